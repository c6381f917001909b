"""How many of its feet a stepping body needs to hold its torsos off the floor.

    python -m experiments.standing --body torque_limit=0.1 lift_torque_limit=0.4
    python -m experiments.standing --body lift_torque_limit=0.4 torso_mass=0.4

A body-design check for the emergence study: a body that few of its feet
can carry leaves a gait free to stand on few, one that needs most of them
makes it stand on most (or put its torsos down). For each
count k of feet down, the legs' lift motors press k feet down at full
torque and hold the others up at full torque, the hips unpowered, in C
MuJoCo at the body's own step; after ``--seconds`` the script prints the
torsos' lowest clearance above the floor, whether any torso touches it,
and the fewest feet from which every larger count holds the torsos up.
The feet down are spread evenly over the body in the pattern of a gait
whose two sides step in antiphase: up to one foot a segment, its side
alternating from segment to segment, then the others.
"""

from __future__ import annotations

import argparse
import dataclasses
from typing import NamedTuple

import mujoco
import numpy as np

from centipede import trial
from centipede.body import compile_body
from centipede.config import BodySpec, body_options


class Stand(NamedTuple):
  """A body standing on some of its feet.

  Attributes:
    feet_down: how many feet press on the floor.
    clearance_m: the lowest torso centre's height less half the torso's
      height, m (a tilted torso's edge may be lower).
    torso_touches: whether a torso touches the floor at the end.
  """
  feet_down: int
  clearance_m: float
  torso_touches: bool


def feet_down_set(n_segments: int, count: int) -> set[tuple[int, int]]:
  """The ``count`` (segment, side) legs pressed down, side 0 left and 1
  right: up to one foot a segment, the side alternating along the body
  (the pattern of a gait whose sides step in antiphase), the segments
  spread evenly along the body; beyond n_segments feet, the others, spread
  the same way."""
  first = [(i, i % 2) for i in range(n_segments)]
  second = [(i, 1 - side) for i, side in first]

  def spread(legs: list[tuple[int, int]], m: int) -> list[tuple[int, int]]:
    return [legs[j] for j in
            np.linspace(0, len(legs) - 1, m).round().astype(int)] if m else []

  if count <= n_segments:
    return set(spread(first, count))
  return set(first) | set(spread(second, count - n_segments))


def stand(spec: BodySpec, feet_down: int, seconds: float = 2.0) -> Stand:
  """The body after ``seconds`` with the feet of ``feet_down_set``
  pressed down and the rest held up, both at full lift torque.

  Raises:
    ValueError: for a body without stepping legs, a count outside
      [0, 2 N] or seconds not above 0.
  """
  if not spec.stepping_legs:
    raise ValueError(f'legs={spec.legs!r}: standing needs stepping legs '
                     '(their lift motors)')
  legs = 2 * spec.n_segments
  if not 0 <= feet_down <= legs:
    raise ValueError(f'feet_down={feet_down}: must be in [0, {legs}]')
  if not seconds > 0:
    raise ValueError(f'seconds={seconds}: must be > 0')
  body = compile_body(spec)
  model = body.model
  data = mujoco.MjData(model)
  lift_motors = body.motor[:, 2:]
  down = feet_down_set(spec.n_segments, feet_down)
  for i in range(spec.n_segments):
    for side in (0, 1):
      # A positive lift torque raises either side's foot.
      sign = -1.0 if (i, side) in down else 1.0
      data.ctrl[lift_motors[i, side]] = sign * spec.lift_torque_limit
  for _ in range(round(seconds / model.opt.timestep)):
    mujoco.mj_step(model, data)
  _, torso_contact = trial.c_floor_contacts(body, data)
  lowest = float(np.min(data.xpos[body.torso_bodies, 2]))
  return Stand(feet_down, lowest - spec.torso_height / 2,
               bool(torso_contact.any()))


def held_from(stands: list[Stand]) -> int | None:
  """The fewest feet down from which every larger count in ``stands`` holds
  every torso off the floor too (None if the most feet do not): a count
  below it that holds, between counts that do not, is left out."""
  held = None
  for s in sorted(stands, key=lambda s: -s.feet_down):
    if s.torso_touches:
      break
    held = s.feet_down
  return held


def main() -> None:
  parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
  parser.add_argument('--body', nargs='*', default=[], metavar='FIELD=VALUE',
                      help='BodySpec fields over the stepping legs '
                           '(e.g. torso_mass=0.4)')
  parser.add_argument('--seconds', type=float, default=2.0,
                      help='how long each stand is simulated, s')
  args = parser.parse_args()
  try:
    stepping = BodySpec(legs='stepping')
    spec = dataclasses.replace(stepping, **body_options(args.body, stepping))
    stands = [stand(spec, k, args.seconds)
              for k in range(2 * spec.n_segments, -1, -1)]
  except ValueError as error:
    parser.error(str(error))
  weight = float(compile_body(spec).weight)
  print(f'{spec.n_segments} segments with stepping legs, '
        f'{" ".join(args.body) or "default body"}: weight {weight:.1f} N, '
        f'lift motors {spec.lift_torque_limit} N*m, {args.seconds} s')
  print('feet down  torso clearance (mm)  torso on the floor')
  for s in stands:
    print(f'{s.feet_down:9d}  {1000 * s.clearance_m:20.1f}  '
          f'{"yes" if s.torso_touches else "no"}')
  print('every count of feet from this one up holds every torso off the '
        f'floor: {held_from(stands)}')


if __name__ == '__main__':
  main()
