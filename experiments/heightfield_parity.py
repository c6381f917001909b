"""A flat heightfield against the plane: how far committed gaits go on
each, and how their feet touch them.

    python -m experiments.heightfield_parity [RUN_DIR ...]

Each run's best genome (default: the emergence study's per-leg runs and
its closest chain run) is replayed in the engine c on the plane and on a
heightfield TERRAIN_M high (``task.terrain_amplitude``: flat to a
hundredth of a millimetre), and each trial's floor contacts are counted
(``terrain.floor_contacts``): contacts per touching foot, and the share
whose normal leans more than terrain.TILTED_DEG from the vertical. Prints
a markdown table.
"""

from __future__ import annotations

import argparse
import pathlib

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
RUNS = HERE / 'emergence' / 'runs'
DEFAULT_RUNS = (
    *(RUNS / 'stepping_weak_hip_lift_far_per_leg' / f'seed{seed}'
      for seed in range(5)),
    RUNS / 'stepping_weak_hip_lift_far_oscillator' / 'seed0',
)
TERRAIN_M = 1e-5


def parity_row(run_dir: pathlib.Path) -> dict:
  """The run's figures on the plane and the flat heightfield: moved_m
  (plane, field), their ratio, slip_fraction, per_foot and tilted_share
  (``terrain.floor_contacts``) on each."""
  from centipede import analysis, rundir, terrain
  from centipede.body import compile_body
  from centipede.replay import replay_trial
  config = rundir.read_config(run_dir).replace('body.engine', 'c')
  genome = np.load(run_dir / rundir.BEST_GENOME)
  row = {'run': str(run_dir.relative_to(HERE))}
  for label, height in (('plane', 0.0), ('field', TERRAIN_M)):
    trial = config.replace('task.terrain_amplitude', height)
    score, trajectory = replay_trial(genome, trial)
    figures = analysis.walking_row(analysis.measure(trial, score,
                                                    trajectory))
    contacts = terrain.floor_contacts(
        compile_body(trial.body, trial.task).model, trajectory.qpos)
    row.update({f'moved_m_{label}': figures['moved_m'],
                f'slip_fraction_{label}': figures['slip_fraction'],
                f'per_foot_{label}': contacts.per_foot,
                f'tilted_share_{label}': contacts.tilted_share})
  row['ratio'] = row['moved_m_field'] / row['moved_m_plane']
  return row


def main(argv=None) -> int:
  parser = argparse.ArgumentParser(
      prog='python -m experiments.heightfield_parity',
      description=__doc__.split('\n\n')[0])
  parser.add_argument('runs', nargs='*', type=pathlib.Path,
                      default=list(DEFAULT_RUNS), metavar='RUN_DIR')
  args = parser.parse_args(argv)
  columns = ('run', 'moved_m_plane', 'moved_m_field', 'ratio',
             'slip_fraction_plane', 'slip_fraction_field', 'per_foot_plane',
             'per_foot_field', 'tilted_share_plane', 'tilted_share_field')
  from experiments import studylib
  rows = [parity_row(run_dir.resolve()) for run_dir in args.runs]
  print('\n'.join(studylib.table_lines(
      columns, ([studylib.cell(row[c]) for c in columns] for row in rows))))
  return 0


if __name__ == '__main__':
  raise SystemExit(main())
