"""``python -m centipede.train``: the paper's evolution experiment.

    python -m centipede.train                      # the paper: 8 segments,
                                                   # 20 x 300 generations
    python -m centipede.train --segments 3 --generations 50 --out runs/small
    python -m centipede.train --config variant.json --set task.n_steps=300
    python -m centipede.train --resume runs/small --generations 80

The config is the paper's (or, with --resume, the stored run's), then the
--config file over it, then the shorthand flags (--segments, --population,
--generations, --steps, --seed), then each --set. A resume may only raise
the generation count. The run itself is ``centipede.evolution.run``; this
module parses flags, opens the run directory and reports. Bad flags and run
directories that cannot serve are refused in one line (exit status 2)
before any compute and without changing a file.

With --coordinator/--processes/--process-id (or --cluster under a launcher)
each process of a multi-process run runs this command; process 0 opens the
run directory and reports, the others take part in every generation
(``centipede.distributed``). If one is lost, the others exit with status 1
and a one-line message.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import pathlib
import sys
from typing import NoReturn

import jax

from centipede import cli
from centipede import distributed
from centipede import engine_c
from centipede import engines
from centipede import evolution
from centipede import parallel
from centipede import progress
from centipede import rundir
from centipede import strategies
from centipede import tensorboard
from centipede.config import RunConfig

PAPER = RunConfig()
PROG = 'centipede.train'
# Shorthand flags: flag -> the config field it sets.
CONFIG_FLAGS = {
    'segments': 'body.n_segments',
    'population': 'ga.population_size',
    'generations': 'ga.n_generations',
    'steps': 'task.n_steps',
    'seed': 'seed',
}


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
  """The command line; UsageError for anything argparse rejects."""
  parser = cli.Parser(
      prog='python -m centipede.train',
      description='Evolve a centipede to crawl toward a light (Ojiri et al.). '
                  'The defaults are the paper\'s experiment.')
  add = parser.add_argument
  cli.add_config_flags(parser)
  add('--print-config', action='store_true',
      help='print the resolved config as JSON and exit')
  # Shorthands default to None so that --resume can tell given from not.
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
      help='devices to split the population over, over all processes '
           '(default all, at most one per individual; on a CPU, one per '
           'core; a resume, as many as the run had; the engine c runs on '
           'one)')
  add('--tensorboard', action='store_true',
      help='also write each generation\'s figures for TensorBoard, in '
           'RUN_DIR/tensorboard (the tensorboard extra)')
  add('--threads', type=cli.at_least(1), metavar='T',
      help="threads of the engine c (--set body.engine=c; default one per "
           'core); its trials are the same at any count')
  cli.add_ray_flags(parser)
  multi = parser.add_argument_group(
      'multi-process runs (docs/usage.md): every process runs the same '
      'command; process 0 writes the run directory')
  multi.add_argument(
      '--coordinator', metavar='HOST:PORT',
      help='join a run of --processes processes coordinated by process 0 at '
           'HOST:PORT')
  multi.add_argument('--processes', type=cli.at_least(1), metavar='N',
                     help='how many processes take part (with --coordinator)')
  multi.add_argument('--process-id', type=cli.at_least(0), metavar='I',
                     help='this process\'s index, 0 to N - 1 (with '
                          '--coordinator)')
  multi.add_argument(
      '--cluster', action='store_true',
      help='join the multi-process run a cluster launcher started (SLURM, '
           'Open MPI, Kubernetes: JAX reads the rest from it)')
  args = parser.parse_args(argv)
  if args.resume is not None and args.out is not None:
    raise cli.UsageError('give --resume DIR or --out DIR, not both')
  args.cluster = cluster_from_args(args)
  return args


def cluster_from_args(args: argparse.Namespace) -> distributed.Cluster | None:
  """The multi-process run the flags ask to join (None: a single process);
  UsageError if they do not fit together."""
  explicit = (args.coordinator, args.processes, args.process_id)
  if args.cluster and any(value is not None for value in explicit):
    raise cli.UsageError('--cluster takes the addresses from the launcher: '
                         'give it or --coordinator/--processes/--process-id, '
                         'not both')
  if not args.cluster and all(value is None for value in explicit):
    return None
  try:
    cluster = distributed.Cluster(*explicit)
  except ValueError as error:
    raise cli.UsageError(f'--coordinator/--processes/--process-id: '
                         f'{error}') from None
  if (args.devices is not None and cluster.n_processes is not None
      and args.devices % cluster.n_processes):
    raise cli.UsageError(f'--devices {args.devices}: must be a multiple of '
                         f'--processes {cluster.n_processes} (each process '
                         'brings as many)')
  return cluster


def resolve_config(args: argparse.Namespace) -> RunConfig:
  """The run's config from the flags (see the module docstring); reads
  config.json with --resume, but no checkpoint. UsageError naming the flag
  whose value is bad."""
  base = PAPER
  if args.resume is not None:
    try:
      base = rundir.read_config(args.resume)
    except rundir.RunDirError as error:
      raise cli.UsageError(f'--resume {args.resume}: {error}') from None
  shorthands = {flag: (path, getattr(args, flag))
                for flag, path in CONFIG_FLAGS.items()}
  return cli.apply_config_flags(args, base, shorthands)


def _default_out(config: RunConfig) -> pathlib.Path:
  return pathlib.Path('runs') / (
      f'seed{config.seed}-{datetime.datetime.now():%Y%m%d-%H%M%S}')


def open_run_dir(args: argparse.Namespace, config: RunConfig,
                 n_devices: int | None = None,
                 write: bool = True) -> rundir.Start:
  """Checks the run directory (a resume, against n_devices if given) and
  (if ``write``) writes config.json there, before any compute; UsageError,
  with no file changed, if it cannot serve."""
  if args.resume is not None:
    try:
      return rundir.resume(args.resume, config, n_devices, write)
    except rundir.RunDirError as error:
      raise cli.UsageError(f'--resume {args.resume}: {error}') from None
  run_dir = args.out or _default_out(config)
  try:
    return rundir.create(run_dir, config)
  except rundir.RunExists as error:
    raise cli.UsageError(
        f'--out {run_dir}: {error}; continue it with --resume {run_dir} or '
        'choose another --out') from None
  except rundir.RunDirError as error:
    raise cli.UsageError(f'--out {run_dir}: {error}') from None


def check_engine(config: RunConfig) -> None:
  """UsageError in one line if the run's engine needs a library that is not
  installed (the engine warp: mujoco-warp), before any file is written."""
  try:
    engines.get(config.body.engine).check_installed()
  except ImportError as error:
    raise cli.UsageError(str(error)) from None


def setting_warnings(args: argparse.Namespace, config: RunConfig,
                     n_devices: int, n_cores: int) -> list[str]:
  """One line for each flag that will not do what it may seem to: --threads
  for an engine that runs no threads, and more CPU devices than cores
  (each device a thread of its own: slower, and another split of the
  population is another program, so another course)."""
  lines = []
  if args.threads is not None and not engines.runs_on_host(config.body):
    lines.append(f'--threads {args.threads}: only the engine c runs '
                 f'threads; the engine {config.body.engine} ignores it')
  if jax.default_backend() == 'cpu' and n_devices > n_cores:
    lines.append(f'--devices {n_devices}: more CPU devices than the '
                 f'{n_cores} cores here, so their trials wait on each other '
                 '(slower); another device count is another program, and '
                 'the run takes another course')
  return lines


def check_actors(args: argparse.Namespace, config: RunConfig) -> None:
  """UsageError in one line if --actors cannot serve: another engine than
  c, or Ray missing (it names the extra)."""
  if args.actors is None:
    return
  from centipede import ray_trials
  try:
    ray_trials.check(config, args.actors, args.ray_address)
  except (ValueError, ImportError) as error:
    raise cli.UsageError(f'--actors {args.actors}: {error}') from None


def check_outputs(args: argparse.Namespace) -> None:
  """UsageError in one line if an output the flags ask for needs a library
  that is not installed (--tensorboard: tensorboardX)."""
  if args.tensorboard:
    try:
      tensorboard.require()
    except ImportError as error:
      raise cli.UsageError(str(error)) from None


def check_optimiser(config: RunConfig) -> None:
  """UsageError in one line if the run's optimiser (GASpec.strategy) cannot
  be built: evosax missing (it names the extra), an unknown algorithm or
  setting. Builds arrays, so call it once JAX has its devices."""
  if config.ga.strategy == strategies.PAPER:
    return
  try:
    strategies.make_algorithm(config.ga, evolution.n_genes(config))
  except ValueError as error:
    raise cli.UsageError(str(error)) from None


def _announce(config: RunConfig, start: rundir.Start, mesh,
              threads: int, actors: int | None = None) -> None:
  resuming = ''
  if start.checkpoint is not None:
    resuming = (f' (resuming at generation '
                f'{int(start.checkpoint["generation"])})')
  where = f'{mesh.size} {jax.default_backend()} device(s)'
  if jax.process_count() > 1:
    where += f' in {jax.process_count()} processes'
  if engines.runs_on_host(config.body):
    where = f'engine c on {threads} thread(s)'
  if actors:
    where = f'engine c on {actors} Ray actor(s)'
  optimiser = ('' if config.ga.strategy == strategies.PAPER
               else f'evosax {config.ga.strategy}, ')
  print(f'{PROG}: {config.body.n_segments} segments, {optimiser}population '
        f'{config.ga.population_size}, {config.ga.n_generations} generations '
        f'of {config.task.n_steps} steps, seed {config.seed}, {where} -> '
        f'{start.run_dir}{resuming}', file=sys.stderr)


def _device_count(args: argparse.Namespace) -> int | None:
  """The devices a single-process run must split over: --devices, else the
  count a resumed run recorded (None: free to choose)."""
  if args.devices is None and args.resume is not None:
    return rundir.checkpoint_devices(args.resume)
  return args.devices


def open_single(args: argparse.Namespace):
  """(config, start, mesh) of a single-process run; UsageError, before any
  compute, if the flags or the run directory cannot serve. Without a device
  count to keep, the run takes one device per core (on a CPU) and at most
  one per individual."""
  config = resolve_config(args)
  if args.resume is not None:  # what is wrong with the run, before devices
    open_run_dir(args, config, write=False)
  n_devices = _device_count(args)
  if engines.runs_on_host(config.body):
    if n_devices not in (None, 1):
      raise cli.UsageError(
          f'--devices {n_devices}: the engine c runs the whole population '
          'on one device, over threads (--threads)')
    n_devices = 1
  # Before JAX touches a device; on a GPU machine this has no effect.
  parallel.request_cpu_devices(
      n_devices or min(os.cpu_count() or 1, config.ga.population_size))
  try:
    mesh = parallel.population_mesh(
        n_devices or min(len(jax.devices()), config.ga.population_size))
  except ValueError as error:
    if args.devices is None:  # the count the resumed run recorded
      raise cli.UsageError(
          f'--resume {args.resume}: the run was split over {n_devices} '
          f'devices and must go on over as many, but JAX has '
          f'{len(jax.devices())} {jax.default_backend()} device(s) here'
      ) from None
    raise cli.UsageError(f'--devices {args.devices}: {error}') from None
  check_optimiser(config)
  check_engine(config)
  check_actors(args, config)
  check_outputs(args)
  for line in setting_warnings(args, config, mesh.size, os.cpu_count() or 1):
    print(f'{PROG}: warning: {line}', file=sys.stderr)
  return config, open_run_dir(args, config, mesh.size), mesh


def open_multi(args: argparse.Namespace):
  """(config, start, mesh) of this process of a multi-process run: joins it,
  then the writer opens the run directory and shares config and start with
  the others. UsageError (on every process) if it cannot serve."""
  if args.devices is not None and args.cluster.n_processes is not None:
    parallel.request_cpu_devices(args.devices // args.cluster.n_processes)
  try:
    distributed.join(args.cluster)
  except distributed.NoLauncher as error:
    raise cli.UsageError(f'--cluster: {error}') from None
  except Exception as error:  # unreachable coordinator, timeout, launcher
    raise cli.UsageError(
        f'cannot join the multi-process run '
        f'({args.cluster.coordinator or "from the cluster launcher"}): '
        f'{cli.first_line(error)}') from None
  mesh = parallel.population_mesh()
  refusal = config = start = None
  if distributed.is_writer():
    try:
      if args.devices is not None and args.devices != mesh.size:
        raise cli.UsageError(
            f'--devices {args.devices}: the processes have {mesh.size} '
            'devices, and a multi-process run uses all of them')
      config = resolve_config(args)
      if engines.runs_on_host(config.body):
        raise cli.UsageError(
            'the engine c runs in one process, over threads: a '
            "multi-process run needs 'mjx' or 'warp'")
      check_optimiser(config)
      check_engine(config)
      check_outputs(args)
      start = open_run_dir(args, config, mesh.size)
    except cli.UsageError as error:
      refusal = str(error)
  try:
    config, start = distributed.share_start(config, start, refusal)
  except distributed.WriterRefused as error:
    raise cli.UsageError(error if distributed.is_writer() else
                         f'process 0 refused the run: {error}') from None
  return config, start, mesh


def main(argv: list[str] | None = None) -> int:
  """The command; returns the exit status (2: bad usage, 130: interrupted,
  1: a multi-process run lost a process)."""
  try:
    args = parse_args(argv)
    if args.print_config:
      cli.print_whole(json.dumps(resolve_config(args).to_dict(), indent=2))
      return 0
    if args.cluster is None:
      config, start, mesh = open_single(args)
    else:
      config, start, mesh = open_multi(args)
  except cli.UsageError as error:
    return cli.usage_error(PROG, error)
  cli.use_compile_cache()
  threads = engine_c.check_threads(args.threads)
  if start.writes:
    _announce(config, start, mesh, threads, args.actors)
  on_generation = board = None
  if start.writes:
    if args.tensorboard:
      board = tensorboard.TensorBoardLog(start.run_dir)
    on_generation = progress.Progress(config.ga.n_generations)
  try:
    with evolution.StopRequest(PROG) as stop:
      summary = evolution.run(config, start, mesh, on_generation,
                              lambda: distributed.any_process(stop()),
                              threads=threads, record=board,
                              actors=args.actors or 0,
                              address=args.ray_address)
  except KeyboardInterrupt:
    summary = None
  except Exception as error:  # any failure, in a multi-process run
    if jax.process_count() == 1:
      raise
    _lost_process(start, error)
  progress.end_line()
  if board is not None:
    board.close()
  if summary is None:
    if start.writes:
      done = rundir.checkpoint_generation(start.run_dir) or 0
      print(f'{PROG}: interrupted with {done} of '
            f'{config.ga.n_generations} generations saved in '
            f'{start.run_dir}; continue with: python -m centipede.train '
            f'--resume {start.run_dir}', file=sys.stderr)
    return 130
  if start.writes:
    print(f'best fitness {summary["best_fitness"]:.2f} '
          f'(generation {summary["best_generation"]}); the head moved '
          f'{summary["moved_toward_light_m"]:.3f} m toward the light '
          f'({summary["start_distance_m"]:.2f} m away at the start, '
          f'{summary["final_distance_m"]:.3f} m at the end); wall time '
          f'{progress.duration(summary["wall_s"])}; files in '
          f'{start.run_dir}')
  return 0


def _lost_process(start: rundir.Start, error: Exception) -> NoReturn:
  """Reports that a multi-process run broke off, and ends this process at
  once with status 1 (JAX's orderly shutdown would wait for the lost
  process)."""
  reason = cli.first_line(error)
  saved = rundir.checkpoint_generation(start.run_dir) if start.writes else None
  where = (f'; {saved} generations are saved in {start.run_dir}'
           if saved is not None else '')
  print(f'{PROG}: {distributed.describe()}: the run broke off, most likely '
        f'because another process of it was lost ({reason}){where}; '
        f'continue with every process and --resume {start.run_dir}',
        file=sys.stderr, flush=True)
  sys.stdout.flush()
  os._exit(1)


if __name__ == '__main__':
  sys.exit(main())
