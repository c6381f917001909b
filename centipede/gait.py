"""Gait metrics from which legs touch the floor at each control step.

Everything here is NumPy on one trial's record (``Trajectory.leg_contact``,
``torso_contact``). A leg is in *stance* while its tip touches the floor and
in *swing* otherwise; a swing of a step or two inside a stance is contact
chatter and counts as stance (``fill_gaps``). A leg's events are its
lift-offs (stance -> swing); the phase of leg B relative to leg A is where,
within A's stride (from one of A's lift-offs to the next), B lifts off:
0 = together, 0.5 = halfway (antiphase). Phases are averaged on the circle;
their *consistency* is the length of the mean phase vector (1: always the
same lag, 0: no relation).

Wave direction, on one side: in a *retrograde* wave the swing travels from
head to tail (leg i+1 lifts shortly after leg i, the lag of i+1 behind i is
in (0, 0.5)), as in centipedes; in a *direct* wave it travels from tail to
head (lag in (0.5, 1)); *none* if the legs move together, in antiphase, or
without a consistent lag.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

# A wave needs a mean neighbour lag at least this far from 0 and 0.5 cycles,
# and at least this consistency.
WAVE_MIN_LAG = 0.05
WAVE_MIN_CONSISTENCY = 0.5
# A left-right pair is in antiphase when its phase is within this of 0.5.
ANTIPHASE_TOLERANCE = 0.15
# A foot sliding or bouncing over the floor breaks contact for a step or two;
# swing gaps up to this long between two stances count as stance (50 ms at
# 60 Hz, a tenth of the shortest real swing seen here).
MAX_GAP_STEPS = 3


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


def wave_direction(lags: list[tuple[float, float] | None]) -> dict[str, Any]:
  """The wave of one body side from the (phase, consistency) of each leg
  behind its front neighbour: {'direction', 'mean_lag' in (-0.5, 0.5],
  'consistency'}; mean_lag is None when no lag is known."""
  known = [phase for phase, _ in filter(None, lags)]
  if not known:
    return {'direction': 'none', 'mean_lag': None, 'consistency': 0.0}
  mean, consistency = circular_mean(np.array(known))
  lag = mean - 1.0 if mean > 0.5 else mean
  direction = 'none'
  if (consistency >= WAVE_MIN_CONSISTENCY
      and WAVE_MIN_LAG <= abs(lag) <= 0.5 - WAVE_MIN_LAG):
    direction = 'retrograde' if lag > 0 else 'direct'
  return {'direction': direction, 'mean_lag': lag, 'consistency': consistency}


def _mean_seconds(lengths: list[int], dt: float) -> float | None:
  return float(np.mean(lengths) * dt) if lengths else None


def _pair(result: tuple[float, float] | None) -> dict[str, float] | None:
  return None if result is None else {'phase': result[0],
                                      'consistency': result[1]}


def gait_metrics(leg_contact: np.ndarray, torso_contact: np.ndarray,
                 dt: float, max_gap: int = MAX_GAP_STEPS) -> dict[str, Any]:
  """The gait of one trial, as a JSON-ready dict.

  Args:
    leg_contact: bool[T, N, 2], whether the tip of segment i's left (0) and
      right (1) leg touches the floor at each control step.
    torso_contact: bool[T, N], whether each torso touches the floor.
    dt: seconds per step.
    max_gap: swing gaps of at most this many steps inside a stance are
      contact chatter and count as stance (``fill_gaps``; 0 keeps them).

  Returns:
    Per side 'L' and 'R', lists over segments 1..N: 'duty_factor' (fraction
    of steps in stance), 'stance_s' and 'swing_s' (mean complete bout, s),
    'stride_period_s' (mean time between lift-offs, s), and 'lag_behind_front'
    (N - 1 {'phase', 'consistency'}: leg i+1 relative to leg i); 'wave' per
    side (see ``wave_direction``); 'left_right' (per segment, the right leg's
    {'phase', 'consistency'} relative to the left: 0.5 = antiphase);
    'antiphase_fraction' (the share of the N pairs whose phase is within
    ANTIPHASE_TOLERANCE of 0.5; a pair without one counts as not in
    antiphase), 'mean_duty_factor' (over all legs),
    'torso_contact_fraction' (steps in which any torso touches the floor).
    'gap_filled_s' (the longest swing counted as chatter, s). Entries that
    the record cannot give (a leg that never lifts has no stride) are None.
  """
  leg_contact = np.asarray(leg_contact, bool)
  torso_contact = np.asarray(torso_contact, bool)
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
  leg_contact = fill_gaps(leg_contact, max_gap)
  n_segments = leg_contact.shape[1]
  events = [[lift_offs(leg_contact[:, i, side]) for i in range(n_segments)]
            for side in (0, 1)]
  result: dict[str, Any] = {'gap_filled_s': max_gap * dt}
  for side, name in enumerate('LR'):
    stance, swing, period = [], [], []
    for i in range(n_segments):
      stance_runs, swing_runs = runs(leg_contact[:, i, side])
      stance.append(_mean_seconds(stance_runs, dt))
      swing.append(_mean_seconds(swing_runs, dt))
      period.append(_mean_seconds(list(np.diff(events[side][i])), dt))
    lags = [relative_phase(events[side][i], events[side][i + 1])
            for i in range(n_segments - 1)]
    result[name] = {
        'duty_factor': leg_contact[:, :, side].mean(axis=0).tolist(),
        'stance_s': stance,
        'swing_s': swing,
        'stride_period_s': period,
        'lag_behind_front': [_pair(lag) for lag in lags],
        'wave': wave_direction(lags),
    }
  result['left_right'] = [_pair(relative_phase(events[0][i], events[1][i]))
                          for i in range(n_segments)]
  result['antiphase_fraction'] = sum(
      pair is not None and abs(pair['phase'] - 0.5) <= ANTIPHASE_TOLERANCE
      for pair in result['left_right']) / n_segments
  result['mean_duty_factor'] = float(leg_contact.mean())
  result['torso_contact_fraction'] = float(torso_contact.any(axis=1).mean())
  return result
