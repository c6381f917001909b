"""The files of a training run, and how they are read back.

A run directory holds:

    config.json       the RunConfig (every setting that decides the result)
    log.csv           one row per evaluated generation: generation, best,
                      mean, worst, unstable, wall_s
    best_genome.npy   f32[G], the best individual so far
    checkpoint.npz    the whole GAState after the last logged generation
    summary.json      the final figures, once the run has finished

Every file is written to a temporary name and renamed into place, so a run
killed at any moment leaves the previous version of each file whole.
"""

from __future__ import annotations

import csv
import io
import json
import os
import pathlib
from typing import Any, Callable

import jax
import jax.numpy as jnp
import numpy as np

from centipede.config import RunConfig
from centipede.ga import GAState, Metrics

CONFIG = 'config.json'
LOG = 'log.csv'
BEST_GENOME = 'best_genome.npy'
CHECKPOINT = 'checkpoint.npz'
SUMMARY = 'summary.json'
LOG_COLUMNS = ('generation', 'best', 'mean', 'worst', 'unstable', 'wall_s')


def _write_atomically(path: pathlib.Path,
                      write: Callable[[io.BufferedWriter], None]) -> None:
  temporary = path.with_name(f'.{path.name}.tmp')
  with open(temporary, 'wb') as file:
    write(file)
    file.flush()
    os.fsync(file.fileno())
  os.replace(temporary, path)


def _write_text(path: pathlib.Path, text: str) -> None:
  _write_atomically(path, lambda file: file.write(text.encode()))


def _number(value: Any) -> str:
  """A float32-exact decimal (9 significant digits); inf as 'inf'."""
  return f'{float(value):.9g}'


def write_config(run_dir: pathlib.Path, config: RunConfig) -> None:
  write_json(run_dir, CONFIG, config.to_dict())


def read_config(run_dir: pathlib.Path) -> RunConfig:
  return RunConfig.from_dict(json.loads((run_dir / CONFIG).read_text()))


def write_json(run_dir: pathlib.Path, name: str, data: dict[str, Any]) -> None:
  _write_text(run_dir / name, json.dumps(data, indent=2) + '\n')


def save_checkpoint(run_dir: pathlib.Path, state: GAState) -> None:
  """Writes the whole GAState (the key as its raw data and PRNG impl)."""
  arrays = {name: np.asarray(getattr(state, name))
            for name in ('population', 'fitness', 'best_genome',
                         'best_fitness', 'generation')}
  arrays['key_data'] = np.asarray(jax.random.key_data(state.key))
  arrays['key_impl'] = np.array(str(jax.random.key_impl(state.key)))
  _write_atomically(run_dir / CHECKPOINT,
                    lambda file: np.savez(file, **arrays))


def load_checkpoint(run_dir: pathlib.Path) -> GAState:
  """The GAState saved by ``save_checkpoint``, bit for bit."""
  with np.load(run_dir / CHECKPOINT) as saved:
    return GAState(
        population=jnp.asarray(saved['population']),
        fitness=jnp.asarray(saved['fitness']),
        best_genome=jnp.asarray(saved['best_genome']),
        best_fitness=jnp.asarray(saved['best_fitness']),
        generation=jnp.asarray(saved['generation']),
        key=jax.random.wrap_key_data(saved['key_data'],
                                     impl=str(saved['key_impl'])),
    )


def checkpoint_generation(run_dir: pathlib.Path) -> int:
  """How many generations the saved checkpoint has evaluated."""
  with np.load(run_dir / CHECKPOINT) as saved:
    return int(saved['generation'])


def save_best_genome(run_dir: pathlib.Path, genome: jax.Array) -> None:
  _write_atomically(run_dir / BEST_GENOME,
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
