"""Map a body's gaits: the most economical gait in each cell of a grid of
two gait descriptors (``centipede.gait_map``; the ``qd`` extra).

    python -m centipede.map_gaits maps/stepping --set body.legs=stepping \\
        --set controller.oscillator=per_leg --evaluations 50000
    python -m centipede.map_gaits maps/stepping         # resume it
    python -m centipede.map_gaits maps/stepping --evaluations 80000

The trials are the config's (--config, --set, as centipede.train takes
them), run in the engine c. A directory that holds a map resumes it with
its own config and settings; only --evaluations and --threads may change
then. Ctrl-C stops after the iteration in progress.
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
              'min_moved': 'min_moved_m', 'emitters': 'emitters',
              'batch_size': 'batch_size', 'sigma0': 'sigma0',
              'evaluations': 'evaluations', 'seed': 'seed',
              'threads': 'threads'}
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
  add('--emitters', type=cli.at_least(1), metavar='E',
      help='CMA-ME emitters (default 5)')
  add('--batch-size', type=cli.at_least(1), metavar='B',
      help='genomes per emitter per iteration (default 20)')
  add('--sigma0', type=float, help="the emitters' initial std (default 0.1)")
  add('--evaluations', type=cli.at_least(1), metavar='N',
      help='the budget (default 50000)')
  add('--seed', type=cli.at_least(0), help='the search seed (default 0)')
  add('--threads', type=cli.at_least(1), metavar='T',
      help="the engine c's threads (default 1)")
  return parser.parse_args(argv)


def resolve(args: argparse.Namespace):
  """(RunConfig, MapSpec) of the command line: a map's own, with its
  resumable fields changed, when args.out holds one; UsageError naming
  the flag that is bad or may not change."""
  from centipede import gait_map, rundir
  given = {field: getattr(args, flag) for flag, field in SPEC_FLAGS.items()
           if getattr(args, flag) is not None}
  if args.ranges is not None:
    given['ranges'] = (tuple(args.ranges[:2]), tuple(args.ranges[2:]))
  if (args.out / gait_map.SPEC).exists():
    fixed = sorted(set(given) - set(RESUMABLE))
    if fixed or args.config is not None or args.set:
      what = (f'--{fixed[0].replace("_", "-")}' if fixed
              else '--config or --set')
      raise cli.UsageError(f'{args.out} holds a map: {what} may not change '
                           f'on a resume (only {", ".join(RESUMABLE)})')
    config = rundir.read_config(args.out)
    data = {**gait_map.read_spec(args.out).to_dict(), **given}
  else:
    config = cli.apply_config_flags(args, RunConfig())
    data = given
  try:
    return config, gait_map.MapSpec.from_dict(data)
  except ValueError as error:
    raise cli.UsageError(str(error)) from None


def main(argv: list[str] | None = None) -> int:
  from centipede import evolution, gait_map, progress, rundir
  try:
    args = parse_args(argv)
    config, spec = resolve(args)
    with evolution.StopRequest(PROG) as stop:
      search = gait_map.run(
          config, spec, args.out,
          lambda s: progress.message(gait_map.describe(s.log[-1],
                                                       spec.evaluations)),
          stop)
  except (cli.UsageError, gait_map.MapError, rundir.RunDirError,
          ImportError) as error:
    return cli.usage_error(PROG, error)
  if search.evaluations < spec.evaluations:
    print(f'{PROG}: stopped; run it again to continue', file=sys.stderr)
    return 130
  print(f'{args.out}: {len(search.archive)} cells after '
        f'{search.evaluations} evaluations')
  return 0


if __name__ == '__main__':
  sys.exit(main())
