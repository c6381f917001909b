"""``python -m centipede.evaluate RUN_DIR``: what the evolved creature does.

    python -m centipede.evaluate runs/paper                  # the run's body
    python -m centipede.evaluate runs/paper --segments 50    # the transfer
    python -m centipede.evaluate runs/paper --genome other.npy --video gif
    python -m centipede.evaluate runs/paper --set body.friction=0.5

Replays the run's best genome (or ``--genome``) in the run's trial, or in
another: ``--segments`` and ``--steps``, a ``--config`` file and ``--set``
may change the body and the task (not the controller, GA or seed), and
writes to ``--out`` (default RUN_DIR/eval; RUN_DIR/eval-N50 for 50
segments, eval-T1000 for 1000 steps, with -custom added for any other
change):

    evaluation.json   fitness, distance moved toward the light, speeds, body
                      height, leg rotation and the gait metrics (gait.py)
    gait.png          the gait diagram (the paper's Fig. 1): stance dark,
                      sliding contact pale
    fitness.png       best and mean fitness per generation, from log.csv
    trial.mp4         the trial rendered offscreen, the camera following

The replay runs in the run's engine (``body.engine``; ``--set`` may choose
another). In MJX it is one trial compiled for a batch of one: it is
bit-reproducible, but a different compiled program from the training batch,
and an 8 s contact-rich trial amplifies float32 differences, so expect its
fitness to differ from the training log's in the third or fourth digit. In
the engine c it is the training's trial bit for bit.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import sys
import zipfile
from typing import Any

import numpy as np

from centipede import analysis
from centipede import cli
from centipede import extras
from centipede import gait
from centipede import provenance
from centipede import rundir
from centipede.config import RunConfig
from centipede.controller import genome_size
from centipede.replay import replay_trial


# What evaluate's config flags may change: the trial, not what made the genome.
TRIAL_SECTIONS = ('body', 'task')


def add_replay_flags(parser: argparse.ArgumentParser) -> None:
  """RUN_DIR, --genome, --segments, --steps, --config and --set (shared with
  centipede.view)."""
  add = parser.add_argument
  add('run_dir', type=pathlib.Path, metavar='RUN_DIR',
      help='a run directory of python -m centipede.train')
  add('--genome', type=pathlib.Path, metavar='FILE',
      help='a .npy genome to replay instead of RUN_DIR/best_genome.npy')
  add('--segments', type=cli.at_least(1), metavar='N',
      help="replay on a body of N segments (default: the run's)")
  add('--steps', type=cli.at_least(1), metavar='T',
      help="control steps of the trial (default: the run's)")
  cli.add_config_flags(parser)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
  parser = cli.Parser(prog='python -m centipede.evaluate',
                      description='Replay a run\'s best genome and measure '
                                  'its gait; write metrics, pictures and a '
                                  'video.')
  add_replay_flags(parser)
  parser.add_argument('--out', type=pathlib.Path, metavar='DIR',
                      help='where to write (default RUN_DIR/eval, or '
                           'eval-N<N>, eval-T<T>, eval-custom for another '
                           'trial)')
  parser.add_argument('--video', choices=('mp4', 'gif', 'none'),
                      default='mp4', help='video format (default mp4)')
  return parser.parse_args(argv)


@dataclasses.dataclass(frozen=True)
class Replay:
  """What to replay: the run's config adjusted to the flags, and the genome
  f32[G] read from genome_path; ``run_config`` is the run's own."""

  config: RunConfig
  genome: np.ndarray
  genome_path: pathlib.Path
  run_config: RunConfig

  @property
  def same_trial(self) -> bool:
    """Whether body and task are the run's own."""
    return self.config == self.run_config


def replay_config(args: argparse.Namespace, run_config: RunConfig) -> RunConfig:
  """The run's config with the flags' changes to its body and task;
  UsageError naming any change elsewhere."""
  config = cli.apply_config_flags(args, run_config, {
      'segments': ('body.n_segments', args.segments),
      'steps': ('task.n_steps', args.steps)})
  elsewhere = run_config.differences(config, [
      path for path in run_config.differing_paths(config)
      if path.partition('.')[0] not in TRIAL_SECTIONS])
  if elsewhere:
    raise cli.UsageError(
        f'only the trial ({", ".join(s + ".*" for s in TRIAL_SECTIONS)}) '
        f'can change in a replay: {"; ".join(elsewhere)}')
  return config


def load_replay(args: argparse.Namespace) -> Replay:
  """The run's config and genome for the flags; UsageError naming what is
  missing or wrong."""
  run_dir = args.run_dir
  try:
    run_config = rundir.read_config(run_dir)
  except rundir.RunDirError as error:
    raise cli.UsageError(f'{run_dir}: {error}') from None
  config = replay_config(args, run_config)
  genome_path = args.genome or run_dir / rundir.BEST_GENOME
  where = f'--genome {genome_path}' if args.genome else str(genome_path)
  n_genes = genome_size(run_config.controller,
                        run_config.body.leg_hinges)
  expected = (f'a genome is a NumPy .npy file of float[{n_genes}], as train '
              f'writes to {rundir.BEST_GENOME}')
  try:
    genome = np.load(genome_path, allow_pickle=False)
  except OSError as error:
    raise cli.UsageError(
        f'{where}: cannot read it: {error.strerror or error}') from None
  except (ValueError, EOFError, zipfile.BadZipFile):  # text, pickle, empty
    raise cli.UsageError(f'{where}: not a genome ({expected})') from None
  if isinstance(genome, np.lib.npyio.NpzFile):
    genome.close()
    raise cli.UsageError(
        f'{where}: not a genome, got a .npz archive ({expected})')
  if genome.shape != (n_genes,) or not np.issubdtype(genome.dtype,
                                                     np.floating):
    raise cli.UsageError(f'{where}: not a genome, got '
                         f'{genome.dtype}{list(genome.shape)} ({expected})')
  if not np.all(np.isfinite(genome)):
    raise cli.UsageError(f'{where}: the genome has non-finite genes')
  return Replay(config, genome.astype(np.float32), genome_path, run_config)


# Changes that name the default output directory: eval-N50, eval-T1000.
_NAMED_CHANGES = {'body.n_segments': 'N', 'task.n_steps': 'T'}


def _default_out(args: argparse.Namespace, replay: Replay) -> pathlib.Path:
  """RUN_DIR/eval, with -N<segments> and -T<steps> where those differ from
  the run's and -custom where anything else does."""
  if args.out is not None:
    return args.out
  suffix, rest = '', replay.run_config
  for path, letter in _NAMED_CHANGES.items():
    value = replay.config.get(path)
    if value != rest.get(path):
      suffix += f'-{letter}{value}'
      rest = rest.replace(path, value)
  if rest != replay.config:
    suffix += '-custom'
  return args.run_dir / f'eval{suffix}'


def _check_extras(video: str) -> None:
  """UsageError before any compute if a picture's library is missing."""
  needs = {'matplotlib': 'drawing the pictures'}
  if video != 'none':
    needs['imageio'] = 'writing the video (or --video none)'
  for module, what in needs.items():
    try:
      extras.require(module, what)
    except ImportError as error:
      raise cli.UsageError(str(error)) from None


def evaluate(args: argparse.Namespace, replay: Replay,
             out: pathlib.Path) -> dict[str, Any]:
  """Replays, measures and writes every file into ``out``; returns the
  figures written to evaluation.json."""
  from centipede import plots
  config = replay.config
  fitness, trajectory = replay_trial(replay.genome, config)
  figures = analysis.measure(config, fitness, trajectory)
  figures['genome'] = str(replay.genome_path)
  figures['trial'] = {section: config.to_dict()[section]
                      for section in TRIAL_SECTIONS}
  summary_path = args.run_dir / rundir.SUMMARY
  if replay.same_trial and args.genome is None and summary_path.exists():
    figures['training_fitness'] = json.loads(
        summary_path.read_text())['best_fitness']
  rundir.write_json(out, 'evaluation.json', figures)
  title = (f"{config.body.n_segments} segments, fitness "
           f"{fitness:.1f}, {figures['moved_toward_light_m']:.2f} m")
  plots.gait_diagram(gait.fill_gaps(trajectory.leg_contact),
                     config.body.control_dt, out / 'gait.png',
                     f'gait diagram: {title}',
                     stance=analysis.stance(config, trajectory))
  log = rundir.read_log(args.run_dir)
  if log:
    plots.fitness_curve(log, out / 'fitness.png',
                        f'{args.run_dir.name}: fitness per generation')
  if args.video != 'none':
    from centipede import render
    render.write_trial_video(config, trajectory.qpos,
                             out / f'trial.{args.video}')
  return figures


def main(argv: list[str] | None = None) -> int:
  try:
    args = parse_args(argv)
    replay = load_replay(args)
    _check_extras(args.video)
    out = _default_out(args, replay)
    try:
      out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
      raise cli.UsageError(f'--out {out}: cannot write there: '
                           f'{error.strerror or error}') from None
  except (cli.UsageError, ValueError) as error:
    return cli.usage_error('centipede.evaluate', error)
  cli.use_compile_cache()
  figures = evaluate(args, replay, out)
  print(analysis.describe(figures))
  if 'training_fitness' in figures:
    print(f"(the training log scored this genome "
          f"{figures['training_fitness']:.2f}; see the module docstring for "
          'why a replay differs slightly)')
  for entry in provenance.read(args.run_dir):
    print(f'run {provenance.describe(entry)}')
  print(f'files in {out}')
  return 0


if __name__ == '__main__':
  sys.exit(main())
