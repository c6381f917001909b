"""The MJX engines of the trial, and a whole population's trials in one call.

``MjxEngine`` gives ``centipede.trial`` MJX's physics, in its JAX
implementation (engine 'mjx', the default: runs wherever JAX runs) or its
Warp implementation (engine 'warp', ``mjx.put_model(..., impl='warp')``,
from the optional mujoco-warp package: built for GPUs; on a CPU it runs, but
slowly). ``run_population`` vmaps the trial over a population (with the JAX
implementation on a CPU in chunks: ``parallel.batch_size``); it is pure and
jittable. ``make_trial`` and ``replay`` are the engines' entries in
``centipede.engines``.
"""

from __future__ import annotations

import contextlib
import functools
import io
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from centipede import controller
from centipede import extras
from centipede import fitness as fitness_lib
from centipede import parallel
from centipede import trial as trial_lib
from centipede.config import BodySpec, ControllerSpec, TaskSpec

# mujoco.mjx prints "Failed to import warp" when the optional Warp backend is
# absent, which it usually is; keep that out of every user's output.
with contextlib.redirect_stdout(io.StringIO()):
  from mujoco import mjx

# The Warp implementation keeps room for a fixed number of contacts and
# constraint rows, or contacts overflow and bodies fall through the floor.
WARP_CONTACTS_PER_GEOM = 4  # a box on a plane makes 4
WARP_ROWS_PER_CONTACT = 6  # a pyramidal friction cone of condim 3 needs 4


class MjxEngine:
  """MJX's physics for a trial (``trial_lib.Engine``) in its JAX implementation,
  the engine 'mjx'.

  Attributes:
    model: the mjx.Model.
    start_data: mjx.Data of the settled start.
  """

  xp = jnp
  dtype = np.float32
  impl = 'jax'

  def __init__(self, setup: trial_lib.Setup, **capacity: int):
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

  def advance(self, state, ctrl, n_steps, substep_work, total):
    data, world = state

    def substep(_, carry):
      data, total = carry
      data = mjx.step(self.model, data)
      return data, total + substep_work(data.qvel)

    data, total = jax.lax.fori_loop(0, n_steps, substep,
                                    (data.replace(ctrl=ctrl), total))
    return (data, world), total

  def read(self, state) -> trial_lib.Reading:
    data, _ = state
    contact = data._impl.contact  # the JAX implementation's own fields
    return trial_lib.Reading(
        data.qpos, data.qvel, data.xipos, trial_lib.touching(
            self._ngeom, contact.dist, contact.geom1, contact.geom2))

  def hold(self, diverged, state):
    data, world = state
    return data.where(diverged, self.start_data), world


class WarpEngine(MjxEngine):
  """MJX's physics in its Warp implementation (from the mujoco-warp
  package), the engine 'warp', for n_worlds trials at once: Warp runs a
  vmapped population as its worlds, with one contact buffer for them all."""

  impl = 'warp'

  def __init__(self, setup: trial_lib.Setup, n_worlds: int):
    extras.require('mujoco_warp', 'the warp engine', extra='warp')
    contacts = WARP_CONTACTS_PER_GEOM * setup.compiled.model.ngeom
    super().__init__(setup, naconmax=n_worlds * contacts,
                     njmax=WARP_ROWS_PER_CONTACT * contacts)

  def read(self, state) -> trial_lib.Reading:
    data, world = state
    impl = data._impl  # the Warp implementation's own fields
    # The first nacon contacts of the buffer are in use, each marked with
    # its world.
    index = jnp.arange(impl.contact__dist.shape[-1])
    valid = (index < impl.nacon[0]) & (impl.contact__worldid == world)
    return trial_lib.Reading(
        data.qpos, data.qvel, data.xipos, trial_lib.touching(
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


def run_trial(setup: trial_lib.Setup, engine: MjxEngine,
              ctrl_spec: ControllerSpec, genome: jax.Array,
              world: Any = 0) -> trial_lib.Trajectory:
  """One individual's whole trial, f32[G] -> Trajectory with leading axis
  task.n_steps (``trial_lib.run``)."""
  return trial_lib.run(setup, engine, ctrl_spec, genome, world)


def run_population(setup: trial_lib.Setup, engine: MjxEngine,
                   ctrl_spec: ControllerSpec,
                   genomes: jax.Array) -> trial_lib.Trajectory:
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


def make_trial(body: BodySpec, task: TaskSpec, ctrl_spec: ControllerSpec,
               threads: int | None = None) -> fitness_lib.TrialFn:
  """``fitness.make_trial`` in the engine body.engine, 'mjx' or 'warp'
  (threads: ignored)."""
  setup = trial_lib.build_setup(body, task)
  n_genes = controller.genome_size(ctrl_spec, body.leg_hinges)
  if body.engine == 'warp':
    # Its capacity depends on P: one engine per P, built at the first call
    # as constants, even inside a caller's jit.
    @functools.cache
    def engine_for(n_trials: int) -> MjxEngine:
      with jax.ensure_compile_time_eval():
        return WarpEngine(setup, n_trials)
  else:
    engine = MjxEngine(setup)

    def engine_for(n_trials: int) -> MjxEngine:
      return engine

  def trial(genomes: jax.Array) -> tuple[jax.Array, trial_lib.Trajectory]:
    genomes = fitness_lib.checked_genomes(genomes, n_genes)
    trajectory = run_population(setup, engine_for(genomes.shape[0]),
                                ctrl_spec, genomes)
    return fitness_lib.score(trajectory, task, body.control_dt), trajectory

  return trial


# Replays kept compiled, one per trial setting: a caller replaying many
# genomes of one setting (a study's controls, a notebook) compiles once.
REPLAY_CACHE_SIZE = 32


@functools.lru_cache(maxsize=REPLAY_CACHE_SIZE)
def jitted_trial(body: BodySpec, task: TaskSpec,
                 ctrl_spec: ControllerSpec) -> fitness_lib.TrialFn:
  """jit(make_trial(body, task, ctrl_spec)), built once per setting (the
  specs are frozen, so hashable)."""
  return jax.jit(make_trial(body, task, ctrl_spec),
                 compiler_options=trial_lib.compiler_options(body))


def population_trials(body: BodySpec, task: TaskSpec,
                      ctrl_spec: ControllerSpec, threads: int | None = None):
  """``engines.Engine.population_trials`` in the engine body.engine, 'mjx'
  or 'warp': make_trial jitted (compiled at the first call of each
  population size), its results brought to the host (threads: ignored)."""
  trial = jax.jit(make_trial(body, task, ctrl_spec),
                  compiler_options=trial_lib.compiler_options(body))

  def run(genomes: np.ndarray) -> tuple[np.ndarray, trial_lib.Trajectory]:
    return jax.device_get(trial(jnp.asarray(genomes, jnp.float32)))

  return run


def replay(genome: jax.Array, config) -> tuple[float, trial_lib.Trajectory]:
  """One genome's trial of config (a RunConfig), f32[G] -> (fitness,
  Trajectory of NumPy arrays with leading axis T). The batch-of-one trial
  is compiled at the first replay of a (body, task, controller) and reused
  after, for the last REPLAY_CACHE_SIZE settings."""
  fitness, trajectory = jitted_trial(config.body, config.task,
                                     config.controller)(
                                         jnp.asarray(genome)[None])
  return float(fitness[0]), jax.tree.map(lambda x: np.asarray(x)[0],
                                         trajectory)
