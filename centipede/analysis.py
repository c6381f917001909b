"""What a replayed trial shows: distance, speed, body height, leg rotation
and the gait, as figures and as a few lines for people.

``measure`` turns one trial's record (a ``Trajectory`` of NumPy arrays with
leading axis T) into a JSON-ready dict: fitness, distance moved toward the
light, mean speeds (also in body lengths per second), torso height (mean and
std), leg turns and angular speed, the hips' positive work and the cost of
transport, and the gait metrics of ``centipede.gait``. ``describe`` writes
it up; ``walking_row`` picks the figures that say whether it walks.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from centipede import gait
from centipede.body import CompiledBody, compile_body
from centipede.config import RunConfig
from centipede.trial import Trajectory


def torso_heights(compiled: CompiledBody, qpos: np.ndarray) -> np.ndarray:
  """f[T, N]: each torso centre's height above the floor, m, for the
  recorded qpos f[T, nq] (C MuJoCo kinematics)."""
  model = compiled.model
  data = mujoco.MjData(model)
  heights = np.empty((qpos.shape[0], compiled.torso_bodies.size))
  for t, row in enumerate(qpos):
    data.qpos[:] = row
    mujoco.mj_kinematics(model, data)
    heights[t] = data.xpos[compiled.torso_bodies, 2]
  return heights


def measure(config: RunConfig, fitness: float,
            trajectory: Trajectory) -> dict[str, Any]:
  """The figures of one replayed trial (NumPy Trajectory, leading axis T),
  as a JSON-ready dict (see the module docstring)."""
  dt = config.body.control_dt
  duration = config.task.n_steps * dt
  moved = config.task.light_distance - float(trajectory.light_distance[-1])
  path = np.linalg.norm(np.diff(trajectory.head_position, axis=0), axis=1)
  compiled = compile_body(config.body, config.task)
  heights = torso_heights(compiled, trajectory.qpos).mean(axis=1)
  body_length = config.body.n_segments * config.body.segment_spacing
  work = float(np.nansum(trajectory.hip_work))
  transport = work / (compiled.weight * moved) if moved > 0 else None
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
      'body_length_m': body_length,
      'body_lengths_per_s': moved / duration / body_length,
      'hip_work_J': work,
      'cost_of_transport': transport,
      'mean_head_speed_m_s': float(path.sum() / duration),
      'body_height_m': {'mean': float(heights.mean()),
                        'std': float(heights.std())},
      'leg_turns': {'mean': float(turns.mean()),
                    'min': float(turns.min()), 'max': float(turns.max())},
      'leg_angular_speed_rad_s': float(speeds.mean()),
      'gait': gait.gait_metrics(trajectory.leg_contact,
                                trajectory.torso_contact, dt),
  }


def stride_period(gait_figures: dict[str, Any]) -> float | None:
  """The mean stride period over every leg that made a stride, s (None if
  none did), from ``gait.gait_metrics``' figures."""
  periods = [p for side in ('L', 'R')
             for p in gait_figures[side]['stride_period_s'] if p is not None]
  return float(np.mean(periods)) if periods else None


def walking_row(figures: dict[str, Any]) -> dict[str, Any]:
  """The figures that say whether a trial walks, from ``measure``'s: moved_m,
  body_lengths_per_s, body_lengths_per_stride (distance per stride cycle in
  body lengths; None without strides), duty_factor (mean over legs),
  wave_L / wave_R (retrograde, direct or none) and their consistency,
  antiphase_fraction, torso_floor_fraction, hip_work_J,
  cost_of_transport."""
  g = figures['gait']
  period = stride_period(g)
  return {
      'moved_m': figures['moved_toward_light_m'],
      'body_lengths_per_s': figures['body_lengths_per_s'],
      'body_lengths_per_stride': (None if period is None
                                  else figures['body_lengths_per_s'] * period),
      'duty_factor': g['mean_duty_factor'],
      'wave_L': g['L']['wave']['direction'],
      'wave_R': g['R']['wave']['direction'],
      'wave_consistency_L': g['L']['wave']['consistency'],
      'wave_consistency_R': g['R']['wave']['consistency'],
      'antiphase_fraction': g['antiphase_fraction'],
      'torso_floor_fraction': g['torso_contact_fraction'],
      'hip_work_J': figures['hip_work_J'],
      'cost_of_transport': figures['cost_of_transport'],
  }


def describe(figures: dict[str, Any]) -> str:
  """A few lines for people, from ``measure``'s figures."""
  g = figures['gait']

  def side(name: str) -> str:
    wave = g[name]['wave']
    if wave['mean_lag'] is None:
      return f"{name} {wave['direction']}"
    return (f"{name} {wave['direction']} (lag {wave['mean_lag']:+.2f}, "
            f"consistency {wave['consistency']:.2f})")

  pairs = [pair for pair in g['left_right'] if pair is not None]
  left_right = 'none measurable'
  if pairs:
    mean, consistency = gait.circular_mean(
        np.array([pair['phase'] for pair in pairs]))
    left_right = f'{mean:.2f} (consistency {consistency:.2f})'
  duty = g['mean_duty_factor']
  transport = figures['cost_of_transport']
  transport = 'none' if transport is None else f'{transport:.2f}'
  period = stride_period(g)
  stride = 'none' if period is None else f'{period:.2f} s'
  return '\n'.join([
      f"{figures['n_segments']} segments, {figures['n_steps']} steps: fitness "
      f"{figures['fitness']:.2f}; the head moved "
      f"{figures['moved_toward_light_m']:.3f} m toward the light "
      f"({figures['mean_speed_toward_light_m_s']:.3f} m/s)"
      + (' [unstable]' if figures['unstable'] else ''),
      f'gait: duty factor {duty:.2f}, stride {stride}, wave {side("L")}, '
      f'{side("R")}; left-right phase {left_right}, '
      f"{100 * g['antiphase_fraction']:.0f} % of pairs in antiphase",
      f"torso on the floor {100 * g['torso_contact_fraction']:.0f} % of the "
      f"time; body height {1000 * figures['body_height_m']['mean']:.1f} ± "
      f"{1000 * figures['body_height_m']['std']:.1f} mm; legs turn "
      f"{figures['leg_turns']['mean']:.1f} times "
      f"({figures['leg_angular_speed_rad_s']:.1f} rad/s); hip work "
      f"{figures['hip_work_J']:.1f} J, cost of transport {transport}",
  ])
