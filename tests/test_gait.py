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


def turning(n_segments):
  """f[T, N, 2]: every leg turning one full circle a stride."""
  return np.broadcast_to(2 * np.pi * np.arange(T)[:, None, None] / PERIOD,
                         (T, n_segments, 2)).copy()


def test_stepping_figures_of_a_known_wave():
  """A retrograde wave of lag 0.15 cycles, stride 0.2 s, duty 0.6, at
  0.3 m/s with segments 0.1 m apart: stride 5 Hz and 0.06 m, stance 0.12 s
  and swing 0.08 s, the wave running head to tail one segment per 0.15
  stride, 3.33 m/s."""
  def stepping(contact, speed=0.3):
    return analysis.stepping(gait.gait_metrics(
        contact, np.zeros(contact.shape[:2], bool), DT,
        leg_angles=turning(contact.shape[1])), speed, 0.1)

  figures = stepping(wave(6, lag=0.15))
  # (T - 1) / PERIOD cycles in T steps: 0.25 % short of 5 Hz.
  assert figures['stride_frequency_hz'] == pytest.approx(
      1 / (PERIOD * DT), rel=0.003)
  assert figures['stride_length_m'] == pytest.approx(0.3 * PERIOD * DT,
                                                     rel=0.003)
  assert figures['stance_s'] == pytest.approx(DUTY * PERIOD * DT, rel=0.02)
  assert figures['swing_s'] == pytest.approx((1 - DUTY) * PERIOD * DT,
                                             rel=0.02)
  assert figures['stance_bout_s'] == pytest.approx(DUTY * PERIOD * DT)
  assert figures['duty_factor'] == pytest.approx(DUTY, abs=0.01)
  assert figures['wave_lag'] == pytest.approx(0.15, abs=1e-6)
  np.testing.assert_allclose(figures['wave_lag_per_segment']['R'], 0.15,
                             atol=1e-6)
  assert figures['wave_speed_m_s'] == pytest.approx(
      0.1 / (0.15 * 0.2), rel=0.003)
  direct = stepping(wave(6, lag=-0.15))
  assert direct['wave_speed_m_s'] == pytest.approx(-0.1 / (0.15 * 0.2),
                                                   rel=0.003)
  # Legs stepping together have a lag of 0: no wave speed to tell.
  assert stepping(wave(6, lag=0.0))['wave_speed_m_s'] is None
  # Legs that hardly move have no strides.
  still = analysis.stepping(gait.gait_metrics(
      np.ones((T, 6, 2), bool), np.zeros((T, 6), bool), DT,
      leg_angles=np.zeros((T, 6, 2))), 0.0, 0.1)
  assert still['stride_frequency_hz'] is None and still['swing_s'] is None


def test_a_leg_s_motion_cycles_count_fractions_of_a_cycle():
  steps = np.arange(1000)
  assert gait.motion_cycles(2 * np.pi * steps / 400) == pytest.approx(
      999 / 400)
  swinging = 0.8 * np.sin(2 * np.pi * steps / 250)  # 4 swings back and forth
  assert gait.motion_cycles(swinging) == pytest.approx(4.0, abs=0.1)
  assert gait.motion_cycles(np.full(1000, 0.3)) is None


# ------------------------------------------------- slip-aware stance

RADIUS = 0.01


def rolling(steps: int, step_angle: float, slide: float = 0.0):
  """(centres f[T, 3], rotations f[T, 3, 3]) of a foot sphere on the floor
  rolling along +x by step_angle rad a step without slipping, and sliding
  by ``slide`` m a step on top."""
  angle = step_angle * np.arange(steps)
  cos, sin = np.cos(angle), np.sin(angle)
  rotations = np.zeros((steps, 3, 3))
  rotations[:, 0, 0], rotations[:, 0, 2] = cos, sin  # about +y
  rotations[:, 1, 1] = 1.0
  rotations[:, 2, 0], rotations[:, 2, 2] = -sin, cos
  centres = np.zeros((steps, 3))
  centres[:, 0] = RADIUS * angle + slide * np.arange(steps)
  centres[:, 2] = RADIUS
  return centres, rotations


def planted_gait(slip):
  """The gait of one segment whose two feet touch the floor throughout,
  their contact points sliding at slip f[T] m/s, stance below 0.05 m/s."""
  contact = np.ones((slip.size, 1, 2), bool)
  return gait.gait_metrics(contact, np.zeros((slip.size, 1), bool), DT,
                           slip=np.repeat(slip[:, None, None], 2, axis=2),
                           slip_threshold=0.05)


def test_a_foot_sliding_on_the_floor_is_not_in_stance():
  centres, rotations = rolling(50, 0.0, slide=0.002)  # 0.2 m/s, no turning
  slip = gait.contact_point_slip(centres, rotations, RADIUS, DT)
  np.testing.assert_allclose(slip, 0.2)
  result = planted_gait(slip)
  assert result['mean_duty_factor'] == 0.0
  assert result['mean_contact_duty_factor'] == 1.0
  assert result['slip_fraction'] == 1.0


def test_the_contact_point_velocity_says_which_way_a_foot_slides():
  forward, rotations = rolling(50, 0.1, slide=0.002)  # rolls, slides +x
  np.testing.assert_allclose(
      gait.contact_point_velocity(forward, rotations, RADIUS, DT),
      np.tile([0.2, 0.0], (50, 1)), atol=1e-3)
  backward = forward * np.array([-1.0, 1.0, 1.0])  # mirrored: along -x
  mirrored = rotations * np.array([[1, 1, -1], [1, 1, 1], [-1, 1, 1]])
  velocity = gait.contact_point_velocity(backward, mirrored, RADIUS, DT)
  np.testing.assert_allclose(velocity, np.tile([-0.2, 0.0], (50, 1)),
                             atol=1e-3)
  np.testing.assert_allclose(
      gait.contact_point_slip(backward, mirrored, RADIUS, DT), 0.2, atol=1e-3)


def test_a_leg_that_pivots_on_its_planted_foot_is_in_stance():
  # The foot rolls under a leg turning at 15 rad/s, faster than any evolved
  # gait's legs here.
  centres, rotations = rolling(50, 0.15)
  slip = gait.contact_point_slip(centres, rotations, RADIUS, DT)
  assert slip.max() < 1e-3  # m/s, while the sphere's centre moves 0.15 m/s
  np.testing.assert_allclose(np.diff(centres[:, 0]) / DT, 0.15)
  result = planted_gait(slip)
  assert result['mean_duty_factor'] == 1.0
  assert result['slip_fraction'] == 0.0
  assert result['slip_per_stance_m'] < 1e-3


def test_slides_inside_stances_shorten_them():
  contact = wave(3, lag=0.1)
  slip = np.zeros(contact.shape)
  slip[5::PERIOD, 0, 0] = 1.0  # a one-step slide: chatter, still stance
  slip[6:10, 1, 0] = 1.0  # four steps: break the first stance in two
  for start in range(6, T, PERIOD):
    slip[start:start + 4, 1, 0] = 1.0
  result = gait.gait_metrics(contact, np.zeros((T, 3), bool), DT, slip=slip,
                             slip_threshold=0.5)
  left = result['L']
  assert left['duty_factor'][0] == pytest.approx(DUTY, abs=0.01)
  assert left['duty_factor'][1] == pytest.approx(DUTY - 4 / PERIOD, abs=0.01)
  assert left['contact_duty_factor'][1] == pytest.approx(DUTY, abs=0.01)
  assert 0 < result['slip_fraction'] < 0.1


def test_a_foot_that_skids_after_touching_down_stands_only_after():
  contact = np.array([0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 0, 0], bool)
  slip = np.array([0, 9, 0, 9, 9, 9, 9, 0, 0, 0, 0, 0, 0, 0], float)
  result = gait.gait_metrics(
      np.repeat(contact[:, None, None], 2, axis=2), np.zeros((14, 1), bool),
      DT, slip=np.repeat(slip[:, None, None], 2, axis=2), slip_threshold=1.0)
  # The one still step between skids is no stance: stance is steps 7..11.
  assert result['mean_duty_factor'] == pytest.approx(5 / 14)
  assert result['mean_contact_duty_factor'] == pytest.approx(11 / 14)
  np.testing.assert_array_equal(
      gait.drop_blips(np.array([1, 0, 0, 0, 0, 1, 1, 1, 1, 0], bool), 3),
      [0, 0, 0, 0, 0, 1, 1, 1, 1, 0])


def test_legs_held_still_are_dragging():
  contact = np.ones((T, 4, 2), bool)  # every foot planted, never lifted
  wobble = 0.1 * np.sin(np.arange(T) / 3)[:, None, None] * np.ones((1, 4, 2))
  result = gait.gait_metrics(contact, np.zeros((T, 4), bool), DT,
                             slip=np.zeros(contact.shape),
                             slip_threshold=0.05, leg_angles=wobble)
  assert result['mean_duty_factor'] == 1.0
  assert result['strides_per_leg'] == 0.0
  assert result['dragging']
  swinging = 0.6 * np.sin(2 * np.pi * np.arange(T) / PERIOD)
  stepping = gait.gait_metrics(
      wave(4, lag=0.1), np.zeros((T, 4), bool), DT,
      leg_angles=swinging[:, None, None] * np.ones((1, 4, 2)))
  assert stepping['strides_per_leg'] >= T / PERIOD - 1
  assert not stepping['dragging']
  # Legs that swing as far but scrape their feet over the floor.
  scraping = gait.gait_metrics(
      contact, np.zeros((T, 4), bool), DT,
      leg_angles=swinging[:, None, None] * np.ones((1, 4, 2)))
  assert scraping['strides_per_leg'] == 0.0 and scraping['dragging']


@pytest.mark.parametrize('angles, strides', [
    (np.zeros(100), 0),                                   # still
    (0.2 * np.sin(np.arange(100) / 2), 0),                # a wobble
    (0.6 * np.sin(2 * np.pi * np.arange(200) / 20), 10),  # 10 swings
    (np.linspace(0, 3.5 * 2 * np.pi, 100), 3),            # 3.5 turns
    (np.linspace(0, -2.2 * 2 * np.pi, 100), 2),           # backwards
])
def test_strides_are_read_from_the_legs_own_motion(angles, strides):
  assert gait.leg_strides(angles) == strides


def test_one_measurable_pair_gives_no_wave():
  assert gait.wave_direction([None, None, (0.2, 1.0)])['direction'] == 'none'
  # Half the pairs measured, but the measured one is erratic on its own.
  weak = gait.wave_direction([(0.2, 0.17), None])
  assert weak['direction'] == 'none'
  assert weak['consistency'] == pytest.approx(0.17)
  strong = gait.wave_direction([(0.2, 0.9), (0.2, 0.9), None])
  assert strong['direction'] == 'retrograde'
  assert strong['travels'] == 'front to rear'
  assert strong['measured_pairs'] == 2


def test_a_wave_needs_half_of_its_pairs_measured():
  contact = wave(6, lag=0.15)
  contact[:, 2:, 0] = True  # the left legs behind the second never lift
  result = metrics(contact)
  assert result['L']['wave']['direction'] == 'none'
  assert result['L']['wave']['measured_pairs'] == 1
  assert result['R']['wave']['direction'] == 'retrograde'


def test_bad_slip_input_is_named():
  contact = np.zeros((10, 3, 2), bool)
  torso = np.zeros((10, 3), bool)
  with pytest.raises(ValueError, match=r'slip must be f\[T, N, 2\]'):
    gait.gait_metrics(contact, torso, DT, slip=np.zeros((10, 3)),
                      slip_threshold=0.1)
  with pytest.raises(ValueError, match='slip_threshold must be a speed > 0'):
    gait.gait_metrics(contact, torso, DT, slip=np.zeros((10, 3, 2)))


# --------------------------------------------------- antiphase by motion


def swings(n_segments: int, left_right: float) -> np.ndarray:
  """f[T, N, 2]: every hip swings ±0.6 rad with PERIOD, the right one
  ``left_right`` cycles after the left."""
  t = np.arange(T)[:, None, None]
  offset = np.array([0.0, left_right])[None, None, :] * PERIOD
  return 0.6 * np.sin(2 * np.pi * (t - offset) / PERIOD) * np.ones(
      (1, n_segments, 1))


@pytest.mark.parametrize('left_right, fraction', [(0.5, 1.0), (0.0, 0.0)])
def test_antiphase_is_also_read_from_the_hips_motion(left_right, fraction):
  result = gait.gait_metrics(wave(3, 0.1, left_right=left_right),
                             np.zeros((T, 3), bool), DT,
                             leg_angles=swings(3, left_right))
  assert result['antiphase_fraction_motion'] == fraction
  assert result['antiphase_fraction'] == fraction
  assert result['antiphase_disagrees'] == []
  for pair in result['left_right_motion']:
    assert pair['phase'] == pytest.approx(left_right % 1, abs=0.01) or \
        pair['phase'] == pytest.approx(1.0, abs=0.01)
    assert pair['consistency'] == pytest.approx(1.0, abs=0.01)


def test_steps_in_antiphase_on_hips_that_turn_together_disagree():
  # Contacts alternate (a rocking body) while the hips swing in phase.
  result = gait.gait_metrics(wave(3, 0.1, left_right=0.5),
                             np.zeros((T, 3), bool), DT,
                             leg_angles=swings(3, 0.0))
  assert result['antiphase_fraction'] == 1.0
  assert result['antiphase_fraction_motion'] == 0.0
  assert result['antiphase_disagrees'] == [0, 1, 2]


def test_turning_legs_half_a_turn_apart_and_still_legs():
  turning = np.linspace(0, 10 * 2 * np.pi, T)
  assert gait.motion_phase(turning)[-1] == pytest.approx(10.0)
  pairs = gait.motion_left_right(np.stack(
      [np.stack([turning, turning + np.pi], axis=-1),
       np.zeros((T, 2))], axis=1))
  assert pairs[0][0] == pytest.approx(0.5)
  assert pairs[1] is None  # legs that never move have no phase


@pytest.mark.parametrize('lag, consistency, expected', [
    (0.2, 0.9, gait.TRAVELLING_WAVE), (-0.2, 0.9, gait.TRAVELLING_WAVE),
    (0.05, 0.9, gait.TRAVELLING_WAVE), (0.4, 0.9, gait.TRAVELLING_WAVE),
    (0.45, 0.9, gait.ALTERNATION), (0.5, 0.9, gait.ALTERNATION),
    (-0.42, 0.9, gait.ALTERNATION), (0.03, 0.9, gait.NO_CLASS),
    (0.2, 0.59, gait.NO_CLASS), (0.5, 0.59, gait.NO_CLASS),
    (None, 1.0, gait.NO_CLASS),
])
def test_each_side_is_a_travelling_wave_an_alternation_or_none(
    lag, consistency, expected):
  assert gait.neighbour_class(lag, consistency) == expected


def test_an_alternation_has_no_direction_and_a_travelling_wave_has_one():
  # Every leg half a cycle from its neighbours: +0.5 and -0.5 are one lag.
  alternation = metrics(wave(6, lag=0.5))['L']['wave']
  assert alternation['class'] == gait.ALTERNATION
  assert alternation['direction'] == 'none'
  # A lag of 0.45 is within 0.1 of half a cycle: an alternation, no wave.
  near = metrics(wave(6, lag=0.45))['L']['wave']
  assert (near['class'], near['direction']) == (gait.ALTERNATION, 'none')
  assert metrics(wave(6, lag=-0.3))['L']['wave']['class'] == (
      gait.TRAVELLING_WAVE)
  assert metrics(wave(6, lag=0.0))['L']['wave']['class'] == gait.NO_CLASS


def test_a_figure_names_the_machine_and_the_date_it_was_drawn_on(tmp_path):
  import datetime

  from centipede import plots, provenance
  figure = plots.pyplot().figure()
  before = datetime.date.today().isoformat()
  plots.save(figure, tmp_path / 'figure.png')
  after = datetime.date.today().isoformat()  # the same but at midnight
  assert (tmp_path / 'figure.png').stat().st_size > 0
  assert [text.get_text() for text in figure.texts] in (
      [f'{provenance.cpu_model()}, {day}'] for day in (before, after))
