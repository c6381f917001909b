"""The engine 'c': a population's trials in C MuJoCo on several threads.

``BatchEngine`` gives ``centipede.trial`` C MuJoCo's physics (float64) for
a lockstep batch through ``mujoco.batch.Batch``: every individual's state
is a row of MuJoCo's integration state (positions, velocities, the solver's
warm start, the controls), a control step's physics steps are one call
(``Batch.rollout``, which records the velocities the hip work needs), and
the controller runs for the whole batch in one NumPy call per control step.
``Trials`` cuts a population into one such batch per thread, each on its
own Python thread, so that one batch's controller runs while another's
physics does. MuJoCo's batch is bit-identical to stepping one MjData per
individual with ``mj_step``, so this engine's trials are those of the
engine 'reference' at any thread count (a test holds it to that), only
faster.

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

import concurrent.futures
import os
import threading
from collections.abc import Callable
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
from centipede.config import BodySpec, ControllerSpec, TaskSpec, check_legs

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


def n_slices(threads: int, n_worlds: int) -> int:
  """How many lockstep batches ``Trials`` on threads threads cuts n_worlds
  trials into: one per thread, at most one per trial."""
  return min(threads, n_worlds)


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
               threads: int | None = None,
               turn: threading.Lock | None = None):
    """turn: a lock that the caller holds while this batch's trial runs,
    released here only while the physics steps (``Trials``' slices take
    turns with it), or None."""
    self.setup = setup
    self._turn = turn
    self.compiled = body_lib.compile_body(setup.body, setup.task,
                                          contact_sensors=True)
    model = self.compiled.model
    self.batch = mujoco_batch.Batch(model, nsim=n_worlds,
                                     nthread=check_threads(threads))
    # The batch's live arrays, bound once (each attribute access binds).
    self._ctrl, self._qvel = self.batch.bind('ctrl'), self.batch.bind('qvel')
    self._qpos, self._xipos = self.batch.bind('qpos'), self.batch.bind('xipos')
    self._sensed = self.batch.bind('sensordata').reshape(n_worlds, -1, 2)
    self._warnings = self.batch.warning[..., 1]  # (P, kinds), live counts
    self._start_row = np.empty(mujoco.mj_stateSize(model, _STATE))
    mujoco.mj_getState(setup.compiled.model, setup.start, self._start_row,
                       _STATE)
    start = setup.start
    self._start_reading = trial_lib.Reading(
        start.qpos.copy(), start.qvel.copy(), start.xipos.copy(),
        trial_lib.c_touching(setup.compiled.model, start))
    # Worlds whose row was just set to the start (bool (P,), None for none):
    # MuJoCo's derived fields (centres of mass, sensors) are another
    # state's until they next step.
    self._at_start = np.ones(n_worlds, bool)
    self._reading = None  # the state's Reading until the state changes

  def start(self, world: Any = 0) -> mujoco_batch.Batch:
    self.batch.state[:] = self._start_row
    self._at_start = np.ones(self.batch.nsim, bool)
    self._reading = None
    return self.batch

  def advance(self, state, ctrl, n_steps, substep_work, total):
    self._ctrl[:] = ctrl
    self._reading = None
    before = state.state.copy()
    warnings = self._warnings.copy()
    qvel = self._physics(state, n_steps)  # (P, S, nv)
    # A rollout stops a world at its first MuJoCo warning, where mj_step
    # goes on (a non-finite control is replaced by 0, a bad state reset):
    # those worlds step again from before, one mj_step at a time.
    rose = self._warnings != warnings  # (P, warning kinds)
    if rose.any():
      warned = np.flatnonzero(rose.any(axis=1))
      state.state[warned] = before[warned]
      for substep in range(n_steps):
        state.step(warned)
        qvel[warned, substep] = self._qvel[warned]
    # One call for all the substeps, on their velocities in C order (S, P,
    # nv): NumPy's sums then group each row's terms as on a single step's.
    work = substep_work(np.ascontiguousarray(qvel.swapaxes(0, 1)))
    for substep in range(n_steps):
      total = total + work[substep]
    self._at_start = None
    return state, total

  def _physics(self, state: mujoco_batch.Batch, n_steps: int) -> np.ndarray:
    """n_steps physics steps of every world: their velocities after each,
    (P, n_steps, nv); the turn is released while they run."""
    if self._turn is None:
      return state.rollout(n_steps, record=('qvel',))['qvel']
    self._turn.release()
    try:
      return state.rollout(n_steps, record=('qvel',))['qvel']
    finally:
      self._turn.acquire()

  def read(self, state) -> trial_lib.Reading:
    if self._reading is None:
      sensed = self._sensed
      touching = np.zeros((len(sensed), self.compiled.model.ngeom), bool)
      # A geom touches when it has a contact at negative distance.
      touching[:, self.compiled.sensed_geoms] = ((sensed[..., 0] > 0)
                                                 & (sensed[..., 1] < 0))
      reading = trial_lib.Reading(self._qpos.copy(), self._qvel.copy(),
                                  self._xipos.copy(), touching)
      if self._at_start is not None:
        for field, start in zip(reading, self._start_reading, strict=True):
          field[self._at_start] = start
      self._reading = reading
    return self._reading

  def hold(self, diverged, state):
    if diverged.any():
      state.state[diverged] = self._start_row
      self._at_start = (diverged.copy() if self._at_start is None
                        else self._at_start | diverged)
      self._reading = None
    return state


class Trials:
  """A body's trials in the engine 'c' (whatever body.engine says):
  ``run(genomes f32[P, G])`` -> the Trajectory, NumPy arrays (float64 and
  bool) with leading axes (P, task.n_steps); ``fitness.score`` scores it.

  On t threads the population is cut into t slices of rows, each run as
  its own lockstep trial (a ``BatchEngine`` of one MuJoCo thread) on its
  own Python thread: MuJoCo releases the GIL while it steps, so one slice's
  controller and readings run while another's physics does, where one
  batch on t threads would leave its threads idle between the physics
  steps. The slices' Python takes turns, a whole control step's at a time
  (a lock released only while a slice's physics steps): Python runs one
  thread at a time anyway, and without the turns two slices' steps
  interleave wherever NumPy lets go of the GIL, so that both finish late
  and each hand-over costs a wake-up. Every row's trial is the same
  whichever slice holds it (the controller works row by row), so the
  trials are those of one lockstep batch bit for bit at any thread count.

  Calls are serialised (a lock), so ``run`` may be called from several
  threads.

  Attributes:
    setup: the trials' set-up.
    threads: the threads, and so the most slices.
  """

  def __init__(self, body: BodySpec = BodySpec(), task: TaskSpec = TaskSpec(),
               ctrl_spec: ControllerSpec = ControllerSpec(),
               threads: int | None = None):
    self.threads = check_threads(threads)
    check_legs(body, ctrl_spec)
    self.ctrl_spec = ctrl_spec
    self.setup = trial_lib.build_setup(body, task)
    self._engines: dict[tuple[int, int], BatchEngine] = {}
    self._pool: concurrent.futures.ThreadPoolExecutor | None = None
    self._lock = threading.Lock()
    self._turn = threading.Lock()  # held by the slice whose Python runs

  def engine(self, n_worlds: int, slice_index: int = 0) -> BatchEngine:
    """The engine of a slice of n_worlds trials, on one MuJoCo thread
    (built at the first use and kept)."""
    key = (slice_index, n_worlds)
    if key not in self._engines:
      self._engines[key] = BatchEngine(self.setup, n_worlds, threads=1,
                                       turn=self._turn)
    return self._engines[key]

  def _run_slice(self, slice_index: int,
                 genomes: np.ndarray) -> trial_lib.Trajectory:
    engine = self.engine(len(genomes), slice_index)
    with self._turn:
      return trial_lib.run(self.setup, engine, self.ctrl_spec, genomes)

  def run(self, genomes: np.ndarray) -> trial_lib.Trajectory:
    genomes = np.asarray(genomes, np.float32)
    slices = np.array_split(genomes, n_slices(self.threads, len(genomes)))
    with self._lock:
      if len(slices) == 1:
        return self._run_slice(0, genomes)
      if self._pool is None:
        self._pool = concurrent.futures.ThreadPoolExecutor(
            self.threads, thread_name_prefix='centipede-c')
      parts = [self._pool.submit(self._run_slice, index, rows)
               for index, rows in enumerate(slices)]
      parts = [part.result() for part in parts]
    return trial_lib.Trajectory(*(np.concatenate(field, axis=0)
                                  for field in zip(*parts, strict=True)))


def check_cpu_backend() -> None:
  """ValueError unless JAX runs on the CPU, where the engine c's host
  calls belong."""
  if jax.default_backend() != 'cpu':
    raise ValueError(
        f"BodySpec.engine 'c' runs C MuJoCo on the CPU, but JAX's backend "
        f"is {jax.default_backend()!r}: use 'mjx' (or 'warp') there")


def host_call(run_on_host: Callable[[np.ndarray], Any],
              shapes: Callable[[tuple[int, ...]], Any], n_genes: int):
  """A JAX function of genomes f32[..., n_genes] that runs
  run_on_host(genomes) on the host behind ``jax.pure_callback``, its
  result shaped as shapes(lead) (ShapeDtypeStructs for the genomes'
  leading axes); a vmapped call passes its batch axis to the host, which
  runs the batch's populations as one. Differentiating it is a
  ValueError: the engine c has no derivatives."""
  @jax.custom_jvp
  def call(genomes: jax.Array):
    genomes = fitness_lib.checked_genomes(genomes, n_genes)
    return jax.pure_callback(run_on_host, shapes(genomes.shape[:-1]),
                             genomes, vmap_method='expand_dims')

  @call.defjvp
  def _no_derivatives(primals, tangents):
    raise ValueError("BodySpec.engine 'c' runs outside JAX and has no "
                     "derivatives: differentiate with 'mjx'")

  return call


def make_trial(body: BodySpec, task: TaskSpec, ctrl_spec: ControllerSpec,
               threads: int | None = None) -> fitness_lib.TrialFn:
  """``fitness.make_trial`` in this engine: ``Trials`` behind
  ``host_call``, the record cast to JAX's dtypes (float32, bool) after
  scoring it in float64; threads: the pool's (None: one per core)."""
  check_cpu_backend()
  trials = Trials(body, task, ctrl_spec, threads)
  n_genes = controller.genome_size(ctrl_spec, body.leg_hinges)

  def run_on_host(genomes: np.ndarray):
    lead = genomes.shape[:-1]  # (P,), or (B, P) under vmap
    record = trials.run(genomes.reshape(-1, n_genes))
    result = (fitness_lib.score(record, task, body.control_dt), record)
    return jax.tree.map(
        lambda x: x.astype(np.float32 if x.dtype == np.float64 else x.dtype
                           ).reshape(lead + x.shape[1:]), result)

  return host_call(
      run_on_host, lambda lead: (
          jax.ShapeDtypeStruct(lead, jnp.float32),
          trial_lib.trajectory_struct(trials.setup, lead)), n_genes)


def population_trials(body: BodySpec, task: TaskSpec,
                      ctrl_spec: ControllerSpec, threads: int | None = None):
  """``engines.Engine.population_trials`` in this engine: ``Trials`` on
  threads (None: one per core), scored in float64."""
  trials = Trials(body, task, ctrl_spec, threads)

  def run(genomes: np.ndarray) -> tuple[np.ndarray, trial_lib.Trajectory]:
    record = trials.run(genomes)
    return fitness_lib.score(record, task, body.control_dt), record

  return run


def replay(genome: np.ndarray, config) -> tuple[float, trial_lib.Trajectory]:
  """(fitness, Trajectory of NumPy arrays with leading axis T) of the
  genome f32[G]'s trial of config (a RunConfig): a population of one, on
  one thread."""
  trials = Trials(config.body, config.task, config.controller, threads=1)
  record = trials.run(np.asarray(genome, np.float32)[None])
  trajectory = trial_lib.Trajectory(*(field[0] for field in record))
  return (float(fitness_lib.score(trajectory, config.task,
                                  config.body.control_dt)), trajectory)
