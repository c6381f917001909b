"""The passive trunk's natural frequencies, and the stiffness that puts its
slowest yaw mode at a frequency.

    python -m experiments.emergence.trunk_modes     # the trunk study's three

The trunk's hinges (a pitch and a yaw hinge between each two segments,
``body.trunk`` 'passive') all have the stiffness k. Its modes are those of
the body in the air at its standing pose, with the legs held to their
segments: the mass matrix of C MuJoCo (``mj_fullM``) over the free joint
and the trunk's hinges, the free joint eliminated (the body floats, so
its rigid motion is no mode), gives M_t; then k v = omega^2 M_t v, so each
mode's frequency is sqrt(k / lambda) / (2 pi) for an eigenvalue lambda of
M_t, and grows as sqrt(k). A mode is a yaw or a pitch mode by where its
motion lies. The floor, the feet's friction and gravity are left out: they
add their own restoring forces, in pitch most.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from typing import NamedTuple

import mujoco
import numpy as np

from centipede.body import compile_body
from centipede.config import BodySpec

# The trunk study's targets for the slowest yaw mode, Hz: the span of the
# per-leg runs' stride frequencies (about 1-2 Hz).
TARGETS_HZ = (1.0, 1.5, 2.0)
# The body whose trunk the study makes passive.
BASE_VARIANT = 'stepping_weak_hip_lift_far_per_leg'


class Mode(NamedTuple):
  """One natural mode of the trunk: frequency_hz, and plane ('yaw' or
  'pitch', where most of its motion lies)."""

  frequency_hz: float
  plane: str


def trunk_modes(body: BodySpec) -> list[Mode]:
  """The passive trunk's modes (module docstring), slowest first; a
  ValueError for a body without a passive trunk."""
  if not body.passive_trunk:
    raise ValueError(f"BodySpec.trunk must be 'passive' for trunk modes, "
                     f'got {body.trunk!r}')
  model = compile_body(body).model
  data = mujoco.MjData(model)
  mujoco.mj_forward(model, data)
  mass = np.zeros((model.nv, model.nv))
  mujoco.mj_fullM(model, data, mass)
  names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, joint)
           for joint in model.dof_jntid]
  free = [i for i, name in enumerate(names) if name == 'root']
  trunk = [i for i, name in enumerate(names)
           if name.startswith(('pitch', 'yaw'))]
  coupling = mass[np.ix_(free, trunk)]
  trunk_mass = (mass[np.ix_(trunk, trunk)]
                - coupling.T @ np.linalg.solve(mass[np.ix_(free, free)],
                                               coupling))
  eigenvalues, vectors = np.linalg.eigh(trunk_mass)
  yaw = np.array([names[i].startswith('yaw') for i in trunk])
  modes = [Mode(math.sqrt(body.trunk_stiffness / value) / (2 * math.pi),
                'yaw' if (vector[yaw] ** 2).sum() > 0.5 else 'pitch')
           for value, vector in zip(eigenvalues, vectors.T, strict=True)]
  return sorted(modes)


def slowest(modes: list[Mode], plane: str = 'yaw') -> float:
  """The slowest mode's frequency in a plane, Hz."""
  return min(mode.frequency_hz for mode in modes if mode.plane == plane)


def stiffness_for(body: BodySpec, target_hz: float) -> float:
  """The trunk stiffness, N*m/rad, that puts body's slowest yaw mode at
  target_hz (the modes grow as the square root of the stiffness)."""
  if not target_hz > 0:
    raise ValueError(f'target_hz must be > 0, got {target_hz!r}')
  return body.trunk_stiffness * (target_hz / slowest(trunk_modes(body))) ** 2


def main(argv=None) -> int:
  parser = argparse.ArgumentParser(
      prog='python -m experiments.emergence.trunk_modes',
      description=__doc__.split('\n\n')[0])
  parser.add_argument('--targets-hz', type=float, nargs='+',
                      default=list(TARGETS_HZ), metavar='HZ',
                      help='the slowest yaw modes wanted (default: the '
                           "trunk study's)")
  args = parser.parse_args(argv)
  from experiments.emergence import study
  body = dataclasses.replace(
      study.EMERGENCE.config(BASE_VARIANT, 0).body, trunk='passive')
  print(f'{body.n_segments} segments; the modes at trunk stiffness '
        f'{body.trunk_stiffness:g} N*m/rad: ' + ', '.join(
            f'{mode.plane} {mode.frequency_hz:.2f}'
            for mode in trunk_modes(body)) + ' Hz')
  for target in args.targets_hz:
    stiffness = stiffness_for(body, target)
    modes = trunk_modes(dataclasses.replace(body,
                                            trunk_stiffness=stiffness))
    print(f'slowest yaw mode {target:g} Hz: stiffness {stiffness:.4g} '
          f'N*m/rad (slowest pitch mode {slowest(modes, "pitch"):.2f} Hz)')
  return 0


if __name__ == '__main__':
  raise SystemExit(main())
