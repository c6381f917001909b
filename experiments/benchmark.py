"""MJX generation call vs native C MuJoCo with a NumPy controller.

On the same body, the same genomes and the same physics settings, measures:

  (a) the MJX GA generation (``centipede.evolution.compile_generation``:
      breed and evaluate the population, one compiled call) with the
      population sharded over the devices, in the engine of --engine (MJX's
      JAX implementation, or its Warp implementation); the compile reported
      apart (tracing, XLA, and loading it from JAX's persistent cache, as a
      rerun does);
  (b) native MuJoCo as a user would write it for this job:
      ``NativePopulation``, the population's MjData stepped in lockstep
      with ``mujoco.mj_step`` and the same controller computed for all of
      it in one NumPy call per control step, one process;
  (c) (b) spread over processes, one per core, each a share of the
      population;
  (r) the float64 reference that exists for checking
      (``centipede.engine_reference.CReference``): one individual after
      another, one process;
  (e) the GA generation in the engine 'c' (``BodySpec.engine='c'``,
      centipede.engine_c: the population's physics in MuJoCo's threaded
      batch, the controller in one NumPy call per control step, behind
      ``jax.pure_callback``), on one device and --threads threads, with
      where its time goes: MuJoCo's physics steps, the rest of the trial
      in Python and NumPy (controller, readings, record), and the JAX side
      (the GA and the callback).

It prints physics steps per second for each (population x control steps x
substeps / seconds), the ratios a/b, a/c and e/a, the projected wall time of
the paper's run (300 generations), and with --tables how MJX and native cost
grow with population (20, 64, 256) and segments (8, 16, 50).

    python -m experiments.benchmark              # the paper's setting
    python -m experiments.benchmark --tables     # + scaling (~8 min)
    python -m experiments.benchmark --torso ellipsoid --iterations 3
    python -m experiments.benchmark --substeps 2
    python -m experiments.benchmark --engine warp    # the warp extra; GPUs
    python -m experiments.benchmark --sweep --quick   # populations of hundreds
    python -m experiments.benchmark --sweep           # up to 16,384 (a GPU)
    python -m experiments.benchmark --sweep --engine c    # the engine c

--sweep measures one engine alone over large populations instead: compile time,
seconds per generation, physics steps/s, XLA's memory figure for the
compiled generation, the device's peak allocation (where the backend
reports it) and the process's peak RSS.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import dataclasses
import multiprocessing
import os
import statistics
import tempfile
import threading
import time
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from centipede.config import TORSO_PROXIES, BodySpec
from centipede.engine_reference import CEngine, CReference

PAPER_GENERATIONS = 300
SWEEP_POPULATIONS = (256, 1024, 4096, 16384)
SWEEP_SEGMENTS = (8, 50)
# A CPU runs the sweep's small end: 4096 trials of 8 segments take minutes
# per generation on 2 cores.
CPU_SWEEP_MAX = 1024
QUICK = {'populations': {8: (256, 1024), 50: (256,)}, 'steps': 20}


def parse_args() -> argparse.Namespace:
  parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
  add = parser.add_argument
  add('--segments', type=int, default=8)
  add('--population', type=int, default=20)
  add('--steps', type=int, default=500, help='control steps per trial')
  add('--generations', type=int, default=3,
      help='MJX generations timed after the first (default %(default)s)')
  add('--devices', type=int, default=os.cpu_count(),
      help='XLA CPU devices for MJX (default: one per core)')
  add('--processes', type=int, default=os.cpu_count(),
      help='processes for (c) (default: one per core)')
  add('--torso', choices=TORSO_PROXIES, default=BodySpec().torso_proxy,
      help='torso contact proxy (default %(default)s)')
  add('--iterations', type=int, default=BodySpec().solver_iterations,
      help='most Newton iterations (default %(default)s)')
  add('--substeps', type=int, default=BodySpec().substeps,
      help='physics steps per control step (default %(default)s)')
  add('--engine', choices=('mjx', 'warp', 'c'), default='mjx',
      help="MJX's implementation for (a) and --sweep: 'mjx' (JAX, default) "
           "or 'warp' (Warp, from the warp extra); with --sweep also 'c'")
  add('--threads', type=int, default=os.cpu_count(),
      help="threads of the engine c, (e) (default: one per core)")
  add('--tables', action='store_true', help='also the scaling tables')
  add('--c-engine', action='store_true',
      help='instead: the engine c against bare batch stepping of its model, '
           'on the paper\'s body and the weak-hip stepping body, on 1 and '
           '--threads threads, its generation split into parts')
  add('--sweep', action='store_true',
      help='instead: MJX alone over large populations (SWEEP_POPULATIONS at '
           '8 and 50 segments): steps/s, memory, compile time')
  add('--quick', action='store_true',
      help='with --sweep: the small end only, short trials (under 10 min '
           'on a 2-core CPU)')
  add('--max-population', type=int,
      help='with --sweep: skip larger populations (default: all on an '
           f'accelerator, {CPU_SWEEP_MAX} on a CPU)')
  add('--table-steps', type=int, default=50,
      help='control steps per trial in the tables (default %(default)s)')
  args = parser.parse_args()
  if args.engine == 'c' and not args.sweep:
    parser.error("--engine c: (e) measures the engine c beside (a) anyway; "
                 'give --engine c with --sweep')
  return args


# ------------------------------------------------------- native C MuJoCo


class NativePopulation:
  """(b): a population's trials in C MuJoCo, stepped in lockstep: each
  control step computes every individual's controller in one NumPy call,
  then steps each MjData. ``run(genomes f32[P, G])`` -> (fitness (P,),
  Trajectory with leading axes (P, T))."""

  def __init__(self, body: BodySpec = BodySpec(), task=None, ctrl_spec=None):
    from centipede import trial
    from centipede.config import ControllerSpec, TaskSpec
    self.task = task or TaskSpec()
    self.ctrl_spec = ctrl_spec or ControllerSpec()
    self.setup = trial.build_setup(body, self.task)

  def run(self, genomes: np.ndarray):
    from centipede import fitness, trial
    genomes = np.asarray(genomes, np.float32)
    engine = CEngine(self.setup, n_worlds=genomes.shape[0])
    record = trial.run(self.setup, engine, self.ctrl_spec, genomes)
    return fitness.score(record, self.task,
                         self.setup.body.control_dt), record


_WORKER: list[NativePopulation] = []  # each pool process's own, built once


def _init_worker(body, task, ctrl_spec):
  _WORKER.append(NativePopulation(body, task, ctrl_spec))


def _worker_fitness(genomes):
  return _WORKER[0].run(genomes)[0]


def time_native(trial: NativePopulation, genomes
                ) -> tuple[np.ndarray, float]:
  """(fitness per genome, seconds) for (b), one process."""
  start = time.perf_counter()
  values = trial.run(genomes)[0]
  return values, time.perf_counter() - start


def time_reference(trial: CReference, genomes) -> tuple[np.ndarray, float]:
  """(fitness per genome, seconds) for (r), one process."""
  start = time.perf_counter()
  values = np.array([trial.run(genome).fitness for genome in genomes])
  return values, time.perf_counter() - start


def time_native_processes(body, task, ctrl_spec, genomes,
                          processes: int) -> tuple[np.ndarray, float]:
  """(fitness per genome, seconds) for (c): each process steps its share of
  the population in lockstep; the pool starts outside the timing, each
  worker builds its model once."""
  context = multiprocessing.get_context('spawn')  # no fork of JAX threads
  shares = np.array_split(np.asarray(genomes), processes)
  with context.Pool(processes, _init_worker,
                    (body, task, ctrl_spec)) as pool:
    pool.map(_worker_fitness, [share[:1] for share in shares])  # warm up
    start = time.perf_counter()
    values = pool.map(_worker_fitness, shares, chunksize=1)
    return np.concatenate(values), time.perf_counter() - start


# ------------------------------------------------------------------- MJX


class Compile(NamedTuple):
  """Seconds to trace and lower the generation, to compile it with XLA, and
  to load that compiled program from the persistent cache instead (None
  where not measured)."""
  trace: float
  xla: float
  from_cache: float | None

  @property
  def total(self) -> float:
    return self.trace + self.xla


class MJXTiming(NamedTuple):
  """One MJX generation measured: its Compile, the first call's seconds, the
  median of the later calls, the initial population f32[P, G] and its
  fitness f32[P] (NumPy), and XLA's own figure for the compiled program's
  memory (arguments, outputs and scratch, bytes); the compiled generation
  and the state after the timed calls, to go on from."""
  compile: Compile
  first_s: float
  generation_s: float
  population: object
  fitness: object
  program_bytes: int
  compiled: object = None
  state: object = None


def time_mjx_generation(config, mesh, n_timed: int, reload: bool = True,
                        threads: int | None = None) -> MJXTiming:
  """Times ``centipede.evolution.compile_generation`` of config over the
  mesh (threads: the engine c's): the compile, then one call and n_timed
  more. With ``reload`` it also times loading the program from the
  persistent compilation cache, which must be on (main puts it in a
  temporary directory)."""
  import jax
  import numpy as np
  from centipede import evolution, ga, parallel
  state = ga.init(jax.random.key(config.seed), evolution.n_genes(config),
                  config.ga)
  state = parallel.put_replicated(state, mesh)
  run_generation = evolution.compile_generation(config, mesh, threads)
  start = time.perf_counter()
  lowered = run_generation.lower(state)
  lowered_at = time.perf_counter()
  compiled = lowered.compile()  # a cache miss: compiles, then stores
  compiled_at = time.perf_counter()
  from_cache = None
  if reload:  # as a rerun would: trace again, then find it in the cache
    jax.clear_caches()
    relowered = run_generation.lower(state)
    reload_start = time.perf_counter()
    relowered.compile()
    from_cache = time.perf_counter() - reload_start
  compile_s = Compile(lowered_at - start, compiled_at - lowered_at,
                      from_cache)
  memory = compiled.memory_analysis()
  program_bytes = (memory.argument_size_in_bytes + memory.output_size_in_bytes
                   + memory.temp_size_in_bytes) if memory is not None else 0
  population = np.asarray(state.population)
  start = time.perf_counter()
  state, _ = compiled(state)
  jax.block_until_ready(state)
  first_s = time.perf_counter() - start
  first_fitness = np.asarray(state.fitness)
  times = []
  for _ in range(n_timed):
    start = time.perf_counter()
    state, _ = compiled(state)
    jax.block_until_ready(state)
    times.append(time.perf_counter() - start)
  return MJXTiming(compile_s, first_s,
                   statistics.median(times) if times else first_s,
                   population, first_fitness, program_bytes, compiled, state)


class CTiming(NamedTuple):
  """The engine c's GA generation measured over n calls: the median
  call's seconds, and the mean call split into parts that add up to it
  (``mean_s``). The trials' wall time is split by what the slices' threads
  did, averaged over the threads: MuJoCo's batch steps, the rest of the
  trials in Python and NumPy (controller, readings, record), waiting for
  the turn to run that Python after the physics (while another slice's
  runs), and waiting for the slowest slice; the rest of the call is the
  GA, JAX's dispatch, the callback's transfers and the scoring. The
  population f32[P, G] and fitness f32[P] of the first call."""
  generation_s: float
  mean_s: float
  physics_s: float
  trials_python_s: float
  turn_s: float
  waiting_s: float
  rest_s: float
  population: np.ndarray
  fitness: np.ndarray

  def parts(self) -> dict[str, float]:
    return {'MuJoCo physics': self.physics_s,
            "the trials' Python and NumPy (controller, readings, record)":
                self.trials_python_s,
            "waiting for the turn to run it": self.turn_s,
            'waiting for the slowest slice': self.waiting_s,
            'the GA, JAX and the callback': self.rest_s}


@contextlib.contextmanager
def timed_calls(*methods: tuple[type, str]):
  """While active, each (class, method name) of methods is wrapped to add
  its calls' wall seconds to the yielded dict, by method name and then by
  the calling thread (a call's seconds count once, on its own thread)."""
  spent = {name: collections.defaultdict(float) for _, name in methods}
  originals = [(cls, name, getattr(cls, name)) for cls, name in methods]

  def wrap(name, original):
    def timed(*args, **kwargs):
      start = time.perf_counter()
      try:
        return original(*args, **kwargs)
      finally:
        spent[name][threading.get_ident()] += time.perf_counter() - start
    return timed

  for cls, name, original in originals:
    setattr(cls, name, wrap(name, original))
  try:
    yield spent
  finally:
    for cls, name, original in originals:
      setattr(cls, name, original)


def time_c_engine(config, threads: int, n_timed: int,
                  after: Callable[[np.ndarray], None] | None = None
                  ) -> CTiming:
  """Times config's generation in the engine c n_timed times after a first
  call, with MuJoCo's batch steps, the trials' slices and the trials timed
  inside the same calls; after (untimed, if given) runs after each timed
  call with the population f32[P, G] that call evaluated, so that another
  measurement of the same trials interleaves with these."""
  import jax
  from mujoco import batch as mujoco_batch

  from centipede import engine_c, parallel
  config = config.replace('body.engine', 'c')
  timing = time_mjx_generation(config, parallel.population_mesh(1), 0,
                               reload=False, threads=threads)
  run_generation, state = timing.compiled, timing.state
  times = []
  with timed_calls((mujoco_batch.Batch, 'rollout'),
                   (mujoco_batch.Batch, 'step'),
                   (engine_c.BatchEngine, '_physics'),
                   (engine_c.Trials, '_run_slice'),
                   (engine_c.Trials, 'run')) as spent:
    for _ in range(max(1, n_timed)):
      start = time.perf_counter()
      state, _ = run_generation(state)
      jax.block_until_ready(state)
      times.append(time.perf_counter() - start)
      if after is not None:
        with paused(spent):
          after(np.asarray(state.population))
  n = len(times)
  mean = sum(times) / n
  trials = sum(spent['run'].values()) / n
  slices = engine_c.n_slices(threads, config.ga.population_size)
  rollout = sum(spent['rollout'].values()) / n / slices
  physics = rollout + sum(spent['step'].values()) / n / slices
  turn = sum(spent['_physics'].values()) / n / slices - rollout
  in_slices = sum(spent['_run_slice'].values()) / n / slices
  return CTiming(statistics.median(times), mean, physics,
                 in_slices - physics - turn, turn, trials - in_slices,
                 mean - trials, timing.population, timing.fitness)


@contextlib.contextmanager
def paused(spent: dict[str, dict[int, float]]):
  """While active, the calls that ``timed_calls`` times add nothing to
  spent (its totals are kept and restored)."""
  kept = {name: dict(by_thread) for name, by_thread in spent.items()}
  try:
    yield
  finally:
    for name, by_thread in kept.items():
      spent[name].clear()
      spent[name].update(by_thread)


class BareStepping:
  """A trial's model stepped bare in one ``mujoco.batch.Batch`` on all the
  threads, one call per control step, no controller: with fixed controls
  (half of every motor's limit), and with the controls that the engine's
  trials of a population apply, step by step (the same physics as the
  engine's, without the rest). ``measure(genomes)`` times each once, for
  the trials of genomes f32[P, G]; ``rates()`` gives the physics steps per
  second of the medians so far, (fixed, the trials' controls)."""

  def __init__(self, config, threads: int):
    from centipede import engine_c
    body, task = config.body, config.task
    # The controls are recorded on one slice (the same trials at any thread
    # count), then stepped in one batch on all the threads.
    self._recorder = engine_c.Trials(body, task, config.controller, threads=1)
    recorded = self._recorder.engine(config.ga.population_size)
    self._applied = []
    advance = recorded.advance

    def recording(state, ctrl, *args):
      self._applied.append(np.array(ctrl))
      return advance(state, ctrl, *args)

    recorded.advance = recording
    self._engine = engine_c.BatchEngine(self._recorder.setup,
                                        config.ga.population_size, threads)
    self._fixed = ([0.5 * self._engine.compiled.model.actuator_ctrlrange[:, 1]]
                   * task.n_steps)
    # Bound now, so that timed_calls' wrapping of Batch.step while the
    # engine's generation is timed does not count these steps.
    self._step = self._engine.batch.step
    self._substeps = body.substeps
    self._steps = config.ga.population_size * task.n_steps * body.substeps
    self._seconds = {'fixed': [], 'same': []}

  def _time(self, controls) -> float:
    batch = self._engine.start()
    start = time.perf_counter()
    for ctrl in controls:
      batch.ctrl[:] = ctrl
      self._step(nstep=self._substeps)
    return time.perf_counter() - start

  def measure(self, genomes: np.ndarray) -> None:
    self._applied.clear()
    self._recorder.run(genomes)
    self._seconds['fixed'].append(self._time(self._fixed))
    self._seconds['same'].append(self._time(self._applied))

  def rates(self) -> tuple[float, float]:
    return tuple(self._steps / statistics.median(self._seconds[kind])
                 for kind in ('fixed', 'same'))


# The bodies --c-engine holds the engine c to: the paper's, and the
# emergence study's weak-hip stepping body with its controller.
C_BODIES = {
    'paper (crank legs)': ((), ()),
    'weak-hip stepping': (('legs', 'stepping'), ('torque_limit', 0.1)),
}


def c_against_bare(args) -> None:
  """--c-engine: the engine c's generation against its bare physics, for
  each of C_BODIES on 1 and on --threads threads."""
  from centipede.config import ControllerSpec
  print(f'engine c against bare batch stepping: population '
        f'{args.population}, {args.steps} control steps; physics steps/s '
        f'(medians of {args.generations}); the split is of the mean '
        'generation')
  for label, fields in C_BODIES.items():
    config = _config(args.segments, args.population, args.steps, args)
    body = dataclasses.replace(config.body, engine='c',
                               **dict(field for field in fields if field))
    ctrl = (ControllerSpec(oscillator='coupled', foot_contact=True)
            if body.stepping_legs else ControllerSpec())
    config = dataclasses.replace(config, body=body, controller=ctrl)
    for threads in sorted({1, args.threads}):
      # Interleaved, generation by generation on the same trials, so that
      # a slower or faster spell of a shared machine falls on both.
      bare = BareStepping(config, threads)
      timing = time_c_engine(config, threads, args.generations,
                             after=bare.measure)
      fixed_rate, same_rate = bare.rates()
      engine_rate = _rate(config, timing.generation_s)
      split = ', '.join(f'{name} {seconds:.3f} s '
                        f'({seconds / timing.mean_s:.0%})'
                        for name, seconds in timing.parts().items())
      print(f'{label}, {threads} thread(s): bare {fixed_rate:,.0f} (fixed '
            f'controls), {same_rate:,.0f} (the trials\' controls); '
            f'engine {engine_rate:,.0f}: {engine_rate / fixed_rate:.2f} of '
            f'the first, {engine_rate / same_rate:.2f} of the '
            f'second; generation {timing.mean_s:.3f} s = {split}',
            flush=True)


def _config(segments: int, population: int, steps: int,
            physics: argparse.Namespace):
  """The run of that size with the physics flags (--torso, --iterations,
  --substeps) of ``physics``."""
  from centipede.config import GASpec, RunConfig, TaskSpec
  base = GASpec()
  if population >= base.population_size:  # the paper's shares, scaled
    ga = dataclasses.replace(base, population_size=population,
                             parent_fraction=0.25, random_fraction=0.2)
  else:
    ga = dataclasses.replace(
        base, population_size=population,
        parent_pool=min(base.parent_pool, population),
        n_random=min(base.n_random, population - base.n_elites))
  body = BodySpec(n_segments=segments, torso_proxy=physics.torso,
                  solver_iterations=physics.iterations,
                  substeps=physics.substeps, engine=physics.engine)
  return RunConfig(body=body,
                   task=TaskSpec(n_steps=steps), ga=ga)


def _rate(config, seconds: float) -> float:
  return (config.ga.population_size * config.task.n_steps
          * config.body.substeps / seconds)


def side_by_side(args, mesh) -> None:
  from scipy import stats
  config = _config(args.segments, args.population, args.steps, args)
  body, task, ctrl = config.body, config.task, config.controller
  timing = time_mjx_generation(config, mesh, args.generations)
  compile_s, first_s, generation_s = (timing.compile, timing.first_s,
                                      timing.generation_s)
  genomes, mjx_fitness = timing.population, timing.fitness
  native_body = dataclasses.replace(body, engine='reference')
  native_values, native_s = time_native(
      NativePopulation(native_body, task, ctrl), genomes)
  pool_values, pool_s = time_native_processes(native_body, task, ctrl,
                                              genomes, args.processes)
  reference_values, reference_s = time_reference(
      CReference(native_body, task, ctrl), genomes)
  c_engine = time_c_engine(config, args.threads, args.generations)
  rates = {'a': _rate(config, generation_s), 'b': _rate(config, native_s),
           'c': _rate(config, pool_s), 'r': _rate(config, reference_s),
           'e': _rate(config, c_engine.generation_s)}
  physics = config.ga.population_size * task.n_steps * body.substeps
  print(f'{body.n_segments} segments, population {config.ga.population_size}, '
        f'{task.n_steps} control steps x {body.substeps} substeps = '
        f'{physics} physics steps per generation; {body.solver} solver, '
        f'{body.solver_iterations} iterations, torso contact '
        f'{body.torso_proxy if body.collision_proxies else "box"}')
  print(f'(a) MJX generation ({body.engine}), {mesh.size} device(s): compile '
        f'{compile_s.total:.1f} s (trace {compile_s.trace:.1f} s + XLA '
        f'{compile_s.xla:.1f} s, or {compile_s.from_cache:.1f} s from the '
        f'persistent cache), first call {first_s:.2f} s, then '
        f'{generation_s:.3f} s/generation = {rates["a"]:,.0f} steps/s')
  print(f'(b) native lockstep, 1 process:    {native_s:.3f} s/generation = '
        f'{rates["b"]:,.0f} steps/s')
  print(f'(c) native lockstep, {args.processes} processes:  {pool_s:.3f} '
        f's/generation = {rates["c"]:,.0f} steps/s')
  print(f'(r) float64 reference, 1 process: {reference_s:.3f} s/generation = '
        f'{rates["r"]:,.0f} steps/s')
  print(f'(e) engine c generation, 1 device, {args.threads} thread(s): '
        f'{c_engine.generation_s:.3f} s/generation = {rates["e"]:,.0f} '
        f'steps/s; the mean generation {c_engine.mean_s:.3f} s: '
        + ', '.join(f'{name} {seconds:.3f} s ({seconds / c_engine.mean_s:.0%})'
                    for name, seconds in c_engine.parts().items()))
  agree = np.max(np.abs(native_values / reference_values - 1))
  print(f'(b) and (c) fitness bit-identical: '
        f'{np.array_equal(native_values, pool_values)}; (b) vs (r): largest '
        f'relative difference {agree:.1e}')
  print(f'(e) fitness = (b) fitness in float32: '
        f'{np.array_equal(c_engine.fitness, native_values.astype(np.float32))}')
  print(f'a/b = {rates["a"] / rates["b"]:.2f}   a/c = '
        f'{rates["a"] / rates["c"]:.2f}   e/a = '
        f'{rates["e"] / rates["a"]:.2f}')
  rho = stats.spearmanr(mjx_fitness, native_values).statistic
  print(f'MJX (float32) and native (float64) fitness of the same '
        f'{len(genomes)} genomes: Spearman rho {rho:.3f}, median relative '
        f'difference {np.median(np.abs(mjx_fitness / native_values - 1)):.2%}')
  run_s = first_s + (PAPER_GENERATIONS - 1) * generation_s
  cached_s = compile_s.trace + compile_s.from_cache + run_s
  print(f'projected {PAPER_GENERATIONS}-generation run: (a) '
        f'{compile_s.total + run_s:.0f} s incl. compile ({cached_s:.0f} s '
        f'with the compile cached), (b) {PAPER_GENERATIONS * native_s:.0f} s, '
        f'(c) {PAPER_GENERATIONS * pool_s:.0f} s, (r) '
        f'{PAPER_GENERATIONS * reference_s:.0f} s, (e) '
        f'{PAPER_GENERATIONS * c_engine.generation_s:.0f} s')


def tables(args, mesh) -> None:
  print(f'\nscaling, {args.table_steps}-step trials; physics steps/s '
        f'(MJX generation | native 1 process | native {args.processes} '
        f'processes), MJX compile s')
  from centipede import parallel
  print(f'{"segments":>8} {"population":>10} {"devices":>7} {"MJX":>9} '
        f'{"native":>9} {"native xP":>9} {"a/c":>5} {"compile":>8}')
  for segments in (8, 16, 50):
    for population in (20, 64, 256):
      config = _config(segments, population, args.table_steps, args)
      row_mesh = parallel.population_mesh(min(mesh.size, population))
      timing = time_mjx_generation(config, row_mesh, 2, reload=False)
      compile_s, generation_s, genomes = (timing.compile, timing.generation_s,
                                          timing.population)
      body = dataclasses.replace(config.body, engine='reference')
      task, ctrl = config.task, config.controller
      _, native_s = time_native(NativePopulation(body, task, ctrl), genomes)
      _, pool_s = time_native_processes(body, task, ctrl, genomes,
                                        args.processes)
      a, b, c = (_rate(config, s) for s in (generation_s, native_s, pool_s))
      print(f'{segments:>8} {population:>10} {row_mesh.size:>7} {a:>9,.0f} '
            f'{b:>9,.0f} {c:>9,.0f} {a / c:>5.2f} {compile_s.total:>7.1f}s',
            flush=True)


def _peak_rss_mb() -> float:
  """This process's peak resident memory so far, MB (Linux: ru_maxrss)."""
  import resource
  return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _device_peak_mb(mesh) -> float | None:
  """The largest peak of allocated memory over the mesh's devices, MB, where
  the backend reports it (GPUs do, CPUs do not)."""
  peaks = []
  for device in mesh.devices.flat:
    stats = device.memory_stats() or {}
    if 'peak_bytes_in_use' in stats:
      peaks.append(stats['peak_bytes_in_use'])
  return max(peaks) / 1e6 if peaks else None


def sweep_plan(args, backend: str) -> list[tuple[int, int, int]]:
  """(segments, population, control steps) of each sweep row."""
  if args.quick:
    return [(segments, population, QUICK['steps'])
            for segments, populations in QUICK['populations'].items()
            for population in populations]
  largest = args.max_population or (
      CPU_SWEEP_MAX if backend == 'cpu' else max(SWEEP_POPULATIONS))
  return [(segments, population, args.table_steps)
          for segments in SWEEP_SEGMENTS for population in SWEEP_POPULATIONS
          if population <= largest]


def sweep(args, mesh) -> None:
  """MJX alone over populations of hundreds to thousands, each generation
  one compiled call with the whole population split over the devices (on
  a CPU each device runs its share in batches, elsewhere in one vmap)."""
  import jax
  backend = jax.default_backend()
  devices = mesh.devices.flat[0]
  where = f'{mesh.size} {backend} device(s) ({devices.device_kind})'
  if args.engine == 'c':
    where = f'{args.threads} thread(s) of the host'
  print(f'sweep of engine {args.engine} on {where}; '
        f'jax {jax.__version__}; the GA breeds from the best quarter '
        '(ga.parent_fraction 0.25, ga.random_fraction 0.2)')
  print(f'{"segments":>8} {"population":>10} {"steps":>5} {"compile s":>9} '
        f'{"s/gen":>8} {"physics steps/s":>15} {"trials/s":>9} '
        f'{"XLA MB":>8} {"device peak MB":>14} {"peak RSS MB":>11}',
        flush=True)
  for segments, population, steps in sweep_plan(args, backend):
    config = _config(segments, population, steps, args)
    timing = time_mjx_generation(config, mesh, 1 if args.quick else 2,
                                 reload=False, threads=args.threads)
    device_peak = _device_peak_mb(mesh)
    device_text = f'{device_peak:,.0f}' if device_peak is not None else '-'
    print(f'{segments:>8} {population:>10} {steps:>5} '
          f'{timing.compile.total:>9.1f} {timing.generation_s:>8.2f} '
          f'{_rate(config, timing.generation_s):>15,.0f} '
          f'{population / timing.generation_s:>9,.1f} '
          f'{timing.program_bytes / 1e6:>8,.1f} {device_text:>14} '
          f'{_peak_rss_mb():>11,.0f}', flush=True)


def main() -> None:
  args = parse_args()
  from centipede import parallel
  parallel.request_cpu_devices(args.devices)
  import jax
  mesh = parallel.population_mesh(
      1 if args.engine == 'c' else min(args.devices, len(jax.devices())))
  # A cache of its own, so that the cold compile is measured on every run.
  with tempfile.TemporaryDirectory() as cache:
    jax.config.update('jax_compilation_cache_dir', cache)
    jax.config.update('jax_persistent_cache_min_compile_time_secs', 0)
    if args.sweep:
      sweep(args, mesh)
      return
    if args.c_engine:
      c_against_bare(args)
      return
    side_by_side(args, mesh)
    if args.tables:
      tables(args, mesh)


if __name__ == '__main__':
  main()
