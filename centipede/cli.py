"""What the commands (train, evaluate, view) share: one-line usage errors,
the config flags and the on-disk cache of compiled programs.

A bad command line or run directory raises ``UsageError``; the command
prints it as ``<command>: error: <message>`` and exits with status 2,
never with a traceback.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Mapping
import json
import os
import pathlib
import sys
from typing import Any

import jax

from centipede.config import RunConfig

USAGE_STATUS = 2


class UsageError(Exception):
  """A bad command line or run directory; the message is one line."""


class Parser(argparse.ArgumentParser):
  """An ArgumentParser that raises UsageError instead of exiting."""

  def error(self, message):
    raise UsageError(message)


def at_least(minimum: int) -> Callable[[str], int]:
  """An argparse type: an integer >= minimum, else a message saying so."""
  def parse(text: str) -> int:
    try:
      value = int(text)
    except ValueError:
      raise argparse.ArgumentTypeError(
          f'must be an integer, got {text!r}') from None
    if value < minimum:
      raise argparse.ArgumentTypeError(f'must be >= {minimum}, got {value}')
    return value
  return parse


def add_config_flags(parser: argparse.ArgumentParser) -> None:
  """--config FILE and --set PATH=VALUE (repeatable)."""
  parser.add_argument(
      '--config', type=pathlib.Path, metavar='FILE',
      help='a RunConfig as JSON, whole or partial (what it leaves out keeps '
           'its value); see --print-config of centipede.train')
  parser.add_argument(
      '--set', action='append', default=[], metavar='SECTION.FIELD=VALUE',
      help='set one config field, e.g. body.n_segments=3 or '
           'task.n_steps=300; repeatable, applied last')


def read_config_file(path: pathlib.Path, base: RunConfig) -> RunConfig:
  """base with the JSON config in ``path`` over it; UsageError naming the
  file and what is wrong."""
  try:
    data = json.loads(path.read_text())
  except OSError as error:
    raise UsageError(f'--config {path}: cannot read it: '
                     f'{error.strerror or error}') from None
  except ValueError as error:  # JSON syntax, or not UTF-8
    raise UsageError(f'--config {path}: not JSON: {error}') from None
  try:
    return RunConfig.from_dict(data, base=base)
  except ValueError as error:
    raise UsageError(f'--config {path}: {error}') from None


def apply_config_flags(args: argparse.Namespace, base: RunConfig,
                       shorthands: Mapping[str, tuple[str, Any]] = {},
                       ) -> RunConfig:
  """base, then the --config file, then each shorthand flag given
  (flag -> (config path, value or None)), then each --set; UsageError naming
  the flag whose value is bad."""
  config = base
  if args.config is not None:
    config = read_config_file(args.config, config)
  for flag, (path, value) in shorthands.items():
    if value is not None:
      try:
        config = config.replace(path, value)
      except ValueError as error:
        raise UsageError(f'--{flag} {value}: {error}') from None
  for assignment in args.set:
    try:
      config = config.with_assignment(assignment)
    except ValueError as error:
      raise UsageError(f'--set {error}') from None
  return config


def print_whole(text: str) -> None:
  """Prints text to stdout. A reader that stops early (``| head``) ends the
  output quietly instead of with a BrokenPipeError traceback."""
  try:
    print(text, flush=True)
  except BrokenPipeError:
    # Python would hit the broken pipe again flushing stdout at exit.
    os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())


def first_line(error: Exception) -> str:
  """The first line of an error's message (its type's name if it has
  none), for a one-line report."""
  text = str(error).strip()
  return text.splitlines()[0] if text else type(error).__name__


def usage_error(command: str, error) -> int:
  """Prints ``<command>: error: <error>`` to stderr; returns the status 2."""
  print(f'{command}: error: {error}', file=sys.stderr)
  return USAGE_STATUS


CACHE_ENV = 'JAX_COMPILATION_CACHE_DIR'


def default_cache_dir(environ: Mapping[str, str] = os.environ) -> pathlib.Path:
  """$XDG_CACHE_HOME/centipede/jax, or ~/.cache/centipede/jax."""
  base = environ.get('XDG_CACHE_HOME') or pathlib.Path.home() / '.cache'
  return pathlib.Path(base) / 'centipede' / 'jax'


def use_compile_cache(environ: Mapping[str, str] = os.environ) -> str | None:
  """Turns on JAX's persistent compilation cache for this process, so that a
  rerun of the same configuration loads its compiled programs instead of
  compiling them again (the same executable, so the same results bit for
  bit). Call it before the first compile.

  A JAX_COMPILATION_CACHE_DIR the user set wins (JAX reads it itself);
  otherwise the cache lives in default_cache_dir(). If that directory cannot
  be made or written, the run goes on without the cache.
  JAX_ENABLE_COMPILATION_CACHE=false turns the cache off either way.

  Returns:
    The cache directory in use, or None when there is none.
  """
  if CACHE_ENV in environ:
    return environ[CACHE_ENV] or None
  path = default_cache_dir(environ)
  try:
    path.mkdir(parents=True, exist_ok=True)
  except OSError:
    return None
  if not os.access(path, os.W_OK | os.X_OK):
    return None
  jax.config.update('jax_compilation_cache_dir', str(path))
  return str(path)


def add_ray_flags(parser: argparse.ArgumentParser) -> None:
  """--actors and --ray-address: the engine c's trials on Ray actors
  (``centipede.ray_trials``)."""
  parser.add_argument(
      '--actors', type=at_least(1), metavar='N',
      help='run the engine c on N Ray actors, processes of their own (the '
           'ray extra); the trials are the same at any count')
  parser.add_argument(
      '--ray-address', metavar='ADDRESS',
      help="with --actors: 'auto' joins this machine's Ray cluster, an "
           'address joins that one (default: a Ray of this machine alone, '
           'on the loopback address)')
