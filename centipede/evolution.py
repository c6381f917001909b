"""A training run as library code: the paper's GA on a run directory.

    mesh = parallel.population_mesh()
    start = rundir.create(pathlib.Path('runs/mine'), config)
    summary = evolution.run(config, start, mesh, on_generation=print_it)

``run`` compiles one generation (``compile_generation``), then loops it
(``evolve``), writing the run files (``centipede.rundir``) after every
generation and calling the caller's ``on_generation`` callback; a
``StopRequest`` (or any ``stop`` callable) ends it cleanly after the
generation in progress. ``progress.Progress`` is the bar the command shows.
"""

from __future__ import annotations

import signal
import threading
import time
from typing import Any
from collections.abc import Callable

import jax
import numpy as np

from centipede import controller
from centipede import engines
from centipede import fitness as fitness_lib
from centipede import ga
from centipede import parallel
from centipede import progress
from centipede import provenance
from centipede import rundir
from centipede import strategies
from centipede import trial
from centipede.config import RunConfig
from centipede.replay import replay_trial

# on_generation(state, metrics, seconds): after each generation, with its
# metrics on the host and its wall time in seconds.
GenerationCallback = Callable[[ga.GAState, ga.Metrics, float], None]


def compile_generation(config: RunConfig, mesh, threads: int | None = None,
                       actors: int = 0, address: str | None = None):
  """``run_generation(state) -> (state, Metrics)``: one jitted GA generation
  on config's fitness, the population's trials split over the mesh (in the
  engine 'c', over threads of the host: threads, None for one per core,
  or with actors > 0 over that many Ray actors at address,
  ``ray_trials``; the mesh must then be one device)."""
  if actors:
    from centipede import ray_trials
    fitness = ray_trials.make_fitness(config, actors, address)
  else:
    fitness = fitness_lib.make_fitness(config.body, config.task,
                                       config.controller, threads)
  if not engines.runs_on_host(config.body):
    fitness = parallel.shard_population(fitness, mesh)
  elif mesh.size != 1:
    raise ValueError(
        f'BodySpec.engine {config.body.engine!r} runs the whole population '
        "on the host's "
        f'threads: its mesh must be one device, not {mesh.size}')
  step = strategies.make_step(fitness, config.ga, n_genes(config))
  state_sharding = parallel.replicated(mesh)

  def run_generation(state):
    return step(ga.generation_key(state), state)

  return jax.jit(run_generation, in_shardings=state_sharding,
                 out_shardings=state_sharding,
                 compiler_options=trial.compiler_options(config.body))


def evolve(run_generation, state: ga.GAState, n_generations: int,
           on_generation: GenerationCallback | None = None,
           stop: Callable[[], bool] | None = None) -> ga.GAState:
  """Calls ``run_generation(state) -> (state, metrics)`` until
  ``state.generation`` reaches n_generations, or ``stop()`` is true after a
  generation, then returns the state."""
  while int(state.generation) < n_generations:
    start = time.perf_counter()
    state, metrics = run_generation(state)
    metrics = jax.device_get(metrics)
    if on_generation is not None:
      on_generation(state, metrics, time.perf_counter() - start)
    if stop is not None and stop():
      break
  return state


def n_genes(config: RunConfig) -> int:
  """The genome length of config's controller on its body."""
  return controller.genome_size(config.controller, config.body.leg_hinges)


def initial_state(config: RunConfig, start: rundir.Start) -> ga.GAState:
  """The state a run starts from: the checkpoint's, or the seed's (its
  optimiser's, ``strategies.init``)."""
  seeded = strategies.init(jax.random.key(config.seed), n_genes(config),
                           config.ga)
  if start.checkpoint is not None:
    return rundir.state_from_checkpoint(start.checkpoint, seeded)
  return seeded


def run(config: RunConfig, start: rundir.Start, mesh,
        on_generation: GenerationCallback | None = None,
        stop: Callable[[], bool] | None = None,
        threads: int | None = None,
        record: GenerationCallback | None = None, actors: int = 0,
        address: str | None = None) -> dict[str, Any] | None:
  """Runs (or continues) the evolution in start.run_dir.

  Args:
    config: the run's config (``start`` was opened for it).
    start: from ``rundir.create`` or ``rundir.resume``.
    mesh: the devices the population is split over
      (``parallel.population_mesh``).
    on_generation: called after each generation, once its files are written.
    stop: asked after each generation; True ends the run there.
    threads: the engine 'c''s threads (None: one per core).
    record: called after each generation's log row and before its
      checkpoint, for a record of every generation that a kill must not
      lose (a generation recorded but not checkpointed is run, and
      recorded, again on resume).
    actors, address: with actors > 0 the engine 'c''s trials run on that
      many Ray actors (``ray_trials``): the same run, bit for bit.

  Each start and resume adds its software and machine to the run's
  provenance.jsonl (``centipede.provenance``).

  Returns:
    The summary (also written to summary.json), or None if stopped early.
    A process that does not write (``start.writes`` false) gets only the
    best fitness and the generation count, and replays nothing.
  """
  session_start = time.perf_counter()
  run_dir, rows = start.run_dir, list(start.log_rows)
  if start.writes:
    resumed = (start.checkpoint is not None
               or (run_dir / provenance.FILE).exists())
    provenance.append(run_dir, provenance.record(
        'resume' if resumed else 'start', config))
  run_generation = compile_generation(config, mesh, threads, actors, address)
  state = parallel.put_replicated(initial_state(config, start), mesh)
  wall_offset = float(rows[-1]['wall_s']) if rows else 0.0

  def write_files(state, metrics, seconds):
    if start.writes:
      rows.append(rundir.log_row(
          metrics, wall_offset + time.perf_counter() - session_start))
      rundir.write_log(run_dir, rows)
      rundir.save_best_genome(run_dir, state.best_genome)
      if record is not None:
        record(state, metrics, seconds)
      rundir.save_checkpoint(run_dir, state, config, mesh.size)
    if on_generation is not None:
      on_generation(state, metrics, seconds)

  try:
    state = evolve(run_generation, state, config.ga.n_generations,
                   write_files, stop)
  finally:
    if actors:
      from centipede import ray_trials
      ray_trials.close_all()
  if int(state.generation) < config.ga.n_generations:
    return None
  if not start.writes:
    return {'best_fitness': float(np.float32(state.best_fitness)),
            'generations': int(state.generation)}
  summary = summarise(config, state, rows)
  summary['wall_s'] = wall_offset + time.perf_counter() - session_start
  rundir.write_json(run_dir, rundir.SUMMARY, summary)
  return summary


def summarise(config: RunConfig, state: ga.GAState,
              rows: list[dict[str, str]]) -> dict[str, Any]:
  """The best genome's figures: fitness, and how far its head moved toward
  the light (one more trial of it, in the run's engine)."""
  replayed, trajectory = replay_trial(np.asarray(state.best_genome), config)
  final_distance = float(trajectory.light_distance[-1])
  best = np.float32(state.best_fitness)
  found = next((int(row['generation']) for row in rows
                if np.float32(row['best']) == best), None)
  return {
      'best_fitness': float(best),
      'best_generation': found,
      'replayed_fitness': replayed,
      'start_distance_m': config.task.light_distance,
      'final_distance_m': final_distance,
      'moved_toward_light_m': config.task.light_distance - final_distance,
      'generations': int(state.generation),
  }


class StopRequest:
  """While active, the first SIGINT (Ctrl-C) asks the run to stop after
  the step in progress (a generation, or what ``unit`` names); a second
  one interrupts at once (KeyboardInterrupt, which the commands catch).
  Only the main thread can take signals; elsewhere this does nothing.
  Call the instance (or read ``requested``) to know whether a stop was
  asked."""

  def __init__(self, name: str = 'centipede', unit: str = 'generation'):
    self.name, self.unit = name, unit
    self.requested = False
    self._previous = None

  def __call__(self) -> bool:
    return self.requested

  def __enter__(self) -> StopRequest:
    if threading.current_thread() is threading.main_thread():
      self._previous = signal.signal(signal.SIGINT, self._handle)
    return self

  def __exit__(self, *exc_info) -> None:
    if self._previous is not None:
      signal.signal(signal.SIGINT, self._previous)

  def _handle(self, signum, frame) -> None:
    if self.requested:
      raise KeyboardInterrupt
    self.requested = True
    progress.message(f'{self.name}: stopping after the {self.unit} in '
                     'progress (Ctrl-C again to stop at once)')
