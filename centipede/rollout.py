"""The MJX engines of the trial, and a whole population's trials in one call.

``MjxEngine`` gives ``centipede.trial`` MJX's physics, in its JAX
implementation (engine 'mjx', the default: runs wherever JAX runs) or its
Warp implementation (engine 'warp', ``mjx.put_model(..., impl='warp')``,
from the optional mujoco-warp package: built for GPUs; on a CPU it runs, but
slowly). ``run_population`` vmaps the trial over a population (with the JAX
implementation on a CPU in chunks: ``parallel.batch_size``); it is pure and
jittable.
"""

from __future__ import annotations

import contextlib
import io
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from centipede import extras
from centipede import parallel
from centipede import trial
from centipede.config import BodySpec, ControllerSpec

# mujoco.mjx prints "Failed to import warp" when the optional Warp backend is
# absent, which it usually is; keep that out of every user's output.
with contextlib.redirect_stdout(io.StringIO()):
  from mujoco import mjx

# The Warp implementation keeps room for a fixed number of contacts and
# constraint rows, or contacts overflow and bodies fall through the floor.
WARP_CONTACTS_PER_GEOM = 4  # a box on a plane makes 4
WARP_ROWS_PER_CONTACT = 6  # a pyramidal friction cone of condim 3 needs 4


class MjxEngine:
  """MJX's physics for a trial (``trial.Engine``) in its JAX implementation,
  the engine 'mjx'.

  Attributes:
    model: the mjx.Model.
    start_data: mjx.Data of the settled start.
  """

  xp = jnp
  dtype = np.float32
  impl = 'jax'

  def __init__(self, setup: trial.Setup, **capacity: int):
    """Puts the set-up's model and start on this process's first device
    (capacity: put_data's sizes, for the Warp implementation)."""
    model = setup.compiled.model
    # MJX's default is jax.devices()[0], which in a multi-process run belongs
    # to process 0; every process's constants must be its own.
    device = jax.local_devices()[0]
    self.model = mjx.put_model(model, device=device, impl=self.impl)
    self.start_data = mjx.put_data(model, setup.start, device=device,
                                   impl=self.impl, **capacity)
    self._ngeom = model.ngeom

  def start(self, world: Any = 0):
    return self.start_data, world

  def advance(self, state, ctrl, n_steps, accumulate, total):
    data, world = state

    def substep(_, carry):
      data, total = carry
      data = mjx.step(self.model, data)
      return data, accumulate(total, data.qvel)

    data, total = jax.lax.fori_loop(0, n_steps, substep,
                                    (data.replace(ctrl=ctrl), total))
    return (data, world), total

  def read(self, state) -> trial.Reading:
    data, _ = state
    contact = data._impl.contact  # the JAX implementation's own fields
    return trial.Reading(data.qpos, data.qvel, data.xipos, trial.touching(
        self._ngeom, contact.dist, contact.geom1, contact.geom2))

  def hold(self, diverged, state):
    data, world = state
    return data.where(diverged, self.start_data), world


class WarpEngine(MjxEngine):
  """MJX's physics in its Warp implementation (from the mujoco-warp
  package), the engine 'warp', for n_worlds trials at once: Warp runs a
  vmapped population as its worlds, with one contact buffer for them all."""

  impl = 'warp'

  def __init__(self, setup: trial.Setup, n_worlds: int):
    extras.require('mujoco_warp', 'the warp engine', extra='warp')
    contacts = WARP_CONTACTS_PER_GEOM * setup.compiled.model.ngeom
    super().__init__(setup, naconmax=n_worlds * contacts,
                     njmax=WARP_ROWS_PER_CONTACT * contacts)

  def read(self, state) -> trial.Reading:
    data, world = state
    impl = data._impl  # the Warp implementation's own fields
    # The first nacon contacts of the buffer are in use, each marked with
    # its world.
    index = jnp.arange(impl.contact__dist.shape[-1])
    valid = (index < impl.nacon[0]) & (impl.contact__worldid == world)
    return trial.Reading(data.qpos, data.qvel, data.xipos, trial.touching(
        self._ngeom, impl.contact__dist, impl.contact__geom[:, 0],
        impl.contact__geom[:, 1], valid))

  def hold(self, diverged, state):
    # The buffers are shared by the worlds: only a world's own state
    # returns to the start.
    data, world = state
    fields = ('qpos', 'qvel', 'act', 'time')
    return data.replace(**{
        name: jnp.where(diverged, getattr(self.start_data, name),
                        getattr(data, name)) for name in fields}), world


MJX_ENGINES = {'mjx': MjxEngine, 'warp': WarpEngine}  # BodySpec.engine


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


def run_trial(setup: trial.Setup, engine: MjxEngine, ctrl_spec: ControllerSpec,
              genome: jax.Array, world: Any = 0) -> trial.Trajectory:
  """One individual's whole trial, f32[G] -> Trajectory with leading axis
  task.n_steps (``trial.run``)."""
  return trial.run(setup, engine, ctrl_spec, genome, world)


def run_population(setup: trial.Setup, engine: MjxEngine,
                   ctrl_spec: ControllerSpec,
                   genomes: jax.Array) -> trial.Trajectory:
  """``run_trial`` for each row of genomes f32[P, G]; fields gain axis P.
  The JAX implementation vmaps in chunks of ``parallel.batch_size`` trials,
  sized by its constraint Jacobian (terrain contacts included); the Warp
  implementation runs the whole population as its worlds."""
  size = None
  if not isinstance(engine, WarpEngine):
    jacobian = engine.start_data._impl.efc_J
    size = parallel.batch_size(jacobian.nbytes, genomes.shape[0])
  if size is None or genomes.shape[0] <= size:
    worlds = jnp.arange(genomes.shape[0])
    return jax.vmap(lambda genome, world: run_trial(
        setup, engine, ctrl_spec, genome, world))(genomes, worlds)
  return jax.lax.map(lambda genome: run_trial(setup, engine, ctrl_spec,
                                              genome),
                     genomes, batch_size=size)
