"""``python -m centipede.evaluate RUN_DIR``: what the evolved creature does.

    python -m centipede.evaluate runs/paper                  # the run's body
    python -m centipede.evaluate runs/paper --segments 50    # the transfer
    python -m centipede.evaluate runs/paper --genome other.npy --video gif

Replays the run's best genome (or ``--genome``) in the run's trial, on the
run's body or on one of ``--segments`` segments, and writes to ``--out``
(default RUN_DIR/eval, or RUN_DIR/eval-N<N> for another body):

    evaluation.json   fitness, distance moved toward the light, speeds, body
                      height, leg rotation and the gait metrics (gait.py)
    gait.png          the gait diagram (the paper's Fig. 1)
    fitness.png       best and mean fitness per generation, from log.csv
    trial.mp4         the trial rendered offscreen, the camera following

The replay is one trial compiled for a batch of one. It is bit-reproducible,
but it is a different compiled program from the training batch, and an 8 s
contact-rich trial amplifies float32 differences: expect its fitness to
differ from the training log's in the third or fourth digit.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import sys
from typing import Any

import mujoco
import numpy as np

from centipede import cli
from centipede import fitness as fitness_lib
from centipede import gait
from centipede import rollout
from centipede import rundir
from centipede.body import compile_body
from centipede.config import RunConfig
from centipede.controller import genome_size

VIDEO_FPS = 30.0


def add_replay_flags(parser: argparse.ArgumentParser) -> None:
  """RUN_DIR, --genome, --segments and --steps (shared with centipede.view)."""
  add = parser.add_argument
  add('run_dir', type=pathlib.Path, metavar='RUN_DIR',
      help='a run directory of python -m centipede.train')
  add('--genome', type=pathlib.Path, metavar='FILE',
      help='a .npy genome to replay instead of RUN_DIR/best_genome.npy')
  add('--segments', type=cli.at_least(1), metavar='N',
      help="replay on a body of N segments (default: the run's)")
  add('--steps', type=cli.at_least(1), metavar='T',
      help="control steps of the trial (default: the run's)")


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
  parser = cli.Parser(prog='python -m centipede.evaluate',
                      description='Replay a run\'s best genome and measure '
                                  'its gait; write metrics, pictures and a '
                                  'video.')
  add_replay_flags(parser)
  parser.add_argument('--out', type=pathlib.Path, metavar='DIR',
                      help='where to write (default RUN_DIR/eval, or '
                           'RUN_DIR/eval-N<N> with --segments)')
  parser.add_argument('--video', choices=('mp4', 'gif', 'none'),
                      default='mp4', help='video format (default mp4)')
  return parser.parse_args(argv)


@dataclasses.dataclass(frozen=True)
class Replay:
  """What to replay: the run's config adjusted to the flags, and the genome
  f32[G] read from genome_path; ``same_trial`` is whether body and trial are
  the run's own."""

  config: RunConfig
  genome: np.ndarray
  genome_path: pathlib.Path
  same_trial: bool


def load_replay(args: argparse.Namespace) -> Replay:
  """The run's config and genome for the flags; UsageError naming what is
  missing or wrong."""
  run_dir = args.run_dir
  try:
    config = rundir.read_config(run_dir)
  except FileNotFoundError:
    raise cli.UsageError(f'{run_dir}: no {rundir.CONFIG} there (not a run '
                         'directory)') from None
  except (ValueError, OSError) as error:
    raise cli.UsageError(f'{run_dir}: bad {rundir.CONFIG}: {error}') from None
  body, task = config.body, config.task
  if args.segments is not None:
    body = dataclasses.replace(body, n_segments=args.segments)
  if args.steps is not None:
    task = dataclasses.replace(task, n_steps=args.steps)
  genome_path = args.genome or run_dir / rundir.BEST_GENOME
  try:
    genome = np.load(genome_path, allow_pickle=False)
  except (OSError, ValueError) as error:
    raise cli.UsageError(
        f'{genome_path}: cannot read a genome: {error}') from None
  n_genes = genome_size(config.controller)
  if genome.shape != (n_genes,) or not np.issubdtype(genome.dtype,
                                                     np.floating):
    raise cli.UsageError(f'{genome_path}: a genome must be float[{n_genes}], '
                         f'got {genome.dtype}{list(genome.shape)}')
  if not np.all(np.isfinite(genome)):
    raise cli.UsageError(f'{genome_path}: the genome has non-finite genes')
  return Replay(dataclasses.replace(config, body=body, task=task),
                genome.astype(np.float32), genome_path,
                same_trial=(body == config.body and task == config.task))


def torso_heights(config: RunConfig, qpos: np.ndarray) -> np.ndarray:
  """f[T, N]: each torso centre's height above the floor, m, for the
  recorded qpos f[T, nq] (C MuJoCo kinematics)."""
  model = compile_body(config.body).model
  data = mujoco.MjData(model)
  torsos = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f'seg{i}')
            for i in range(config.body.n_segments)]
  heights = np.empty((qpos.shape[0], len(torsos)))
  for t, row in enumerate(qpos):
    data.qpos[:] = row
    mujoco.mj_kinematics(model, data)
    heights[t] = data.xpos[torsos, 2]
  return heights


def measure(config: RunConfig, fitness: float,
            trajectory: rollout.Trajectory) -> dict[str, Any]:
  """The figures of one replayed trial (numpy Trajectory, leading axis T)."""
  dt = config.body.control_dt
  duration = config.task.n_steps * dt
  moved = config.task.light_distance - float(trajectory.light_distance[-1])
  path = np.linalg.norm(np.diff(trajectory.head_position, axis=0), axis=1)
  heights = torso_heights(config, trajectory.qpos).mean(axis=1)
  turns = (trajectory.leg_angles[-1] - trajectory.leg_angles[0]) / (2 * np.pi)
  speeds = np.abs(np.diff(trajectory.leg_angles, axis=0)) / dt
  return {
      'n_segments': config.body.n_segments,
      'n_steps': config.task.n_steps,
      'duration_s': duration,
      'fitness': fitness,
      'unstable': bool(trajectory.unstable[-1]),
      'start_distance_m': config.task.light_distance,
      'final_distance_m': float(trajectory.light_distance[-1]),
      'moved_toward_light_m': moved,
      'mean_speed_toward_light_m_s': moved / duration,
      'mean_head_speed_m_s': float(path.sum() / duration),
      'body_height_m': {'mean': float(heights.mean()),
                        'std': float(heights.std())},
      'leg_turns': {'mean': float(turns.mean()),
                    'min': float(turns.min()), 'max': float(turns.max())},
      'leg_angular_speed_rad_s': float(speeds.mean()),
      'gait': gait.gait_metrics(trajectory.leg_contact,
                                trajectory.torso_contact, dt),
  }


def describe(figures: dict[str, Any]) -> str:
  """A few lines for people, from ``measure``'s figures."""
  g = figures['gait']
  side = lambda name: (  # noqa: E731
      f"{name} {g[name]['wave']['direction']}"
      + (f" (lag {g[name]['wave']['mean_lag']:+.2f}, consistency "
         f"{g[name]['wave']['consistency']:.2f})"
         if g[name]['wave']['mean_lag'] is not None else ''))
  pairs = [pair for pair in g['left_right'] if pair is not None]
  left_right = 'none measurable'
  if pairs:
    mean, consistency = gait.circular_mean(
        np.array([pair['phase'] for pair in pairs]))
    left_right = f'{mean:.2f} (consistency {consistency:.2f})'
  duty = np.mean(g['L']['duty_factor'] + g['R']['duty_factor'])
  periods = [p for p in g['L']['stride_period_s'] + g['R']['stride_period_s']
             if p is not None]
  stride = f'{np.mean(periods):.2f} s' if periods else 'none'
  return '\n'.join([
      f"{figures['n_segments']} segments, {figures['n_steps']} steps: fitness "
      f"{figures['fitness']:.2f}; the head moved "
      f"{figures['moved_toward_light_m']:.3f} m toward the light "
      f"({figures['mean_speed_toward_light_m_s']:.3f} m/s)"
      + (' [unstable]' if figures['unstable'] else ''),
      f'gait: duty factor {duty:.2f}, stride {stride}, wave {side("L")}, '
      f'{side("R")}; left-right phase {left_right}',
      f"torso on the floor {100 * g['torso_contact_fraction']:.0f} % of the "
      f"time; body height {1000 * figures['body_height_m']['mean']:.1f} ± "
      f"{1000 * figures['body_height_m']['std']:.1f} mm; legs turn "
      f"{figures['leg_turns']['mean']:.1f} times "
      f"({figures['leg_angular_speed_rad_s']:.1f} rad/s)",
  ])


def _default_out(args: argparse.Namespace, replay: Replay) -> pathlib.Path:
  if args.out is not None:
    return args.out
  suffix = ('' if args.segments is None
            else f'-N{replay.config.body.n_segments}')
  return args.run_dir / f'eval{suffix}'


def _check_extras(video: str) -> None:
  """UsageError before any compute if a picture's library is missing."""
  needs = {'matplotlib': 'the pictures'}
  if video != 'none':
    needs['imageio'] = 'the video (or pass --video none)'
  for module, what in needs.items():
    try:
      __import__(module)
    except ImportError:
      raise cli.UsageError(f"{what} need {module}: pip install "
                           "'centipede[viz]'") from None


def evaluate(args: argparse.Namespace, replay: Replay,
             out: pathlib.Path) -> dict[str, Any]:
  """Replays, measures and writes every file into ``out``; returns the
  figures written to evaluation.json."""
  from centipede import plots  # pylint: disable=g-import-not-at-top
  config = replay.config
  fitness, trajectory = fitness_lib.replay(replay.genome, config.body,
                                           config.task, config.controller)
  figures = measure(config, fitness, trajectory)
  figures['genome'] = str(replay.genome_path)
  summary_path = args.run_dir / rundir.SUMMARY
  if replay.same_trial and args.genome is None and summary_path.exists():
    figures['training_fitness'] = json.loads(
        summary_path.read_text())['best_fitness']
  rundir.write_json(out, 'evaluation.json', figures)
  title = (f"{config.body.n_segments} segments, fitness "
           f"{fitness:.1f}, {figures['moved_toward_light_m']:.2f} m")
  plots.gait_diagram(gait.fill_gaps(trajectory.leg_contact),
                     config.body.control_dt,
                     out / 'gait.png', f'gait diagram: {title}')
  log = rundir.read_log(args.run_dir)
  if log:
    plots.fitness_curve(log, out / 'fitness.png',
                        f'{args.run_dir.name}: fitness per generation')
  if args.video != 'none':
    from centipede import render  # pylint: disable=g-import-not-at-top
    every = max(1, round(1 / (config.body.control_dt * VIDEO_FPS)))
    compiled = compile_body(config.body)
    light = rollout.light_position(
        compiled, rollout.settled_start(compiled, config.task), config.task)
    frames = render.render_frames(config.body, trajectory.qpos, light, every)
    render.write_video(frames, out / f'trial.{args.video}',
                       1 / (every * config.body.control_dt))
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
  print(describe(figures))
  if 'training_fitness' in figures:
    print(f"(the training log scored this genome "
          f"{figures['training_fitness']:.2f}; see the module docstring for "
          'why a replay differs slightly)')
  print(f'files in {out}')
  return 0


if __name__ == '__main__':
  sys.exit(main())
