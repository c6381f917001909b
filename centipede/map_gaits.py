"""Map a body's gaits: the most economical gait in each cell of a grid of
two gait descriptors (``centipede.gait_map``; the ``qd`` extra).

    python -m centipede.map_gaits maps/stepping --set body.legs=stepping \\
        --set controller.oscillator=per_leg --evaluations 50000
    python -m centipede.map_gaits maps/stepping         # resume it
    python -m centipede.map_gaits maps/stepping --evaluations 80000

The trials are the config's (--config, --set, as centipede.train takes
them), run in its engine (body.engine). A directory that holds a map
resumes it with its own config and settings; only --evaluations (not
below the evaluations done) and --threads may change then. A directory
that cannot serve is refused in one line (exit status 2) before any file
is written. Ctrl-C stops after the iteration in progress (exit status
130), a second Ctrl-C at once; either way the map resumes from its last
checkpoint.
"""

from __future__ import annotations

import argparse
import pathlib
import sys

from centipede import cli
from centipede.config import RunConfig

PROG = 'centipede.map_gaits'
# Flags that set a MapSpec field (flag -> field).
SPEC_FLAGS = {'descriptors': 'descriptors', 'bins': 'bins',
              'min_moved': 'min_moved_m', 'algorithm': 'algorithm',
              'emitters': 'emitters', 'batch_size': 'batch_size',
              'sigma0': 'sigma0', 'learning_rate': 'learning_rate',
              'evaluations': 'evaluations', 'seed': 'seed',
              'threads': 'threads', 'stable_replays': 'stable_replays',
              'nudge': 'nudge'}
RESUMABLE = ('evaluations', 'threads')


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
  from centipede import gait_map
  parser = cli.Parser(prog=f'python -m {PROG}',
                      description=__doc__.split('\n\n')[0])
  parser.add_argument('out', type=pathlib.Path,
                      help="the map's directory (new, or a map to resume)")
  cli.add_config_flags(parser)
  add = parser.add_argument
  add('--descriptors', nargs=2, metavar='NAME',
      help=f'the two descriptors, of {", ".join(gait_map.DESCRIPTORS)} '
           '(default: speed duty_factor)')
  add('--bins', nargs=2, type=cli.at_least(1), metavar='N',
      help='cells along each descriptor (default 20 20)')
  add('--ranges', nargs=4, type=float, metavar=('LOW1', 'HIGH1', 'LOW2',
                                                'HIGH2'),
      help='each descriptor\'s range (default 0 0.8 0 1)')
  add('--min-moved', type=float, metavar='M',
      help='metres a passing gait moves toward the light (default 0.15)')
  add('--algorithm', metavar='NAME',
      help=f'the search, one of {", ".join(gait_map.ALGORITHMS)} '
           '(default cma_me)')
  add('--emitters', type=cli.at_least(1), metavar='E',
      help='emitters (default 5)')
  add('--batch-size', type=cli.at_least(1), metavar='B',
      help='genomes per emitter per iteration (default 20)')
  add('--sigma0', type=float,
      help="the emitters' initial std, or MAP-Elites' mutation std "
           '(default 0.1)')
  add('--learning-rate', type=float, metavar='A',
      help="CMA-MAE's archive learning rate (default 0.01)")
  add('--evaluations', type=cli.at_least(1), metavar='N',
      help='the budget (default 50000); the map stops at the first '
           'iteration that reaches it')
  add('--seed', type=cli.at_least(0), help='the search seed (default 0)')
  add('--stable-replays', type=cli.at_least(0), metavar='R',
      help='replays of each genome that would enter the archive, each '
           'with its genes nudged; it enters only if all keep its cell and '
           'verdict (default 2; 0 admits every genome)')
  add('--nudge', type=float, metavar='X',
      help="the replays' relative change of each gene (default 1e-6)")
  add('--threads', type=cli.at_least(1), metavar='T',
      help="the engine c's threads (default 1); the trials are the same at "
           'any count')
  cli.add_ray_flags(parser)
  add('--tensorboard', action='store_true',
      help="also write each iteration's figures for TensorBoard, in "
           'DIR/tensorboard (the tensorboard extra)')
  add('--convert-pickle', action='store_true',
      help="rewrite the map's checkpoint.pkl (the layout before version 2) "
           'as checkpoint.npz, and exit; it unpickles the file, so only for '
           'a map you trust')
  return parser.parse_args(argv)


def resolve(args: argparse.Namespace):
  """(RunConfig, MapSpec) of the command line: a map's own, with its
  resumable fields changed, when args.out holds one (a config.json);
  UsageError naming the flag that is bad or may not change, MapError for
  a map's file that is missing or bad."""
  from centipede import gait_map
  given = {field: getattr(args, flag) for flag, field in SPEC_FLAGS.items()
           if getattr(args, flag) is not None}
  if args.ranges is not None:
    given['ranges'] = (tuple(args.ranges[:2]), tuple(args.ranges[2:]))
  if (args.out / gait_map.CONFIG).exists():
    fixed = sorted(set(given) - set(RESUMABLE))
    if fixed or args.config is not None or args.set:
      flags = {field: flag for flag, field in SPEC_FLAGS.items()}
      what = (f'--{flags.get(fixed[0], fixed[0]).replace("_", "-")}'
              if fixed else '--config or --set')
      raise cli.UsageError(f'{args.out} holds a map: {what} may not change '
                           f'on a resume (only {", ".join(RESUMABLE)})')
    config = gait_map.read_config(args.out)
    data = {**gait_map.read_spec(args.out).to_dict(), **given}
  else:
    config = cli.apply_config_flags(args, RunConfig())
    data = given
  try:
    return config, gait_map.MapSpec.from_dict(data)
  except ValueError as error:
    raise cli.UsageError(str(error)) from None


def announce(config: RunConfig, spec, directory: pathlib.Path,
             done: int, actors: int | None = None) -> None:
  """The map's line before its first iteration: what it searches, how
  far, where, from how many evaluations done (and the exact stop, where
  the budget is not a whole number of iterations)."""
  from centipede import engines
  end = spec.n_iterations * spec.per_iteration
  stop = (f'{end} evaluations' if end == spec.evaluations else
          f'{end} evaluations (--evaluations {spec.evaluations} is not a '
          f'whole number of iterations of {spec.per_iteration}: it stops at '
          'the first that reaches it)')
  where = engines.label(config.body)
  if actors:
    where += f' on {actors} Ray actor(s)'
  elif engines.runs_on_host(config.body):
    where += f' on {spec.threads} thread(s)'
  print(f'{PROG}: {spec.algorithm}, {spec.emitters} x {spec.batch_size} '
        f'genomes an iteration over {" x ".join(spec.descriptors)} '
        f'({spec.bins[0]} x {spec.bins[1]} cells), to {stop}, '
        f'{config.body.n_segments} segments, {where} -> {directory}'
        + (f' (resuming at {done} evaluations)' if done else ''),
        file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
  """The command; returns the exit status (2: bad usage or a map directory
  that cannot serve, 130: interrupted)."""
  from centipede import engines, evolution, gait_map, progress, rundir
  from centipede import tensorboard
  try:
    args = parse_args(argv)
    gait_map.require()
    if args.convert_pickle:
      search = gait_map.convert_pickle_checkpoint(args.out)
      print(f'{args.out}: {gait_map.CHECKPOINT} written ({search.iterations} '
            f'iterations, {search.evaluations} evaluations); '
            f'{gait_map.PICKLE_CHECKPOINT} removed')
      return 0
    config, spec = resolve(args)
    engines.get(config.body.engine).check_installed()
    if args.tensorboard:
      tensorboard.require()
    if args.actors:
      from centipede import ray_trials
      ray_trials.check(config, args.actors, args.ray_address)
    found, _ = gait_map.check_map(args.out, config, spec)
  except (cli.UsageError, gait_map.MapError, rundir.RunDirError,
          ImportError, ValueError) as error:
    return cli.usage_error(PROG, error)
  announce(config, spec, args.out, 0 if found is None else found.evaluations,
           args.actors)
  board = None

  def record(search, row, seconds):
    nonlocal board
    if board is None:
      board = tensorboard.TensorBoardLog(args.out)
    board.iteration(search, row, seconds)

  search = None
  try:
    with evolution.StopRequest(PROG, 'iteration') as stop:
      search = gait_map.run(config, spec, args.out,
                            gait_map.progress_bar(config, spec), stop,
                            record if args.tensorboard else None,
                            actors=args.actors or 0,
                            address=args.ray_address)
  except (gait_map.MapError, rundir.RunDirError, ImportError) as error:
    progress.end_line()  # another process took the map in between
    return cli.usage_error(PROG, error)
  except KeyboardInterrupt:
    pass
  progress.end_line()
  if board is not None:
    board.close()
  end = spec.n_iterations * spec.per_iteration
  if search is None or search.evaluations < end:
    done = gait_map.saved_evaluations(args.out) or 0
    print(f'{PROG}: interrupted with {done} of {end} evaluations saved in '
          f'{args.out}; continue with: python -m {PROG} {args.out}',
          file=sys.stderr)
    return 130
  figures = gait_map.archive_figures(search.archive)
  print(f'{args.out}: {figures["passing_cells"]} cells hold a passing gait '
        f'({figures["coverage"]:.1%} coverage, QD score '
        f'{figures["qd_score"]:.2f}; {figures["cells"]} cells held) after '
        f'{search.evaluations} evaluations')
  return 0


if __name__ == '__main__':
  sys.exit(main())
