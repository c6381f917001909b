"""Gaits trained on the flat floor, replayed on the rough-terrain variant's
ground: what training on rough terrain adds.

    python -m experiments.walking.terrain_transfer \
        experiments/walking/runs/combo_coupled_compliant_buehler/seed0 [...]

Replays each run's best genome in its engine on the terrain of a rough-terrain
variant (``--terrain-from``, by default the study's
``combo_coupled_compliant_buehler_rough``: its amplitude and feature size)
on the study's 3 unseen terrain seeds. These are the trials of a
rough-terrain run's own evaluation (``study.evaluate``), so a genome trained
on the flat floor and one trained on rough terrain are compared on the same
ground. Writes ``terrain_transfer.json`` in each run directory (the
terrain, and the walking figures per terrain seed and their mean) and
prints one line per run.
"""

from __future__ import annotations

import argparse
import pathlib
import statistics
import sys

import numpy as np

from experiments import studylib
from experiments.walking import study

DEFAULT_TERRAIN_VARIANT = 'combo_coupled_compliant_buehler_rough'
MEAN_COLUMNS = ('moved_m', 'duty_factor', 'antiphase_fraction',
                'torso_contact_fraction', 'cost_of_transport')


def rough_ground(terrain_variant: str,
                 walking: studylib.Study = study.WALKING):
  """The TaskSpec of the walking study's variant; cli.UsageError naming the
  variant if there is none of that name or it trains on the flat floor."""
  from centipede import cli
  ground = walking.config(terrain_variant, 0).task
  if ground.terrain_amplitude == 0:
    raise cli.UsageError(f'--terrain-from {terrain_variant}: that variant '
                         'trains on the flat floor')
  return ground


def transfer(run_dir: pathlib.Path, terrain_variant: str,
             walking: studylib.Study = study.WALKING,
             terrain_seeds: tuple[int, ...] = study.UNSEEN_TERRAINS) -> dict:
  """The run's best genome on the unseen terrains (terrain_seeds) of the
  walking study's terrain_variant; the dict written to
  terrain_transfer.json."""
  from centipede import analysis, engines, rundir
  ground = rough_ground(terrain_variant, walking)
  config = (rundir.read_config(run_dir)
            .replace('task.terrain_amplitude', ground.terrain_amplitude)
            .replace('task.terrain_feature_size', ground.terrain_feature_size))
  genome = np.load(run_dir / rundir.BEST_GENOME)
  rows = [analysis.walking_row(figures)
          for figures in study.unseen_terrain_figures(config, genome,
                                                      terrain_seeds)]
  return {
      'analysis_version': analysis.ANALYSIS_VERSION,
      'engine': engines.label(config.body),
      'terrain_from': terrain_variant,
      'terrain_amplitude': ground.terrain_amplitude,
      'terrain_feature_size': ground.terrain_feature_size,
      'terrain_seeds': list(terrain_seeds), 'per_terrain': rows,
      'mean': {column: _mean(row[column] for row in rows)
               for column in MEAN_COLUMNS},
  }


def _mean(values) -> float | None:
  """None if any value is None (a cost of transport where the body did not
  move forward)."""
  values = list(values)
  return None if None in values else statistics.mean(values)


def _cell(value: float | None) -> str:
  return '-' if value is None else f'{value:.1f}'


def main() -> int:
  parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
  parser.add_argument('run_dirs', nargs='+', type=pathlib.Path,
                      metavar='RUN_DIR')
  parser.add_argument('--terrain-from', default=DEFAULT_TERRAIN_VARIANT,
                      metavar='VARIANT')
  args = parser.parse_args()
  from centipede import cli, parallel, rundir
  try:  # every bad argument before any replay
    rough_ground(args.terrain_from)
  except cli.UsageError as error:
    return cli.usage_error('terrain_transfer', error)
  for run_dir in args.run_dirs:
    try:
      rundir.read_config(run_dir)
    except rundir.RunDirError as error:
      return cli.usage_error('terrain_transfer', f'{run_dir}: {error}')
  parallel.request_cpu_devices(1)
  cli.use_compile_cache()
  for run_dir in args.run_dirs:
    result = transfer(run_dir, args.terrain_from)
    rundir.write_json(run_dir, 'terrain_transfer.json', result)
    mean, rows = result['mean'], result['per_terrain']
    waves = ', '.join(f"{row['wave_L']}/{row['wave_R']}" for row in rows)
    print(f"{run_dir}: on terrains {result['terrain_seeds']} moved "
          f"{mean['moved_m']:.2f} m, duty factor {mean['duty_factor']:.2f}, "
          f"antiphase {mean['antiphase_fraction']:.2f}, torso "
          f"{mean['torso_contact_fraction']:.3f}, CoT "
          f"{_cell(mean['cost_of_transport'])} (means); waves {waves}")
  return 0


if __name__ == '__main__':
  sys.exit(main())
