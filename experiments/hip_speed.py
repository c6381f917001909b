"""How fast a run's hips turn while its feet stand, slide and swing.

    python -m experiments.hip_speed experiments/emergence/runs/V/seed0
    python -m experiments.hip_speed RUN --set body.hip_damping=0.01

A check of what bounds a gait's stance: a hip motor of torque limit tau and
damping b (BodySpec.torque_limit, hip_damping) turns an unloaded leg at
most tau / b, its free speed. A leg's swing cannot be quicker than the arc
it sweeps at that speed, and a standing foot holds still only while its
hip sweeps it back as fast as the body moves on. The script replays the
run's best genome in the run's own engine, while the head travels (the
emergence study's share of the way), sorts every leg's every control step
into standing (touching, the contact point slower than the gait measures'
slip threshold), sliding forward or backward (touching and faster, along
or against the head's travel) and in the air, and prints for each how
fast the hips turn: the median and 90th percentile of |d angle / dt|
(central differences of the recorded hip angles, rad/s) and the median as a
share of the free speed.
"""

from __future__ import annotations

import argparse
import pathlib
from typing import NamedTuple

import numpy as np

from centipede import analysis, gait, rundir
from centipede.config import RunConfig
from centipede.replay import replay_trial
from centipede.trial import Trajectory

# The emergence study's TRAVEL_SHARE: the gait while the head travels.
TRAVEL_SHARE = 0.9
KINDS = ('standing', 'sliding forward', 'sliding backward', 'in the air')


class HipSpeed(NamedTuple):
  """How fast the hips turn in one kind of leg step.

  Attributes:
    kind: one of KINDS.
    steps: how many leg steps (a leg in a control step) are of this kind.
    median_rad_s: the median |hip angular speed| over them, rad/s (None
      without steps).
    p90_rad_s: its 90th percentile, rad/s (None without steps).
    of_free_speed: median_rad_s / (torque_limit / hip_damping); None
      without steps or without damping.
  """
  kind: str
  steps: int
  median_rad_s: float | None
  p90_rad_s: float | None
  of_free_speed: float | None


def step_kinds(config: RunConfig, trajectory: Trajectory
               ) -> dict[str, np.ndarray]:
  """{kind: bool[T, N, 2]} for KINDS, which partition the recorded trial's
  leg steps (NumPy Trajectory, leading axis T); in a trial whose head ends
  where it began, every slide counts as sliding backward."""
  dt = config.body.control_dt
  parts = analysis.kinematics(analysis.compile_body(config.body, config.task),
                              np.asarray(trajectory.qpos, float))
  contact = np.asarray(trajectory.leg_contact, bool)
  sliding = gait.sliding_steps(contact, analysis.contact_slip(config, parts),
                               analysis.slip_threshold(trajectory, dt))
  forward = analysis.moving_forward(trajectory.head_position,
                                    analysis.contact_velocity(config, parts))
  if forward is None:
    forward = np.zeros_like(contact)
  return {'standing': contact & ~sliding,
          'sliding forward': sliding & forward,
          'sliding backward': sliding & ~forward,
          'in the air': ~contact}


def free_speed(body) -> float | None:
  """The hip's free speed torque_limit / hip_damping, rad/s, of a BodySpec;
  None without damping."""
  return body.torque_limit / body.hip_damping if body.hip_damping > 0 \
      else None


def hip_speeds(config: RunConfig, trajectory: Trajectory) -> list[HipSpeed]:
  """One HipSpeed per KINDS of the recorded trial (at least 2 steps)."""
  if len(trajectory.leg_angles) < 2:
    raise ValueError(f'a trial of {len(trajectory.leg_angles)} steps has no '
                     'hip speeds: it needs at least 2')
  body = config.body
  speed = np.abs(np.gradient(np.asarray(trajectory.leg_angles, float),
                             body.control_dt, axis=0))
  free = free_speed(body)
  rows = []
  for kind, steps in step_kinds(config, trajectory).items():
    if not steps.any():
      rows.append(HipSpeed(kind, 0, None, None, None))
      continue
    median = float(np.median(speed[steps]))
    rows.append(HipSpeed(kind, int(steps.sum()), median,
                         float(np.percentile(speed[steps], 90)),
                         median / free if free else None))
  return rows


def run_hip_speeds(directory: pathlib.Path, assignments=(),
                   travel_share: float = TRAVEL_SHARE
                   ) -> tuple[RunConfig, list[HipSpeed]]:
  """(the config replayed, ``hip_speeds``) of the run's best genome in its
  config with ``assignments`` ('field=value') applied, while the head
  travels travel_share of the way."""
  config = rundir.read_config(directory)
  for assignment in assignments:
    config = config.with_assignment(assignment)
  _, trajectory = replay_trial(np.load(directory / rundir.BEST_GENOME), config)
  config, trajectory = analysis.while_travelling(config, trajectory,
                                                 travel_share)
  return config, hip_speeds(config, trajectory)


def _fmt(value: float | None, spec: str) -> str:
  return '-' if value is None else format(value, spec)


def main() -> None:
  parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
  parser.add_argument('run', type=pathlib.Path, help='a run directory')
  parser.add_argument('--set', nargs='+', default=[], metavar='FIELD=VALUE',
                      help='replay with config fields changed')
  args = parser.parse_args()
  if not (args.run / rundir.BEST_GENOME).exists():
    parser.error(f'{args.run}: no {rundir.BEST_GENOME} (not a run directory?)')
  try:
    config, rows = run_hip_speeds(args.run, args.set)
  except ValueError as error:
    parser.error(str(error))
  body = config.body
  print(f'{args.run}: hips {body.torque_limit:g} N*m, damping '
        f'{body.hip_damping:g} N*m*s/rad, free speed '
        f'{_fmt(free_speed(body), ".2f")} rad/s; {config.task.n_steps} '
        'control steps while the head travels')
  total = sum(row.steps for row in rows)
  print('| leg steps | share | median hip speed | 90th percentile | '
        'median / free speed |')
  print('| --- | --- | --- | --- | --- |')
  for row in rows:
    print(f'| {row.kind} | {row.steps / total:.2f} | '
          f'{_fmt(row.median_rad_s, ".2f")} rad/s | '
          f'{_fmt(row.p90_rad_s, ".2f")} rad/s | '
          f'{_fmt(row.of_free_speed, ".2f")} |')


if __name__ == '__main__':
  main()
