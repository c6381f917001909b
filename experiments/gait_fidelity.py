"""Does a physics setting show an evolved gait as the fine reference does?

    python -m experiments.gait_fidelity RUN_DIR [RUN_DIR ...] \
        [--settings 3:4 6:4 12:4 12:20]

The ranking check (``experiments.physics_fidelity``) asks whether a
setting orders random genomes as the fine reference does; this asks
whether it shows an evolved gait alike: each run's best genome is
replayed, while the head travels as the emergence study measures it, in
the fine C reference (``experiments.walking.fine_replay``'s setting) and in
the engine c at each setting (substeps:solver iterations), and its
slip-aware stance duty factor and share of sliding contact steps are
printed with their differences from the reference's (docs/physics.md,
*The stepping bodies' training physics*).
"""

from __future__ import annotations

import argparse
import dataclasses
import pathlib
import sys
from typing import Any, NamedTuple

import numpy as np

from experiments import studylib

TRAVEL_SHARE = 0.9  # the emergence study's
TOLERANCE = 0.05  # on the stance duty factor and the sliding share


class Setting(NamedTuple):
  substeps: int
  iterations: int


def parse_setting(text: str) -> Setting:
  try:
    substeps, iterations = (int(part) for part in text.split(':'))
  except ValueError:
    raise argparse.ArgumentTypeError(
        f'{text!r}: give SUBSTEPS:ITERATIONS, e.g. 12:4') from None
  if substeps < 1 or iterations < 1:
    raise argparse.ArgumentTypeError(f'{text!r}: both must be >= 1')
  return Setting(substeps, iterations)


def gait(config, genome, engine: str) -> dict[str, Any]:
  """``analysis.walking_row`` of the genome's trial of config in engine,
  while the head travels."""
  from centipede import analysis
  from centipede.replay import replay_trial
  config = config.replace('body.engine', engine)
  score, trajectory = replay_trial(genome, config)
  return analysis.walking_row(analysis.measure_while_travelling(
      config, score, trajectory, TRAVEL_SHARE))


def compare(run_dir: pathlib.Path, settings: list[Setting]
            ) -> tuple[dict[str, Any], dict[Setting, dict[str, Any]]]:
  """(the fine reference's gait, {setting: its gait}) of the run's best
  genome."""
  from centipede import rundir
  from experiments.walking.fine_replay import fine_body
  config = rundir.read_config(run_dir)
  genome = np.load(run_dir / rundir.BEST_GENOME)
  fine = gait(dataclasses.replace(config, body=fine_body(config.body)),
              genome, 'reference')
  return fine, {setting: gait(
      config.replace('body.substeps', setting.substeps)
      .replace('body.solver_iterations', setting.iterations), genome, 'c')
      for setting in settings}


def agrees(fine: dict[str, Any], candidate: dict[str, Any]) -> bool:
  """Whether the candidate's stance and sliding share are both within
  TOLERANCE of the reference's."""
  pairs = [(candidate[column], fine[column])
           for column in ('duty_factor', 'slip_fraction')]
  return all(None not in pair and abs(pair[0] - pair[1]) <= TOLERANCE
             for pair in pairs)


def main() -> int:
  parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
  parser.add_argument('run_dirs', nargs='+', type=pathlib.Path,
                      metavar='RUN_DIR')
  parser.add_argument('--settings', nargs='+', type=parse_setting,
                      default=[Setting(3, 4), Setting(6, 4), Setting(12, 4)],
                      metavar='SUBSTEPS:ITERATIONS')
  args = parser.parse_args()
  from centipede import cli, rundir
  for run_dir in args.run_dirs:
    try:
      rundir.read_config(run_dir)
    except rundir.RunDirError as error:
      return cli.usage_error('gait_fidelity', f'{run_dir}: {error}')
  for run_dir in args.run_dirs:
    fine, candidates = compare(run_dir, args.settings)
    print(f"{run_dir}: fine reference stance {fine['duty_factor']:.3f}, "
          f"sliding {studylib.cell(fine['slip_fraction'])}, moved "
          f"{fine['moved_m']:.2f} m")
    for setting, row in candidates.items():
      print(f'  {setting.substeps} substeps, {setting.iterations} '
            f"iterations: stance {row['duty_factor']:.3f} "
            f"({row['duty_factor'] - fine['duty_factor']:+.3f}), sliding "
            f"{studylib.cell(row['slip_fraction'])}, moved "
            f"{row['moved_m']:.2f} m, waves {row['wave_L']}/{row['wave_R']}: "
            + ('agrees' if agrees(fine, row) else 'differs'))
  return 0


if __name__ == '__main__':
  sys.exit(main())
