"""Describe a run's best motion in numbers: is it walking, or a stroke?

Replays the best genome of a run directory in MJX with the run's settings
and prints how far and how the creature moved: the head's path and height,
how often the torsos touch the floor, how many turns the legs make, and how
the legs' phases line up (all in phase, as in the paper's "butterfly"
stroke, or a wave along the body, as in real centipedes). A fuller gait
analysis lands with the evaluation issue (#4).

    python experiments/describe_motion.py experiments/paper_baseline
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib

import numpy as np

import centipede
from centipede import body as body_lib
from centipede import rundir
from centipede.fitness import replay


def circular_mean(angles: np.ndarray) -> tuple[float, float]:
  """(mean phase in turns in [0, 1), consistency R in [0, 1]) of angles in
  rad; R = 1 means the same angle every time."""
  vector = np.mean(np.exp(1j * angles))
  return float(np.angle(vector) / (2 * math.pi) % 1.0), float(np.abs(vector))


def describe(config: centipede.RunConfig, fitness: float,
             t: centipede.Trajectory) -> dict:
  """The figures of one replayed trial, as a JSON-ready dict."""
  dt = config.body.control_dt
  angles = t.leg_angles  # (T, N, 2)
  head = t.head_position
  seconds = len(head) * dt
  moved = head[-1] - head[0]
  turns = (angles[-1] - angles[0]) / (2 * math.pi)
  legs = angles.reshape(len(angles), -1)
  synchrony = np.mean(np.abs(np.mean(np.exp(1j * legs), axis=1)))
  left_right = circular_mean((angles[:, :, 0] - angles[:, :, 1]).ravel())
  neighbours = circular_mean((angles[:, :-1] - angles[:, 1:]).ravel())
  speeds = np.diff(angles, axis=0) / dt
  return {
      'fitness': fitness,
      'seconds': seconds,
      'moved_toward_light_m': float(config.task.light_distance
                                    - t.light_distance[-1]),
      'head_displacement_m': [round(float(v), 4) for v in moved],
      'mean_speed_m_per_s': float(np.linalg.norm(moved[:2]) / seconds),
      'head_height_m': {'standing': body_lib.standing_height(config.body),
                        'mean': float(head[:, 2].mean()),
                        'min': float(head[:, 2].min()),
                        'max': float(head[:, 2].max()),
                        'std': float(head[:, 2].std())},
      'any_torso_on_floor_fraction': float(t.torso_contact.any(axis=1).mean()),
      'torso_on_floor_fraction_mean': float(t.torso_contact.mean()),
      'leg_tip_on_floor_fraction_mean': float(t.leg_contact.mean()),
      'leg_turns': {'mean': float(turns.mean()), 'min': float(turns.min()),
                    'max': float(turns.max())},
      'leg_speed_rad_per_s_mean': float(np.abs(speeds).mean()),
      'all_legs_phase_synchrony_R': float(synchrony),
      'left_minus_right_phase': {'turns': left_right[0], 'R': left_right[1]},
      'front_minus_behind_phase': {'turns': neighbours[0], 'R': neighbours[1]},
  }


def timeline(config: centipede.RunConfig, t: centipede.Trajectory,
             every_s: float = 0.5) -> list[str]:
  """A few lines through the trial: time, head x and z, mean leg phase,
  torsos on the floor."""
  every = max(1, round(every_s / config.body.control_dt))
  lines = ['   t s   head x m  head z mm  mean leg phase (turns)  torsos down']
  for i in range(0, len(t.head_position), every):
    phase, _ = circular_mean(t.leg_angles[i].ravel())
    lines.append(f'{(i + 1) * config.body.control_dt:6.2f}  '
                 f'{t.head_position[i, 0]:9.3f}  '
                 f'{1000 * t.head_position[i, 2]:9.1f}  {phase:22.2f}  '
                 f'{int(t.torso_contact[i].sum()):>11d}')
  return lines


def main() -> None:
  parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
  parser.add_argument('run_dir', type=pathlib.Path)
  parser.add_argument('--json', type=pathlib.Path,
                      help='also write the figures to this file')
  args = parser.parse_args()
  config = rundir.read_config(args.run_dir)
  genome = np.load(args.run_dir / rundir.BEST_GENOME)
  fitness, trajectory = replay(genome, config.body, config.task,
                               config.controller)
  figures = describe(config, fitness, trajectory)
  print(json.dumps(figures, indent=2))
  print('\n'.join(timeline(config, trajectory)))
  if args.json:
    args.json.write_text(json.dumps(figures, indent=2) + '\n')


if __name__ == '__main__':
  main()
