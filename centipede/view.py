"""``python -m centipede.view RUN_DIR``: watch the best genome in MuJoCo's
interactive viewer (needs a screen).

    python -m centipede.view runs/paper
    python -m centipede.view runs/paper --segments 50
    python -m centipede.view runs/paper --loops 1    # play once, then close

The trial is replayed once in the run's engine, exactly as
``centipede.evaluate`` does, and its recorded motion is then played in a
loop at real time until the window is closed, the camera following the
creature as in the video. On a machine without a screen, use
``python -m centipede.evaluate RUN_DIR`` for a video instead.
"""

from __future__ import annotations

import argparse
import sys
import time

from centipede import cli
from centipede import evaluate
from centipede.replay import replay_trial
from centipede.screen import has_screen


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
  parser = cli.Parser(
      prog='python -m centipede.view',
      description='Play a run\'s best genome in MuJoCo\'s viewer.')
  evaluate.add_replay_flags(parser)
  parser.add_argument('--loops', type=cli.at_least(1), metavar='K',
                      help='close after playing the trial K times (default: '
                           'play until the window is closed)')
  return parser.parse_args(argv)


def play(replay: evaluate.Replay, loops: int | None = None) -> None:
  """Replays the trial in MJX, then plays its motion in the viewer, the
  camera following the creature as in the video (the mouse still turns and
  zooms it), until the window is closed or after ``loops`` plays."""
  import mujoco
  import mujoco.viewer
  from centipede import render
  config = replay.config
  fitness, trajectory = replay_trial(replay.genome, config)
  print(f'fitness {fitness:.2f}; close the window to quit', file=sys.stderr)
  compiled, light = render.scene(config)
  model = compiled.model
  data = mujoco.MjData(model)
  dt = config.body.control_dt
  with mujoco.viewer.launch_passive(model, data, show_left_ui=False,
                                    show_right_ui=False) as viewer:
    with viewer.lock():
      render.follow_camera(compiled, viewer.cam)
      render.add_light_marker(viewer.user_scn, light)
    played = 0
    while viewer.is_running() and (loops is None or played < loops):
      for row in trajectory.qpos:
        if not viewer.is_running():
          break
        start = time.perf_counter()
        with viewer.lock():
          data.qpos[:] = row
          mujoco.mj_forward(model, data)
          render.aim(viewer.cam, compiled, data, light)
        viewer.sync()
        time.sleep(max(0.0, dt - (time.perf_counter() - start)))
      played += 1


def main(argv: list[str] | None = None) -> int:
  try:
    args = parse_args(argv)
    replay = evaluate.load_replay(args)  # a bad run is named first
    if not has_screen():
      raise cli.UsageError(
          'no screen here (DISPLAY is not set); for a video run: '
          f'python -m centipede.evaluate {args.run_dir}')
  except (cli.UsageError, ValueError) as error:
    return cli.usage_error('centipede.view', error)
  cli.use_compile_cache()
  try:
    play(replay, args.loops)
  except RuntimeError as error:  # the viewer could not open a window
    print(f'centipede.view: error: the viewer failed: {error}',
          file=sys.stderr)
    return 1
  return 0


if __name__ == '__main__':
  sys.exit(main())
