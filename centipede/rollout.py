"""One closed-loop trial in MJX, and the same for a whole population.

``Simulation`` is built once in plain Python (MJCF -> MjModel -> mjx.Model);
``run_trial`` is pure: it scans ``control_step`` over the trial, each control
step computing the controller's torques from the hip states and advancing the
physics by ``BodySpec.substeps`` MJX steps. ``run_population`` vmaps it
(on a CPU in chunks: ``parallel.batch_size``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from centipede import body as body_lib
from centipede import controller
from centipede import parallel
from centipede.config import BodySpec, ControllerSpec, TaskSpec

# mujoco.mjx prints "Failed to import warp" when the optional GPU backend is
# absent, which it always is here; keep that out of every user's output.
with contextlib.redirect_stdout(io.StringIO()):
  from mujoco import mjx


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
    hip_work: (T,) the hips' positive mechanical work during the step, J:
      the sum over hips and physics steps of max(torque * angular velocity,
      0) * timestep.
    unstable: (T,) whether the simulation had diverged by this step; from then
      on the state is held at the start and the trial's fitness is +inf.
    qpos: (T, nq) the whole generalised position (root position and
      quaternion, then the hips), for replaying the motion in C MuJoCo.
  """

  head_position: jax.Array
  light_distance: jax.Array
  leg_angles: jax.Array
  leg_contact: jax.Array
  torso_contact: jax.Array
  hip_work: jax.Array
  unstable: jax.Array
  qpos: jax.Array


@dataclasses.dataclass(frozen=True)
class Simulation:
  """A compiled centipede on the MJX side, with everything a trial needs.

  Attributes:
    compiled: the C model and its index maps.
    model: the mjx.Model.
    start: mjx.Data of the deterministic start (see settled_start).
    start_leg_contact: (N, 2) bool, which feet touch the floor at the start.
    light_position: (3,) where the light stands, m.
  """

  compiled: body_lib.CompiledBody
  model: mjx.Model
  start: mjx.Data
  start_leg_contact: np.ndarray
  light_position: np.ndarray

  @property
  def spec(self) -> BodySpec:
    return self.compiled.spec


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


def build_simulation(body: BodySpec = BodySpec(),
                     task: TaskSpec = TaskSpec()) -> Simulation:
  """Compiles the body for MJX, settles it and places the light."""
  compiled = body_lib.compile_body(body, task)
  start = settled_start(compiled, task)
  # MJX's default is jax.devices()[0], which in a multi-process run belongs
  # to process 0; every process's constants must be its own.
  device = jax.local_devices()[0]
  return Simulation(
      compiled=compiled,
      model=mjx.put_model(compiled.model, device=device),
      start=mjx.put_data(compiled.model, start, device=device),
      start_leg_contact=compiled.floor_contacts(start)[0],
      light_position=light_position(compiled, start, task).astype(np.float32),
  )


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


def hip_state(sim: Simulation, data: mjx.Data) -> tuple[jax.Array, jax.Array]:
  """(angles, velocities), each (N, 2), of the hips in ``data``."""
  return data.qpos[sim.compiled.hip_qpos], data.qvel[sim.compiled.hip_dof]


def floor_contacts(sim: Simulation,
                   data: mjx.Data) -> tuple[jax.Array, jax.Array]:
  """(leg_contact (N, 2), torso_contact (N,)): which parts penetrate the
  floor, i.e. have a contact with negative distance, after the last step."""
  contact = data._impl.contact  # MJX's JAX-implementation fields
  touching = contact.dist < 0
  ngeom = sim.compiled.model.ngeom
  by_geom = (jnp.zeros(ngeom, bool).at[contact.geom1].max(touching)
             .at[contact.geom2].max(touching))
  return by_geom[sim.compiled.leg_geoms], by_geom[sim.compiled.torso_geoms]


def has_diverged(qpos, qvel, max_speed: float):
  """Whether a state has left the physics: a non-finite position, or a
  generalised speed of max_speed or more. NumPy or JAX arrays (bool)."""
  xp = controller.array_namespace(qpos, qvel)
  return ~(xp.all(xp.isfinite(qpos)) & xp.all(xp.abs(qvel) < max_speed))


def _physics_step(sim: Simulation, data: mjx.Data,
                  torques: jax.Array) -> tuple[mjx.Data, jax.Array]:
  """BodySpec.substeps MJX steps with the hip ``torques`` (N, 2) applied;
  returns the state and the hips' positive work over them, J."""
  timestep = sim.spec.timestep

  def substep(_, carry):
    data, work = carry
    data = mjx.step(sim.model, data)
    power = torques * data.qvel[sim.compiled.hip_dof]
    return data, work + jnp.maximum(power, 0.0).sum() * timestep

  return jax.lax.fori_loop(0, sim.spec.substeps, substep,
                           (data, jnp.zeros((), jnp.float32)))


def control_step(sim: Simulation, ctrl_spec: ControllerSpec, task: TaskSpec,
                 genome: jax.Array, data: mjx.Data, unstable: jax.Array,
                 step: jax.Array, leg_contact: jax.Array, phases=None,
                 ) -> tuple[mjx.Data, jax.Array, Trajectory, jax.Array | None]:
  """Advances one control step of 1/60 s.

  Args:
    sim: the simulation.
    ctrl_spec: the controller setting.
    task: the task (for the divergence bound).
    genome: f32[G] one individual.
    data: the state before the step.
    unstable: bool scalar, whether the trial has already diverged.
    step: i32 scalar, the control step's index (the clock's time).
    leg_contact: (N, 2) bool, the feet on the floor before the step (the
      foot-contact input).
    phases: (N,) the coupled oscillators' phases before the step (None for
      the other controllers).

  Returns:
    (data, unstable, record, phases): the state after the step, the updated
    flag, this step's row of the Trajectory and the oscillators' phases
    after it (None unless coupled).
  """
  angles, velocities = hip_state(sim, data)
  commands = controller.leg_commands(genome, angles, velocities, ctrl_spec,
                                     time=step * sim.spec.control_dt,
                                     contact=leg_contact, phases=phases)
  torques = sim.spec.torque_limit * commands
  ctrl = jnp.zeros(sim.compiled.model.nu).at[sim.compiled.motor].set(torques)
  data, hip_work = _physics_step(sim, data.replace(ctrl=ctrl), torques)
  unstable = unstable | has_diverged(data.qpos, data.qvel, task.max_speed)
  # A diverged state is replaced by the start so that later steps stay cheap
  # and finite; the flag makes the trial's fitness +inf regardless.
  data = data.where(unstable, sim.start)
  head = sim.compiled.head_position(data.xipos)
  leg_contact, torso_contact = floor_contacts(sim, data)
  record = Trajectory(
      head_position=head,
      light_distance=jnp.linalg.norm(head - sim.light_position),
      leg_angles=hip_state(sim, data)[0],
      leg_contact=leg_contact,
      torso_contact=torso_contact,
      hip_work=hip_work,
      unstable=unstable,
      qpos=data.qpos,
  )
  if phases is not None:
    phases = controller.advance_phases(phases, genome, leg_contact, ctrl_spec,
                                       sim.spec.control_dt)
  return data, unstable, record, phases


def run_trial(sim: Simulation, ctrl_spec: ControllerSpec, task: TaskSpec,
              genome: jax.Array) -> Trajectory:
  """One individual's whole trial from the deterministic start.

  Args:
    sim: the simulation.
    ctrl_spec: the controller setting.
    task: the trial length and light.
    genome: f32[G].

  Returns:
    The Trajectory, every field with a leading axis of task.n_steps.
  """

  def scan_body(carry, step):
    data, unstable, leg_contact, phases = carry
    data, unstable, record, phases = control_step(
        sim, ctrl_spec, task, genome, data, unstable, step, leg_contact,
        phases)
    return (data, unstable, record.leg_contact, phases), record

  phases = None  # an empty carry for the controllers without state
  if ctrl_spec.oscillator == 'coupled':
    phases = controller.initial_phases(genome, ctrl_spec, sim.spec.n_segments)
  start = (sim.start, jnp.array(False), jnp.asarray(sim.start_leg_contact),
           phases)
  _, trajectory = jax.lax.scan(scan_body, start,
                               jnp.arange(task.n_steps, dtype=jnp.int32))
  return trajectory


def run_population(sim: Simulation, ctrl_spec: ControllerSpec, task: TaskSpec,
                   genomes: jax.Array) -> Trajectory:
  """``run_trial`` for each row of genomes f32[P, G]; fields gain axis P.
  Vmapped in chunks of ``parallel.batch_size`` trials, sized by the MJX
  constraint Jacobian of this model (terrain contacts included)."""

  def trial(genome):
    return run_trial(sim, ctrl_spec, task, genome)

  jacobian = sim.start._impl.efc_J  # MJX's JAX-implementation fields
  size = parallel.batch_size(jacobian.nbytes, genomes.shape[0])
  if size is None or genomes.shape[0] <= size:
    return jax.vmap(trial)(genomes)
  return jax.lax.map(trial, genomes, batch_size=size)
