"""What a replayed trial shows: distance, speed, body height, leg rotation
and the gait, as figures and as a few lines for people.

``measure`` turns one trial's record (a ``Trajectory`` of NumPy arrays with
leading axis T) into a JSON-ready dict: fitness, distance moved toward the
light, mean speeds (also in body lengths per second), how fast a touching
foot slides (the median over every foot's contact steps, m/s) and which way
(the share of its slides that go forward, dragged), torso height
(mean and std), leg turns and angular speed, the hips' positive work and the
cost of transport, the gait metrics of ``centipede.gait`` and how the legs
step at that speed (``stepping``: stride frequency and length, stance and
swing times, the wave's lag and speed). ``describe`` writes it up;
``walking_row`` picks the figures that say whether it walks.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import mujoco
import numpy as np

from centipede import gait
from centipede.body import CompiledBody, compile_body
from centipede.config import RunConfig
from centipede.trial import Trajectory


# The version of these measures, recorded in what they write: an
# evaluation written by another version is recomputed, never reused.
# Figures added without changing the others keep the version.
ANALYSIS_VERSION = 3


class Kinematics(NamedTuple):
  """Where the parts of a recorded trial were (C MuJoCo kinematics of its
  qpos): torso_heights f[T, N], each torso centre's height, m;
  foot_centres f[T, N, 2, 3], each foot sphere's centre (the leg tip), m;
  foot_rotations f[T, N, 2, 3, 3], the orientation of its frame."""

  torso_heights: np.ndarray
  foot_centres: np.ndarray
  foot_rotations: np.ndarray


def kinematics(compiled: CompiledBody, qpos: np.ndarray) -> Kinematics:
  """``Kinematics`` of the recorded qpos f[T, nq]."""
  model = compiled.model
  data = mujoco.MjData(model)
  tips = compiled.tip_sites
  steps = qpos.shape[0]
  heights = np.empty((steps, compiled.torso_bodies.size))
  centres = np.empty((steps, *tips.shape, 3))
  rotations = np.empty((steps, *tips.shape, 3, 3))
  for t, row in enumerate(qpos):
    data.qpos[:] = row
    mujoco.mj_kinematics(model, data)
    heights[t] = data.xpos[compiled.torso_bodies, 2]
    centres[t] = data.site_xpos[tips]
    rotations[t] = data.site_xmat[tips].reshape(*tips.shape, 3, 3)
  return Kinematics(heights, centres, rotations)


def slip_threshold(trajectory: Trajectory, dt: float) -> float:
  """The speed below which a touching foot stands, m/s:
  gait.STANCE_SLIP_FRACTION of the head's mean horizontal speed over the
  trial, at least gait.STANCE_SLIP_FLOOR_M_S."""
  steps = np.diff(np.asarray(trajectory.head_position, float)[:, :2], axis=0)
  speed = float(np.linalg.norm(steps, axis=1).mean() / dt) if len(steps) \
      else 0.0
  return max(gait.STANCE_SLIP_FRACTION * speed, gait.STANCE_SLIP_FLOOR_M_S)


def stance(config: RunConfig, trajectory: Trajectory) -> np.ndarray:
  """bool[T, N, 2]: the steps in which each foot of the recorded trial
  stands (``gait.stance_steps`` with its contact points' slip), the stance
  that ``measure``'s gait figures read."""
  dt = config.body.control_dt
  parts = kinematics(compile_body(config.body, config.task),
                     np.asarray(trajectory.qpos, float))
  return gait.stance_steps(np.asarray(trajectory.leg_contact, bool),
                           slip=contact_slip(config, parts),
                           slip_threshold=slip_threshold(trajectory, dt))


def contact_slip(config: RunConfig, parts: Kinematics) -> np.ndarray:
  """f[T, N, 2]: how fast each foot's contact point moves, m/s
  (``gait.contact_point_slip`` of the trial's kinematics)."""
  return gait.contact_point_slip(parts.foot_centres, parts.foot_rotations,
                                 config.body.leg_radius,
                                 config.body.control_dt)


def contact_velocity(config: RunConfig, parts: Kinematics) -> np.ndarray:
  """f[T, N, 2, 2]: the horizontal velocity of each foot's contact point,
  m/s (``gait.contact_point_velocity`` of the trial's kinematics)."""
  return gait.contact_point_velocity(parts.foot_centres, parts.foot_rotations,
                                     config.body.leg_radius,
                                     config.body.control_dt)


def travel_direction(head_position: np.ndarray) -> np.ndarray | None:
  """f[2]: the unit vector of the head's net horizontal travel (head
  positions f[T, 3]); None if the head has not moved."""
  head = np.asarray(head_position, float)[:, :2]
  travel = head[-1] - head[0]
  if not np.linalg.norm(travel) > 0:
    return None
  return travel / np.linalg.norm(travel)


def moving_forward(head_position: np.ndarray, velocity: np.ndarray
                   ) -> np.ndarray | None:
  """bool[T, N, 2]: the steps in which each foot's contact point (velocity
  f[T, N, 2, 2], ``contact_velocity``) moves forward, along the head's net
  horizontal travel (head_position f[T, 3]); None if the head has not
  moved."""
  direction = travel_direction(head_position)
  return None if direction is None else velocity @ direction > 0


def forward_slide_fraction(head_position: np.ndarray, velocity: np.ndarray,
                           sliding: np.ndarray) -> float | None:
  """The share of a trial's sliding contact steps (sliding bool[T, N, 2],
  ``gait.sliding_steps``) in which the contact point moves forward
  (``moving_forward``): a foot dragged along by a body that outruns it,
  whose friction brakes the body, rather than one slipping backward as it
  pushes. None if no foot slides or the head has not moved."""
  forward = moving_forward(head_position, velocity)
  if forward is None or not sliding.any():
    return None
  return float((forward & sliding).sum() / sliding.sum())


def forward_swing_contact_fraction(head_position: np.ndarray,
                                   foot_centres: np.ndarray,
                                   contact: np.ndarray) -> float | None:
  """The share of the steps in which a foot swings forward that it spends
  on the floor: a foot swings forward in a step when its centre (foot
  centres f[T, N, 2, 3]) moves along the head's net horizontal travel (head
  f[T, 3]) farther than the head does; it is on the floor when its contact
  (bool[T, N, 2]) at the step's end says so. Near 0 for feet carried
  forward in the air, near 1 for feet pushed or dragged forward along the
  floor. None if the head has not moved or no foot swings forward."""
  direction = travel_direction(head_position)
  if direction is None:
    return None
  foot_step = np.diff(np.asarray(foot_centres, float)[..., :2],
                      axis=0) @ direction
  head_step = np.diff(np.asarray(head_position, float)[:, :2],
                      axis=0) @ direction
  forward = foot_step > head_step[:, None, None]
  if not forward.any():
    return None
  touching = np.asarray(contact, bool)[1:]
  return float((forward & touching).sum() / forward.sum())


def while_travelling(config: RunConfig, trajectory: Trajectory,
                     share: float) -> tuple[RunConfig, Trajectory]:
  """The part of a recorded trial (NumPy Trajectory, leading axis T) in
  which the head travels: up to (not including) the first step by which it
  has come share (0 < share <= 1) of the way to its closest approach to the
  light, with config's task.n_steps set to that length, so that
  ``measure`` reads the gait of a creature on its way and not one that
  stands once it is near the light. The whole trial if the head never
  comes closer than it started, or has come that far within the first
  step (a slide's speed needs two steps)."""
  if not 0 < share <= 1:
    raise ValueError(f'share must be in (0, 1], got {share!r}')
  distance = np.asarray(trajectory.light_distance, float)
  progress = config.task.light_distance - np.minimum.accumulate(distance)
  if progress[-1] <= 0:
    return config, trajectory
  steps = int(np.argmax(progress >= share * progress[-1]))
  if steps < 2:
    return config, trajectory
  return (config.replace('task.n_steps', steps),
          Trajectory(*(np.asarray(field)[:steps] for field in trajectory)))


def measure(config: RunConfig, fitness: float,
            trajectory: Trajectory) -> dict[str, Any]:
  """The figures of one replayed trial (NumPy Trajectory, leading axis T),
  as a JSON-ready dict (see the module docstring)."""
  dt = config.body.control_dt
  duration = config.task.n_steps * dt
  moved = config.task.light_distance - float(trajectory.light_distance[-1])
  path = np.linalg.norm(np.diff(trajectory.head_position, axis=0), axis=1)
  compiled = compile_body(config.body, config.task)
  parts = kinematics(compiled, np.asarray(trajectory.qpos, float))
  heights = parts.torso_heights.mean(axis=1)
  velocity = contact_velocity(config, parts)
  slip = np.linalg.norm(velocity, axis=-1)
  threshold = slip_threshold(trajectory, dt)
  touching = np.asarray(trajectory.leg_contact, bool)
  body_length = config.body.n_segments * config.body.segment_spacing
  work = float(np.nansum(trajectory.hip_work))
  transport = work / (compiled.weight * moved) if moved > 0 else None
  turns = (trajectory.leg_angles[-1] - trajectory.leg_angles[0]) / (2 * np.pi)
  speeds = np.abs(np.diff(trajectory.leg_angles, axis=0)) / dt
  gait_figures = gait.gait_metrics(
      trajectory.leg_contact, trajectory.torso_contact, dt, slip=slip,
      slip_threshold=threshold, leg_angles=trajectory.leg_angles)
  return {
      'analysis_version': ANALYSIS_VERSION,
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
      'contact_slip_median_m_s': (float(np.median(slip[touching]))
                                  if touching.any() else None),
      'forward_slide_fraction': forward_slide_fraction(
          trajectory.head_position, velocity,
          gait.sliding_steps(touching, slip, threshold)),
      'forward_swing_contact_fraction': forward_swing_contact_fraction(
          trajectory.head_position, parts.foot_centres, touching),
      'body_height_m': {'mean': float(heights.mean()),
                        'std': float(heights.std())},
      'leg_turns': {'mean': float(turns.mean()),
                    'min': float(turns.min()), 'max': float(turns.max())},
      'leg_turns_per_s': float(np.abs(turns).mean() / duration),
      'leg_angular_speed_rad_s': float(speeds.mean()),
      'gait': gait_figures,
      'stepping': stepping(gait_figures, moved / duration,
                           config.body.segment_spacing),
  }


def measure_while_travelling(config: RunConfig, fitness: float,
                             trajectory: Trajectory,
                             share: float | None) -> dict[str, Any]:
  """``measure`` of the part of the trial in which the head travels share
  of the way (``while_travelling``), the figures then also recording
  travel_share and travel_s (the seconds measured); of the whole trial if
  share is None."""
  if share is None:
    return measure(config, fitness, trajectory)
  measured, kept = while_travelling(config, trajectory, share)
  figures = measure(measured, fitness, kept)
  figures.update(travel_share=share,
                 travel_s=measured.task.n_steps * config.body.control_dt)
  return figures


def stride_period(gait_figures: dict[str, Any]) -> float | None:
  """The mean stride period over every leg that made a stride, s (None if
  none did), from ``gait.gait_metrics``' figures."""
  periods = [p for side in ('L', 'R')
             for p in gait_figures[side]['stride_period_s'] if p is not None]
  return float(np.mean(periods)) if periods else None


# Below this lag (cycles per segment) the wave's speed along the body is
# not told: the legs step nearly together.
WAVE_SPEED_MIN_LAG = 0.02


def stepping(gait_figures: dict[str, Any], speed: float,
             segment_spacing: float) -> dict[str, Any]:
  """How the legs step at a speed, from ``gait.gait_metrics``' figures (with
  leg angles), the mean speed toward the light (m/s) and the distance
  between segments (m): stride_frequency_hz (the median leg's cycles of
  its own motion per second), stride_period_s, stride_length_m (speed x
  period), duty_factor (slip-aware stance), stance_s and swing_s (the
  stance and swing shares of a stride period: duty x period and (1 - duty)
  x period), stance_bout_s and swing_bout_s (the mean complete bout over
  legs, which a stance lost to sliding lengthens into two cycles' swing),
  wave_lag_per_segment ({'L', 'R'}: each leg's lag behind the one in front,
  cycles in (-0.5, 0.5], positive head to tail; None where unmeasurable),
  wave_lag (the mean of the two sides' ``wave_direction`` lags), and
  wave_speed_m_s (how fast that wave runs along the body: spacing / (lag x
  period), positive head to tail; None without a lag of at least
  WAVE_SPEED_MIN_LAG). None where the trial cannot give one."""
  g = gait_figures
  frequency = g.get('stride_frequency_hz')
  period = None if not frequency else 1.0 / frequency
  duty = g['mean_duty_factor']

  def mean_over_legs(key):
    values = [v for side in ('L', 'R') for v in g[side][key] if v is not None]
    return float(np.mean(values)) if values else None

  lags = [g[side]['wave']['mean_lag'] for side in ('L', 'R')]
  lags = [lag for lag in lags if lag is not None]
  lag = float(np.mean(lags)) if lags else None
  wave_speed = None
  if lag is not None and period is not None and (
      abs(lag) >= WAVE_SPEED_MIN_LAG):
    wave_speed = segment_spacing / (lag * period)
  return {
      'speed_m_s': speed,
      'stride_frequency_hz': frequency,
      'stride_period_s': period,
      'stride_length_m': None if period is None else speed * period,
      'duty_factor': duty,
      'stance_s': None if period is None else duty * period,
      'swing_s': None if period is None else (1 - duty) * period,
      'stance_bout_s': mean_over_legs('stance_s'),
      'swing_bout_s': mean_over_legs('swing_s'),
      'wave_lag_per_segment': {
          side: [None if pair is None else gait.signed_cycles(pair['phase'])
                 for pair in g[side]['lag_behind_front']]
          for side in ('L', 'R')},
      'wave_lag': lag,
      'wave_speed_m_s': wave_speed,
  }


def walking_row(figures: dict[str, Any]) -> dict[str, Any]:
  """The figures that say whether a trial walks, from ``measure``'s: moved_m,
  body_lengths_per_s, body_lengths_per_stride (distance per stride cycle in
  body lengths; None without strides), duty_factor (stance, slip-aware,
  mean over legs), contact_duty_factor, slip_fraction, strides_per_leg,
  dragging, wave_L / wave_R (a travelling wave's direction, retrograde or
  direct, else none) and their consistency, neighbours_L / neighbours_R
  (each side's class, ``gait.neighbour_class``), antiphase_fraction (from
  the steps), antiphase_fraction_motion (from the hips' motion),
  torso_contact_fraction, hip_work_J, cost_of_transport."""
  g = figures['gait']
  period = stride_period(g)
  return {
      'moved_m': figures['moved_toward_light_m'],
      'body_lengths_per_s': figures['body_lengths_per_s'],
      'body_lengths_per_stride': (None if period is None
                                  else figures['body_lengths_per_s'] * period),
      'duty_factor': g['mean_duty_factor'],
      'contact_duty_factor': g.get('mean_contact_duty_factor'),
      'slip_fraction': g.get('slip_fraction'),
      'strides_per_leg': g.get('strides_per_leg'),
      'dragging': g.get('dragging'),
      'wave_L': g['L']['wave']['direction'],
      'wave_R': g['R']['wave']['direction'],
      'wave_consistency_L': g['L']['wave']['consistency'],
      'wave_consistency_R': g['R']['wave']['consistency'],
      'neighbours_L': g['L']['wave']['class'],
      'neighbours_R': g['R']['wave']['class'],
      'antiphase_fraction': g['antiphase_fraction'],
      'antiphase_fraction_motion': g.get('antiphase_fraction_motion'),
      'torso_contact_fraction': g['torso_contact_fraction'],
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
  slip = g.get('slip_fraction')
  stance = (f'duty factor {duty:.2f} (contact '
            f"{g['mean_contact_duty_factor']:.2f}, "
            + ('no contact' if slip is None
               else f'{100 * slip:.0f} % of contact steps sliding') + ')')
  strides = ('' if g['strides_per_leg'] is None else
             f"{g['strides_per_leg']:.1f} strides per leg"
             + (' (dragging)' if g['dragging'] else '') + ', ')
  transport = figures['cost_of_transport']
  transport = 'none' if transport is None else f'{transport:.2f}'
  period = stride_period(g)
  stride = 'none' if period is None else f'{period:.2f} s'
  motion = ''
  if g.get('antiphase_fraction_motion') is not None:
    motion = (f" by their steps, {100 * g['antiphase_fraction_motion']:.0f} "
              f"% by their hips' motion")
  return '\n'.join([
      f"{figures['n_segments']} segments, {figures['n_steps']} steps: fitness "
      f"{figures['fitness']:.2f}; the head moved "
      f"{figures['moved_toward_light_m']:.3f} m toward the light "
      f"({figures['mean_speed_toward_light_m_s']:.3f} m/s)"
      + (' [unstable]' if figures['unstable'] else ''),
      f'gait: {stance}, stride {stride}, {strides}wave {side("L")}, '
      f'{side("R")}; left-right phase {left_right}, '
      f"{100 * g['antiphase_fraction']:.0f} % of pairs in antiphase"
      + motion,
      f"torso on the floor {100 * g['torso_contact_fraction']:.0f} % of the "
      f"time; body height {1000 * figures['body_height_m']['mean']:.1f} ± "
      f"{1000 * figures['body_height_m']['std']:.1f} mm; legs turn "
      f"{figures['leg_turns']['mean']:.1f} times "
      f"({figures['leg_angular_speed_rad_s']:.1f} rad/s); hip work "
      f"{figures['hip_work_J']:.1f} J, cost of transport {transport}",
  ])
