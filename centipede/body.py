"""The centipede as MJCF, and the compiled MuJoCo model with its index maps.

``centipede_mjcf(spec)`` writes the model of docs/spec.md §1: N box torsos
welded into one rigid chain under a free root joint, two legs per segment on
unlimited hinges about the lateral axis, one torque motor per leg and contact
with the floor only; with stepping legs (BodySpec.legs) each leg is on a
limited hip hinge about the vertical axis and a limited lift hinge about
the body axis, each with its motor. Names are stable, so tools can rely on
them:

  bodies     seg{i}, leg_L{i}, leg_R{i}; with compliant legs also
             foot_L{i}, foot_R{i} (each foot on its spring slide)
  joints     root (free), hip_L{i}, hip_R{i}; with stepping legs also
             lift_L{i}, lift_R{i}; with compliant legs also
             spring_L{i}, spring_R{i} (the slides); with a passive trunk
             pitch{i}, yaw{i} (i >= 1, segment i to segment i-1)
  actuators  motor_L{i}, motor_R{i}; with stepping legs also
             lift_motor_L{i}, lift_motor_R{i}
  geoms      floor, torso{i}, leg_L{i}, leg_R{i}; with collision proxies also
             belly{i} (torso proxy), foot_L{i}, foot_R{i} (tip spheres)
  sites      tip_L{i}, tip_R{i} (leg tips)

``python -m centipede.make_models`` writes the committed ``models/*.xml``.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import mujoco
import numpy as np

from centipede import legs
from centipede import terrain
from centipede.config import BodySpec, TaskSpec

SIDES = ('L', 'R')
# Creature geoms collide with the floor (conaffinity 1) and never with each
# other (their own conaffinity is 0).
_CREATURE_CONTACT = 'contype="1" conaffinity="0"'
_FLOOR_CONTACT = 'contype="0" conaffinity="1"'
_NO_CONTACT = 'contype="0" conaffinity="0"'


def _fmt(*values: float) -> str:
  return ' '.join(f'{v:.9g}' for v in values)


def standing_height(spec: BodySpec) -> float:
  """Height of the torso centres, m, at which the lowest part just touches
  the floor with every leg at angle 0."""
  tilt = math.radians(spec.leg_tilt_deg)
  foot_depth = spec.leg_length * math.sin(tilt) + spec.leg_radius
  return max(spec.torso_height / 2, foot_depth)


def _leg_xml(spec: BodySpec, i: int, side: str, indent: str) -> str:
  sign = 1.0 if side == 'L' else -1.0
  tilt = math.radians(spec.leg_tilt_deg)
  attach_y = sign * spec.torso_width / 2
  tip = (0.0, sign * spec.leg_length * math.cos(tilt),
         -spec.leg_length * math.sin(tilt))
  leg_contact = _NO_CONTACT if spec.collision_proxies else _CREATURE_CONTACT
  lines = [
      f'<body name="leg_{side}{i}" pos="{_fmt(0, attach_y, 0)}">',
      *legs.KINDS[spec.legs].hinges_xml(spec, i, side),
      f'  <geom name="leg_{side}{i}" type="capsule"'
      f' fromto="{_fmt(0, 0, 0, *tip)}" size="{spec.leg_radius:.9g}"'
      f' mass="{spec.leg_mass:.9g}" material="leg" {leg_contact}/>',
  ]
  if spec.compliant_legs:
    lines += _compliant_foot_xml(spec, i, side, tip)
  else:
    if spec.collision_proxies:
      lines.append(
          f'  <geom name="foot_{side}{i}" type="sphere" pos="{_fmt(*tip)}"'
          f' size="{spec.leg_radius:.9g}" mass="0" {_CREATURE_CONTACT}'
          ' group="3"/>'
      )
    lines.append(
        f'  <site name="tip_{side}{i}" pos="{_fmt(*tip)}" size="0.005"/>')
  lines.append('</body>')
  return '\n'.join(indent + line for line in lines)


def _compliant_foot_xml(spec: BodySpec, i: int, side: str,
                        tip: tuple[float, float, float]) -> list[str]:
  """A foot body at the leg's tip on a slide along the line from the hip
  axis (the leg frame's y axis) to the tip, i.e. the leg frame's z axis: the
  floor pushes it up toward the axis against the spring; unloaded it rests
  fully extended, at the tip."""
  return [
      f'  <body name="foot_{side}{i}" pos="{_fmt(*tip)}">',
      f'    <joint name="spring_{side}{i}" type="slide" axis="0 0 1"'
      f' range="0 {spec.leg_spring_travel:.9g}"'
      f' stiffness="{spec.leg_spring_stiffness:.9g}"'
      f' damping="{spec.leg_spring_damping:.9g}"/>',
      f'    <geom name="foot_{side}{i}" type="sphere"'
      f' size="{spec.leg_radius:.9g}" mass="{spec.foot_mass:.9g}"'
      f' material="leg" {_CREATURE_CONTACT}/>',
      f'    <site name="tip_{side}{i}" pos="0 0 0" size="0.005"/>',
      '  </body>',
  ]


def _belly_shape(spec: BodySpec) -> str:
  """The type and size attributes of a torso's floor-contact proxy."""
  half = (spec.torso_length / 2, spec.torso_width / 2, spec.torso_height / 2)
  if spec.torso_proxy == 'ellipsoid':
    return f'type="ellipsoid" size="{_fmt(*half)}"'
  reach = half[1] - half[2]
  # A torso as high as it is wide leaves no capsule axis: use its sphere.
  if reach <= 1e-6 * half[1]:
    return f'type="sphere" size="{half[2]:.9g}"'
  return (f'type="capsule" fromto="{_fmt(0, -reach, 0, 0, reach, 0)}"'
          f' size="{half[2]:.9g}"')


def _segment_open_xml(spec: BodySpec, i: int, indent: str,
                      lift: float = 0.0) -> str:
  """The opening of segment i's body (its torso and legs); the caller closes
  it. In the rigid trunk segments 1.. are children of the head, each welded
  to it (no joint): one rigid chain whose kinematic tree is 3 deep for any
  N, which keeps MJX's per-depth passes, and its compile, short. In the
  passive trunk segment i is a child of segment i-1, joined to it by a pitch
  and a yaw hinge half way between the two. ``lift`` raises the head (and
  so the creature) above the standing height, m."""
  if i == 0:
    height = standing_height(spec) + lift
    head = (f'<body name="seg0" pos="{_fmt(0, 0, height)}">\n'
            f'{indent}  <freejoint name="root"/>')
  elif spec.passive_trunk:
    joint = (f' type="hinge" pos="{_fmt(spec.segment_spacing / 2, 0, 0)}"'
             f' stiffness="{spec.trunk_stiffness:.9g}"'
             f' damping="{spec.trunk_damping:.9g}"')
    head = (f'<body name="seg{i}" pos="{_fmt(-spec.segment_spacing, 0, 0)}">'
            f'\n{indent}  <joint name="pitch{i}" axis="0 1 0"{joint}/>'
            f'\n{indent}  <joint name="yaw{i}" axis="0 0 1"{joint}/>')
  else:
    head = (f'<body name="seg{i}" '
            f'pos="{_fmt(-i * spec.segment_spacing, 0, 0)}">')
  half = (spec.torso_length / 2, spec.torso_width / 2, spec.torso_height / 2)
  torso_contact = _NO_CONTACT if spec.collision_proxies else _CREATURE_CONTACT
  lines = [
      f'  <geom name="torso{i}" type="box" size="{_fmt(*half)}"'
      f' mass="{spec.torso_mass:.9g}" material="torso" {torso_contact}/>',
  ]
  if spec.collision_proxies:
    lines.append(
        f'  <geom name="belly{i}" {_belly_shape(spec)}'
        f' mass="0" {_CREATURE_CONTACT} group="3"/>'
    )
  body = '\n'.join(indent + line for line in lines)
  legs = '\n'.join(_leg_xml(spec, i, side, indent + '  ') for side in SIDES)
  return f'{indent}{head}\n{body}\n{legs}'


def _floor_contact_patterns(spec: BodySpec) -> tuple[str, str]:
  """The names of the geoms by which a leg and a torso meet the floor, as
  patterns of side and i."""
  if spec.collision_proxies:
    return 'foot_{side}{i}', 'belly{i}'
  return 'leg_{side}{i}', 'torso{i}'


def _floor_contact_names(spec: BodySpec) -> list[str]:
  """Every floor-contact geom's name: the legs' (L0, R0, L1, ...), then the
  torsos'."""
  legs, torsos = _floor_contact_patterns(spec)
  return ([legs.format(side=side, i=i) for i in range(spec.n_segments)
           for side in SIDES]
          + [torsos.format(i=i) for i in range(spec.n_segments)])


def _contact_sensors_xml(spec: BodySpec) -> str:
  """A contact sensor on each floor-contact geom: whether it has contacts
  and the least distance among them (negative: penetrating), which is the
  contact rule (``trial.touching``) without reading MjData's contacts."""
  sensors = '\n'.join(
      f'    <contact name="touch_{name}" geom1="{name}" num="1" '
      'data="found dist" reduce="mindist"/>'
      for name in _floor_contact_names(spec))
  return f'  <sensor>\n{sensors}\n  </sensor>\n'


def centipede_mjcf(spec: BodySpec = BodySpec(),
                   field: terrain.Heightfield | None = None,
                   contact_sensors: bool = False) -> str:
  """Returns the MJCF text of the centipede described by ``spec``.

  Args:
    spec: the body and physics setting; it validated itself on construction.
    field: rough terrain (``terrain.heightfield``) instead of the flat
      floor; the creature then starts just above its highest point under
      the body (the settled start lets it down). The heights themselves are
      model data, set by ``compile_body``.
    contact_sensors: if True, a contact sensor touch_<geom> on each
      floor-contact geom (legs first, then torsos), for engines that read
      contacts through sensors (centipede.engine_c); sensors change nothing
      in the physics.

  Returns:
    An MJCF document as a string; ``mujoco.MjModel.from_xml_string`` compiles
    it.
  """
  if not isinstance(spec, BodySpec):
    raise ValueError(f'spec must be a BodySpec, got {spec!r}')
  n = spec.n_segments
  lift = 0.0 if field is None else _terrain_lift(spec, field)
  segments = [_segment_open_xml(spec, 0, '    ', lift)]
  if spec.passive_trunk:  # each segment inside the one in front
    indents = ['    ' + '  ' * i for i in range(n)]
    segments += [_segment_open_xml(spec, i, indents[i]) for i in range(1, n)]
    closing = '\n'.join(f'{indent}</body>' for indent in reversed(indents))
  else:
    segments += [_segment_open_xml(spec, i, '      ') + '\n      </body>'
                 for i in range(1, n)]
    closing = '    </body>'
  motors = '\n'.join(
      f'    <motor name="{motor}_{side}{i}" joint="{joint}_{side}{i}"'
      f' gear="1" ctrlrange="{_fmt(-limit, limit)}"/>'
      for motor, joint, limit in _motors(spec)
      for i in range(n) for side in SIDES
  )
  return f"""<mujoco model="centipede_{n}">
  <!-- Generated by centipede.body.centipede_mjcf; do not edit by hand. -->
  <!-- {spec} -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{spec.timestep:.9g}" iterations="{spec.solver_iterations}"
          ls_iterations="{spec.linesearch_iterations}" solver="{spec.solver}"
          integrator="Euler" cone="pyramidal"/>
  <visual>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/>
  </visual>
  <asset>
    {'' if field is None else terrain.mjcf_asset(field)}
    <texture name="grid" type="2d" builtin="checker" width="256" height="256"
             rgb1="0.32 0.36 0.40" rgb2="0.24 0.27 0.30"/>
    <material name="floor" texture="grid" texrepeat="8 8" texuniform="true"/>
    <material name="torso" rgba="0.72 0.42 0.20 1"/>
    <material name="leg" rgba="0.25 0.18 0.12 1"/>
  </asset>
  <default>
    <geom condim="3" friction="{spec.friction:.9g} 0.005 0.0001"/>
  </default>
  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true"/>
    {_floor_xml(field)}
{chr(10).join(segments)}
{closing}
  </worldbody>
  <actuator>
{motors}
  </actuator>
{_contact_sensors_xml(spec) if contact_sensors else ''}</mujoco>
"""


def _motors(spec: BodySpec) -> list[tuple[str, str, float]]:
  """(motor name, joint name, torque limit) of each kind of a leg's
  motors, in the order of the controller's commands."""
  return [(motor, joint, getattr(spec, limit))
          for motor, joint, limit in legs.KINDS[spec.legs].motors]


@dataclasses.dataclass(frozen=True)
class CompiledBody:
  """A compiled centipede and where its parts live in MuJoCo's arrays.

  Attributes:
    spec: the spec it was built from.
    model: the compiled C model.
    hip_qpos: (N, 2) qpos addresses of hip_L{i}, hip_R{i}.
    hip_dof: (N, 2) dof addresses of the same hinges.
    joint_qpos: (N, 2 H) qpos addresses of every driven hinge of segment
      i, H = BodySpec.leg_hinges per leg: hip_L{i}, hip_R{i} (then
      lift_L{i}, lift_R{i} with stepping legs), the controller's order.
    joint_dof: (N, 2 H) dof addresses of the same hinges.
    motor: (N, 2 H) actuator ids of their motors (motor_L{i}, motor_R{i},
      then lift_motor_L{i}, lift_motor_R{i}).
    torque_limits: (2 H,) each of a segment's motors' torque limit, N*m.
    torso_bodies: (N,) body ids of seg{i}.
    head_bodies: ids of the head segment's bodies: seg0, leg_L0, leg_R0
      (and foot_L0, foot_R0 with compliant legs).
    head_mass_fraction: f32 masses of those bodies over their sum.
    leg_geoms: (N, 2) id of the geom by which each leg meets the floor.
    tip_sites: (N, 2) ids of the sites tip_L{i}, tip_R{i} (each foot
      sphere's centre).
    torso_geoms: (N,) ids of each torso's floor-contact geom.
    floor_geom: id of the floor.
    sensed_geoms: (K,) the geoms whose contact sensor is the k-th (legs
      then torsos), or (0,) without contact sensors.
  """

  spec: BodySpec
  model: mujoco.MjModel
  hip_qpos: np.ndarray
  hip_dof: np.ndarray
  joint_qpos: np.ndarray
  joint_dof: np.ndarray
  motor: np.ndarray
  torque_limits: np.ndarray
  torso_bodies: np.ndarray
  head_bodies: np.ndarray
  head_mass_fraction: np.ndarray
  leg_geoms: np.ndarray
  tip_sites: np.ndarray
  torso_geoms: np.ndarray
  floor_geom: int
  sensed_geoms: np.ndarray

  @functools.cached_property
  def motor_order(self) -> np.ndarray | None:
    """(nu,): where each actuator's command sits among the legs' commands
    (N, 2 H) flattened, so that ctrl = commands.reshape(N * 2 H)[order];
    None if some actuator drives no leg."""
    ids = self.motor.ravel()
    if not np.array_equal(np.sort(ids), np.arange(self.model.nu)):
      return None
    return np.argsort(ids)

  def head_position(self, xipos):
    """Head segment's centre of mass (..., 3) from the bodies' centres of
    mass xipos (..., nbody, 3); works on NumPy and JAX arrays."""
    return self.head_mass_fraction @ xipos[..., self.head_bodies, :]

  @property
  def mass(self) -> float:
    """The whole creature's mass, kg."""
    return float(self.model.body_mass.sum())

  @property
  def weight(self) -> float:
    """The whole creature's weight under the model's gravity, N."""
    return self.mass * float(np.linalg.norm(self.model.opt.gravity))


def _floor_xml(field: terrain.Heightfield | None) -> str:
  if field is None:
    return (f'<geom name="floor" type="plane" size="0 0 0.05" '
            f'material="floor" {_FLOOR_CONTACT}/>')
  return (f'<geom name="floor" type="hfield" hfield="terrain" '
          f'pos="{_fmt(*field.centre, 0)}" material="floor" '
          f'{_FLOOR_CONTACT}/>')


def _terrain_lift(spec: BodySpec, field: terrain.Heightfield) -> float:
  """The highest terrain point under the standing creature's footprint, m,
  plus a millimetre."""
  reach = spec.torso_width / 2 + spec.leg_length + spec.leg_radius
  x = np.linspace(-spec.n_segments * spec.segment_spacing,
                  spec.torso_length / 2, 8 * spec.n_segments + 2)
  y = np.linspace(-reach, reach, 16)
  xs, ys = np.meshgrid(x, y)
  return float(field.height_at(xs, ys).max()) + 1e-3


def compile_body(spec: BodySpec = BodySpec(), task: TaskSpec | None = None,
                 contact_sensors: bool = False) -> CompiledBody:
  """Compiles ``centipede_mjcf(spec, contact_sensors=...)`` and looks up its
  parts by name; with a ``task`` whose terrain is rough, on that terrain's
  heightfield (the trial's own model: pass the task wherever a trial is
  simulated or drawn).
  """
  field = None if task is None else terrain.heightfield(spec, task)
  model = mujoco.MjModel.from_xml_string(
      centipede_mjcf(spec, field, contact_sensors))
  if field is not None:
    model.hfield_data[:] = field.heights.ravel()

  def ids(obj: mujoco.mjtObj, pattern: str) -> np.ndarray:
    """(N, 2) ids of the pattern's left and right parts, or (N,) ids if the
    pattern names no side."""
    found = np.array(
        [[mujoco.mj_name2id(model, obj, pattern.format(side=s, i=i))
          for s in SIDES] for i in range(spec.n_segments)]
    )
    return found if '{side}' in pattern else found[:, 0]

  motors = _motors(spec)
  joints = np.concatenate(
      [ids(mujoco.mjtObj.mjOBJ_JOINT, f'{joint}_{{side}}{{i}}')
       for _, joint, _ in motors], axis=1)
  leg_geom, torso_geom = _floor_contact_patterns(spec)
  sensed = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
            for name in _floor_contact_names(spec)] if contact_sensors else []
  head_names = ['seg0', 'leg_L0', 'leg_R0']
  if spec.compliant_legs:
    head_names += ['foot_L0', 'foot_R0']
  head_bodies = np.array([
      mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
      for name in head_names])
  head_masses = model.body_mass[head_bodies]
  return CompiledBody(
      spec=spec,
      model=model,
      hip_qpos=model.jnt_qposadr[joints[:, :2]],
      hip_dof=model.jnt_dofadr[joints[:, :2]],
      joint_qpos=model.jnt_qposadr[joints],
      joint_dof=model.jnt_dofadr[joints],
      motor=np.concatenate([
          ids(mujoco.mjtObj.mjOBJ_ACTUATOR, f'{motor}_{{side}}{{i}}')
          for motor, _, _ in motors], axis=1),
      torque_limits=np.repeat([limit for _, _, limit in motors], 2),
      torso_bodies=ids(mujoco.mjtObj.mjOBJ_BODY, 'seg{i}'),
      head_bodies=head_bodies,
      head_mass_fraction=(head_masses / head_masses.sum()).astype(np.float32),
      leg_geoms=ids(mujoco.mjtObj.mjOBJ_GEOM, leg_geom),
      tip_sites=ids(mujoco.mjtObj.mjOBJ_SITE, 'tip_{side}{i}'),
      torso_geoms=ids(mujoco.mjtObj.mjOBJ_GEOM, torso_geom),
      floor_geom=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, 'floor'),
      sensed_geoms=np.array(sensed, np.int64),
  )
