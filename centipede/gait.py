"""Gait metrics from which legs stand on the floor at each control step.

Everything here is NumPy on one trial's record. A leg is in *stance* while
its foot touches the floor (``Trajectory.leg_contact``) and its contact
point stays nearly still (``contact_point_slip`` below a threshold from the
body's speed, docs/spec.md §6): a foot sliding over the floor touches it
but does not stand. Otherwise the leg is in *swing*. A swing of a step or
two inside a stance is contact chatter and counts as stance
(``fill_gaps``), and a stance of a step or two between slides is none
(``drop_blips``). A leg's events are its lift-offs (stance -> swing); the
phase of leg B relative to leg A is where, within A's stride (from one of
A's lift-offs to the next), B lifts off: 0 = together, 0.5 = halfway
(antiphase). Phases are averaged on the circle; their *consistency* is the
length of the mean phase vector (1: always the same lag, 0: no relation).

The neighbours' class, on one side, from the mean lag of each leg behind
its front neighbour (cycles in (-0.5, 0.5]) and its consistency
(``neighbour_class``): a *travelling wave* when the lag lies in one
direction, TRAVELLING_LAG cycles from 0; an *alternation* when it lies
within ALTERNATION_TOLERANCE of half a cycle, where +0.5 and -0.5 are one
lag and there is no direction (the many-legged tripod or trot); both need
NEIGHBOUR_CONSISTENCY; otherwise *none* (the legs move together, without a
consistent lag, or fewer than half of the side's neighbour pairs have a
measurable lag). Each pair weighs by its own consistency, so one
consistent pair among erratic ones makes no class. A travelling wave's
direction: *retrograde* when the swing travels from head to tail (leg i+1
lifts shortly after leg i: a positive lag), as in centipedes; *direct*
when it travels from tail to head (a negative lag).

A pair's antiphase is read from its lift-offs and, apart, from its hips'
own motion (``motion_left_right``); where the two disagree the evaluation
says so.

A leg's strides are the cycles of its own motion (``leg_strides``: a swing
back and forth, or a full turn) in which its foot leaves the floor: a
foot scraped back and forth makes none. A gait whose legs make fewer than
DRAGGING_STRIDES strides each in the whole trial (the median leg) is
*dragging*, whatever its duty factor: the feet stay down because the legs
hardly step.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

# The neighbours' classes (module docstring): a travelling wave's mean lag,
# cycles either way from 0; an alternation's largest distance from half a
# cycle; the consistency both need.
TRAVELLING_WAVE, ALTERNATION, NO_CLASS = ('travelling wave', 'alternation',
                                         'none')
NEIGHBOUR_CLASSES = (TRAVELLING_WAVE, ALTERNATION, NO_CLASS)
TRAVELLING_LAG = (0.05, 0.4)
ALTERNATION_TOLERANCE = 0.1
NEIGHBOUR_CONSISTENCY = 0.6
# A left-right pair is in antiphase when its phase is within this of 0.5.
ANTIPHASE_TOLERANCE = 0.15
# A foot sliding or bouncing over the floor breaks contact for a step or two;
# swing gaps up to this long between two stances count as stance (50 ms at
# 60 Hz, a tenth of the shortest real swing seen here).
MAX_GAP_STEPS = 3
# A touching foot stands while its contact point moves horizontally slower
# than this share of the body's mean horizontal speed, and never slower
# than STANCE_SLIP_FLOOR_M_S (docs/spec.md §6 says why).
STANCE_SLIP_FRACTION = 0.25
STANCE_SLIP_FLOOR_M_S = 0.005
# Fewer strides than this per leg (the median over the legs) in the whole
# trial: dragging.
DRAGGING_STRIDES = 1.0
# A leg's motion reverses when it turns back this far from its furthest
# angle (20 degrees): smaller wobbles are no step.
STRIDE_REVERSAL_RAD = 0.35


def leg_strides(angles: np.ndarray,
                reversal: float = STRIDE_REVERSAL_RAD) -> int:
  """How many strides one leg's hip angle f[T] (rad, unwrapped) makes: a
  leg that swings back and forth makes one per two reversals (a turn back
  of more than ``reversal`` from its furthest angle), one that turns round
  one per full turn between reversals."""
  angles = np.asarray(angles, float)
  if angles.size == 0:
    return 0
  reversals, turns = 0, 0
  start = extreme = angles[0]
  direction = 0  # +1 turning up, -1 down
  for angle in angles[1:]:
    if direction == 0:  # not yet moved far enough to have a direction
      if abs(angle - start) > reversal:
        direction, extreme = (1 if angle > start else -1), angle
    elif (angle - extreme) * direction > 0:
      extreme = angle
    elif (extreme - angle) * direction > reversal:
      reversals += 1
      turns += int(abs(extreme - start) // (2 * np.pi))
      start, extreme, direction = extreme, angle, -direction
  turns += int(abs(extreme - start) // (2 * np.pi))
  return reversals // 2 + turns


def motion_phase(angles: np.ndarray) -> np.ndarray | None:
  """f[T]: where one leg is in its own motion cycle, in cycles, from its
  hip angle f[T] (rad, unwrapped); None for a leg that hardly moves. A leg
  that turns round at least once: its angle over a full turn. One that
  swings back and forth: the phase of its swing (the angle of the analytic
  signal of the angle about its mean)."""
  angles = np.asarray(angles, float)
  if abs(angles[-1] - angles[0]) >= 2 * np.pi:
    return angles / (2 * np.pi)
  swing = angles - angles.mean()
  if swing.std() < STRIDE_REVERSAL_RAD / 4:
    return None
  spectrum = np.fft.fft(swing)
  gain = np.zeros(swing.size)  # the analytic signal's: keep positive freqs
  gain[0] = 1.0
  gain[1:(swing.size + 1) // 2] = 2.0
  if swing.size % 2 == 0:
    gain[swing.size // 2] = 1.0
  return np.angle(np.fft.ifft(spectrum * gain)) / (2 * np.pi)


def motion_cycles(angles: np.ndarray) -> float | None:
  """How many cycles of its own motion one leg's hip angle f[T] (rad,
  unwrapped) makes in the record, fractions of a cycle included (the
  unwrapped change of ``motion_phase``); None for a leg that hardly
  moves."""
  phase = motion_phase(angles)
  if phase is None:
    return None
  return float(abs(np.unwrap(2 * np.pi * phase)[-1]
                   - 2 * np.pi * phase[0]) / (2 * np.pi))


def motion_left_right(angles: np.ndarray) -> list[tuple[float, float] | None]:
  """Per segment, (mean phase in [0, 1), consistency) of the right hip's
  motion relative to the left's (``motion_phase``), from the hips' angles
  f[T, N, 2]; None where a leg hardly moves."""
  pairs = []
  for i in range(angles.shape[1]):
    left, right = motion_phase(angles[:, i, 0]), motion_phase(angles[:, i, 1])
    pairs.append(None if left is None or right is None
                 else circular_mean(right - left))
  return pairs


def _in_antiphase(pair: dict[str, float] | None) -> bool:
  return pair is not None and abs(pair['phase'] - 0.5) <= ANTIPHASE_TOLERANCE


def contact_point_velocity(centres: np.ndarray, rotations: np.ndarray,
                           radius: float, dt: float) -> np.ndarray:
  """f[T, ..., 2]: the horizontal velocity (x, y) over the floor of each
  foot's contact point, m/s.

  Args:
    centres: f[T, ..., 3], each foot sphere's centre at each step, m.
    rotations: f[T, ..., 3, 3], the orientation of each foot's body frame
      (world from body).
    radius: the foot sphere's radius, m.
    dt: seconds per step.

  The contact point at step t is the foot's material point lowest on the
  sphere (centre - radius * z, the floor taken as level); its velocity is
  how far that same material point moved horizontally from step t - 1 to
  t, over dt (step 0 takes step 1's). A foot that rolls or pivots on the
  floor without slipping keeps that point still; one dragged over the floor
  moves it with the body.
  """
  centres = np.asarray(centres, float)
  rotations = np.asarray(rotations, float)
  down = np.array([0.0, 0.0, -radius])
  # The lowest material point at step t, in the foot's frame of step t ...
  local = np.einsum('...ji,j->...i', rotations[1:], down)
  # ... and where that point was at step t - 1.
  before = centres[:-1] + np.einsum('...ij,...j->...i', rotations[:-1], local)
  now = centres[1:] + down
  velocity = (now - before)[..., :2] / dt
  return (np.concatenate([velocity[:1], velocity]) if velocity.size
          else velocity)


def contact_point_slip(centres: np.ndarray, rotations: np.ndarray,
                       radius: float, dt: float) -> np.ndarray:
  """f[T, ...]: how fast each foot's contact point slides over the floor,
  m/s, horizontally: the length of ``contact_point_velocity`` (the same
  arguments)."""
  return np.linalg.norm(
      contact_point_velocity(centres, rotations, radius, dt), axis=-1)


def bouts(contact: np.ndarray) -> list[tuple[int, int, bool]]:
  """(begin, end, in_stance) of each bout of one leg's bool[T] contact, in
  order: steps begin..end-1 all in stance, or all in swing."""
  contact = np.asarray(contact, bool)
  changes = np.flatnonzero(contact[1:] != contact[:-1]) + 1
  edges = np.concatenate([[0], changes, [contact.size]]).tolist()
  return [(begin, end, bool(contact[begin]))
          for begin, end in itertools.pairwise(edges) if end > begin]


def fill_gaps(contact: np.ndarray, max_gap: int = MAX_GAP_STEPS) -> np.ndarray:
  """bool[T, ...] contact with every swing of at most ``max_gap`` steps
  between two stances of the same leg turned into stance (axis 0 is time)."""
  contact = np.array(contact, bool)
  flat = contact.reshape(contact.shape[0], -1)
  for leg in range(flat.shape[1]):
    for begin, end, stance in bouts(flat[:, leg])[1:-1]:  # interior bouts
      if not stance and end - begin <= max_gap:
        flat[begin:end, leg] = True
  return flat.reshape(contact.shape)


def drop_blips(stance: np.ndarray, max_blip: int = MAX_GAP_STEPS
               ) -> np.ndarray:
  """bool[T, ...] stance with every stance bout of at most ``max_blip``
  steps turned into swing (axis 0 is time): a foot that skids after
  touching down stands still for a step or two between slides, which is
  no stance of its own."""
  stance = np.array(stance, bool)
  flat = stance.reshape(stance.shape[0], -1)
  for leg in range(flat.shape[1]):
    for begin, end, standing in bouts(flat[:, leg]):
      if standing and end - begin <= max_blip:
        flat[begin:end, leg] = False
  return flat.reshape(stance.shape)


def stance_steps(leg_contact: np.ndarray, max_gap: int = MAX_GAP_STEPS,
                 slip: np.ndarray | None = None,
                 slip_threshold: float | None = None) -> np.ndarray:
  """bool[T, N, 2]: the steps in which each foot stands, of leg_contact
  bool[T, N, 2]. Without slip, every touching step (chatter gaps of at most
  max_gap steps filled); with slip f[T, N, 2] (m/s), the touching steps
  whose contact point moves slower than slip_threshold, gaps filled, and
  stances of at most max_gap steps between slides dropped."""
  if slip is None:
    return fill_gaps(leg_contact, max_gap)
  return drop_blips(fill_gaps(leg_contact & (slip < slip_threshold),
                              max_gap), max_gap)


def runs(contact: np.ndarray) -> tuple[list[int], list[int]]:
  """Lengths, in steps, of the complete stance and swing bouts of one leg's
  bool[T] contact record; the bouts cut by the trial's start or end are
  left out, since their length is unknown."""
  stance, swing = [], []
  for begin, end, in_stance in bouts(contact)[1:-1]:  # interior bouts only
    (stance if in_stance else swing).append(end - begin)
  return stance, swing


def lift_offs(contact: np.ndarray) -> np.ndarray:
  """i64[K]: the steps at which one leg's bool[T] contact goes from stance
  to swing."""
  contact = np.asarray(contact, bool)
  return np.flatnonzero(contact[:-1] & ~contact[1:]) + 1


def relative_phase(reference: np.ndarray,
                   other: np.ndarray) -> tuple[float, float] | None:
  """(mean phase in [0, 1), consistency in [0, 1]) of the ``other`` leg's
  events within the ``reference`` leg's strides, from two event-step
  arrays; None if no event of ``other`` falls inside a stride."""
  reference = np.asarray(reference)
  phases = []
  for event in np.asarray(other):
    k = np.searchsorted(reference, event, side='right')
    if 0 < k < reference.size:
      start, end = reference[k - 1], reference[k]
      phases.append((event - start) / (end - start))
  if not phases:
    return None
  return circular_mean(np.array(phases))


def circular_mean(phases: np.ndarray) -> tuple[float, float]:
  """(mean in [0, 1), consistency in [0, 1]) of phases in cycles."""
  vector = np.exp(2j * np.pi * np.asarray(phases, float)).mean()
  return float(np.angle(vector) / (2 * np.pi) % 1.0), float(abs(vector))


def signed_cycles(phase: float) -> float:
  """A phase in [0, 1) cycles as a lag in (-0.5, 0.5]."""
  return phase - 1.0 if phase > 0.5 else phase


# Where a side's swing travels along the body, by wave direction: the
# paper's criterion of a wave.
TRAVELS = {'retrograde': 'front to rear', 'direct': 'rear to front',
           'none': 'none'}


def neighbour_class(mean_lag: float | None, consistency: float) -> str:
  """One side's class (NEIGHBOUR_CLASSES, module docstring) from its mean
  lag behind the front neighbour, cycles in (-0.5, 0.5] (None:
  unmeasurable), and that mean's consistency."""
  if mean_lag is None or not consistency >= NEIGHBOUR_CONSISTENCY:
    return NO_CLASS
  low, high = TRAVELLING_LAG
  if low <= abs(mean_lag) <= high:
    return TRAVELLING_WAVE
  if abs(abs(mean_lag) - 0.5) <= ALTERNATION_TOLERANCE:
    return ALTERNATION
  return NO_CLASS


def wave_direction(lags: list[tuple[float, float] | None]) -> dict[str, Any]:
  """The neighbours of one body side from the (phase, consistency) of each
  leg behind its front neighbour (None where unmeasurable): {'class'
  (``neighbour_class``), 'direction' (a travelling wave's 'retrograde' or
  'direct', else 'none'), 'travels' (TRAVELS), 'mean_lag' in (-0.5, 0.5],
  'consistency', 'measured_pairs'}. The mean weighs each pair's phase
  vector by the pair's consistency; with fewer than half of the pairs
  measured there is no class and no mean_lag (None)."""
  known = [lag for lag in lags if lag is not None]
  result = {'class': NO_CLASS, 'direction': 'none', 'travels': 'none',
            'mean_lag': None, 'consistency': 0.0,
            'measured_pairs': len(known)}
  if not known or 2 * len(known) < len(lags):
    return result
  phases, weights = np.array(known).T
  vector = (weights * np.exp(2j * np.pi * phases)).mean()
  lag = signed_cycles(float(np.angle(vector) / (2 * np.pi) % 1.0))
  consistency = float(abs(vector))
  found = neighbour_class(lag, consistency)
  direction = 'none'
  if found == TRAVELLING_WAVE:
    direction = 'retrograde' if lag > 0 else 'direct'
  result.update({'class': found}, direction=direction,
                travels=TRAVELS[direction], mean_lag=lag,
                consistency=consistency)
  return result


def _mean_seconds(lengths: list[int], dt: float) -> float | None:
  return float(np.mean(lengths) * dt) if lengths else None


def _pair(result: tuple[float, float] | None) -> dict[str, float] | None:
  return None if result is None else {'phase': result[0],
                                      'consistency': result[1]}


def _check(leg_contact, torso_contact, dt, max_gap, slip, slip_threshold):
  if leg_contact.ndim != 3 or leg_contact.shape[2] != 2:
    raise ValueError(f'leg_contact must be bool[T, N, 2], got shape '
                     f'{leg_contact.shape}')
  if torso_contact.shape != leg_contact.shape[:2]:
    raise ValueError(f'torso_contact must be bool[T, N] = '
                     f'{leg_contact.shape[:2]}, got {torso_contact.shape}')
  if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
    raise ValueError(f'dt must be a number of seconds > 0, got {dt!r}')
  if not (isinstance(max_gap, int) and max_gap >= 0):
    raise ValueError(f'max_gap must be an integer >= 0, got {max_gap!r}')
  if slip is not None:
    if slip.shape != leg_contact.shape:
      raise ValueError(f'slip must be f[T, N, 2] = {leg_contact.shape}, got '
                       f'{slip.shape}')
    if not (isinstance(slip_threshold, (int, float))
            and math.isfinite(slip_threshold) and slip_threshold > 0):
      raise ValueError(f'slip_threshold must be a speed > 0 (m/s) with '
                       f'slip, got {slip_threshold!r}')


def sliding_steps(leg_contact: np.ndarray, slip: np.ndarray,
                  slip_threshold: float) -> np.ndarray:
  """bool[T, N, 2]: the touching steps of leg_contact bool[T, N, 2] whose
  contact point slides, at slip f[T, N, 2] (m/s) of at least
  slip_threshold."""
  return np.asarray(leg_contact, bool) & (slip >= slip_threshold)


def _slip_figures(leg_contact, stance, slip, threshold, dt):
  """(share of contact steps that slide, mean slip distance per stance in
  m) of one trial, None where there is no contact or no stance."""
  touching = leg_contact.sum()
  sliding = sliding_steps(leg_contact, slip, threshold).sum()
  distances = []
  for i in range(stance.shape[1]):
    for side in (0, 1):
      for begin, end, standing in bouts(stance[:, i, side]):
        if standing:
          steps = slice(begin, end)
          distances.append(float((slip[steps, i, side]
                                  * leg_contact[steps, i, side]).sum() * dt))
  return (float(sliding / touching) if touching else None,
          float(np.mean(distances)) if distances else None)


def gait_metrics(leg_contact: np.ndarray, torso_contact: np.ndarray,
                 dt: float, max_gap: int = MAX_GAP_STEPS,
                 slip: np.ndarray | None = None,
                 slip_threshold: float | None = None,
                 leg_angles: np.ndarray | None = None) -> dict[str, Any]:
  """The gait of one trial, as a JSON-ready dict.

  Args:
    leg_contact: bool[T, N, 2], whether the foot of segment i's left (0) and
      right (1) leg touches the floor at each control step.
    torso_contact: bool[T, N], whether each torso touches the floor.
    dt: seconds per step.
    max_gap: swing gaps of at most this many steps inside a stance are
      contact chatter and count as stance (``fill_gaps``; 0 keeps them);
      with slip, stances of at most this many steps between slides are
      none (``drop_blips``).
    slip: f[T, N, 2], how fast each foot's contact point slides
      (``contact_point_slip``), m/s; None takes every contact as stance.
    slip_threshold: with slip, the speed below which a touching foot
      stands, m/s.
    leg_angles: f[T, N, 2], the hips' unwrapped angles, rad, for the
      strides (``leg_strides``) and the pairs' motion; None leaves those
      figures None.

  Returns:
    Per side 'L' and 'R', lists over segments 1..N: 'duty_factor' (fraction
    of steps in stance), 'contact_duty_factor' (fraction touching),
    'stance_s' and 'swing_s' (mean complete bout, s), 'stride_period_s'
    (mean time between lift-offs, s), 'strides' (the leg's strides in the
    trial: cycles of its motion, ``leg_strides``, but no more than its
    foot's lift-offs from the floor), and 'lag_behind_front' (N - 1
    {'phase', 'consistency'}: leg
    i+1 relative to leg i); 'wave' per side (see ``wave_direction``);
    'left_right' (per segment, the right leg's {'phase', 'consistency'}
    relative to the left: 0.5 = antiphase); 'antiphase_fraction' (the share
    of the N pairs whose phase is within ANTIPHASE_TOLERANCE of 0.5; a pair
    without one counts as not in antiphase), 'mean_duty_factor' and
    'mean_contact_duty_factor' (over all legs), 'slip_fraction' (the share
    of contact steps whose contact point slides), 'slip_per_stance_m' (how
    far a contact point moves in a stance, on average), 'slip_threshold_m_s',
    'left_right_motion' (per segment, the right hip's motion's phase
    relative to the left's, ``motion_left_right``), 'antiphase_fraction_motion'
    (as 'antiphase_fraction', from it) and 'antiphase_disagrees' (the
    segments where the two say differently whether the pair is in
    antiphase: legs that step in antiphase while the hips turn together
    point to a body rocking, not stepping),
    'motion_cycles' per side (each leg's cycles of its own motion in the
    trial, ``motion_cycles``), 'stride_frequency_hz' (their median over
    legs per second), 'strides_per_leg' (the median over legs), 'dragging'
    (strides_per_leg <
    DRAGGING_STRIDES), 'torso_contact_fraction' (steps in which any torso
    touches the floor), 'gap_filled_s' (the longest swing counted as
    chatter, s). Entries that the record cannot give (a leg that never
    lifts has no stride; the slip figures without slip) are None.
  """
  leg_contact = np.asarray(leg_contact, bool)
  torso_contact = np.asarray(torso_contact, bool)
  if slip is not None:
    slip = np.asarray(slip, float)
  if leg_angles is not None:
    leg_angles = np.asarray(leg_angles, float)
    if leg_angles.shape != leg_contact.shape:
      raise ValueError(f'leg_angles must be f[T, N, 2] = {leg_contact.shape}'
                       f', got {leg_angles.shape}')
  _check(leg_contact, torso_contact, dt, max_gap, slip, slip_threshold)
  stance = stance_steps(leg_contact, max_gap, slip, slip_threshold)
  contact = fill_gaps(leg_contact, max_gap)
  n_segments = stance.shape[1]
  events = [[lift_offs(stance[:, i, side]) for i in range(n_segments)]
            for side in (0, 1)]
  result: dict[str, Any] = {'gap_filled_s': max_gap * dt}
  for side, name in enumerate('LR'):
    stance_s, swing_s, period = [], [], []
    for i in range(n_segments):
      stance_runs, swing_runs = runs(stance[:, i, side])
      stance_s.append(_mean_seconds(stance_runs, dt))
      swing_s.append(_mean_seconds(swing_runs, dt))
      period.append(_mean_seconds(list(np.diff(events[side][i])), dt))
    lags = [relative_phase(events[side][i], events[side][i + 1])
            for i in range(n_segments - 1)]
    result[name] = {
        'duty_factor': stance[:, :, side].mean(axis=0).tolist(),
        'contact_duty_factor': contact[:, :, side].mean(axis=0).tolist(),
        'stance_s': stance_s,
        'swing_s': swing_s,
        'stride_period_s': period,
        # A stride is a cycle of the leg's motion in which the foot
        # leaves the floor: no more than either count.
        'strides': (None if leg_angles is None else
                    [min(leg_strides(leg_angles[:, i, side]),
                         len(lift_offs(contact[:, i, side])))
                     for i in range(n_segments)]),
        'lag_behind_front': [_pair(lag) for lag in lags],
        'wave': wave_direction(lags),
        'motion_cycles': (None if leg_angles is None else
                          [motion_cycles(leg_angles[:, i, side])
                           for i in range(n_segments)]),
    }
  result['left_right'] = [_pair(relative_phase(events[0][i], events[1][i]))
                          for i in range(n_segments)]
  result['antiphase_fraction'] = sum(
      map(_in_antiphase, result['left_right'])) / n_segments
  result['left_right_motion'] = result['antiphase_fraction_motion'] = None
  result['antiphase_disagrees'] = None
  if leg_angles is not None:
    motion = [_pair(pair) for pair in motion_left_right(leg_angles)]
    result['left_right_motion'] = motion
    result['antiphase_fraction_motion'] = sum(
        map(_in_antiphase, motion)) / n_segments
    # The segments whose stepping and whose hips' motion disagree on it.
    result['antiphase_disagrees'] = [
        i for i, (steps, moves) in enumerate(zip(
            result['left_right'], motion, strict=True))
        if _in_antiphase(steps) != _in_antiphase(moves)]
  result['mean_duty_factor'] = float(stance.mean())
  result['mean_contact_duty_factor'] = float(contact.mean())
  result['slip_fraction'], result['slip_per_stance_m'] = (
      (None, None) if slip is None
      else _slip_figures(leg_contact, stance, slip, slip_threshold, dt))
  result['slip_threshold_m_s'] = slip_threshold
  result['strides_per_leg'] = result['dragging'] = None
  result['stride_frequency_hz'] = None
  if leg_angles is not None:
    cycles = [c for side in 'LR' for c in result[side]['motion_cycles']
              if c is not None]
    if cycles:
      result['stride_frequency_hz'] = float(
          np.median(cycles) / (leg_contact.shape[0] * dt))
    result['strides_per_leg'] = float(np.median(result['L']['strides']
                                                + result['R']['strides']))
    result['dragging'] = result['strides_per_leg'] < DRAGGING_STRIDES
  result['torso_contact_fraction'] = float(torso_contact.any(axis=1).mean())
  return result
