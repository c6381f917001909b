"""The files of a training run, and how they are read back.

A run directory holds:

    config.json       the RunConfig (every setting that decides the result)
    log.csv           one row per evaluated generation: generation, best,
                      mean, worst, unstable, wall_s
    best_genome.npy   f32[G], the best individual so far
    checkpoint.npz    the whole GAState after the last logged generation (an
                      evosax algorithm's state as strategy0, strategy1,
                      ...), and the config it was made with
    summary.json      the final figures, once the run has finished
    provenance.jsonl  the software and machine of each start and resume
                      (``centipede.provenance``; never read back)

Every file is written to a temporary name and renamed into place, so a run
killed at any moment leaves the previous version of each file whole.

``create`` opens a new run directory and ``resume`` an existing one; both
check everything before they change a file, and raise ``RunDirError`` with
a one-line message when the directory cannot serve. Before its first write a
process takes the directory's lock and holds it until it exits, so a second
process cannot write the same run (``RunInUse``).
"""

from __future__ import annotations

import csv
import fcntl
import io
import json
import os
import pathlib
from typing import Any
from collections.abc import Callable
from typing import NamedTuple
import zipfile

import jax
import jax.numpy as jnp
import numpy as np

from centipede.config import RunConfig
from centipede.controller import genome_size
from centipede.ga import GAState, Metrics

CONFIG = 'config.json'
LOG = 'log.csv'
BEST_GENOME = 'best_genome.npy'
CHECKPOINT = 'checkpoint.npz'
SUMMARY = 'summary.json'
RUN_FILES = (CONFIG, LOG, BEST_GENOME, CHECKPOINT, SUMMARY)
LOG_COLUMNS = ('generation', 'best', 'mean', 'worst', 'unstable', 'wall_s')


def write_atomically(path: pathlib.Path,
                     write: Callable[[io.BufferedWriter], None]) -> None:
  """Writes path whole or not at all: write(file) into a temporary file
  beside it, synced, then renamed over it (a kill leaves the old one)."""
  temporary = path.with_name(f'.{path.name}.tmp')
  with open(temporary, 'wb') as file:
    write(file)
    file.flush()
    os.fsync(file.fileno())
  os.replace(temporary, path)


def _write_text(path: pathlib.Path, text: str) -> None:
  write_atomically(path, lambda file: file.write(text.encode()))


def _number(value: Any) -> str:
  """A float32-exact decimal (9 significant digits); inf as 'inf'."""
  return f'{float(value):.9g}'


class RunDirError(ValueError):
  """A run directory that cannot serve; the message is one line."""


class RunExists(RunDirError):
  """A new run was asked for in a directory that already holds one."""


class RunInUse(RunDirError):
  """Another process holds the run directory's lock."""


class CheckpointError(RunDirError):
  """A checkpoint that cannot be read, or that belongs to another run."""


def write_config(run_dir: pathlib.Path, config: RunConfig) -> None:
  write_json(run_dir, CONFIG, config.to_dict())


def read_config(run_dir: pathlib.Path) -> RunConfig:
  """The run's stored config; RunDirError if there is none or it is bad."""
  path = run_dir / CONFIG
  if not path.is_file():
    raise RunDirError(f'no {CONFIG} there (not a run directory)')
  try:
    return RunConfig.from_dict(json.loads(path.read_text()))
  except (ValueError, OSError) as error:
    raise RunDirError(f'bad {CONFIG}: {error}') from None


def write_json(run_dir: pathlib.Path, name: str, data: dict[str, Any]) -> None:
  _write_text(run_dir / name, json.dumps(data, indent=2) + '\n')


_STATE_ARRAYS = ('population', 'fitness', 'best_genome', 'best_fitness',
                 'generation')
_CHECKPOINT_ARRAYS = (*_STATE_ARRAYS, 'key_data', 'key_impl', 'config')
# The leaves of an evosax algorithm's state (GAState.strategy), in
# jax.tree.leaves order: strategy0, strategy1, ...
STRATEGY = 'strategy'
# The device count a checkpoint records; checkpoints older than the record
# have none and resume on any count.
DEVICES = 'devices'


def save_checkpoint(run_dir: pathlib.Path, state: GAState,
                    config: RunConfig, n_devices: int | None = None) -> None:
  """Writes the whole GAState (the key as its raw data and PRNG impl), the
  config it was made with and, if given, how many devices the population was
  split over (a resume must use as many: ``check_devices``)."""
  arrays = {name: np.asarray(getattr(state, name)) for name in _STATE_ARRAYS}
  arrays['key_data'] = np.asarray(jax.random.key_data(state.key))
  arrays['key_impl'] = np.array(str(jax.random.key_impl(state.key)))
  arrays['config'] = np.array(json.dumps(config.to_dict()))
  for index, leaf in enumerate(jax.tree.leaves(state.strategy)):
    arrays[f'{STRATEGY}{index}'] = np.asarray(leaf)
  if n_devices is not None:
    arrays[DEVICES] = np.array(n_devices, np.int64)
  write_atomically(run_dir / CHECKPOINT,
                   lambda file: np.savez(file, **arrays))


def read_checkpoint(run_dir: pathlib.Path,
                    config: RunConfig) -> dict[str, np.ndarray]:
  """The checkpoint's arrays, checked to be whole and to belong to a run of
  ``config`` (any n_generations). NumPy only: safe before JAX picks devices.

  Raises:
    CheckpointError: naming what is wrong (unreadable or truncated, an array
      missing or of the wrong shape, non-finite genes, another config).
  """
  try:
    with np.load(run_dir / CHECKPOINT, allow_pickle=False) as saved:
      arrays = {name: saved[name] for name in saved.files}  # reads, CRC-checks
  except (OSError, ValueError, EOFError, KeyError,
          zipfile.BadZipFile) as error:
    raise CheckpointError(f'unreadable {CHECKPOINT}: {error}') from None
  missing = sorted(set(_CHECKPOINT_ARRAYS) - set(arrays))
  if missing:
    raise CheckpointError(f'{CHECKPOINT} lacks {missing}')
  try:
    made_with = RunConfig.from_dict(json.loads(str(arrays['config'])))
  except (ValueError, TypeError) as error:
    raise CheckpointError(f'{CHECKPOINT} holds a bad config: {error}') from None
  changed = made_with.same_run_differences(config)
  if changed:
    raise CheckpointError(
        f'{CHECKPOINT} was made for another run than {CONFIG} describes '
        f'(checkpoint vs {CONFIG}): {"; ".join(changed)}')
  p, g = config.ga.population_size, genome_size(config.controller,
                                                config.body.leg_hinges)
  expected = {'population': (p, g), 'fitness': (p,), 'best_genome': (g,),
              'best_fitness': (), 'generation': ()}
  for name, shape in expected.items():
    if arrays[name].shape != shape:
      raise CheckpointError(
          f'{CHECKPOINT}: {name} has shape {arrays[name].shape}, a run of '
          f'population {p} and genome length {g} needs {shape}')
  if not np.all(np.isfinite(arrays['population'])):
    raise CheckpointError(f'{CHECKPOINT}: the population has non-finite genes')
  if np.isnan(arrays['fitness']).any() or np.isnan(arrays['best_fitness']):
    raise CheckpointError(f'{CHECKPOINT}: fitness holds NaN')
  if int(arrays['generation']) < 0:
    raise CheckpointError(f'{CHECKPOINT}: generation '
                          f'{int(arrays["generation"])} < 0')
  return arrays


def state_from_checkpoint(arrays: dict[str, np.ndarray],
                          template: GAState | None = None) -> GAState:
  """The GAState of ``read_checkpoint``'s arrays, bit for bit. An evosax
  algorithm's state takes its structure from ``template`` (a fresh state
  of the same run, ``strategies.init``); without one the checkpoint must
  hold none.

  Raises:
    CheckpointError: if the saved algorithm state does not fit the
      template's (another algorithm, or arrays of other shapes).
  """
  structure = jax.tree.structure(() if template is None
                                 else template.strategy)
  expected = (() if template is None else jax.tree.leaves(template.strategy))
  saved = sorted((name for name in arrays if name.startswith(STRATEGY)),
                 key=lambda name: int(name[len(STRATEGY):]))
  leaves = [arrays[name] for name in saved]
  if len(leaves) != len(expected) or any(
      leaf.shape != np.shape(want) or leaf.dtype != np.asarray(want).dtype
      for leaf, want in zip(leaves, expected, strict=False)):
    raise CheckpointError(
        f'{CHECKPOINT} holds {len(leaves)} optimiser arrays that do not fit '
        f'the run\'s optimiser ({len(expected)} arrays)')
  return GAState(
      **{name: jnp.asarray(arrays[name]) for name in _STATE_ARRAYS},
      key=jax.random.wrap_key_data(arrays['key_data'],
                                   impl=str(arrays['key_impl'])),
      strategy=jax.tree.unflatten(structure,
                                  [jnp.asarray(leaf) for leaf in leaves]))


def load_checkpoint(run_dir: pathlib.Path, config: RunConfig,
                    template: GAState | None = None) -> GAState:
  """The GAState saved by ``save_checkpoint``, checked against config
  (``state_from_checkpoint``'s template for an evosax algorithm's)."""
  return state_from_checkpoint(read_checkpoint(run_dir, config), template)


def checkpoint_devices(run_dir: pathlib.Path) -> int | None:
  """How many devices the checkpoint's run was split over (None if there is
  no whole, readable checkpoint, or it predates the record). NumPy only."""
  try:
    with np.load(run_dir / CHECKPOINT, allow_pickle=False) as saved:
      arrays = {name: saved[name] for name in saved.files}  # reads, CRC-checks
      return int(arrays[DEVICES]) if DEVICES in arrays else None
  except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile):
    return None


def check_devices(checkpoint: dict[str, np.ndarray] | None,
                  n_devices: int) -> None:
  """RunDirError unless a run resumed from ``checkpoint`` (read_checkpoint's
  arrays; None: a new run) may go on over n_devices: the count it recorded,
  if any. The split decides how trials are batched, so only the same count
  continues the run bit for bit."""
  if checkpoint is None or DEVICES not in checkpoint:
    return
  recorded = int(checkpoint[DEVICES])
  if recorded != n_devices:
    raise RunDirError(
        f'the run was split over {recorded} devices and must go on over as '
        f'many (--devices {recorded}), not {n_devices}')


def checkpoint_generation(run_dir: pathlib.Path) -> int | None:
  """How many generations the checkpoint has evaluated (None if there is
  no readable one)."""
  try:
    with np.load(run_dir / CHECKPOINT, allow_pickle=False) as saved:
      return int(saved['generation'])
  except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile):
    return None


def save_best_genome(run_dir: pathlib.Path, genome: jax.Array) -> None:
  write_atomically(run_dir / BEST_GENOME,
                   lambda file: np.save(file, np.asarray(genome, np.float32)))


def log_row(metrics: Metrics, wall_s: float) -> dict[str, str]:
  """One log.csv row for a generation's metrics, as text."""
  return {
      'generation': str(int(metrics.generation)),
      'best': _number(metrics.best),
      'mean': _number(metrics.mean),
      'worst': _number(metrics.worst),
      'unstable': str(int(metrics.n_unstable)),
      'wall_s': f'{wall_s:.3f}',
  }


def read_log(run_dir: pathlib.Path) -> list[dict[str, str]]:
  """log.csv's rows (empty if there is none yet)."""
  path = run_dir / LOG
  if not path.exists():
    return []
  with open(path, newline='') as file:
    return list(csv.DictReader(file))


def write_log(run_dir: pathlib.Path, rows: list[dict[str, str]]) -> None:
  """Replaces log.csv with these rows."""
  text = io.StringIO()
  writer = csv.DictWriter(text, LOG_COLUMNS, lineterminator='\n')
  writer.writeheader()
  writer.writerows(rows)
  _write_text(run_dir / LOG, text.getvalue())


# ------------------------------------------------ opening a run directory


class Start(NamedTuple):
  """Where a run starts: its directory, the checkpoint's arrays to continue
  from (None: a new run from the seed), the log rows kept, and whether this
  process writes the run files (in a multi-process run only process 0
  does)."""
  run_dir: pathlib.Path
  checkpoint: dict[str, np.ndarray] | None
  log_rows: list[dict[str, str]]
  writes: bool = True


def create(run_dir: pathlib.Path, config: RunConfig) -> Start:
  """A new run in ``run_dir`` (made if needed): writes config.json there.

  Raises:
    RunExists: if the directory already holds any run file; nothing is
      changed.
    RunDirError: if it holds other files, or cannot be written.
  """
  present = [name for name in RUN_FILES if (run_dir / name).exists()]
  if present:
    raise RunExists(f'already holds a run ({present[0]})')
  others = _other_files(run_dir)
  if others:
    raise RunDirError(
        f'holds {len(others)} file(s) of no run ({others[0]}, ...): choose '
        'a new or empty directory, so that the run files land among none '
        'of yours')
  _write_config_there(run_dir, config)
  return Start(run_dir, None, [])


def _other_files(run_dir: pathlib.Path) -> list[str]:
  """The names in run_dir (if it is a directory) that no run wrote: all but
  the temporary files of a run killed while writing its first file."""
  if not run_dir.is_dir():
    return []
  ours = {f'.{name}.tmp' for name in RUN_FILES}
  return sorted(path.name for path in run_dir.iterdir()
                if path.name not in ours)


def resume(run_dir: pathlib.Path, config: RunConfig,
           n_devices: int | None = None, write: bool = True) -> Start:
  """The run in ``run_dir`` continued with ``config``, which may differ from
  the stored one only where a resume may (``RunConfig.same_run_differences``:
  more generations), over n_devices (if given, checked against the count the
  checkpoint recorded: ``check_devices``). Checks the config, the log and
  the checkpoint, then (if ``write``) rewrites config.json.

  Raises:
    RunDirError: naming what is wrong (another config, an unreadable or
      short log, a damaged or foreign checkpoint, fewer generations than
      already evaluated, another device count); nothing is changed.
  """
  changed = read_config(run_dir).same_run_differences(config)
  if changed:
    raise RunDirError(f'the run was made with another config (the run\'s vs '
                      f'the one asked for): {"; ".join(changed)}')
  try:
    rows = read_log(run_dir)
  except (OSError, UnicodeDecodeError, csv.Error) as error:
    raise RunDirError(f'unreadable {LOG}: {error}') from None
  if not (run_dir / CHECKPOINT).exists():
    if rows:
      raise RunDirError(f'{LOG} has {len(rows)} generations but there is no '
                        f'{CHECKPOINT}')
    if write:
      _write_config_there(run_dir, config)  # stopped before generation 0
    return Start(run_dir, None, [])
  checkpoint = read_checkpoint(run_dir, config)
  if n_devices is not None:
    check_devices(checkpoint, n_devices)
  done = int(checkpoint['generation'])
  if config.ga.n_generations < done:
    raise RunDirError(f'the run has already evaluated {done} generations, '
                      f'more than ga.n_generations {config.ga.n_generations}')
  logged = [row.get('generation') for row in rows[:done]]
  if logged != [str(g) for g in range(done)]:
    raise RunDirError(f'{LOG} does not hold the {done} generations of '
                      f'{CHECKPOINT}')
  if write:
    _write_config_there(run_dir, config)
  return Start(run_dir, checkpoint, rows[:done])


# The run directories this process holds the lock of: resolved path -> the
# open descriptor that holds it (kept open until the process exits).
_CLAIMED: dict[pathlib.Path, int] = {}


def claim(run_dir: pathlib.Path) -> None:
  """Takes the lock of the existing directory ``run_dir`` for this process
  until it exits (an exclusive flock on the directory itself, which the
  system drops when the process ends, however it ends); claiming a
  directory this process holds already does nothing.

  Raises:
    RunInUse: if another process holds it; nothing is changed.
  """
  path = pathlib.Path(run_dir).resolve()
  if path in _CLAIMED:
    return
  descriptor = os.open(path, os.O_RDONLY)
  try:
    fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
  except BlockingIOError:
    os.close(descriptor)
    raise RunInUse('another process is writing this run (it holds the run '
                   "directory's lock); let it finish or stop it first"
                   ) from None
  _CLAIMED[path] = descriptor


def _write_config_there(run_dir: pathlib.Path, config: RunConfig) -> None:
  try:
    run_dir.mkdir(parents=True, exist_ok=True)
    claim(run_dir)  # RunInUse is no OSError: it passes as it is
    write_config(run_dir, config)
  except OSError as error:
    raise RunDirError(
        f'cannot write there: {error.strerror or error}') from None
