"""One closed-loop trial, the same for every physics engine.

This module holds what a trial is: its set-up (``Setup``: the compiled body,
the settled start and the light), the order of a control step
(``control_step``: observe, command, advance the physics, check for
divergence, read the contacts, record), the contact and divergence rules and
the ``Trajectory`` it records. An engine (``Engine``) supplies only the
physics: its form of the start, "advance n physics steps", "read the state"
and "hold the start where diverged". The engines (``centipede.engines``)
are MJX's JAX and Warp implementations (centipede.engine_mjx) and C MuJoCo
(centipede.engine_c, centipede.engine_reference); ``engine`` in BodySpec
chooses one.

A trial runs through ``jax.lax.scan`` with an engine whose arrays are JAX's
and through a Python loop with one whose arrays are NumPy's; arrays may
carry leading batch axes (a population stepped in lockstep).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from types import ModuleType
from typing import Any, NamedTuple, Protocol

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from centipede import body as body_lib
from centipede import controller
from centipede.config import BodySpec, ControllerSpec, TaskSpec


class Trajectory(NamedTuple):
  """What one trial records after every control step (T = n_steps).

  Attributes:
    head_position: (T, 3) centre of mass of the head segment (torso and its
      two legs), m.
    light_distance: (T,) distance from head_position to the light, m.
    leg_angles: (T, N, 2) hip angles of each segment's left and right leg,
      rad, unwrapped (full turns accumulate).
    leg_contact: (T, N, 2) whether each leg touches the floor.
    torso_contact: (T, N) whether each torso touches the floor.
    hip_work: (T,) the leg motors' positive mechanical work during the
      step, J: the sum over driven hinges (the hips, and with stepping legs
      the lift hinges) and physics steps of max(torque * angular velocity,
      0) * timestep.
    unstable: (T,) whether the simulation had diverged by this step; from then
      on the state is held at the start and the trial's fitness is +inf.
    qpos: (T, nq) the whole generalised position (root position and
      quaternion, then the hips), for replaying the motion in C MuJoCo.
  """

  head_position: Any
  light_distance: Any
  leg_angles: Any
  leg_contact: Any
  torso_contact: Any
  hip_work: Any
  unstable: Any
  qpos: Any


class Reading(NamedTuple):
  """What an engine reads of a physics state (leading batch axes allowed).

  Attributes:
    qpos: (..., nq) generalised positions.
    qvel: (..., nv) generalised velocities.
    xipos: (..., nbody, 3) bodies' centres of mass, m.
    touching: (..., ngeom) bool, the geoms with a contact at negative
      distance after the last physics step (``touching``).
  """

  qpos: Any
  qvel: Any
  xipos: Any
  touching: Any


class Engine(Protocol):
  """The physics of a trial.

  Attributes:
    xp: the array namespace of its states (numpy or jax.numpy).
    dtype: its floating type.
  """

  xp: ModuleType
  dtype: Any

  def start(self, world: Any = 0) -> Any:
    """The settled start as this engine's state; world is the trial's index
    in a batch (an engine that batches its own worlds reads it)."""

  def advance(self, state: Any, ctrl: Any, n_steps: int,
              substep_work: Callable[[Any], Any], total: Any
              ) -> tuple[Any, Any]:
    """n_steps physics steps with the actuators' ctrl (..., nu) held;
    returns (state, total) with total = total + substep_work(qvel) after
    each step, qvel (..., nv) the velocities after it. substep_work
    broadcasts over leading axes: an engine may call it once on the
    velocities of all the steps, (n_steps, ..., nv) -> (n_steps, ...), and
    add its rows in order."""

  def read(self, state: Any) -> Reading:
    """The state's positions, velocities, centres of mass and contacts."""

  def hold(self, diverged: Any, state: Any) -> Any:
    """The state, with the start in place of every trial that diverged."""


@dataclasses.dataclass(frozen=True)
class Setup:
  """A trial's set-up, engine-neutral.

  Attributes:
    compiled: the C model and its index maps.
    task: the task (trial length, light, divergence bound).
    start: the settled start in C MuJoCo (``settled_start``); never modify.
    start_leg_contact: (N, 2) bool, which feet touch the floor at the start.
    light_position: (3,) where the light stands, m (float64).
  """

  compiled: body_lib.CompiledBody
  task: TaskSpec
  start: mujoco.MjData
  start_leg_contact: np.ndarray
  light_position: np.ndarray

  @property
  def body(self) -> BodySpec:
    return self.compiled.spec


def compiler_options(body: BodySpec) -> dict[str, str] | None:
  """XLA options for compiling trials of this body (``jax.jit``'s
  compiler_options), or None for XLA's defaults.

  A passive trunk nests every segment in the one in front, so MJX's
  kinematics walks a chain N + 2 bodies deep. XLA's algebraic simplifier
  rewrites that chain into a program whose size grows exponentially with
  the depth (docs/performance.md), so it is switched off for these bodies;
  the other bodies keep the defaults, and with them their committed runs
  bit for bit.
  """
  if body.passive_trunk:
    return {'xla_disable_hlo_passes': 'algsimp'}
  return None


def settled_start(compiled: body_lib.CompiledBody,
                  task: TaskSpec) -> mujoco.MjData:
  """The trial's deterministic start, computed with C MuJoCo.

  The model's initial pose (every leg at angle 0, the feet just touching the
  floor) is simulated without torque for task.settle_time, so that the
  contacts carry the weight, and its velocities are then zeroed. Starting
  from the touching pose itself would leave each engine to resolve contacts
  at exactly zero distance, where float32 and float64 disagree.
  """
  model = compiled.model
  data = mujoco.MjData(model)
  for _ in range(round(task.settle_time / model.opt.timestep)):
    mujoco.mj_step(model, data)
  data.qvel[:] = 0.0
  data.qacc_warmstart[:] = 0.0
  data.time = 0.0
  mujoco.mj_forward(model, data)
  return data


def light_position(compiled: body_lib.CompiledBody, start: mujoco.MjData,
                   task: TaskSpec) -> np.ndarray:
  """Where the light stands (3,), m: task.light_distance ahead (+x) of the
  head's centre of mass at the start, at floor height."""
  head = compiled.head_position(start.xipos)
  return np.array([head[0] + task.light_distance, head[1], 0.0])


def build_setup(body: BodySpec = BodySpec(),
                task: TaskSpec = TaskSpec()) -> Setup:
  """Compiles the body, settles it and places the light."""
  compiled = body_lib.compile_body(body, task)
  start = settled_start(compiled, task)
  return Setup(compiled=compiled, task=task, start=start,
               start_leg_contact=c_floor_contacts(compiled, start)[0],
               light_position=light_position(compiled, start, task))


def trajectory_struct(setup: Setup, lead: tuple[int, ...] = ()
                      ) -> Trajectory:
  """The Trajectory's shapes and dtypes as JAX records them (float32 and
  bool), one ``jax.ShapeDtypeStruct`` per field, with leading axes lead and
  then the time axis."""
  compiled, n_steps = setup.compiled, setup.task.n_steps
  legs = compiled.hip_qpos.shape

  def struct(*shape, dtype=jnp.float32):
    return jax.ShapeDtypeStruct((*lead, n_steps, *shape), dtype)

  return Trajectory(
      head_position=struct(3), light_distance=struct(),
      leg_angles=struct(*legs), leg_contact=struct(*legs, dtype=jnp.bool_),
      torso_contact=struct(legs[0], dtype=jnp.bool_), hip_work=struct(),
      unstable=struct(dtype=jnp.bool_), qpos=struct(compiled.model.nq))


def touching(ngeom: int, dist, geom1, geom2, valid=True):
  """The contact rule: (ngeom,) bool, the geoms in a contact at negative
  distance (penetrating the floor), of one state's contacts dist (C,)
  between geom1 and geom2 (C,); valid (C,) masks the contacts that exist.
  NumPy or JAX (vmap it for a batch)."""
  xp = controller.array_namespace(dist, geom1, geom2)
  penetrating = (dist < 0) & valid
  if xp is np:
    by_geom = np.zeros(ngeom, bool)
    by_geom[geom1[penetrating]] = True
    by_geom[geom2[penetrating]] = True
    return by_geom
  return (jnp.zeros(ngeom, bool).at[geom1].max(penetrating)
          .at[geom2].max(penetrating))


def c_touching(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
  """``touching`` of a C MuJoCo state's contacts, (ngeom,) bool."""
  contact = data.contact
  return touching(model.ngeom, contact.dist, contact.geom1, contact.geom2)


def floor_contacts(compiled: body_lib.CompiledBody, by_geom):
  """(leg_contact (..., N, 2), torso_contact (..., N)) from ``touching``."""
  return (by_geom[..., compiled.leg_geoms],
          by_geom[..., compiled.torso_geoms])


def c_floor_contacts(compiled: body_lib.CompiledBody, data: mujoco.MjData):
  """``floor_contacts`` of a C MuJoCo state."""
  return floor_contacts(compiled, c_touching(compiled.model, data))


def has_diverged(qpos, qvel, max_speed: float, torques):
  """The divergence rule: whether a trial has left the physics, a
  non-finite position, a generalised speed of max_speed or more, or a
  non-finite command. qpos (..., nq), qvel (..., nv) and torques (..., N,
  2 H), NumPy or JAX; bool (...). (C MuJoCo replaces a non-finite control
  by 0 and steps on, so the commands are checked themselves: a NaN genome
  scores +inf in every engine.)"""
  xp = controller.array_namespace(qpos, qvel)
  return ~(xp.isfinite(qpos).all(axis=-1)
           & (xp.abs(qvel) < max_speed).all(axis=-1)
           & xp.isfinite(torques).all(axis=(-2, -1)))


def _actuators(xp: ModuleType, compiled: body_lib.CompiledBody, torques):
  """ctrl (..., nu) with the legs' torques (..., N, 2 H) at their motors'
  ids (``CompiledBody.motor``), 0 for any other actuator."""
  lead, nu = torques.shape[:-2], compiled.model.nu
  if xp is np:
    if compiled.motor_order is not None:  # one gather, the same numbers
      return torques.reshape(*lead, -1)[..., compiled.motor_order]
    ctrl = np.zeros((*lead, nu))
    ctrl[..., compiled.motor] = torques
    return ctrl
  return jnp.zeros((*lead, nu)).at[..., compiled.motor].set(torques)


class Row(NamedTuple):
  """What a control step keeps of the state after it (leading batch axes
  allowed), from which ``record`` makes its row of the Trajectory.

  Attributes:
    qpos: (..., nq) generalised positions.
    head_position: (..., 3) the head segment's centre of mass, m.
    leg_contact: (..., N, 2) bool, the feet touching the floor.
    torso_contact: (..., N) bool, the torsos touching it.
    hip_work: (...,) the step's positive motor work, J.
    unstable: (...,) bool, whether the trial has diverged.
  """

  qpos: Any
  head_position: Any
  leg_contact: Any
  torso_contact: Any
  hip_work: Any
  unstable: Any


def record(setup: Setup, row: Row, dtype) -> Trajectory:
  """The Trajectory of a step's Row, or of a whole trial's rows stacked
  (every field with the same extra axes); dtype: the engine's float type.
  NumPy or JAX."""
  xp = controller.array_namespace(row.qpos, row.head_position)
  light = setup.light_position.astype(dtype)
  return Trajectory(
      head_position=row.head_position,
      light_distance=xp.linalg.norm(row.head_position - light, axis=-1),
      leg_angles=row.qpos[..., setup.compiled.hip_qpos],
      leg_contact=row.leg_contact,
      torso_contact=row.torso_contact,
      hip_work=row.hip_work,
      unstable=row.unstable,
      qpos=row.qpos,
  )


Carry = tuple[Any, Any, Any, controller.State]  # physics, unstable, contact


def control_step(setup: Setup, engine: Engine, ctrl_spec: ControllerSpec,
                 genome, carry: Carry, step) -> tuple[Carry, Row]:
  """One control step of BodySpec.control_dt.

  Args:
    setup: the trial's set-up.
    engine: its physics.
    ctrl_spec: the controller setting.
    genome: (..., G) the individual(s).
    carry: (physics state, unstable (...) bool, the feet's contact (..., N,
      2) after the previous step, the controller's State).
    step: the control step's index (the clock's time is step * control_dt).

  Returns:
    (the carry after the step, this step's Row).
  """
  physics, unstable, contact, state = carry
  compiled, body, xp = setup.compiled, setup.body, engine.xp
  reading = engine.read(physics)
  observation = controller.Observation(
      angles=reading.qpos[..., compiled.joint_qpos].astype(np.float32),
      velocities=reading.qvel[..., compiled.joint_dof].astype(np.float32),
      contact=contact, time=step * body.control_dt, dt=body.control_dt)
  commands, state = controller.step(genome, ctrl_spec, state, observation)
  torques = compiled.torque_limits * commands.astype(engine.dtype)

  def hip_work(qvel):  # positive work only: braking costs nothing
    power = torques * qvel[..., compiled.joint_dof]
    return xp.maximum(power, 0.0).sum(axis=(-2, -1)) * body.timestep

  physics, work = engine.advance(
      physics, _actuators(xp, compiled, torques),
      body.substeps, hip_work, xp.zeros(unstable.shape, engine.dtype))
  reading = engine.read(physics)
  unstable = unstable | has_diverged(reading.qpos, reading.qvel,
                                     setup.task.max_speed, torques)
  # A diverged state is replaced by the start so that later steps stay cheap
  # and finite; the flag makes the trial's fitness +inf regardless.
  physics = engine.hold(unstable, physics)
  reading = engine.read(physics)
  leg_contact, torso_contact = floor_contacts(compiled, reading.touching)
  return ((physics, unstable, leg_contact, state),
          Row(reading.qpos, compiled.head_position(reading.xipos), leg_contact,
              torso_contact, work, unstable))


def run(setup: Setup, engine: Engine, ctrl_spec: ControllerSpec, genome,
        world: Any = 0) -> Trajectory:
  """A whole trial from the settled start.

  Args:
    setup: the trial's set-up (its task gives the length).
    engine: the physics.
    ctrl_spec: the controller setting.
    genome: (..., G): one individual, or a batch that the engine steps in
      lockstep.
    world: the trial's index in a batch of the engine's own
      (``Engine.start``).

  Returns:
    The Trajectory, every field with the batch axes (...) and then a time
    axis of task.n_steps.
  """
  xp = engine.xp
  lead = genome.shape[:-1]
  carry = (engine.start(world), xp.zeros(lead, bool),
           xp.broadcast_to(xp.asarray(setup.start_leg_contact),
                           lead + setup.start_leg_contact.shape),
           controller.init(genome, ctrl_spec, setup.body.n_segments,
                           setup.body.leg_hinges))

  def scan_body(carry, step):
    return control_step(setup, engine, ctrl_spec, genome, carry, step)

  n_steps = setup.task.n_steps
  if xp is jnp:
    def recorded_step(carry, step):
      carry, row = scan_body(carry, step)
      return carry, record(setup, row, engine.dtype)

    _, trajectory = jax.lax.scan(recorded_step, carry,
                                 jnp.arange(n_steps, dtype=jnp.int32))
    return trajectory
  # In NumPy the record is made once, of the whole trial's rows: the same
  # numbers as step by step, for a few NumPy calls instead of a few a step.
  rows = []
  for step in range(n_steps):
    carry, row = scan_body(carry, step)
    rows.append(row)
  return record(setup, Row(*(np.stack(field, axis=len(lead))
                             for field in zip(*rows, strict=True))),
                engine.dtype)
