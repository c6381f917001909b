"""``python -m centipede.train``: the paper's evolution experiment.

    python -m centipede.train                      # the paper: 8 segments,
                                                   # 20 x 300 generations
    python -m centipede.train --segments 3 --generations 50 --out runs/small
    python -m centipede.train --config variant.json --set task.n_steps=300
    python -m centipede.train --resume runs/small --generations 80

The config is the paper's (or, with --resume, the stored run's), then the
--config file over it, then the shorthand flags (--segments, --population,
--generations, --steps, --seed), then each --set. A resume may only raise
the generation count. The run itself is ``centipede.evolution.run``; this
module parses flags, opens the run directory and reports. Bad flags and run
directories that cannot serve are refused in one line (exit status 2)
before any compute and without changing a file.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import pathlib
import sys

import jax

from centipede import cli
from centipede import evolution
from centipede import parallel
from centipede import rundir
from centipede.config import RunConfig

PAPER = RunConfig()
PROG = 'centipede.train'
# Shorthand flags: flag -> the config field it sets.
CONFIG_FLAGS = {
    'segments': 'body.n_segments',
    'population': 'ga.population_size',
    'generations': 'ga.n_generations',
    'steps': 'task.n_steps',
    'seed': 'seed',
}


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
  """The command line; UsageError for anything argparse rejects."""
  parser = cli.Parser(
      prog='python -m centipede.train',
      description='Evolve a centipede to crawl toward a light (Ojiri et al.). '
                  'The defaults are the paper\'s experiment.')
  add = parser.add_argument
  cli.add_config_flags(parser)
  add('--print-config', action='store_true',
      help='print the resolved config as JSON and exit')
  # Shorthands default to None so that --resume can tell given from not.
  add('--segments', type=cli.at_least(1), metavar='N',
      help=f'body segments (default {PAPER.body.n_segments})')
  add('--population', type=cli.at_least(1), metavar='P',
      help=f'individuals per generation (default {PAPER.ga.population_size})')
  add('--generations', type=cli.at_least(1), metavar='G',
      help=f'generations to evaluate (default {PAPER.ga.n_generations}); with '
           '--resume, the generation to continue to')
  add('--steps', type=cli.at_least(1), metavar='T',
      help=f'control steps of 1/60 s per trial (default {PAPER.task.n_steps})')
  add('--seed', type=cli.at_least(0), help=f'PRNG seed (default {PAPER.seed})')
  add('--out', type=pathlib.Path, metavar='DIR',
      help='new run directory (default runs/seed<SEED>-<date>-<time>)')
  add('--resume', type=pathlib.Path, metavar='DIR',
      help='continue the run in DIR from its last checkpoint')
  add('--devices', type=cli.at_least(1), metavar='D',
      help='devices to split the population over (default all, at most one '
           'per individual; on a CPU, one per core)')
  args = parser.parse_args(argv)
  if args.resume is not None and args.out is not None:
    raise cli.UsageError('give --resume DIR or --out DIR, not both')
  return args


def resolve_config(args: argparse.Namespace) -> RunConfig:
  """The run's config from the flags (see the module docstring); reads
  config.json with --resume, but no checkpoint. UsageError naming the flag
  whose value is bad."""
  base = PAPER
  if args.resume is not None:
    try:
      base = rundir.read_config(args.resume)
    except rundir.RunDirError as error:
      raise cli.UsageError(f'--resume {args.resume}: {error}') from None
  shorthands = {flag: (path, getattr(args, flag))
                for flag, path in CONFIG_FLAGS.items()}
  return cli.apply_config_flags(args, base, shorthands)


def _default_out(config: RunConfig) -> pathlib.Path:
  return pathlib.Path('runs') / (
      f'seed{config.seed}-{datetime.datetime.now():%Y%m%d-%H%M%S}')


def open_run_dir(args: argparse.Namespace,
                 config: RunConfig) -> rundir.Start:
  """Checks the run directory and writes config.json there, before any
  compute; UsageError, with no file changed, if it cannot serve."""
  if args.resume is not None:
    try:
      return rundir.resume(args.resume, config)
    except rundir.RunDirError as error:
      raise cli.UsageError(f'--resume {args.resume}: {error}') from None
  run_dir = args.out or _default_out(config)
  try:
    return rundir.create(run_dir, config)
  except rundir.RunExists as error:
    raise cli.UsageError(
        f'--out {run_dir}: {error}; continue it with --resume {run_dir} or '
        'choose another --out') from None
  except rundir.RunDirError as error:
    raise cli.UsageError(f'--out {run_dir}: {error}') from None


def _announce(config: RunConfig, start: rundir.Start, mesh) -> None:
  resuming = ''
  if start.checkpoint is not None:
    resuming = (f' (resuming at generation '
                f'{int(start.checkpoint["generation"])})')
  print(f'{PROG}: {config.body.n_segments} segments, population '
        f'{config.ga.population_size}, {config.ga.n_generations} generations '
        f'of {config.task.n_steps} steps, seed {config.seed}, {mesh.size} '
        f'{jax.default_backend()} device(s) -> {start.run_dir}{resuming}',
        file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
  """The command; returns the exit status (2: bad usage, 130: interrupted)."""
  try:
    args = parse_args(argv)
    config = resolve_config(args)
  except cli.UsageError as error:
    return cli.usage_error(PROG, error)
  if args.print_config:
    print(json.dumps(config.to_dict(), indent=2))
    return 0
  # Before JAX touches a device; on a GPU machine this has no effect.
  parallel.request_cpu_devices(
      args.devices or min(os.cpu_count() or 1, config.ga.population_size))
  try:
    mesh = parallel.population_mesh(
        args.devices or min(len(jax.devices()), config.ga.population_size))
  except ValueError as error:
    return cli.usage_error(PROG, f'--devices {args.devices}: {error}')
  try:
    start = open_run_dir(args, config)
  except cli.UsageError as error:
    return cli.usage_error(PROG, error)
  cli.use_compile_cache()
  _announce(config, start, mesh)
  try:
    with evolution.StopRequest(PROG) as stop:
      summary = evolution.run(config, start, mesh,
                              evolution.Progress(config.ga.n_generations),
                              stop)
  except KeyboardInterrupt:
    summary = None
  if summary is None:
    done = rundir.checkpoint_generation(start.run_dir) or 0
    print(f'{PROG}: interrupted with {done} of '
          f'{config.ga.n_generations} generations saved in {start.run_dir}; '
          f'continue with: python -m centipede.train --resume '
          f'{start.run_dir}', file=sys.stderr)
    return 130
  print(f'best fitness {summary["best_fitness"]:.2f} '
        f'(generation {summary["best_generation"]}); the head moved '
        f'{summary["moved_toward_light_m"]:.3f} m toward the light '
        f'({summary["start_distance_m"]:.2f} m away at the start, '
        f'{summary["final_distance_m"]:.3f} m at the end); wall time '
        f'{evolution.duration(summary["wall_s"])}; files in {start.run_dir}')
  return 0


if __name__ == '__main__':
  sys.exit(main())
