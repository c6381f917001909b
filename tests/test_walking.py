"""The walking options (docs/spec.md §6): fitness terms, the clock and the
foot-contact input, compliant legs. (The paper's default against its
committed log: test_train.py.)"""

import dataclasses

import jax
import mujoco
import numpy as np
import pytest

import centipede
from centipede import body as body_lib
from centipede import controller
from centipede import fitness as fitness_lib
from centipede import rollout
from centipede.config import BodySpec, ControllerSpec, TaskSpec
from centipede.reference import CReference
from conftest import SMALL_BODY, ZERO

COMPLIANT = BodySpec(n_segments=3, leg_spring_stiffness=400.0)


def constructed(light, torso, work, height, unstable=False, feet=None):
  """A one-trial Trajectory of T steps from per-step values (feet: bool[T,
  3, 2], every foot down by default)."""
  steps = len(light)
  if feet is None:
    feet = np.ones((steps, 3, 2), bool)
  return rollout.Trajectory(
      head_position=np.stack([np.zeros(steps), np.zeros(steps),
                              np.asarray(height, float)], axis=-1),
      light_distance=np.asarray(light, float), leg_angles=None,
      leg_contact=np.asarray(feet, bool),
      torso_contact=np.asarray(torso, bool)[:, None].repeat(3, axis=1),
      hip_work=np.asarray(work, float),
      unstable=np.full(steps, unstable), qpos=None)


def test_each_fitness_term_adds_its_weighted_measure():
  trajectory = constructed(light=[2.0, 1.5, 1.0, 1.0],
                           torso=[True, False, True, True],
                           work=[0.5, 0.25, 0.0, 0.25],
                           height=[0.03, 0.04, 0.03, 0.03])
  paper = fitness_lib.score(trajectory, TaskSpec())
  assert paper == 5.5
  assert fitness_lib.score(
      trajectory, TaskSpec(torso_contact_cost=2.0)) == 5.5 + 2.0 * 3
  assert fitness_lib.score(
      trajectory, TaskSpec(energy_cost=4.0)) == 5.5 + 4.0 * 1.0
  assert fitness_lib.score(
      trajectory, TaskSpec(bobbing_cost=10.0)) == pytest.approx(
          5.5 + 10.0 * 0.02)
  unstable = trajectory._replace(unstable=np.array([False, False, True,
                                                    True]))
  assert fitness_lib.score(unstable, TaskSpec(energy_cost=1.0)) == np.inf


def test_the_support_terms_charge_segments_by_their_feet_down():
  # 3 segments x 4 steps; True = foot on the floor.
  feet = np.ones((4, 3, 2), bool)
  feet[0] = False                 # step 0: every segment in the air
  feet[1, 0] = False              # step 1: segment 0 in the air
  feet[2, :, 0] = False           # step 2: every left foot up, rights down
  trajectory = constructed(light=[1.0] * 4, torso=[False] * 4,
                           work=[0.0] * 4, height=[0.03] * 4, feet=feet)
  task = TaskSpec(support_cost=3.0)
  assert fitness_lib.score(trajectory, task) == pytest.approx(
      4.0 + 3.0 * (1.0 + 1 / 3))
  # Both feet down: segments 1 and 2 at step 1, every segment at step 3.
  doubled = TaskSpec(double_support_cost=3.0)
  assert fitness_lib.score(trajectory, doubled) == pytest.approx(
      4.0 + 3.0 * (2 / 3 + 1.0))


def test_the_support_terms_prefer_alternating_legs():
  # The same duty factor 0.5 on every foot; only the pairing differs.
  stance = np.arange(8) % 4 < 2                     # down, down, up, up
  in_phase = np.stack([stance, stance], axis=-1)
  antiphase = np.stack([stance, ~stance], axis=-1)
  dragging = np.ones((8, 2), bool)                  # feet never lift

  def cost(pairs, task):
    feet = np.repeat(pairs[:, None, :], 3, axis=1)
    return fitness_lib.score(constructed(
        light=[0.0] * 8, torso=[False] * 8, work=[0.0] * 8,
        height=[0.03] * 8, feet=feet), task)

  support = TaskSpec(support_cost=1.0)
  assert cost(antiphase, support) == 0.0
  assert cost(in_phase, support) == 4.0
  assert cost(dragging, support) == 0.0
  # Dragged feet pay the double-support cost every step; alternating legs
  # pay neither.
  both = TaskSpec(support_cost=1.0, double_support_cost=0.5)
  assert cost(antiphase, both) == 0.0
  assert cost(in_phase, both) == 4.0 + 0.5 * 4
  assert cost(dragging, both) == 0.5 * 8


def test_a_body_lying_on_the_floor_pays_the_torso_cost_every_step():
  lying = constructed(light=[2.0] * 5, torso=[True] * 5, work=[0.0] * 5,
                      height=[0.02] * 5)
  task = TaskSpec(torso_contact_cost=1.5)
  assert fitness_lib.score(lying, task) == 10.0 + 1.5 * 5


@pytest.fixture(scope='module')
def small_trial_with_terms():
  task = TaskSpec(n_steps=60, torso_contact_cost=2.0, energy_cost=0.5,
                  support_cost=1.0, double_support_cost=0.5)
  return task, jax.jit(centipede.make_trial(SMALL_BODY, task))


@pytest.mark.slow
def test_no_torque_does_no_work_and_work_is_reported(small_trial_with_terms,
                                                     genomes):
  task, trial = small_trial_with_terms
  fitness, trajectory = trial(genomes[:3])
  work = np.asarray(trajectory.hip_work)
  assert work.shape == (3, 60)
  assert np.all(work[ZERO] == 0.0)  # zero genome: zero torque
  assert np.all(work >= 0) and work[1:].sum(axis=1).min() > 0.1
  expected = fitness_lib.score(jax.tree.map(np.asarray, trajectory), task)
  np.testing.assert_allclose(fitness, expected, rtol=1e-6)


# ------------------------------------------------------------ controllers


def hand_genome(spec: ControllerSpec, w1: np.ndarray,
                w2: np.ndarray) -> np.ndarray:
  """f32[genome_size(spec)]: the network's weights w1 (I, H) and w2 (H, O),
  every bias and every oscillator gene 0."""
  genome = np.zeros(controller.genome_size(spec), np.float32)
  network = np.concatenate([np.ravel(w1), np.zeros(spec.n_hidden),
                            np.ravel(w2), np.zeros(controller.n_outputs(spec))])
  genome[:network.size] = network
  return genome


def clock_only_genome(spec: ControllerSpec, frequency_gene: float,
                      lag_gene: float) -> np.ndarray:
  """A genome whose network reads only the clock (sin phase -> hidden 0 ->
  left output; cos phase -> hidden 1 -> right output)."""
  h = spec.n_hidden
  w1 = np.zeros((controller.n_inputs(spec), h), np.float32)
  w1[controller.N_INPUTS, 0] = 1.0
  w1[controller.N_INPUTS + 1, 1] = 1.0
  w2 = np.zeros((h, 2), np.float32)
  w2[0, 0] = w2[1, 1] = 1.0
  genome = hand_genome(spec, w1, w2)
  genome[-2:] = frequency_gene, lag_gene
  return genome


@pytest.mark.parametrize('n_segments', [1, 2, 5, 50])
def test_a_positive_clock_lag_is_a_wave_from_head_to_tail(n_segments):
  spec = ControllerSpec(oscillator='clock')
  genome = clock_only_genome(spec, frequency_gene=0.3, lag_gene=0.4)
  frequency, lag = controller.clock(genome, spec)
  assert 0 < frequency < spec.clock_max_hz and 0 < lag < 0.5
  still = np.zeros((n_segments, 2), np.float32)

  def commands(time):
    return controller.leg_commands(genome, still, still, spec, time=time)

  now, later = commands(0.7), commands(0.7 + lag / frequency)
  # Segment i+1 does, lag cycles later, what segment i does now.
  np.testing.assert_allclose(later[1:], now[:-1], atol=2e-5)
  if n_segments > 1:
    assert not np.allclose(now[1:], now[:-1], atol=1e-3)


def test_clock_genes_follow_the_layout():
  spec = ControllerSpec(oscillator='clock', clock_max_hz=3.0)
  assert controller.genome_size(spec) == 20 * 20 + 20 + 40 + 2 + 2
  genome = np.zeros(controller.genome_size(spec), np.float32)
  genome[-2:] = [10.0, -10.0]
  frequency, lag = controller.clock(genome, spec)
  assert frequency == pytest.approx(3.0) and lag == pytest.approx(-0.5)
  with pytest.raises(ValueError, match='no clock genes'):
    controller.clock(np.zeros(422, np.float32), ControllerSpec())


def test_the_contact_input_reaches_the_network():
  spec = ControllerSpec(foot_contact=True)
  assert controller.n_inputs(spec) == 20
  h = spec.n_hidden
  w1 = np.zeros((20, h), np.float32)
  w1[18, 0] = w1[19, 1] = 2.0  # left foot -> hidden 0, right foot -> 1
  w2 = np.zeros((h, 2), np.float32)
  w2[0, 0] = w2[1, 1] = 1.0
  genome = hand_genome(spec, w1, w2)
  still = np.zeros((3, 2), np.float32)
  contact = np.array([[True, False], [False, True], [False, False]])
  commands = controller.leg_commands(genome, still, still, spec,
                                     contact=contact)
  np.testing.assert_array_equal(commands > 0.5, contact)
  np.testing.assert_array_equal(commands[~contact], 0.0)
  with pytest.raises(ValueError, match='needs contact'):
    controller.leg_commands(genome, still, still, spec)


COUPLED = ControllerSpec(oscillator='coupled')


def coupled_genes(genome, frequency=0.3, lag=0.4, coupling=-50.0,
                  reset=-50.0):
  """genome with its four oscillator genes set (-50: a strength of 0)."""
  genome = np.array(genome, np.float32)
  genome[-4:] = frequency, lag, coupling, reset
  return genome


def test_coupled_genes_follow_the_layout():
  assert controller.genome_size(COUPLED) == 20 * 20 + 20 + 40 + 2 + 4
  genome = coupled_genes(np.zeros(controller.genome_size(COUPLED)),
                         10.0, -10.0, 10.0, -10.0)
  frequency, lag = controller.clock(genome, COUPLED)
  strength, reset = controller.coupling(genome, COUPLED)
  assert (frequency, lag) == (pytest.approx(2.0), pytest.approx(-0.5))
  assert (strength, reset) == (pytest.approx(COUPLED.coupling_max),
                               pytest.approx(0.0, abs=1e-6))
  with pytest.raises(ValueError, match='no coupling genes'):
    controller.coupling(np.zeros(464, np.float32),
                        ControllerSpec(oscillator='clock'))


@pytest.mark.parametrize('oscillator', ['clock', 'coupled'])
def test_a_retrograde_wave_setting_keeps_every_lag_head_to_tail(oscillator):
  free = ControllerSpec(oscillator=oscillator, foot_contact=True)
  retrograde = dataclasses.replace(free, wave='retrograde')
  genome = np.zeros(controller.genome_size(free), np.float32)
  lag_gene = 1 - {'clock': controller.N_CLOCK_GENES,
                  'coupled': controller.N_COUPLED_GENES}[oscillator]
  lags = []
  for gene in (-20.0, -1.0, 0.0, 1.0, 20.0):
    genome[lag_gene] = gene
    free_lag = controller.clock(genome, free)[1]
    assert free_lag == np.float32(0.5) * np.tanh(np.float32(gene))
    lags.append(float(controller.clock(genome, retrograde)[1]))
  assert lags == sorted(lags) and lags[0] >= 0 and lags[-1] <= 0.5
  assert lags[2] == 0.25  # the free setting's lag 0 is the middle one here


ANTIPHASE = ControllerSpec(oscillator='coupled', foot_contact=True,
                           sides='antiphase')


def random_state(n_segments: int, seed: int):
  """(angles, velocities, contact, phases) of a body of n_segments."""
  rng = np.random.default_rng(seed)
  return (rng.uniform(-np.pi, np.pi, (n_segments, 2)).astype(np.float32),
          rng.normal(0, 5, (n_segments, 2)).astype(np.float32),
          rng.random((n_segments, 2)) < 0.5,
          rng.uniform(-np.pi, np.pi, n_segments).astype(np.float32))


def test_antiphase_sides_have_one_output_less():
  independent = dataclasses.replace(ANTIPHASE, sides='independent')
  h = ANTIPHASE.n_hidden
  assert controller.n_outputs(ANTIPHASE) == 1
  assert controller.genome_size(ANTIPHASE) == (
      controller.genome_size(independent) - h - 1) == 22 * h + h + h + 1 + 4
  params = controller.unpack(
      np.arange(controller.genome_size(ANTIPHASE), dtype=np.float32),
      ANTIPHASE)
  assert params.w2.shape == (h, 1) and params.b2.shape == (1,)


@pytest.mark.parametrize('n_segments', [1, 3, 50])
def test_antiphase_sides_drive_the_right_leg_as_the_mirrored_left(n_segments):
  genome = np.random.default_rng(1).normal(
      0, 1, controller.genome_size(ANTIPHASE)).astype(np.float32)
  angles, velocities, contact, phases = random_state(n_segments, 2)
  commands = controller.leg_commands(genome, angles, velocities, ANTIPHASE,
                                     contact=contact, phases=phases)
  assert commands.shape == (n_segments, 2)
  # The right leg does what the left would do on the mirrored body with its
  # phase half a cycle on, and the other way round.
  mirrored = controller.leg_commands(
      genome, angles[:, ::-1], velocities[:, ::-1], ANTIPHASE,
      contact=contact[:, ::-1], phases=phases + np.float32(np.pi))
  np.testing.assert_allclose(mirrored[:, 0], commands[:, 1], atol=1e-5)
  np.testing.assert_allclose(mirrored[:, 1], commands[:, 0], atol=1e-5)
  assert not np.allclose(commands[:, 0], commands[:, 1], atol=1e-3)


def test_antiphase_sides_put_the_legs_of_a_pair_half_a_cycle_apart():
  spec = ControllerSpec(oscillator='clock', sides='antiphase')
  h = spec.n_hidden
  w1 = np.zeros((controller.n_inputs(spec), h), np.float32)
  w1[controller.N_INPUTS, 0] = w1[controller.N_INPUTS + 1, 1] = 1.0
  w2 = np.array([[1.0], [0.5]] + [[0.0]] * (h - 2), np.float32)
  genome = hand_genome(spec, w1, w2)
  genome[-2:] = 0.3, 0.4
  frequency, _ = controller.clock(genome, spec)
  still = np.zeros((4, 2), np.float32)
  now = controller.leg_commands(genome, still, still, spec, time=0.7)
  later = controller.leg_commands(genome, still, still, spec,
                                  time=0.7 + 0.5 / frequency)
  np.testing.assert_allclose(later[:, 0], now[:, 1], atol=2e-5)
  np.testing.assert_allclose(later[:, 1], now[:, 0], atol=2e-5)
  assert np.abs(now[:, 0] - now[:, 1]).min() > 0.1


def test_antiphase_sides_run_the_same_in_numpy_and_jitted_jax():
  genome = np.random.default_rng(3).normal(
      0, 1, controller.genome_size(ANTIPHASE)).astype(np.float32)
  state = random_state(5, 4)

  def commands(genome, angles, velocities, contact, phases):
    return controller.leg_commands(genome, angles, velocities, ANTIPHASE,
                                   contact=contact, phases=phases)

  in_numpy = commands(genome, *state)
  assert isinstance(in_numpy, np.ndarray)
  np.testing.assert_allclose(jax.jit(commands)(genome, *state), in_numpy,
                             atol=1e-5)


TRACKING = dataclasses.replace(ANTIPHASE, phase_input='relative')


def phase_reader(spec: ControllerSpec) -> np.ndarray:
  """A genome whose network reads only the first relative-phase input
  (sin of the leg's lead on its phase -> hidden 0 -> -3 x the command)."""
  h = spec.n_hidden
  w1 = np.zeros((controller.n_inputs(spec), h), np.float32)
  w1[controller.N_INPUTS, 0] = 3.0
  w2 = np.zeros((h, controller.n_outputs(spec)), np.float32)
  w2[0, :] = -3.0
  return hand_genome(spec, w1, w2)


def test_relative_phase_inputs_are_each_leg_s_lead_on_its_phase():
  assert controller.n_inputs(TRACKING) == 18 + 4 + 2
  assert controller.genome_size(TRACKING) == 24 * 20 + 20 + 20 + 1 + 4
  independent = dataclasses.replace(TRACKING, sides='independent')
  h = independent.n_hidden
  w1 = np.zeros((24, h), np.float32)
  for k in range(4):  # sin L, cos L, sin R, cos R of the leads -> hidden k
    w1[18 + k, k] = 1.0
  w2 = np.zeros((h, 2), np.float32)
  w2[0, 0] = w2[2, 1] = 1.0  # the two sines -> left and right commands
  genome = hand_genome(independent, w1, w2)
  angles, velocities, contact, phases = random_state(3, 5)
  commands = controller.leg_commands(genome, angles, velocities, independent,
                                     contact=contact, phases=phases)
  lead = angles - np.stack([phases, phases + np.pi], axis=-1)
  np.testing.assert_allclose(commands, np.tanh(np.tanh(np.sin(lead))),
                             atol=1e-6)


def test_relative_phases_let_a_network_make_each_leg_follow_its_phase():
  genome = phase_reader(TRACKING)
  phases = np.array([0.3, -1.2, 2.8], np.float32)
  still = np.zeros((3, 2), np.float32)
  contact = np.zeros((3, 2), bool)

  def commands(lead):
    """The commands with the left leg lead rad ahead of its phase and the
    right leg lead ahead of its own, half a cycle on."""
    angles = np.stack([phases + lead, phases + np.pi + lead], axis=-1)
    return controller.leg_commands(genome, angles.astype(np.float32), still,
                                   TRACKING, contact=contact, phases=phases)

  np.testing.assert_allclose(commands(0.0), 0.0, atol=1e-5)
  assert (commands(0.4) < -0.5).all() and (commands(-0.4) > 0.5).all()


BUEHLER = dataclasses.replace(ANTIPHASE, phase_input='buehler')


def test_buehler_genes_follow_the_layout():
  assert controller.genome_size(BUEHLER) == (
      controller.genome_size(TRACKING) + 2) == 527
  genome = np.zeros(controller.genome_size(BUEHLER), np.float32)
  share, arc = controller.buehler(genome, BUEHLER)
  assert (share, arc) == (pytest.approx(0.5), pytest.approx(np.pi / 2))
  genome[-2:] = 20.0, -20.0
  share, arc = controller.buehler(genome, BUEHLER)
  assert (share, arc) == (pytest.approx(0.95), pytest.approx(0.0))
  # The oscillator's own genes come first, as without the Buehler clock.
  genome[-6:-2] = 0.3, 0.4, 0.5, 0.6
  tracking = np.delete(genome, [-2, -1])
  assert controller.clock(genome, BUEHLER) == controller.clock(tracking,
                                                               TRACKING)
  assert controller.coupling(genome, BUEHLER) == controller.coupling(
      tracking, TRACKING)
  with pytest.raises(ValueError, match='no Buehler clock genes'):
    controller.buehler(tracking, TRACKING)


def test_the_buehler_clock_sweeps_its_stance_arc_in_its_share_of_the_cycle():
  phase = np.linspace(-np.pi, np.pi, 7201)[:-1]
  share, arc = 0.7, 0.6
  angle = controller.buehler_angle(phase, share, arc)
  assert controller.buehler_angle(0.0, share, arc) == pytest.approx(0.0)
  turned = np.diff(np.unwrap(angle))
  assert (turned > 0).all() and turned.max() < 0.01  # increasing, continuous
  assert np.unwrap(angle)[-1] - np.unwrap(angle)[0] == pytest.approx(
      2 * np.pi, abs=0.01)
  wrapped = np.angle(np.exp(1j * angle))
  assert np.mean(np.abs(wrapped) <= arc) == pytest.approx(share, abs=1e-3)
  # Half the cycle over half the circle is the phase itself.
  np.testing.assert_allclose(
      np.exp(1j * controller.buehler_angle(phase, 0.5, np.pi / 2)),
      np.exp(1j * phase), atol=1e-9)


def test_the_buehler_clock_sets_the_angle_each_leg_is_led_to():
  genome = phase_reader(BUEHLER)
  genome[-2:] = 1.0, -0.5
  phases = np.array([0.3, -1.2, 2.8], np.float32)
  references = controller.leg_references(genome, phases, BUEHLER)
  share, arc = controller.buehler(genome, BUEHLER)
  np.testing.assert_allclose(
      references, controller.buehler_angle(
          np.stack([phases, phases + np.pi], axis=-1), share, arc))
  still = np.zeros((3, 2), np.float32)
  commands = controller.leg_commands(
      genome, references.astype(np.float32), still, BUEHLER,
      contact=np.zeros((3, 2), bool), phases=phases)
  np.testing.assert_allclose(commands, 0.0, atol=1e-5)


@pytest.mark.parametrize('field, default, value', [
    ('wave', 'free', 'retrograde'), ('sides', 'independent', 'antiphase'),
    ('phase_input', 'absolute', 'relative'),
    ('phase_input', 'absolute', 'buehler')])
def test_the_oscillator_settings_need_an_oscillator(field, default, value):
  with pytest.raises(ValueError, match=rf"ControllerSpec\.{field} must be "
                                       rf"'{default}' without an oscillator"):
    ControllerSpec(**{field: value})
  with pytest.raises(ValueError, match=rf'ControllerSpec\.{field} must be one '):
    ControllerSpec(oscillator='clock', **{field: 'sideways'})


@pytest.mark.parametrize('n_segments', [1, 2, 5, 50])
def test_uncoupled_oscillators_are_the_clock(n_segments):
  genome = coupled_genes(np.zeros(controller.genome_size(COUPLED)))
  frequency, lag = controller.clock(genome, COUPLED)
  phases = controller.initial_phases(genome, COUPLED, n_segments)
  contact = np.ones((n_segments, 2), bool)
  dt = 1 / 60
  for _ in range(30):
    phases = controller.advance_phases(phases, genome, contact, COUPLED, dt)
  clock = controller.clock_phases(frequency, lag, 30 * dt, n_segments)
  np.testing.assert_allclose(np.cos(phases), np.cos(clock), atol=1e-4)
  np.testing.assert_allclose(np.sin(phases), np.sin(clock), atol=1e-4)


@pytest.mark.parametrize('n_segments', [2, 5, 50])
def test_coupling_pulls_random_phases_into_the_retrograde_wave(n_segments):
  genome = coupled_genes(np.zeros(controller.genome_size(COUPLED)),
                         coupling=1.0)
  _, lag = controller.clock(genome, COUPLED)
  assert 0 < lag < 0.5  # a retrograde lag
  phases = np.random.default_rng(0).uniform(-np.pi, np.pi, n_segments)
  no_contact = np.zeros((n_segments, 2), bool)
  for _ in range(20000):  # a chain of 50 settles slowly (time ~ N^2 / K)
    phases = controller.advance_phases(phases, genome, no_contact, COUPLED,
                                       1 / 60)
  # Each segment ends lag cycles behind the one in front: the clock's wave.
  behind = np.angle(np.exp(1j * (phases[:-1] - phases[1:])))
  np.testing.assert_allclose(behind, 2 * np.pi * lag, atol=1e-3)


def test_a_foot_on_the_floor_resets_its_segment_s_phase():
  genome = coupled_genes(np.zeros(controller.genome_size(COUPLED)),
                         frequency=-50.0, reset=1.0)  # no turning, no coupling
  phases = np.array([1.0, -2.0, 2.5])
  contact = np.array([[True, False], [False, True], [False, False]])
  for _ in range(600):
    phases = controller.advance_phases(phases, genome, contact, COUPLED,
                                       1 / 60)
  # Left stance pulls toward 0, right stance toward pi; no contact, nothing.
  np.testing.assert_allclose(np.cos(phases[:2]), [1.0, -1.0], atol=1e-4)
  assert phases[2] == pytest.approx(2.5)


def test_the_phases_reach_the_network_and_are_required():
  genome = clock_only_genome(COUPLED, 0.0, 0.0)
  still = np.zeros((3, 2), np.float32)
  phases = np.array([0.5, -1.0, 2.0], np.float32)
  commands = controller.leg_commands(genome, still, still, COUPLED,
                                     phases=phases)
  # The test network's outputs are tanh(tanh(sin)) and tanh(tanh(cos)).
  np.testing.assert_allclose(commands[:, 0], np.tanh(np.tanh(np.sin(phases))),
                             atol=1e-6)
  np.testing.assert_allclose(commands[:, 1], np.tanh(np.tanh(np.cos(phases))),
                             atol=1e-6)
  with pytest.raises(ValueError, match='needs phases'):
    controller.leg_commands(genome, still, still, COUPLED)


def mjx_and_c_trials(spec: ControllerSpec, seed: int,
                     body: BodySpec = SMALL_BODY):
  """(MJX, C) trajectories of one random genome of ``spec``: 20 steps of
  ``body``, with the line search both engines agree on."""
  body = dataclasses.replace(body, linesearch_iterations=8)
  task = TaskSpec(n_steps=20)
  genome = np.asarray(jax.random.uniform(
      jax.random.key(seed), (controller.genome_size(spec),), minval=-1,
      maxval=1))
  _, mjx_trial = fitness_lib.replay(genome, body, task, spec)
  return mjx_trial, CReference(body, task, spec).run(genome).trajectory


@pytest.mark.slow
def test_mjx_and_c_agree_with_coupled_oscillators():
  mjx_trial, c_trial = mjx_and_c_trials(
      ControllerSpec(oscillator='coupled', foot_contact=True), seed=4)
  np.testing.assert_allclose(mjx_trial.leg_angles, c_trial.leg_angles,
                             atol=1e-3)


@pytest.mark.slow
def test_mjx_and_c_agree_with_antiphase_sides_and_the_buehler_clock():
  mjx_trial, c_trial = mjx_and_c_trials(BUEHLER, seed=6)
  np.testing.assert_allclose(mjx_trial.leg_angles, c_trial.leg_angles,
                             atol=1e-3)


def test_the_start_contacts_are_what_mjx_and_c_say():
  sim = rollout.build_simulation(SMALL_BODY, TaskSpec(n_steps=10))
  mjx_legs, _ = rollout.floor_contacts(sim, sim.start)
  np.testing.assert_array_equal(sim.start_leg_contact, np.asarray(mjx_legs))
  assert sim.start_leg_contact.all()  # the settled creature stands


@pytest.mark.slow
def test_mjx_and_c_agree_with_the_clock_and_contact_inputs():
  """Both engines feed the clock and the previous step's contacts the same
  way: over the first steps their trials agree."""
  mjx_trial, c_trial = mjx_and_c_trials(
      ControllerSpec(oscillator='clock', foot_contact=True), seed=3)
  np.testing.assert_allclose(mjx_trial.leg_angles, c_trial.leg_angles,
                             atol=1e-3)
  np.testing.assert_allclose(mjx_trial.hip_work, c_trial.hip_work,
                             rtol=0.05, atol=1e-4)


# ---------------------------------------------------------- compliant legs


def test_compliant_legs_put_each_foot_on_a_spring_slide():
  compiled = body_lib.compile_body(COMPLIANT)
  model = compiled.model
  for i in range(3):
    for side in 'LR':
      joint = model.joint(f'spring_{side}{i}')
      assert joint.type == mujoco.mjtJoint.mjJNT_SLIDE
      assert joint.stiffness == 400.0
      np.testing.assert_allclose(joint.range, [0, COMPLIANT.leg_spring_travel])
      assert model.body(f'foot_{side}{i}').mass == COMPLIANT.foot_mass
  assert model.nv == 6 + 2 * 3 + 2 * 3
  rigid = body_lib.compile_body(dataclasses.replace(COMPLIANT,
                                                    leg_spring_stiffness=0.0))
  assert compiled.mass == pytest.approx(rigid.mass + 6 * COMPLIANT.foot_mass)


def test_the_compliant_creature_stands_on_compressed_springs():
  compiled = body_lib.compile_body(COMPLIANT)
  start = rollout.settled_start(compiled, TaskSpec(settle_time=1.0))
  springs = np.array([start.qpos[compiled.model.joint(f'spring_{s}{i}').qposadr]
                      for i in range(3) for s in 'LR']).ravel()
  legs, torsos = compiled.floor_contacts(start)
  assert legs.all() and not torsos.any()
  weight_per_foot = compiled.weight / 6
  np.testing.assert_allclose(springs, weight_per_foot / 400.0, rtol=0.3)


def test_a_spring_too_stiff_for_the_step_is_refused():
  with pytest.raises(ValueError, match='leg_spring_stiffness must be small '
                                       'enough for the explicit spring'):
    BodySpec(leg_spring_stiffness=2000.0)
  with pytest.raises(ValueError, match='collision proxies'):
    BodySpec(leg_spring_stiffness=100.0, collision_proxies=False)
  # The stability check needs a valid step: a bad one is named first.
  with pytest.raises(ValueError, match=r'^BodySpec\.control_dt must be'):
    BodySpec(control_dt=float('nan'))


# ----------------------------------------------------------- passive trunk


def test_a_passive_trunk_chains_the_segments_on_pitch_and_yaw_hinges():
  spec = BodySpec(n_segments=3, trunk='passive', trunk_stiffness=0.7)
  compiled = body_lib.compile_body(spec)
  model = compiled.model
  for i in (1, 2):
    assert model.body(f'seg{i}').parentid == model.body(f'seg{i - 1}').id
    for name, axis in ((f'pitch{i}', [0, 1, 0]), (f'yaw{i}', [0, 0, 1])):
      joint = model.joint(name)
      assert joint.bodyid == model.body(f'seg{i}').id
      np.testing.assert_array_equal(joint.axis, axis)
      assert joint.stiffness == 0.7
  assert model.nv == 6 + 2 * 3 + 2 * 2
  rigid = body_lib.compile_body(BodySpec(n_segments=3))
  assert compiled.mass == pytest.approx(rigid.mass)
  start = rollout.settled_start(compiled, TaskSpec(settle_time=1.0))
  legs, torsos = compiled.floor_contacts(start)
  assert legs.all() and not torsos.any()
  # The hips are still found by name: their qpos follow the trunk hinges.
  assert compiled.hip_qpos.shape == (3, 2)
  assert len(set(compiled.hip_qpos.ravel().tolist())) == 6


def test_only_a_passive_trunk_compiles_without_the_algebraic_simplifier():
  assert rollout.compiler_options(BodySpec()) is None
  assert rollout.compiler_options(BodySpec(leg_spring_stiffness=400.0)) is None
  options = rollout.compiler_options(BodySpec(trunk='passive'))
  assert 'algsimp' in options['xla_disable_hlo_passes'].split(',')


@pytest.mark.slow
def test_mjx_and_c_agree_on_a_passive_trunk():
  """The trunk's program, compiled with its own XLA options, is still the
  physics C MuJoCo computes."""
  body = dataclasses.replace(SMALL_BODY, trunk='passive', trunk_stiffness=0.7)
  mjx_trial, c_trial = mjx_and_c_trials(
      ControllerSpec(oscillator='clock', foot_contact=True), seed=5, body=body)
  np.testing.assert_allclose(mjx_trial.leg_angles, c_trial.leg_angles,
                             atol=1e-3)
  np.testing.assert_allclose(mjx_trial.qpos, c_trial.qpos, atol=1e-3)


# ------------------------------------------------------------ rough terrain

ROUGH = TaskSpec(n_steps=30, terrain_amplitude=0.02, terrain_seed=4)


def test_the_terrain_is_seeded_and_spans_the_body_and_the_light():
  from centipede import terrain
  field = terrain.heightfield(SMALL_BODY, ROUGH)
  again = terrain.heightfield(SMALL_BODY, ROUGH)
  other = terrain.heightfield(SMALL_BODY, dataclasses.replace(
      ROUGH, terrain_seed=5))
  np.testing.assert_array_equal(field.heights, again.heights)
  assert not np.array_equal(field.heights, other.heights)
  assert field.heights.min() >= 0 and field.heights.max() <= 1
  assert field.heights.max() - field.heights.min() > 0.5
  x_min = field.centre[0] - field.half_size[0]
  x_max = field.centre[0] + field.half_size[0]
  assert x_min < -3 * SMALL_BODY.segment_spacing and x_max > 2.0
  assert terrain.heightfield(SMALL_BODY, TaskSpec()) is None  # flat: paper


def test_the_heightfield_compiles_and_matches_its_heights():
  from centipede import terrain
  compiled = body_lib.compile_body(SMALL_BODY, ROUGH)
  model = compiled.model
  assert model.geom('floor').type == mujoco.mjtGeom.mjGEOM_HFIELD
  field = terrain.heightfield(SMALL_BODY, ROUGH)
  data = mujoco.MjData(model)
  mujoco.mj_forward(model, data)
  for x, y in [(0.4, 0.3), (1.5, -0.6), (-0.25, 0.1)]:
    hit = np.zeros(1, np.int32)
    distance = mujoco.mj_ray(model, data, np.array([x, y, 1.0]),
                             np.array([0.0, 0.0, -1.0]), None, 1, -1, hit)
    assert hit[0] == model.geom('floor').id
    assert 1.0 - distance == pytest.approx(float(field.height_at(x, y)),
                                           abs=1e-6)


def test_the_creature_rests_on_the_terrain():
  compiled = body_lib.compile_body(SMALL_BODY, ROUGH)
  start = rollout.settled_start(compiled, ROUGH)
  legs, torsos = compiled.floor_contacts(start)
  assert legs.sum() >= 2 and not torsos.any()
  assert np.abs(start.qvel).max() == 0.0  # settled, then stopped
  # Left alone for another half second it stays up on its feet (its free
  # legs may roll it a little down a slope, but it neither sinks nor falls).
  data = mujoco.MjData(compiled.model)
  mujoco.mj_copyData(data, compiled.model, start)
  for _ in range(round(0.5 / compiled.model.opt.timestep)):
    mujoco.mj_step(compiled.model, data)
  assert data.qpos[2] == pytest.approx(start.qpos[2], abs=2e-3)
  assert not compiled.floor_contacts(data)[1].any()
  # It stands higher than on the flat floor only by the ground under it.
  flat = rollout.settled_start(body_lib.compile_body(SMALL_BODY), ROUGH)
  assert 0 < start.qpos[2] - flat.qpos[2] < ROUGH.terrain_amplitude + 2e-3


@pytest.mark.slow
def test_mjx_matches_c_on_the_terrain(genomes):
  """MJX's heightfield contacts are computed differently from C MuJoCo's,
  so on rough ground the two trials part sooner than on the flat floor
  (measured: head within 6 um and hips within 3e-4 rad over the first 10
  steps, head 4 mm apart by step 30):
  they must agree closely at first and score alike over a second."""
  body = dataclasses.replace(SMALL_BODY, linesearch_iterations=8)
  task = dataclasses.replace(ROUGH, n_steps=60)
  genome = np.asarray(genomes[1])
  mjx_fitness, mjx_trial = fitness_lib.replay(genome, body, task)
  c_fitness, c_trial = CReference(body, task).run(genome)
  np.testing.assert_allclose(mjx_trial.head_position[:10],
                             c_trial.head_position[:10], atol=2e-5)
  np.testing.assert_allclose(mjx_trial.leg_angles[:10],
                             c_trial.leg_angles[:10], atol=1e-3)
  assert mjx_fitness == pytest.approx(c_fitness, rel=5e-3)
  assert np.abs(np.diff(c_trial.head_position[:, 2])).sum() > 1e-3


def test_an_ellipsoid_torso_is_refused_on_rough_terrain():
  from centipede.config import RunConfig
  with pytest.raises(ValueError, match='torso_proxy must be capsule on rough '
                                       'terrain'):
    RunConfig(body=BodySpec(torso_proxy='ellipsoid'),
              task=TaskSpec(terrain_amplitude=0.01))
