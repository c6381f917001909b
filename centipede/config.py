"""Every default of the project, in frozen dataclasses.

``BodySpec`` is the creature and its physics setting, ``ControllerSpec`` the
shared segment network, ``TaskSpec`` the trial and its fitness, ``GASpec``
the genetic algorithm, and ``RunConfig`` all four and a seed. Fields marked
*paper* are fixed facts of Ojiri et al.; the others are choices
(docs/spec.md) that a user may change. Every spec checks itself on
construction and raises ``ValueError`` naming the bad field and value, so a
bad setting fails before any model is built or any JAX code is traced.

A run can be configured without code: ``RunConfig.from_dict`` reads a whole
or partial JSON config over a base, and ``RunConfig.with_assignment`` sets
one field from ``section.field=value`` text, typed from the dataclasses
(the reading of text, paths and stored configs is config_text.py's).
"""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

from centipede import config_text
from centipede import legs as legs_lib
from centipede.engines import NAMES as ENGINES
from centipede.legs import NAMES as LEGS


def _require(spec: Any, field: str, ok: bool, requirement: str) -> None:
  if not ok:
    value = getattr(spec, field)
    raise ValueError(
        f'{type(spec).__name__}.{field} must be {requirement}, got {value!r}'
    )


def _is_int(value: Any) -> bool:
  return isinstance(value, int) and not isinstance(value, bool)


def _is_real(value: Any) -> bool:
  return (
      isinstance(value, (int, float))
      and not isinstance(value, bool)
      and math.isfinite(value)
  )


def _check_positive_ints(spec: Any, *fields: str) -> None:
  for field in fields:
    value = getattr(spec, field)
    _require(spec, field, _is_int(value) and value >= 1, 'an integer >= 1')


def _check_nonnegative_ints(spec: Any, *fields: str) -> None:
  for field in fields:
    value = getattr(spec, field)
    _require(spec, field, _is_int(value) and value >= 0, 'an integer >= 0')


def _check_positive_reals(spec: Any, *fields: str) -> None:
  for field in fields:
    value = getattr(spec, field)
    _require(spec, field, _is_real(value) and value > 0, 'a finite number > 0')


def _check_nonnegative_reals(spec: Any, *fields: str) -> None:
  for field in fields:
    value = getattr(spec, field)
    _require(spec, field, _is_real(value) and value >= 0,
             'a finite number >= 0')


TORSO_PROXIES = ('capsule', 'ellipsoid')
OSCILLATORS = ('none', 'clock', 'coupled', 'per_leg')
# The oscillators with phases of their own (a state the trial starts from).
PHASED_OSCILLATORS = ('coupled', 'per_leg')
WAVES = ('free', 'retrograde')
SIDES = ('independent', 'antiphase')
PHASE_INPUTS = ('absolute', 'relative', 'buehler')
LAWS = ('network', 'tracking', 'designed')
TRUNKS = ('rigid', 'passive')
# sqrt(k / m) * dt of a foot spring must stay below this (explicit Euler).
SPRING_STABILITY = 1.5
SOLVERS = ('Newton', 'CG')


@dataclasses.dataclass(frozen=True)
class BodySpec:
  """The centipede and the physics it is simulated with (docs/spec.md §1, §3).

  Segment 0 is the head; the body axis is +x, segment i sits at
  x = -i * segment_spacing. Each segment is a box torso with a left (+y) and a
  right (-y) leg, each leg a capsule on a hinge about the lateral (y) axis
  through its attachment point at the centre of the torso's side face (the
  paper's crank legs), or with stepping legs on two limited hinges there.

  Attributes:
    n_segments: number of segments N (paper: 8 for training, 50 for transfer).
    torso_length: torso box size along the body axis x, m.
    torso_width: torso box size across the body, y, m.
    torso_height: torso box height, z, m.
    segment_spacing: distance between the centres of neighbouring torsos, m.
    torso_mass: mass of one torso, kg.
    leg_length: leg length from attachment to tip, m.
    leg_radius: leg capsule radius (and foot sphere radius), m.
    leg_mass: mass of one leg, kg.
    leg_tilt_deg: *paper* angle between the leg and its rotation axis, deg.
      At angle 0 the leg points outward and this much downward.
    torque_limit: largest torque a hip motor applies, N*m. A leg carrying
      its share of the body's weight (about 1.2 N at the tip, 31 mm from the
      axis) needs about 0.04 N*m; the rest accelerates the body.
    hip_damping: viscous damping in each hip, N*m*s/rad (the motor's back-EMF;
      it sets the free spinning speed torque_limit / hip_damping).
    hip_armature: rotor inertia added to each hip, kg*m^2 (a thin leg alone
      has almost no inertia about its own axis, which would make it spin up
      within one physics step).
    friction: sliding friction coefficient between the creature and floor.
    collision_proxies: if True the floor collides with a proxy of each torso
      (see torso_proxy) and a sphere at each leg tip, which is cheaper; if
      False with the torso box and the whole leg capsule. Masses and inertias
      are the same.
    torso_proxy: the torso's floor-contact shape with the collision proxies:
      'capsule' (across the body, two contact points) or 'ellipsoid'
      (inscribed in the torso box, one contact point, cheaper). Both pass
      the physics ranking check, but motions evolved with the ellipsoid
      transfer worse to the fine reference physics, so the capsule is the
      default (docs/physics.md).
    control_dt: *paper* duration of one control step, s (1/60).
    substeps: physics steps per control step; physics step = control_dt /
      substeps. The default 3 (1/180 s) is the coarsest step that passes
      the physics ranking check (docs/physics.md).
    solver: MuJoCo's constraint solver, 'Newton' or 'CG' (conjugate
      gradient: no Hessian factorisation per iteration).
    solver_iterations: most constraint-solver iterations per step; fewer is
      faster and less faithful (docs/physics.md has what each count gave).
    linesearch_iterations: most line-search iterations per solver
      iteration; the default 4 is the fewest that passes the ranking check.
    leg_spring_stiffness: radially compliant legs (a body option; 0, the
      default, keeps the paper's rigid legs): the foot sits on a slide
      along the line from the hip axis to the tip, on a spring of this
      stiffness, N/m, which the floor compresses toward the axis. Needs
      the collision proxies (the foot sphere is what slides).
    leg_spring_damping: the foot slide's damping, N*s/m.
    leg_spring_travel: how far the foot can be pushed toward the hip axis,
      m (from fully extended, where it rests unloaded).
    trunk: 'rigid' (the paper: every segment welded to the head) or
      'passive' (a body option: each segment joined to the one in front by
      a pitch and a yaw hinge with the stiffness and damping below, the
      flexible trunk linked to undulation at speed). A passive trunk makes
      the kinematic tree N + 2 deep, so MJX compiles slower as N grows.
    trunk_stiffness: stiffness of each trunk hinge, N*m/rad.
    trunk_damping: damping of each trunk hinge, N*m*s/rad.
    foot_mass: mass of a compliant leg's foot, kg. The spring is integrated
      explicitly, so sqrt(leg_spring_stiffness / foot_mass) * timestep must
      stay below 1.5: a 2 g foot on 400 N/m bounces the body off the floor
      at 1/180 s; the default 10 g settles.
    legs: 'crank' (the paper: one unlimited hinge a leg, about the lateral
      axis, which the leg can turn full circles about) or 'stepping' (a body
      option: each leg on two limited hinges at its attachment, as an
      arthropod's coxa: the hip hinge about the vertical axis swings it
      forward and back within +-swing_range_deg, driven by the hip motor
      with torque_limit and hip_damping; then the lift hinge about the
      horizontal axis along the body raises the foot by up to lift_up_deg
      and lowers it by up to lift_down_deg, with its own motor, damping and
      spring). A stepping leg cannot turn round: it has to step. Positive
      angles are mirrored between the sides: a positive hip angle swings
      either leg backward, a positive lift angle raises either foot.
    swing_range_deg: a stepping leg's hip range, +- degrees about pointing
      straight out.
    lift_up_deg: how far a stepping leg's lift hinge raises the foot from
      its rest angle (the leg at leg_tilt_deg below horizontal), degrees.
    lift_down_deg: how far it lowers the foot below its rest angle, degrees.
    lift_torque_limit: the largest torque of a lift motor, N*m. Holding the
      body up on half of the feet takes about 0.3 N*m a leg (a 2.3 N load
      at 0.12 m).
    lift_damping: viscous damping in each lift hinge, N*m*s/rad (its free
      speed lift_torque_limit / lift_damping = 8 rad/s; at the hip's 0.03
      the lift motor whips the leg against its stops and the training
      step's physics no longer ranks as the fine reference's,
      docs/physics.md).
    lift_stiffness: the lift hinge's spring toward the rest angle, N*m/rad
      (a muscle's passive stiffness): with every foot down the body's
      weight bends it about 5 degrees, so the creature stands without
      torque; 0 leaves it to the lift motors.
    engine: the physics engine of the trial (docs/spec.md §3): 'mjx' (MJX's
      JAX implementation, float32, the default; on a GPU the accelerator
      path), 'warp' (MJX's Warp implementation, for GPUs; the ``warp``
      extra), 'c' (C MuJoCo in float64, the population stepped on a thread
      pool of the CPU, outside JAX: the fastest on a CPU, and trainable
      through ``jax.pure_callback``) or 'reference' (the same C MuJoCo one
      trial at a time: for replays and checks, not for training).
  """

  n_segments: int = 8
  torso_length: float = 0.10
  torso_width: float = 0.12
  torso_height: float = 0.04
  segment_spacing: float = 0.11
  torso_mass: float = 0.2
  leg_length: float = 0.12
  leg_radius: float = 0.01
  leg_mass: float = 0.02
  leg_tilt_deg: float = 15.0
  torque_limit: float = 0.3
  hip_damping: float = 0.03
  hip_armature: float = 1e-4
  friction: float = 1.0
  collision_proxies: bool = True
  torso_proxy: str = 'capsule'
  control_dt: float = 1.0 / 60.0
  substeps: int = 3
  solver: str = 'Newton'
  solver_iterations: int = 4
  linesearch_iterations: int = 4
  leg_spring_stiffness: float = 0.0
  leg_spring_damping: float = 2.0
  leg_spring_travel: float = 0.012
  foot_mass: float = 0.01
  trunk: str = 'rigid'
  trunk_stiffness: float = 0.5
  trunk_damping: float = 0.01
  legs: str = 'crank'
  swing_range_deg: float = 45.0
  lift_up_deg: float = 30.0
  lift_down_deg: float = 15.0
  lift_torque_limit: float = 0.8
  lift_damping: float = 0.1
  lift_stiffness: float = 1.5
  engine: str = 'mjx'

  def __post_init__(self):
    _check_positive_ints(
        self, 'n_segments', 'substeps', 'solver_iterations',
        'linesearch_iterations',
    )
    _check_positive_reals(
        self, 'torso_length', 'torso_width', 'torso_height', 'segment_spacing',
        'torso_mass', 'leg_length', 'leg_radius', 'leg_mass', 'torque_limit',
        'control_dt',
    )
    _check_nonnegative_reals(self, 'hip_damping', 'hip_armature', 'friction')
    _require(
        self, 'leg_tilt_deg',
        _is_real(self.leg_tilt_deg) and 0 <= self.leg_tilt_deg < 90,
        'a number of degrees in [0, 90)',
    )
    _require(
        self, 'collision_proxies', isinstance(self.collision_proxies, bool),
        'True or False',
    )
    _require(self, 'torso_proxy', self.torso_proxy in TORSO_PROXIES,
             f'one of {TORSO_PROXIES}')
    _require(self, 'solver', self.solver in SOLVERS, f'one of {SOLVERS}')
    _require(self, 'engine', self.engine in ENGINES, f'one of {ENGINES}')
    _require(
        self, 'torso_height', self.torso_height <= self.torso_width,
        f'<= torso_width ({self.torso_width}) so the torso capsule fits',
    )
    _require(
        self, 'leg_radius', self.leg_radius < self.leg_length,
        f'< leg_length ({self.leg_length})',
    )
    # The body options, checked after the fields they depend on.
    _check_nonnegative_reals(self, 'leg_spring_stiffness',
                             'leg_spring_damping')
    _check_positive_reals(self, 'leg_spring_travel', 'foot_mass')
    _check_nonnegative_reals(self, 'trunk_stiffness', 'trunk_damping')
    _require(self, 'trunk', self.trunk in TRUNKS, f'one of {TRUNKS}')
    _require(self, 'legs', self.legs in LEGS, f'one of {LEGS}')
    _require(self, 'swing_range_deg', _is_real(self.swing_range_deg)
             and 0 < self.swing_range_deg < 90,
             'a number of degrees in (0, 90)')
    _require(self, 'lift_up_deg', _is_real(self.lift_up_deg)
             and 0 < self.lift_up_deg < 90, 'a number of degrees in (0, 90)')
    _require(self, 'lift_down_deg', _is_real(self.lift_down_deg)
             and 0 <= self.lift_down_deg < 90, 'a number of degrees in [0, 90)')
    if self.stepping_legs:
      _require(self, 'lift_down_deg',
               self.lift_down_deg < 90 - self.leg_tilt_deg,
               f'< {90 - self.leg_tilt_deg:g} (90 less leg_tilt_deg) with '
               'stepping legs: the leg stops short of straight down')
    _check_positive_reals(self, 'lift_torque_limit')
    _check_nonnegative_reals(self, 'lift_damping', 'lift_stiffness')
    if self.leg_spring_stiffness > 0:
      _require(self, 'leg_spring_stiffness', self.collision_proxies,
               '0 without the collision proxies (the foot sphere is what '
               'slides)')
      _require(
          self, 'leg_spring_stiffness',
          math.sqrt(self.leg_spring_stiffness / self.foot_mass)
          * self.timestep < SPRING_STABILITY,
          f'small enough for the explicit spring: sqrt(stiffness / '
          f'foot_mass {self.foot_mass}) * timestep {self.timestep:.4g} < '
          f'{SPRING_STABILITY}')

  @property
  def timestep(self) -> float:
    """The physics time step, s."""
    return self.control_dt / self.substeps

  @property
  def n_legs(self) -> int:
    return 2 * self.n_segments

  @property
  def passive_trunk(self) -> bool:
    """Whether neighbouring segments are joined by passive hinges."""
    return self.trunk == 'passive'

  @property
  def stepping_legs(self) -> bool:
    """Whether each leg is on a hip and a lift hinge (legs 'stepping')."""
    return self.legs == 'stepping'

  @property
  def leg_hinges(self) -> int:
    """Driven hinges per leg (``legs.KINDS``): 1 for crank legs, 2 for
    stepping legs."""
    return legs_lib.KINDS[self.legs].hinges

  @property
  def compliant_legs(self) -> bool:
    """Whether each foot sits on a spring slide (leg_spring_stiffness > 0)."""
    return self.leg_spring_stiffness > 0


@dataclasses.dataclass(frozen=True)
class ControllerSpec:
  """The network every segment shares (docs/spec.md §2).

  Attributes:
    n_hidden: *paper* hidden tanh units (20); the paper's 18 inputs and 2
      outputs are fixed by the body (3 segments x 2 legs x (sin, cos, scaled
      speed)).
    velocity_scale: factor on a leg's angular velocity before it enters the
      network, s/rad; the default maps the free spinning speed of a leg
      (BodySpec.torque_limit / hip_damping = 10 rad/s) to about 1.
    The options below are described, with their genes and equations, in
    docs/spec.md §6 (one place); each is a table entry in controller.py.
    oscillator: 'none' (the paper), 'clock' (a phase per segment from two
      genes, frequency and lag), 'coupled' (phase oscillators with
      Kuramoto coupling and contact reset, two genes more) or 'per_leg'
      (a phase per leg, coupled to no other, pulled only by its own
      foot's contact: frequency and feedback genes). 'per_leg' needs
      sides 'independent', phase_input 'absolute' and law 'network'.
    clock_max_hz: the oscillators' largest frequency, Hz.
    coupling_max: the coupled oscillators' largest coupling strength, rad/s.
    reset_max: their largest contact reset strength, rad/s.
    feedback_max: the per-leg oscillators' largest feedback gain sigma,
      rad/s per unit load.
    foot_contact: whether the network also sees its own feet's contact.
    neighbours: whether each segment's network also sees the hinges of
      the segments in front and behind (the paper's); False: strictly
      local, its own segment's hinges, phases and contacts alone, so that
      only the body carries one leg's state to another.
    frozen_neighbours: with neighbours, the network sees the neighbours'
      hinges as if at rest (angle 0, speed 0) whatever they do: the
      control that tells what reading them carries.
    wave: 'free' or 'retrograde' (the lag kept head to tail). Needs an
      oscillator.
    sides: 'independent' (the paper: one output per leg) or 'antiphase'
      (one output, each leg driven from its own side, half a cycle apart).
      Needs an oscillator.
    phase_input: 'absolute', 'relative' or 'buehler': what the network sees
      of the phase. Needs an oscillator.
    law: 'network' (the evolved network drives the legs), 'tracking' (a
      fixed law drives each leg toward the angle its phase stands for, and
      the network's genes are ignored: the walking study's control of
      what evolving the network adds) or 'designed' (no network: each
      hinge of a stepping leg follows a periodic target of seven genes
      through a PD law, the gait maps' designed baseline). Needs an
      oscillator; 'designed' needs oscillator 'clock', wave 'free', sides
      'independent', phase_input 'absolute', no foot_contact and stepping
      legs.
    tracking_gain: the tracking law's gain k on sin of a leg's lead.
    designed_kp: the designed law's stiffness, the share of a motor's
      torque limit per rad of error.
    designed_kd: its damping, the share of the torque limit per rad/s.
    designed_sweep_max_deg: the largest hip sweep its gene gives, deg
      (either side of the leg pointing straight out).
    designed_lift_max_deg: the largest foot lift its gene gives, deg.
    designed_press_max_deg: the largest stance press (the lift hinge's
      target below its rest angle while the foot stands) its gene gives,
      deg.
    start_phase_seed: -1: the oscillator's own start (the coupled chain's
      is its lag's wave, the per-leg oscillators' every phase 0); k >= 0:
      every phase drawn uniformly from [0, 2 pi), each on its own, from
      seed k (the robust verdicts' replays). Needs oscillator 'coupled' or
      'per_leg' (the others have no phase of their own to start).
  """

  n_hidden: int = 20
  velocity_scale: float = 1.0 / 10.0
  oscillator: str = 'none'
  clock_max_hz: float = 2.0
  foot_contact: bool = False
  neighbours: bool = True
  frozen_neighbours: bool = False
  coupling_max: float = 10.0
  reset_max: float = 10.0
  feedback_max: float = 20.0
  wave: str = 'free'
  sides: str = 'independent'
  phase_input: str = 'absolute'
  law: str = 'network'
  tracking_gain: float = 3.0
  designed_kp: float = 4.0
  designed_kd: float = 0.1
  designed_sweep_max_deg: float = 45.0
  designed_lift_max_deg: float = 30.0
  designed_press_max_deg: float = 15.0
  start_phase_seed: int = -1

  def __post_init__(self):
    _check_positive_ints(self, 'n_hidden')
    _check_positive_reals(self, 'velocity_scale', 'clock_max_hz',
                          'coupling_max', 'reset_max', 'feedback_max',
                          'tracking_gain', 'designed_kp',
                          'designed_sweep_max_deg', 'designed_lift_max_deg',
                          'designed_press_max_deg')
    _check_nonnegative_reals(self, 'designed_kd')
    _require(self, 'oscillator', self.oscillator in OSCILLATORS,
             f'one of {OSCILLATORS}')
    for field in ('foot_contact', 'neighbours', 'frozen_neighbours'):
      _require(self, field, isinstance(getattr(self, field), bool),
               'True or False')
    _require(self, 'wave', self.wave in WAVES, f'one of {WAVES}')
    _require(self, 'wave', self.wave == 'free' or self.oscillator != 'none',
             "'free' without an oscillator (oscillator 'none' has no wave)")
    _require(self, 'sides', self.sides in SIDES, f'one of {SIDES}')
    _require(self, 'sides',
             self.sides == 'independent' or self.oscillator != 'none',
             "'independent' without an oscillator (the half cycle between "
             "the sides is a shift of the oscillator's phase)")
    _require(self, 'phase_input', self.phase_input in PHASE_INPUTS,
             f'one of {PHASE_INPUTS}')
    _require(self, 'phase_input',
             self.phase_input == 'absolute' or self.oscillator != 'none',
             "'absolute' without an oscillator (there is no phase to see)")
    _require(self, 'law', self.law in LAWS, f'one of {LAWS}')
    _require(self, 'law', self.law == 'network' or self.oscillator != 'none',
             "'network' without an oscillator (the tracking law follows the "
             "oscillator's phase)")
    if self.oscillator == 'per_leg':
      for field, alone in (('sides', 'independent'),
                           ('phase_input', 'absolute'), ('law', 'network')):
        _require(self, field, getattr(self, field) == alone,
                 f"{alone!r} with oscillator 'per_leg' (each leg has its "
                 'own phase: no segment phase to offset, reference or '
                 'track)')
      _require(self, 'wave', self.wave == 'free',
               "'free' with oscillator 'per_leg' (it has no lag)")
    _require(self, 'frozen_neighbours',
             not self.frozen_neighbours or self.neighbours,
             'False with neighbours False (no neighbour is seen)')
    _require(self, 'start_phase_seed',
             _is_int(self.start_phase_seed)
             and self.start_phase_seed >= -1, 'an integer >= -1')
    _require(self, 'start_phase_seed', self.start_phase_seed == -1
             or self.oscillator in PHASED_OSCILLATORS,
             f'-1 unless oscillator is one of {PHASED_OSCILLATORS} (the '
             'others have no phase of their own to start)')
    if self.law == 'designed':
      for field, alone in (('oscillator', 'clock'), ('wave', 'free'),
                           ('sides', 'independent'),
                           ('phase_input', 'absolute'),
                           ('foot_contact', False)):
        _require(self, field, getattr(self, field) == alone,
                 f"{alone!r} with law 'designed' (its targets follow a "
                 'clock of a free lag, each leg on its own, and no network '
                 'reads anything)')


@dataclasses.dataclass(frozen=True)
class TaskSpec:
  """The trial and its fitness (docs/spec.md §3).

  Attributes:
    n_steps: *paper* control steps in one trial (500 of 1/60 s).
    light_distance: how far ahead of the head's start (+x) the light stands, m;
      it is at floor height.
    settle_time: before the trial, the creature stands this long without
      torque so that its feet carry its weight; then the clock starts, s.
    max_speed: a trial whose generalised velocity exceeds this (m/s or rad/s)
      or turns non-finite is declared unstable and scores +inf.
    torso_contact_cost: the legs-only term: added to the fitness for every
      control step in which any torso touches the floor, m (the fitness is
      a sum of distances over steps; 2.0 makes such a step as bad as
      standing at the start). 0, the paper, turns it off.
    energy_cost: added to the fitness per joule of the hips' positive
      mechanical work, sum of max(torque * angular velocity, 0) * dt over
      hips and physics steps; m/J. 0 turns it off.
    bobbing_cost: added to the fitness per metre of the head's vertical
      travel (the sum of |change of its height| over steps); m/m. 0 turns it
      off.
    support_cost: the support term: added to the fitness for every control
      step, times the share of segments with neither foot on the floor, m
      (1.0 makes a step with every segment unsupported cost half as much as
      standing at the start). It favours stance-dominated stepping with the
      legs of a pair in antiphase, the one gait that always keeps a foot of
      every pair down. 0 turns it off.
    double_support_cost: added to the fitness for every control step, times
      the share of segments with both feet on the floor, m. With
      support_cost it favours one foot of each pair down at a time (the
      legs alternating), against feet that never lift: legs that drag their
      feet along the floor pay it on every step. 0 turns it off.
    target_speed: the speed task (off, None, by default): the speed toward
      the light the head should hold, m/s. Each control step adds
      speed_cost times |v - target_speed| to the fitness, v the head's
      speed toward the light over the last speed_window seconds (from the
      start, over a full window, before one has passed).
    speed_cost: the speed term's weight, m per (m/s) per step. The summed
      distance rewards speed by about n_steps^2 * control_dt / 2 m per m/s
      (2083 in the paper's trial); n_steps * speed_cost must be well above
      it for the target, not the light, to set the speed.
    speed_window: the window over which the speed term measures the head's
      speed, s (about a stride, so that the speed's rise and fall within a
      stride is not what it penalises).
    terrain_amplitude: rough terrain (a task option; 0, the paper, is the
      flat floor): the heightfield's highest point above its lowest, m.
    terrain_feature_size: the distance between the terrain's independent
      random heights, m (bumps are about this wide).
    terrain_seed: the seed of the terrain's random heights.
  """

  n_steps: int = 500
  light_distance: float = 2.0
  settle_time: float = 0.25
  max_speed: float = 1000.0
  torso_contact_cost: float = 0.0
  energy_cost: float = 0.0
  bobbing_cost: float = 0.0
  support_cost: float = 0.0
  double_support_cost: float = 0.0
  target_speed: float | None = None
  speed_cost: float = 20.0
  speed_window: float = 1.0
  terrain_amplitude: float = 0.0
  terrain_feature_size: float = 0.1
  terrain_seed: int = 0

  def __post_init__(self):
    _check_positive_ints(self, 'n_steps')
    _check_positive_reals(self, 'light_distance', 'max_speed')
    _check_nonnegative_reals(self, 'settle_time', 'torso_contact_cost',
                             'energy_cost', 'bobbing_cost', 'support_cost',
                             'double_support_cost', 'terrain_amplitude')
    _check_positive_reals(self, 'terrain_feature_size', 'speed_cost',
                          'speed_window')
    _check_nonnegative_ints(self, 'terrain_seed')
    _require(self, 'target_speed', self.target_speed is None or (
        _is_real(self.target_speed) and self.target_speed > 0),
             'None (off) or a speed > 0 in m/s')


def check_terrain(body: BodySpec, task: TaskSpec) -> None:
  """ValueError if the body cannot touch the task's terrain in MJX, which
  has no heightfield-ellipsoid contact."""
  if (task.terrain_amplitude > 0 and body.collision_proxies
      and body.torso_proxy == 'ellipsoid'):
    raise ValueError(
        'BodySpec.torso_proxy must be capsule on rough terrain '
        '(TaskSpec.terrain_amplitude > 0): MJX has no heightfield-ellipsoid '
        "contact, got 'ellipsoid'")


def check_legs(body: BodySpec, controller: ControllerSpec) -> None:
  """ValueError if the controller's options need legs that turn round and
  the body's legs step: the half cycle between the sides, the tracking law
  and the relative and Buehler phase inputs all read a leg's angle as the
  phase of a full turn."""
  if legs_lib.KINDS[body.legs].turns_round:
    if controller.law == 'designed':
      raise ValueError(
          "ControllerSpec.law 'designed' needs BodySpec.legs 'stepping' (its "
          f'targets are a hip sweep and a foot lift), got {body.legs!r}')
    return
  for field, paper in legs_lib.PHASE_READERS:
    value = getattr(controller, field)
    if value != paper and (field, value) not in legs_lib.PHASE_FREE:
      raise ValueError(
          f'ControllerSpec.{field} must be {paper!r} with {body.legs} legs '
          f"(BodySpec.legs {body.legs!r}: a leg's angle is no phase of a "
          f'full turn), got {value!r}')


def _is_json_object_or_empty(text: str) -> bool:
  if not text:
    return True
  try:
    return isinstance(json.loads(text), dict)
  except ValueError:
    return False


def _check_probabilities(spec: Any, *fields: str) -> None:
  for field in fields:
    value = getattr(spec, field)
    _require(spec, field, _is_real(value) and 0 <= value <= 1,
             'a probability in [0, 1]')


@dataclasses.dataclass(frozen=True)
class GASpec:
  """The real-coded genetic algorithm (docs/spec.md §4).

  Each generation the next population is, in this order: the n_elites best
  unchanged; population_size - n_elites - n_random children of parents drawn
  by roulette (weights 1/fitness) among the parent_pool best, by two-point
  crossover with probability crossover_rate (else a copy of the first
  parent); n_random new individuals with genes uniform in
  [-init_range, init_range]. Then every gene of every non-elite, with
  probability mutation_rate, gets Gaussian noise of std mutation_sigma.

  Attributes:
    population_size: *paper* individuals per generation (20).
    n_generations: *paper* generations in a run (300), the first one being
      the initial random population.
    n_elites: *paper* best individuals copied unchanged (1).
    parent_pool: *paper* the best this many are the only parents (5).
    n_random: *paper* new random individuals per generation (4); the paper's
      20 - 1 - 4 = 15 are children.
    crossover_rate: *paper* probability that a child is a two-point
      crossover of its parents (0.95).
    mutation_rate: *paper* per-gene mutation probability (0.1).
    mutation_sigma: std of the Gaussian noise added to a mutated gene. A
      choice, the paper gives none: 0.1, a twentieth of the initial range
      [-1, 1], nudges a weight rather than replacing it.
    init_range: initial and new random genes are uniform in
      [-init_range, init_range] (1).
    parent_fraction: if set, the parent pool is this share of the
      population (rounded, at least 1) instead of parent_pool: counts that
      scale with the population. The paper's 5 of 20 is 0.25. Default
      None: the count.
    random_fraction: if set, the newcomers are this share of the
      population (rounded) instead of n_random; the paper's 4 of 20 is
      0.2. Default None: the count.
    strategy: the optimiser (centipede.strategies): 'paper', this GA, or
      the name of an algorithm of evosax (the ``evosax`` extra), such as
      'CMA_ES', 'SNES' or 'Open_ES', run by evosax's own code on a
      population of population_size; the fields above but population_size,
      n_generations and init_range are then unused.
    strategy_std: an evosax algorithm's initial search std (its params'
      std_init, or its constant std schedule), where it has one.
    strategy_learning_rate: the Adam learning rate of an evosax algorithm
      that takes an optimizer (Open_ES, SNES, xNES, PGPE, ...).
    strategy_settings: more of its params as a JSON object (for example
      '{"c_mean": 0.5}' for CMA_ES), over its defaults; '' for none.
  """

  population_size: int = 20
  n_generations: int = 300
  n_elites: int = 1
  parent_pool: int = 5
  n_random: int = 4
  crossover_rate: float = 0.95
  mutation_rate: float = 0.1
  mutation_sigma: float = 0.1
  init_range: float = 1.0
  parent_fraction: float | None = None
  random_fraction: float | None = None
  strategy: str = 'paper'
  strategy_std: float = 0.1
  strategy_learning_rate: float = 0.05
  strategy_settings: str = ''

  def __post_init__(self):
    _check_positive_ints(self, 'population_size', 'n_generations',
                         'parent_pool')
    _check_nonnegative_ints(self, 'n_elites', 'n_random')
    _check_probabilities(self, 'crossover_rate', 'mutation_rate')
    _check_nonnegative_reals(self, 'mutation_sigma')
    _check_positive_reals(self, 'init_range')
    for field in ('parent_fraction', 'random_fraction'):
      value = getattr(self, field)
      _require(self, field,
               value is None or (_is_real(value) and 0 < value <= 1),
               'null (use the count) or a share in (0, 1]')
    _require(self, 'strategy', isinstance(self.strategy, str)
             and self.strategy.isidentifier(),
             "'paper' or the name of an evosax algorithm")
    _check_positive_reals(self, 'strategy_std', 'strategy_learning_rate')
    _require(self, 'strategy_settings',
             isinstance(self.strategy_settings, str)
             and _is_json_object_or_empty(self.strategy_settings),
             "'' or a JSON object of the evosax algorithm's params")
    # A count too large for the population is named from the population's
    # side, which is what a user usually changed (--population); a parent
    # pool given as a share of the population always fits it.
    _require(
        self, 'population_size', self.n_parents <= self.population_size,
        f'>= parent_pool ({self.parent_pool}), the individuals the parents '
        'are drawn from',
    )
    if self.random_fraction is None:
      _require(
          self, 'population_size',
          self.n_elites + self.n_newcomers <= self.population_size,
          f'>= n_elites + n_random ({self.n_elites} + {self.n_random}), the '
          'individuals kept and the newcomers of each generation',
      )
    else:
      _require(
          self, 'random_fraction',
          self.n_elites + self.n_newcomers <= self.population_size,
          f'<= population_size - n_elites '
          f'({self.population_size - self.n_elites}) (it makes '
          f'{self.n_newcomers} newcomers)',
      )

  @property
  def n_parents(self) -> int:
    """The size of the parent pool in effect: parent_pool, or with
    parent_fraction that share of the population, rounded, at least 1."""
    if self.parent_fraction is None:
      return self.parent_pool
    return max(1, round(self.parent_fraction * self.population_size))

  @property
  def n_newcomers(self) -> int:
    """New random individuals per generation in effect: n_random, or with
    random_fraction that share of the population, rounded."""
    if self.random_fraction is None:
      return self.n_random
    return round(self.random_fraction * self.population_size)

  @property
  def n_children(self) -> int:
    """Individuals bred by crossover each generation (paper: 15)."""
    return self.population_size - self.n_elites - self.n_newcomers


SECTIONS = {'body': BodySpec, 'controller': ControllerSpec, 'task': TaskSpec,
            'ga': GASpec}
# What a resumed run may change: it may be extended, nothing else.
RESUMABLE = frozenset({'ga.n_generations'})


@dataclasses.dataclass(frozen=True)
class RunConfig:
  """Everything that decides a training run's result.

  Attributes:
    body, controller, task, ga: the specs above.
    seed: the run's PRNG seed (an integer >= 0).

  A field is named by its path: ``seed``, or ``section.field`` such as
  ``body.n_segments`` (``field_paths`` lists them all).
  """

  body: BodySpec = dataclasses.field(default_factory=BodySpec)
  controller: ControllerSpec = dataclasses.field(default_factory=ControllerSpec)
  task: TaskSpec = dataclasses.field(default_factory=TaskSpec)
  ga: GASpec = dataclasses.field(default_factory=GASpec)
  seed: int = 0

  def __post_init__(self):
    for name, cls in SECTIONS.items():
      _require(self, name, isinstance(getattr(self, name), cls),
               f'a {cls.__name__}')
    _check_nonnegative_ints(self, 'seed')
    check_terrain(self.body, self.task)
    check_legs(self.body, self.controller)

  @staticmethod
  def field_paths() -> list[str]:
    """Every field's path, section by section, then 'seed'."""
    return [f'{name}.{field.name}' for name, cls in SECTIONS.items()
            for field in dataclasses.fields(cls)] + ['seed']

  def get(self, path: str) -> Any:
    """The value of the field at ``path`` (ValueError if there is none)."""
    section, field = config_text.split_path(SECTIONS, path)
    return getattr(getattr(self, section) if section else self, field)

  def replace(self, path: str, value: Any) -> RunConfig:
    """A copy with the field at ``path`` set to ``value``; ValueError from
    the spec's own check if the value is not valid there."""
    section, field = config_text.split_path(SECTIONS, path)
    if section is None:
      return dataclasses.replace(self, seed=value)
    return dataclasses.replace(self, **{section: dataclasses.replace(
        getattr(self, section), **{field: value})})

  def with_assignment(self, assignment: str) -> RunConfig:
    """A copy with one field set from text, ``section.field=value`` (or
    ``seed=value``), the value parsed by the field's type: integers, numbers
    (a fraction such as 1/60 too), true/false, or text.

    Raises:
      ValueError: naming the assignment, for a bad key or value.
    """
    path, sign, text = assignment.partition('=')
    path = path.strip()
    try:
      if not sign:
        raise ValueError('expected section.field=value')
      section, field = config_text.split_path(SECTIONS, path)
      kind = config_text.field_types(
          SECTIONS[section] if section else RunConfig)[field]
      return self.replace(path, config_text.parse(text.strip(), kind))
    except ValueError as error:
      raise ValueError(f'{assignment}: {error}') from None

  def to_dict(self) -> dict[str, Any]:
    """A JSON-ready dict; ``from_dict`` inverts it exactly."""
    return dataclasses.asdict(self)

  def differing_paths(self, other: RunConfig) -> list[str]:
    """The paths of the fields whose values differ, in field_paths order."""
    return [path for path in self.field_paths()
            if self.get(path) != other.get(path)]

  def differences(self, other: RunConfig,
                  paths: list[str] | None = None) -> list[str]:
    """'path mine vs theirs' for every field that differs (or for
    ``paths``, from differing_paths)."""
    if paths is None:
      paths = self.differing_paths(other)
    return [f'{path} {self.get(path)!r} vs {other.get(path)!r}'
            for path in paths]

  def same_run_differences(self, other: RunConfig) -> list[str]:
    """``differences`` in every field but those a resume may change
    (RESUMABLE): empty exactly when ``other`` continues this run."""
    return self.differences(other, [
        path for path in self.differing_paths(other)
        if path not in RESUMABLE])

  @classmethod
  def from_dict(cls, data: Any, base: RunConfig | None = None) -> RunConfig:
    """The config a JSON dict describes.

    Without ``base`` the dict must be whole, as ``to_dict`` writes it (a
    stored run must not take a default that changed between versions), but
    for the fields added later (``config_text.ADDED_LATER``), which take
    their listed values; with ``base`` it may be partial, and what it
    leaves out is base's.

    Raises:
      ValueError: naming any unknown section or field, any missing one
        (without base), or a value the spec refuses.
    """
    if not isinstance(data, dict):
      raise ValueError(f'a run config must be a JSON object, got {data!r}')
    names = set(SECTIONS) | {'seed'}
    config_text.check_names('run config', 'section', set(data), names,
                            base is None)
    config = base or cls()
    for name, spec_cls in SECTIONS.items():
      if name in data:
        section = config_text.section_from_dict(
            name, spec_cls, data[name], getattr(config, name), base is None)
        config = dataclasses.replace(config, **{name: section})
    if 'seed' in data:
      config = dataclasses.replace(config, seed=data['seed'])
    return config


def body_options(assignments: list[str],
                 base: BodySpec | None = None) -> dict[str, Any]:
  """The BodySpec fields that 'field=value' assignments set over ``base``
  (the default body if None), each value parsed by its field's type as
  ``RunConfig.with_assignment`` does: {field: value} for the fields that
  then differ from base's; ValueError naming a bad assignment."""
  start = RunConfig(body=base or BodySpec())
  config = start
  for text in assignments:
    config = config.with_assignment(f'body.{text}')
  return {path.removeprefix('body.'): config.get(path)
          for path in config.differing_paths(start)}
