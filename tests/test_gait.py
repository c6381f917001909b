"""Gait metrics on synthetic contact patterns whose answers are known."""

import numpy as np
import pytest

from centipede import analysis
from centipede import gait

DT = 0.01
PERIOD = 20  # steps per stride
DUTY = 0.6
T = 400


def wave(n_segments, lag, left_right=0.0, duty=DUTY):
  """bool[T, N, 2]: every leg steps with PERIOD and ``duty``; leg i+1 lags
  leg i by ``lag`` cycles on each side, the right leg lags the left by
  ``left_right`` cycles."""
  t = np.arange(T)[:, None, None]
  offset = (np.arange(n_segments)[None, :, None] * lag
            + np.array([0.0, left_right])[None, None, :]) * PERIOD
  return ((t - offset) % PERIOD) < duty * PERIOD


def metrics(contact, torso=None):
  if torso is None:
    torso = np.zeros(contact.shape[:2], bool)
  return gait.gait_metrics(contact, torso, DT)


def test_a_perfect_retrograde_wave():
  result = metrics(wave(6, lag=0.15))
  for side in 'LR':
    assert result[side]['wave']['direction'] == 'retrograde'
    assert result[side]['wave']['mean_lag'] == pytest.approx(0.15, abs=1e-6)
    assert result[side]['wave']['consistency'] == pytest.approx(1.0)
    for lag in result[side]['lag_behind_front']:
      assert lag['phase'] == pytest.approx(0.15, abs=1e-6)
    np.testing.assert_allclose(result[side]['duty_factor'], DUTY, atol=0.01)
    np.testing.assert_allclose(result[side]['stride_period_s'], PERIOD * DT)
    np.testing.assert_allclose(result[side]['stance_s'], DUTY * PERIOD * DT)
    np.testing.assert_allclose(result[side]['swing_s'],
                               (1 - DUTY) * PERIOD * DT)


def test_a_direct_wave():
  result = metrics(wave(6, lag=-0.2))
  for side in 'LR':
    assert result[side]['wave']['direction'] == 'direct'
    assert result[side]['wave']['mean_lag'] == pytest.approx(-0.2, abs=1e-6)
    assert result[side]['lag_behind_front'][0]['phase'] == pytest.approx(0.8)


@pytest.mark.parametrize('lag', [0.0, 0.5])
def test_legs_together_or_in_antiphase_make_no_wave(lag):
  result = metrics(wave(4, lag=lag))
  assert result['L']['wave']['direction'] == 'none'


def test_random_stepping_makes_no_wave():
  rng = np.random.default_rng(0)
  contact = wave(8, lag=0.0)
  for i in range(8):  # each leg its own random offset
    for side in range(2):
      contact[:, i, side] = np.roll(contact[:, i, side], rng.integers(PERIOD))
  assert metrics(contact)['L']['wave']['direction'] == 'none'


def test_antiphase_pairs():
  result = metrics(wave(3, lag=0.1, left_right=0.5))
  for pair in result['left_right']:
    assert pair['phase'] == pytest.approx(0.5)
    assert pair['consistency'] == pytest.approx(1.0)


@pytest.mark.parametrize('left_right, fraction', [
    (0.5, 1.0), (0.4, 1.0), (0.3, 0.0), (0.0, 0.0)])
def test_antiphase_fraction_counts_pairs_near_half_a_cycle(left_right,
                                                           fraction):
  result = metrics(wave(4, lag=0.1, left_right=left_right))
  assert result['antiphase_fraction'] == fraction
  assert result['mean_duty_factor'] == pytest.approx(DUTY, abs=0.01)


def test_a_pair_that_never_steps_is_not_in_antiphase():
  contact = wave(2, lag=0.1, left_right=0.5)
  contact[:, 1, 1] = True  # segment 2's right leg never lifts
  assert metrics(contact)['antiphase_fraction'] == 0.5


def test_in_phase_pairs():
  result = metrics(wave(3, lag=0.1, left_right=0.0))
  for pair in result['left_right']:
    assert pair['phase'] == pytest.approx(0.0, abs=1e-9) or \
        pair['phase'] == pytest.approx(1.0)
    assert pair['consistency'] == pytest.approx(1.0)


def test_a_leg_that_never_lifts():
  contact = wave(3, lag=0.1)
  contact[:, 1, 0] = True
  result = metrics(contact)
  left = result['L']
  assert left['duty_factor'][1] == 1.0
  assert left['stance_s'][1] is None and left['swing_s'][1] is None
  assert left['stride_period_s'][1] is None
  assert left['lag_behind_front'][0] is None  # leg 2 vs a leg with no stride
  assert left['lag_behind_front'][1] is None
  assert result['left_right'][1] is None
  assert result['R']['stride_period_s'][1] == pytest.approx(PERIOD * DT)


def test_torso_contact_fraction_counts_steps_with_any_torso_down():
  torso = np.zeros((T, 3), bool)
  torso[:100, 0] = True
  torso[50:150, 2] = True
  assert metrics(wave(3, 0.1), torso)['torso_contact_fraction'] == \
      pytest.approx(150 / T)


def test_bouts_split_the_record_into_stance_and_swing():
  from centipede import plots
  contact = np.array([1, 1, 0, 0, 0, 1, 0], bool)
  assert gait.bouts(contact) == [(0, 2, True), (2, 5, False), (5, 6, True),
                                 (6, 7, False)]
  assert gait.bouts(np.zeros(0, bool)) == []
  assert plots.stance_intervals(contact) == [(0, 2), (5, 1)]


def test_bouts_cut_by_the_trial_are_left_out():
  contact = np.array([1, 1, 0, 0, 0, 1, 1, 1, 1, 0], bool)
  assert gait.runs(contact) == ([4], [3])
  np.testing.assert_array_equal(gait.lift_offs(contact), [2, 9])


@pytest.mark.parametrize('leg, torso, dt, message', [
    (np.zeros((10, 3)), np.zeros((10, 3)), DT, r'leg_contact must be bool\[T, N, 2\], got shape \(10, 3\)'),
    (np.zeros((10, 3, 2)), np.zeros((10, 2)), DT, r'torso_contact must be bool\[T, N\] = \(10, 3\), got \(10, 2\)'),
    (np.zeros((10, 3, 2)), np.zeros((10, 3)), 0.0, r'dt must be a number of seconds > 0, got 0.0'),
])
def test_bad_input_is_named(leg, torso, dt, message):
  with pytest.raises(ValueError, match=message):
    gait.gait_metrics(leg, torso, dt)


def test_contact_chatter_inside_a_stance_is_filled():
  contact = wave(3, lag=0.1)
  chattered = contact.copy()
  leg = contact[:, 0, 0]
  inside = np.flatnonzero(leg[1:-1] & leg[:-2] & leg[2:]) + 1
  chattered[inside[::5], 0, 0] = False  # one-step breaks inside stances
  assert metrics(chattered) == metrics(contact)
  raw = gait.gait_metrics(chattered, np.zeros((T, 3), bool), DT, max_gap=0)
  assert raw['L']['stride_period_s'][0] < PERIOD * DT  # extra lift-offs


def test_fill_gaps_leaves_real_swings_and_the_edges():
  contact = np.array([0, 1, 0, 1, 0, 0, 0, 0, 1, 0], bool)
  np.testing.assert_array_equal(
      gait.fill_gaps(contact, 3), [0, 1, 1, 1, 0, 0, 0, 0, 1, 0])


def test_walking_row_gives_the_distance_per_stride_in_body_lengths():
  def row(contact):
    return analysis.walking_row({
        'gait': metrics(contact), 'moved_toward_light_m': 1.0,
        'body_lengths_per_s': 0.5, 'hip_work_J': 1.0,
        'cost_of_transport': 2.0})

  stepping = row(wave(6, lag=0.15))
  assert stepping['body_lengths_per_stride'] == pytest.approx(
      0.5 * PERIOD * DT)
  assert stepping['duty_factor'] == pytest.approx(DUTY, abs=0.01)
  assert row(np.ones((T, 6, 2), bool))['body_lengths_per_stride'] is None
