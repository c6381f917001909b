"""The kinds of leg (BodySpec.legs), each one entry of ``KINDS``.

A kind says what a leg is: its driven hinges in the controller's order,
their MJCF, their motors (with the BodySpec field that limits each one's
torque) and whether the leg turns full circles (a crank), which the
controller options that read a leg's angle as a phase need. ``body`` builds
the MJCF from it, ``config`` checks a body and controller against it, and
the controller sizes its network by its hinges: adding a kind of leg is
one entry here.

    kind = legs.KINDS[body.legs]
    kind.joints          # ('hip', 'lift'): hip_L{i}, lift_L{i}, ...
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any


def _fmt(*values: float) -> str:
  return ' '.join(f'{v:.9g}' for v in values)


def _drive(spec: Any) -> str:
  """The hip's damping and armature attributes, closing its joint tag."""
  return (f' damping="{spec.hip_damping:.9g}"'
          f' armature="{spec.hip_armature:.9g}"/>')


def _crank_hinges(spec: Any, i: int, side: str) -> list[str]:
  """The paper's leg: one unlimited hip about the lateral axis."""
  return [f'  <joint name="hip_{side}{i}" type="hinge" axis="0 1 0"'
          f'{_drive(spec)}']


def _stepping_hinges(spec: Any, i: int, side: str) -> list[str]:
  """A hip about the vertical axis, then a lift hinge about the body axis
  (turned with the hip), their axes mirrored on the right so that positive
  angles swing either leg backward and raise either foot."""
  sign = 1 if side == 'L' else -1
  swing = math.radians(spec.swing_range_deg)
  lift = (-math.radians(spec.lift_down_deg), math.radians(spec.lift_up_deg))
  return [
      f'  <joint name="hip_{side}{i}" type="hinge" axis="0 0 {sign}"'
      f' range="{_fmt(-swing, swing)}"{_drive(spec)}',
      f'  <joint name="lift_{side}{i}" type="hinge" axis="{sign} 0 0"'
      f' range="{_fmt(*lift)}"'
      f' stiffness="{spec.lift_stiffness:.9g}"'
      f' damping="{spec.lift_damping:.9g}"'
      f' armature="{spec.hip_armature:.9g}"/>',
  ]


@dataclasses.dataclass(frozen=True)
class LegKind:
  """One kind of leg.

  Attributes:
    name: its BodySpec.legs value.
    joints: its driven hinges' names, in the controller's order (the
      joint of segment i's left leg is f'{joint}_L{i}').
    motors: (motor name, joint name, BodySpec field of its torque limit)
      per hinge, in the same order.
    turns_round: whether the leg turns full circles, so that its hip angle
      is the phase of a cycle.
    hinges_xml: (spec, i, side) -> the MJCF lines of the leg's joints.
  """

  name: str
  joints: tuple[str, ...]
  motors: tuple[tuple[str, str, str], ...]
  turns_round: bool
  hinges_xml: Callable[[Any, int, str], list[str]]

  @property
  def hinges(self) -> int:
    """Driven hinges per leg."""
    return len(self.joints)


KINDS = {kind.name: kind for kind in (
    LegKind('crank', ('hip',), (('motor', 'hip', 'torque_limit'),),
            turns_round=True, hinges_xml=_crank_hinges),
    LegKind('stepping', ('hip', 'lift'),
            (('motor', 'hip', 'torque_limit'),
             ('lift_motor', 'lift', 'lift_torque_limit')),
            turns_round=False, hinges_xml=_stepping_hinges),
)}
NAMES = tuple(KINDS)
# ControllerSpec fields, with their paper values, that read a leg's angle
# as the phase of a full turn: a leg that does not turn round needs these.
PHASE_READERS = (('sides', 'independent'), ('law', 'network'),
                 ('phase_input', 'absolute'))
# Other values of those fields that read no leg's angle as a phase.
PHASE_FREE = frozenset({('law', 'designed')})
