"""The gait-map study: which gaits can this creature use at each speed, and
which costs least?

    python -m experiments.gait_map               # map what is missing
    python -m experiments.gait_map --only chain
    python -m experiments.gait_map --report      # figures and tables only

Each map (MAPS) is a ``centipede.gait_map`` search over the speed and the
stance duty factor of the emergence study's weak-hip, weak-lift stepping
body (``stepping_weak_hip_lift_far_per_leg``: 12 substeps, the light 10 m
ahead), its cost of transport the objective: with the structure-free
per-leg oscillators, and with the coupled chain beside it. Maps live in
``maps/<name>/``, checkpointed every iteration: a killed or stopped map
resumes where it stopped, and a finished one is skipped.
"""

from __future__ import annotations

import argparse
import pathlib
import sys
from collections.abc import Sequence

from experiments import studylib

HERE = pathlib.Path(__file__).resolve().parent
EMERGENCE_VARIANTS = HERE.parent / 'emergence' / 'variants'
BODY = 'stepping_weak_hip_lift_far_per_leg'
# A trial of 250 control steps (4.2 s, half the paper's 8.3 s): the
# descriptors hold on the full trial (README: the elites replayed).
TRIAL_STEPS = 250
SETTINGS = ('body.engine=c', f'task.n_steps={TRIAL_STEPS}')
# name -> the assignments over BODY's variant file.
MAPS = {
    'per_leg': (),
    'chain': ('controller.oscillator=coupled',),
}
STUDY = studylib.Study('gait_map', HERE, tuple((name, 1) for name in MAPS),
                       SETTINGS, variants_from=EMERGENCE_VARIANTS)


def map_spec(evaluations: int | None = None, threads: int = 1):
  """The study's MapSpec: speed 0-0.8 body lengths/s (the fastest run so
  far, 0.47) by stance 0-1, 20 x 20; a passing gait moves 0.15 m, keeps its
  torsos down at most studylib.TORSO_DOWN of the time and does not drag."""
  from centipede import gait_map
  spec = gait_map.MapSpec(
      ranges=((0.0, 0.8), (0.0, 1.0)), min_moved_m=0.15,
      max_torso_fraction=studylib.TORSO_DOWN, threads=threads)
  if evaluations is not None:
    spec = gait_map.MapSpec(**{**spec.to_dict(), 'evaluations': evaluations})
  return spec


def map_config(name: str):
  """The RunConfig of map ``name``'s trials."""
  return studylib.variant_config(STUDY, BODY, 0, MAPS[name])


def map_dir(name: str) -> pathlib.Path:
  return HERE / 'maps' / name


def run_map(name: str, spec) -> bool:
  """Runs map ``name`` to spec's budget, or resumes it; True if it reached
  the budget, False if stopped (Ctrl-C)."""
  from centipede import evolution, gait_map, progress

  def report(search):
    progress.message(
        f'{name}: {gait_map.describe(search.log[-1], spec.evaluations)}')

  with evolution.StopRequest('gait map') as stop:
    search = gait_map.run(map_config(name), spec, map_dir(name), report, stop)
  return search.evaluations >= spec.evaluations


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
  parser = argparse.ArgumentParser(prog='python -m experiments.gait_map',
                                   description=__doc__.split('\n\n')[0])
  parser.add_argument('--only', nargs='+', choices=tuple(MAPS),
                      help='these maps only (default: all)')
  parser.add_argument('--report', action='store_true',
                      help='figures and tables of the maps as they stand; '
                           'map nothing')
  parser.add_argument('--evaluations', type=int, metavar='N',
                      help='the budget (default: the MapSpec\'s, 50,000)')
  parser.add_argument('--threads', type=int, default=1,
                      help="the engine c's threads (1: one map per core)")
  return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
  args = parse_args(argv)
  from centipede import cli, gait_map
  try:
    spec = map_spec(args.evaluations, args.threads)
  except ValueError as error:
    return cli.usage_error('experiments.gait_map', error)
  if not args.report:
    for name in args.only or MAPS:
      try:
        if not run_map(name, spec):
          print('gait map: stopped; run it again to continue',
                file=sys.stderr)
          return 130
      except (gait_map.MapError, cli.UsageError) as error:
        return cli.usage_error('experiments.gait_map', error)
  return 0
