"""``python -m centipede.train``: the paper's evolution experiment.

    python -m centipede.train                      # the paper: 8 segments,
                                                   # 20 x 300 generations
    python -m centipede.train --segments 3 --generations 50 --out runs/small
    python -m centipede.train --resume runs/small --generations 80

Each generation is one compiled call (``ga.make_step``), its population
sharded over the machine's devices (on a CPU, one XLA device per core). The
run directory (see ``centipede.rundir``) gets the config, a per-generation
log, the best genome and a checkpoint of the whole GA state after every
generation; ``--resume`` continues from the checkpoint and ends exactly where
an uninterrupted run would, even after a kill. Ctrl-C stops after the
generation in progress. Bad flags and run directories that cannot serve are
refused in one line (exit status 2) before any compute and without changing
a file.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import datetime
import os
import pathlib
import signal
import sys
import threading
import time
from typing import Callable, NamedTuple

import jax
import numpy as np

from centipede import cli
from centipede import controller
from centipede import fitness as fitness_lib
from centipede import ga
from centipede import parallel
from centipede import rundir
from centipede.config import RunConfig

PAPER = RunConfig()
PROG = 'centipede.train'
# Flags that set the RunConfig: flag -> (section, field).
CONFIG_FLAGS = {
    'segments': ('body', 'n_segments'),
    'population': ('ga', 'population_size'),
    'generations': ('ga', 'n_generations'),
    'steps': ('task', 'n_steps'),
    'seed': (None, 'seed'),
}


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
  """The command line; UsageError for anything argparse rejects."""
  parser = cli.Parser(
      prog='python -m centipede.train',
      description='Evolve a centipede to crawl toward a light (Ojiri et al.). '
                  'The defaults are the paper\'s experiment.')
  add = parser.add_argument
  # Config flags default to None so that --resume can tell given from not.
  add('--segments', type=cli.at_least(1), metavar='N',
      help=f'body segments (default {PAPER.body.n_segments})')
  add('--population', type=cli.at_least(1), metavar='P',
      help=f'individuals per generation (default {PAPER.ga.population_size})')
  add('--generations', type=cli.at_least(1), metavar='G',
      help=f'generations to evaluate (default {PAPER.ga.n_generations}); with '
           '--resume, the generation to continue to')
  add('--steps', type=cli.at_least(1), metavar='T',
      help=f'control steps of 1/60 s per trial (default {PAPER.task.n_steps})')
  add('--seed', type=cli.at_least(0), help=f'PRNG seed (default {PAPER.seed})')
  add('--out', type=pathlib.Path, metavar='DIR',
      help='new run directory (default runs/seed<SEED>-<date>-<time>)')
  add('--resume', type=pathlib.Path, metavar='DIR',
      help='continue the run in DIR from its last checkpoint')
  add('--devices', type=cli.at_least(1), metavar='D',
      help='devices to split the population over (default all, at most one '
           'per individual; on a CPU, one per core)')
  args = parser.parse_args(argv)
  if args.resume is not None and args.out is not None:
    raise cli.UsageError('give --resume DIR or --out DIR, not both')
  return args


def config_from_flags(args: argparse.Namespace,
                      base: RunConfig = PAPER) -> RunConfig:
  """``base`` with the config flags that were given; UsageError naming the
  flag if the result is not a valid config."""
  sections = {name: getattr(base, name) for name in ('body', 'task', 'ga')}
  seed = base.seed
  for flag, (section, field) in CONFIG_FLAGS.items():
    value = getattr(args, flag)
    if value is None:
      continue
    try:
      if section is None:
        seed = value
      else:
        sections[section] = dataclasses.replace(sections[section],
                                                **{field: value})
    except ValueError as error:
      raise cli.UsageError(f'--{flag} {value}: {error}') from None
  return RunConfig(body=sections['body'], controller=base.controller,
                   task=sections['task'], ga=sections['ga'], seed=seed)


def _flag_value(config: RunConfig, flag: str):
  section, field = CONFIG_FLAGS[flag]
  return getattr(getattr(config, section) if section else config, field)


def _differences(stored: RunConfig, wanted: RunConfig) -> list[str]:
  out = []
  for flag in CONFIG_FLAGS:
    was, now = _flag_value(stored, flag), _flag_value(wanted, flag)
    if was != now and flag != 'generations':  # a run may be extended
      out.append(f'--{flag} {now} (the run has {was})')
  return out


# ------------------------------------------------------------------ the loop


def evolve(run_generation, state, n_generations: int,
           on_generation: Callable | None = None,
           stop: Callable[[], bool] | None = None):
  """Calls ``run_generation(state) -> (state, metrics)`` until
  ``state.generation`` reaches n_generations, or ``stop()`` is true after a
  generation, then returns the state.

  ``on_generation(state, metrics, seconds)`` is called after each generation
  with its metrics on the host and its wall time.
  """

  while int(state.generation) < n_generations:
    start = time.perf_counter()
    state, metrics = run_generation(state)
    metrics = jax.device_get(metrics)
    if on_generation is not None:
      on_generation(state, metrics, time.perf_counter() - start)
    if stop is not None and stop():
      break
  return state


class Progress:
  """A one-line progress bar on stderr (a line per ~5 % when not a tty)."""

  def __init__(self, n_generations: int, stream=sys.stderr):
    self.n_generations = n_generations
    self.stream = stream
    self.is_tty = stream.isatty()
    self.times: list[float] = []

  def update(self, metrics, seconds: float) -> None:
    done = int(metrics.generation) + 1
    self.times.append(seconds)
    recent = self.times[1:]  # the first generation's time includes compile
    if recent:
      left = (self.n_generations - done) * sum(recent) / len(recent)
      eta = f'{_duration(left)} left'
    else:
      eta = '(includes the compile)'
    filled = 20 * done // self.n_generations
    line = (f'gen {done:>{len(str(self.n_generations))}}/{self.n_generations} '
            f'[{"#" * filled}{"-" * (20 - filled)}] '
            f'best {float(metrics.best):.2f}  mean {float(metrics.mean):.2f}  '
            f'unstable {int(metrics.n_unstable)}  {seconds:.2f} s/gen  {eta}')
    if self.is_tty:
      end = '\n' if done == self.n_generations else ''
      print(f'\r{line}', end=end, file=self.stream, flush=True)
    elif (done % max(1, self.n_generations // 20) == 0
          or done in (1, self.n_generations)):
      print(line, file=self.stream, flush=True)


def _duration(seconds: float) -> str:
  minutes, seconds = divmod(round(seconds), 60)
  return f'{minutes} min {seconds:02d} s' if minutes else f'{seconds} s'


# --------------------------------------------------------------- the command


def resolve_config(args: argparse.Namespace) -> RunConfig:
  """The run's config: the flags over the paper's, or with --resume the
  stored run's, which the flags may only extend; reads no checkpoint."""
  if args.resume is None:
    return config_from_flags(args)
  run_dir = args.resume
  if not (run_dir / rundir.CONFIG).is_file():
    raise cli.UsageError(f'--resume {run_dir}: no {rundir.CONFIG} there')
  try:
    stored = rundir.read_config(run_dir)
  except (ValueError, OSError) as error:
    raise cli.UsageError(f'--resume {run_dir}: bad {rundir.CONFIG}: '
                         f'{error}') from None
  wanted = config_from_flags(args, stored)
  changed = _differences(stored, wanted)
  if changed:
    raise cli.UsageError(f'--resume {run_dir}: the run was made with another '
                         f'config: {"; ".join(changed)}')
  return wanted


class Start(NamedTuple):
  """Where a run starts: its directory, the checkpoint's arrays to continue
  from (None: a new run from the seed) and the log rows kept."""
  run_dir: pathlib.Path
  checkpoint: dict[str, np.ndarray] | None
  log_rows: list[dict[str, str]]


def open_run_dir(args: argparse.Namespace, config: RunConfig) -> Start:
  """Checks the run directory and writes config.json there, before any
  compute; UsageError, with no file changed, if it cannot serve."""
  if args.resume is not None:
    return _open_for_resume(args.resume, config)
  run_dir = args.out or pathlib.Path('runs') / (
      f'seed{config.seed}-{datetime.datetime.now():%Y%m%d-%H%M%S}')
  present = [name for name in rundir.RUN_FILES if (run_dir / name).exists()]
  if present:
    raise cli.UsageError(
        f'--out {run_dir} already holds a run ({present[0]}); continue it '
        f'with --resume {run_dir} or choose another --out')
  _write_config(run_dir, config, '--out')
  return Start(run_dir, None, [])


def _open_for_resume(run_dir: pathlib.Path, config: RunConfig) -> Start:
  try:
    rows = rundir.read_log(run_dir)
  except (OSError, UnicodeDecodeError, csv.Error) as error:
    raise cli.UsageError(f'--resume {run_dir}: unreadable {rundir.LOG}: '
                         f'{error}') from None
  if not (run_dir / rundir.CHECKPOINT).exists():
    if rows:
      raise cli.UsageError(f'--resume {run_dir}: {rundir.LOG} has {len(rows)} '
                           f'generations but there is no {rundir.CHECKPOINT}')
    _write_config(run_dir, config, '--resume')  # stopped before generation 0
    return Start(run_dir, None, [])
  try:
    checkpoint = rundir.read_checkpoint(run_dir, config)
  except rundir.CheckpointError as error:
    raise cli.UsageError(f'--resume {run_dir}: {error}') from None
  done = int(checkpoint['generation'])
  if config.ga.n_generations < done:
    raise cli.UsageError(f'--generations {config.ga.n_generations}: the run in '
                         f'{run_dir} has already evaluated {done}')
  logged = [row.get('generation') for row in rows[:done]]
  if logged != [str(g) for g in range(done)]:
    raise cli.UsageError(f'--resume {run_dir}: {rundir.LOG} does not hold the '
                         f'{done} generations of {rundir.CHECKPOINT}')
  _write_config(run_dir, config, '--resume')
  return Start(run_dir, checkpoint, rows[:done])


def _write_config(run_dir: pathlib.Path, config: RunConfig, flag: str) -> None:
  try:
    run_dir.mkdir(parents=True, exist_ok=True)
    rundir.write_config(run_dir, config)
  except OSError as error:
    raise cli.UsageError(f'{flag} {run_dir}: cannot write there: '
                         f'{error.strerror or error}') from None


class StopRequest:
  """While active, the first SIGINT (Ctrl-C) asks the run to stop after
  the generation in progress; a second one interrupts at once. Only the
  main thread can take signals; elsewhere this does nothing."""

  def __init__(self):
    self.requested = False
    self._previous = None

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
    print('\ncentipede.train: stopping after the generation in progress '
          '(Ctrl-C again to stop at once)', file=sys.stderr, flush=True)


def compile_generation(config: RunConfig, mesh):
  """``run_generation(state) -> (state, Metrics)``: one jitted GA generation
  on config's fitness, the population's trials split over the mesh."""
  fitness = parallel.shard_population(
      fitness_lib.make_fitness(config.body, config.task, config.controller),
      mesh)
  step = ga.make_step(fitness, config.ga)
  state_sharding = parallel.replicated(mesh)

  def run_generation(state):
    return step(ga.generation_key(state), state)

  return jax.jit(run_generation, in_shardings=state_sharding,
                 out_shardings=state_sharding)


def train(config: RunConfig, start: Start, mesh,
          stop: StopRequest | None = None) -> dict | None:
  """Runs (or continues) the evolution in start.run_dir, the population
  split over the devices of ``mesh``, writing the run files after every
  generation; returns the summary, or None if ``stop`` was requested."""
  session_start = time.perf_counter()
  run_dir, rows = start.run_dir, list(start.log_rows)
  run_generation = compile_generation(config, mesh)
  if start.checkpoint is not None:
    state = rundir.state_from_checkpoint(start.checkpoint)
  else:
    state = ga.init(jax.random.key(config.seed),
                    controller.genome_size(config.controller), config.ga)
  wall_offset = float(rows[-1]['wall_s']) if rows else 0.0
  state = jax.device_put(state, parallel.replicated(mesh))
  print(f'centipede.train: {config.body.n_segments} segments, population '
        f'{config.ga.population_size}, {config.ga.n_generations} generations '
        f'of {config.task.n_steps} steps, seed {config.seed}, {mesh.size} '
        f'{jax.default_backend()} device(s) -> {run_dir}'
        + (f' (resuming at generation {int(state.generation)})'
           if start.checkpoint is not None else ''), file=sys.stderr)
  progress = Progress(config.ga.n_generations)

  def on_generation(state, metrics, seconds):
    rows.append(rundir.log_row(
        metrics, wall_offset + time.perf_counter() - session_start))
    rundir.write_log(run_dir, rows)
    rundir.save_best_genome(run_dir, state.best_genome)
    rundir.save_checkpoint(run_dir, state, config)
    progress.update(metrics, seconds)

  stopped = (lambda: stop.requested) if stop is not None else None
  state = evolve(run_generation, state, config.ga.n_generations,
                 on_generation, stopped)
  if int(state.generation) < config.ga.n_generations:
    return None
  summary = summarise(config, state, rows)
  summary['wall_s'] = wall_offset + time.perf_counter() - session_start
  rundir.write_json(run_dir, rundir.SUMMARY, summary)
  return summary


def summarise(config: RunConfig, state, rows: list[dict]) -> dict:
  """The best genome's figures: fitness, and how far its head moved toward
  the light (one more MJX trial of it)."""
  replayed, trajectory = fitness_lib.replay(state.best_genome, config.body,
                                            config.task, config.controller)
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


def main(argv: list[str] | None = None) -> int:
  """The command; returns the exit status (2: bad usage, 130: interrupted)."""
  try:
    args = parse_args(argv)
    config = resolve_config(args)
  except (cli.UsageError, ValueError) as error:
    return cli.usage_error(PROG, error)
  # Before JAX touches a device; on a GPU machine this has no effect.
  parallel.request_cpu_devices(
      args.devices or min(os.cpu_count() or 1, config.ga.population_size))
  try:
    mesh = parallel.population_mesh(
        args.devices or min(len(jax.devices()), config.ga.population_size))
  except ValueError as error:
    return cli.usage_error(PROG, f'--devices {args.devices}: {error}')
  try:
    start = open_run_dir(args, config)
  except cli.UsageError as error:
    return cli.usage_error(PROG, error)
  cli.use_compile_cache()
  try:
    with StopRequest() as stop:
      summary = train(config, start, mesh, stop)
  except KeyboardInterrupt:
    summary = None
  if summary is None:
    done = rundir.checkpoint_generation(start.run_dir) or 0
    print(f'centipede.train: interrupted with {done} of '
          f'{config.ga.n_generations} generations saved in {start.run_dir}; '
          f'continue with: python -m centipede.train --resume '
          f'{start.run_dir}', file=sys.stderr)
    return 130
  print(f'best fitness {summary["best_fitness"]:.2f} '
        f'(generation {summary["best_generation"]}); the head moved '
        f'{summary["moved_toward_light_m"]:.3f} m toward the light '
        f'({summary["start_distance_m"]:.2f} m away at the start, '
        f'{summary["final_distance_m"]:.3f} m at the end); wall time '
        f'{_duration(summary["wall_s"])}; files in {start.run_dir}')
  return 0


if __name__ == '__main__':
  sys.exit(main())
