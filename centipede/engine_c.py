"""The engine 'c': a population's trials in C MuJoCo on a thread pool.

``BatchEngine`` gives ``centipede.trial`` C MuJoCo's physics (float64) for a
whole population through ``mujoco.batch.Batch``: every individual's state
is a row of MuJoCo's integration state (positions, velocities, the solver's
warm start, the controls), the rows are stepped on a persistent thread pool,
and the controller runs for the whole population in one NumPy call per
control step between the physics steps. MuJoCo's batch is bit-identical to
stepping one MjData per individual with ``mj_step`` at any thread count, so
this engine's trials are those of the engine 'reference' (a test holds it to
that), only faster.

Contacts are read through a contact sensor on each floor-contact geom
(``body.compile_body(contact_sensors=True)``): whether it has contacts and
their least distance, which is the contact rule (``trial.touching``).

``Trials`` runs a population's trials in NumPy; ``make_trial`` makes them a
JAX function with ``jax.pure_callback`` (``fitness.make_trial`` with
BodySpec.engine 'c').

    trials = engine_c.Trials(BodySpec(), TaskSpec(), threads=2)
    trajectory = trials.run(genomes)      # f32[P, G] -> Trajectory (P, T, ...)
"""

from __future__ import annotations

import os
import threading
from typing import Any

import jax
import jax.numpy as jnp
import mujoco
from mujoco import batch as mujoco_batch
import numpy as np

from centipede import body as body_lib
from centipede import controller
from centipede import fitness as fitness_lib
from centipede import trial as trial_lib
from centipede.config import BodySpec, ControllerSpec, TaskSpec

_STATE = mujoco.mjtState.mjSTATE_INTEGRATION


def default_threads() -> int:
  """One thread per core this process may run on."""
  try:
    return len(os.sched_getaffinity(0))
  except AttributeError:  # not on Linux
    return os.cpu_count() or 1


def check_threads(threads: int | None) -> int:
  """threads, or ``default_threads()`` for None; ValueError naming a bad
  value."""
  if threads is None:
    return default_threads()
  if not isinstance(threads, int) or isinstance(threads, bool) or threads < 1:
    raise ValueError(f'threads must be an integer >= 1, got {threads!r}')
  return threads


class BatchEngine:
  """C MuJoCo's physics for n_worlds trials stepped together
  (``trial.Engine``), on ``threads`` threads. A state is the engine's
  ``mujoco.batch.Batch``, changed in place; arrays have the batch axis
  (n_worlds, ...).

  Attributes:
    setup: the trial's set-up.
    compiled: the set-up's body compiled with contact sensors (the same
      physics).
    batch: the ``mujoco.batch.Batch`` of the n_worlds trials.
  """

  xp = np
  dtype = np.float64

  def __init__(self, setup: trial_lib.Setup, n_worlds: int,
               threads: int | None = None):
    self.setup = setup
    self.compiled = body_lib.compile_body(setup.body, setup.task,
                                          contact_sensors=True)
    model = self.compiled.model
    self.batch = mujoco_batch.Batch(model, nsim=n_worlds,
                                     nthread=check_threads(threads))
    self._start_row = np.empty(mujoco.mj_stateSize(model, _STATE))
    mujoco.mj_getState(setup.compiled.model, setup.start, self._start_row,
                       _STATE)
    start = setup.start
    self._start_reading = trial_lib.Reading(
        start.qpos.copy(), start.qvel.copy(), start.xipos.copy(),
        trial_lib.c_touching(setup.compiled.model, start))
    # Worlds whose row was just set to the start: MuJoCo's derived fields
    # (centres of mass, sensors) are another state's until they next step.
    self._at_start = np.ones(n_worlds, bool)
    self._reading = None  # the state's Reading until the state changes

  def start(self, world: Any = 0) -> mujoco_batch.Batch:
    self.batch.state[:] = self._start_row
    self._at_start[:] = True
    self._reading = None
    return self.batch

  def advance(self, state, ctrl, n_steps, accumulate, total):
    state.ctrl[:] = ctrl
    self._reading = None
    for _ in range(n_steps):
      state.step()
      total = accumulate(total, state.qvel)
    self._at_start[:] = False
    return state, total

  def read(self, state) -> trial_lib.Reading:
    if self._reading is None:
      sensed = state.sensordata.reshape(state.nsim, -1, 2)
      touching = np.zeros((state.nsim, self.compiled.model.ngeom), bool)
      # A geom touches when it has a contact at negative distance.
      touching[:, self.compiled.sensed_geoms] = ((sensed[..., 0] > 0)
                                                 & (sensed[..., 1] < 0))
      reading = trial_lib.Reading(state.qpos.copy(), state.qvel.copy(),
                                  state.xipos.copy(), touching)
      if self._at_start.any():
        for field, start in zip(reading, self._start_reading, strict=True):
          field[self._at_start] = start
      self._reading = reading
    return self._reading

  def hold(self, diverged, state):
    if diverged.any():
      state.state[diverged] = self._start_row
      self._at_start |= diverged
      self._reading = None
    return state


class Trials:
  """A body's trials in the engine 'c' (whatever body.engine says):
  ``run(genomes f32[P, G])`` -> the Trajectory, NumPy arrays (float64 and
  bool) with leading axes (P, task.n_steps); ``fitness.score`` scores it.

  One engine per population size is kept, with its thread pool; calls are
  serialised (a lock), so ``run`` may be called from several threads.

  Attributes:
    setup: the trials' set-up.
    threads: the pool's threads.
  """

  def __init__(self, body: BodySpec = BodySpec(), task: TaskSpec = TaskSpec(),
               ctrl_spec: ControllerSpec = ControllerSpec(),
               threads: int | None = None):
    self.threads = check_threads(threads)
    self.ctrl_spec = ctrl_spec
    self.setup = trial_lib.build_setup(body, task)
    self._engines: dict[int, BatchEngine] = {}
    self._lock = threading.Lock()

  def engine(self, n_worlds: int) -> BatchEngine:
    """The engine of n_worlds trials (built at the first use)."""
    if n_worlds not in self._engines:
      self._engines[n_worlds] = BatchEngine(self.setup, n_worlds,
                                            self.threads)
    return self._engines[n_worlds]

  def run(self, genomes: np.ndarray) -> trial_lib.Trajectory:
    genomes = np.asarray(genomes, np.float32)
    with self._lock:
      return trial_lib.run(self.setup, self.engine(genomes.shape[0]),
                           self.ctrl_spec, genomes)


def make_trial(body: BodySpec, task: TaskSpec, ctrl_spec: ControllerSpec,
               threads: int | None = None) -> fitness_lib.TrialFn:
  """``fitness.make_trial`` in this engine: ``Trials`` behind
  ``jax.pure_callback``, the record cast to JAX's dtypes (float32, bool)
  after scoring it in float64; threads: the pool's (None: one per core)."""
  if jax.default_backend() != 'cpu':
    raise ValueError(
        f"BodySpec.engine 'c' runs C MuJoCo on the CPU, but JAX's backend "
        f"is {jax.default_backend()!r}: use 'mjx' (or 'warp') there")
  trials = Trials(body, task, ctrl_spec, threads)
  n_genes = controller.genome_size(ctrl_spec, body.leg_hinges)

  def run_on_host(genomes: np.ndarray):
    lead = genomes.shape[:-1]  # (P,), or (B, P) under vmap
    record = trials.run(genomes.reshape(-1, n_genes))
    result = (fitness_lib.score(record, task, body.control_dt), record)
    return jax.tree.map(
        lambda x: x.astype(np.float32 if x.dtype == np.float64 else x.dtype
                           ).reshape(lead + x.shape[1:]), result)

  @jax.custom_jvp
  def trial(genomes: jax.Array) -> tuple[jax.Array, trial_lib.Trajectory]:
    genomes = fitness_lib.checked_genomes(genomes, n_genes)
    lead = genomes.shape[:-1]
    shapes = (jax.ShapeDtypeStruct(lead, jnp.float32),
              trial_lib.trajectory_struct(trials.setup, lead))
    # expand_dims: a vmapped call passes its batch axis to the host, which
    # runs the batch's populations as one.
    return jax.pure_callback(run_on_host, shapes, genomes,
                             vmap_method='expand_dims')

  @trial.defjvp
  def _no_derivatives(primals, tangents):
    raise ValueError("BodySpec.engine 'c' runs outside JAX and has no "
                     "derivatives: differentiate with 'mjx'")

  return trial


def replay(genome: np.ndarray, config) -> tuple[float, trial_lib.Trajectory]:
  """(fitness, Trajectory of NumPy arrays with leading axis T) of the
  genome f32[G]'s trial of config (a RunConfig): a population of one, on
  one thread."""
  trials = Trials(config.body, config.task, config.controller, threads=1)
  record = trials.run(np.asarray(genome, np.float32)[None])
  trajectory = trial_lib.Trajectory(*(field[0] for field in record))
  return (float(fitness_lib.score(trajectory, config.task,
                                  config.body.control_dt)), trajectory)
