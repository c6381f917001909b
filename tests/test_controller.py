"""The segment controller: the shared MLP (genome layout, inputs, padding,
any body size), its option tables and their dynamics (the clock, the
coupled oscillators, the foot-contact input, antiphase sides, the relative
and Buehler phase inputs, the tracking law), in JAX and NumPy, one body or a
batch."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from centipede import controller
from centipede.config import ControllerSpec
from conftest import commands, hand_genome, set_genes


def _random(key, shape, scale=1.0):
  return scale * jax.random.normal(jax.random.key(key), shape)


def test_paper_genome_has_422_genes():
  assert controller.genome_size() == 422
  assert controller.genome_size(ControllerSpec(n_hidden=5)) == 18 * 5 + 5 + 10 + 2


def test_unpack_follows_the_spec_layout():
  genome = jnp.arange(422, dtype=jnp.float32)
  params = controller.unpack(genome)
  assert params.w1.shape == (18, 20) and params.b1.shape == (20,)
  assert params.w2.shape == (20, 2) and params.b2.shape == (2,)
  assert params.w1[0, 1] == 1 and params.w1[1, 0] == 20  # row-major
  assert params.b1[0] == 360
  assert params.w2[0, 1] == 381 and params.w2[1, 0] == 382
  assert list(params.b2) == [420, 421]


def test_unpack_rejects_wrong_length():
  with pytest.raises(ValueError, match=r'\(422,\).*\(421,\)'):
    controller.unpack(jnp.zeros(421))


def test_observations_order_and_zero_padding():
  angles = jnp.array([[0.0, np.pi / 2], [np.pi, 0.3], [-0.2, 1.0]])
  velocities = jnp.array([[10.0, -5.0], [0.0, 1.0], [2.0, 3.0]])
  spec = ControllerSpec(velocity_scale=0.1)
  obs = controller.observations(angles, velocities, spec)
  assert obs.shape == (3, 18)
  # segment 0, itself: [sin L, cos L, w L, sin R, cos R, w R]
  np.testing.assert_allclose(obs[0, 6:12], [0, 1, 1, 1, 0, -0.5], atol=1e-6)
  np.testing.assert_array_equal(obs[0, :6], 0)  # nothing before the head
  np.testing.assert_array_equal(obs[2, 12:], 0)  # nothing after the tail
  np.testing.assert_array_equal(obs[1, :6], obs[0, 6:12])  # front = i - 1
  np.testing.assert_array_equal(obs[1, 12:], obs[2, 6:12])  # behind = i + 1


def test_single_segment_sees_only_itself():
  obs = controller.observations(jnp.ones((1, 2)), jnp.ones((1, 2)))
  assert obs.shape == (1, 18)
  np.testing.assert_array_equal(obs[0, :6], 0)
  np.testing.assert_array_equal(obs[0, 12:], 0)
  assert np.all(obs[0, 6:12] != 0)


@pytest.mark.parametrize('n_segments', [1, 3, 50])
def test_one_genome_drives_any_body(n_segments):
  genome = _random(0, (422,))
  angles, velocities = _random(1, (n_segments, 2)), _random(2, (n_segments, 2))
  driven = commands(genome, angles, velocities)
  assert driven.shape == (n_segments, 2)
  assert np.all(np.abs(driven) <= 1)


def test_every_segment_shares_one_network():
  """Interior segments in the same state, with neighbours in the same state,
  get the same command; the ends differ only by their zero padding."""
  genome = _random(3, (422,))
  angles = jnp.tile(jnp.array([[0.4, -1.1]]), (50, 1))
  velocities = jnp.tile(jnp.array([[3.0, 2.0]]), (50, 1))
  driven = np.asarray(commands(genome, angles, velocities))
  np.testing.assert_allclose(driven[1:-1], np.broadcast_to(driven[1], (48, 2)),
                             rtol=1e-6)
  assert not np.allclose(driven[0], driven[1])


def test_mlp_matches_numpy():
  genome = _random(4, (422,))
  inputs = _random(5, (7, 18))
  p = controller.unpack(genome)
  expected = np.tanh(np.tanh(np.asarray(inputs) @ np.asarray(p.w1)
                             + np.asarray(p.b1)) @ np.asarray(p.w2)
                     + np.asarray(p.b2))
  np.testing.assert_allclose(controller.mlp(p, inputs), expected, rtol=1e-5,
                             atol=1e-6)


def test_zero_genome_commands_nothing():
  driven = commands(jnp.zeros(422), _random(6, (8, 2)), _random(7, (8, 2)))
  np.testing.assert_array_equal(driven, 0)


def test_jit_equals_eager():
  genome = _random(8, (422,))
  angles, velocities = _random(9, (8, 2)), _random(10, (8, 2))
  eager = commands(genome, angles, velocities)
  jitted = jax.jit(commands)(genome, angles, velocities)
  np.testing.assert_allclose(eager, jitted, rtol=1e-6, atol=1e-7)


def test_numpy_inputs_run_the_same_controller_in_numpy():
  """The C reference drives MuJoCo with NumPy arrays: the same function then
  computes in NumPy, and agrees with JAX to float32 rounding."""
  genome = np.asarray(_random(11, (422,)))
  angles = np.asarray(_random(12, (5, 2)))
  velocities = np.asarray(_random(13, (5, 2)))
  in_numpy = commands(genome, angles, velocities)
  assert isinstance(in_numpy, np.ndarray) and in_numpy.dtype == np.float32
  in_jax = commands(jnp.asarray(genome), angles, velocities)
  assert isinstance(in_jax, jax.Array)
  np.testing.assert_allclose(in_numpy, in_jax, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize('hinges', [1, 2])
@pytest.mark.parametrize('n_segments', [1, 4])
def test_numpy_builds_the_inputs_and_outputs_of_the_plain_formulas(
    hinges, n_segments):
  """In NumPy the observations are written into one array and the network
  computes in place: the numbers of the plain formulas, bit for bit, for a
  batch, any body length and stepping legs' hinges."""
  spec = ControllerSpec()
  rng = np.random.default_rng(2)
  angles, velocities = (rng.normal(size=(3, n_segments, 2 * hinges))
                        .astype(np.float32) for _ in range(2))
  features = np.stack([np.sin(angles), np.cos(angles),
                       spec.velocity_scale * velocities], axis=-1
                      ).reshape(3, n_segments, 6 * hinges)
  padded = np.pad(features, ((0, 0), (1, 1), (0, 0)))
  expected = np.concatenate([padded[:, :-2], padded[:, 1:-1], padded[:, 2:]],
                            axis=-1)
  inputs = controller.observations(angles, velocities, spec)
  assert inputs.dtype == np.float32
  np.testing.assert_array_equal(inputs, expected)
  genomes = rng.normal(size=(3, controller.genome_size(spec, hinges))
                       ).astype(np.float32)
  p = controller.unpack(genomes, spec, hinges)
  hidden = np.tanh(inputs @ p.w1 + p.b1[:, None, :])
  np.testing.assert_array_equal(controller.mlp(p, inputs),
                                np.tanh(hidden @ p.w2 + p.b2[:, None, :]))


def test_bad_controller_spec():
  with pytest.raises(ValueError, match=r'ControllerSpec\.n_hidden .*0'):
    ControllerSpec(n_hidden=0)
  with pytest.raises(ValueError, match=r'ControllerSpec\.velocity_scale'):
    ControllerSpec(velocity_scale=-1.0)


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
  return set_genes(hand_genome(spec, w1, w2), spec,
                   frequency=frequency_gene, lag=lag_gene)


@pytest.mark.parametrize('n_segments', [1, 2, 5, 50])
def test_a_positive_clock_lag_is_a_wave_from_head_to_tail(n_segments):
  spec = ControllerSpec(oscillator='clock')
  genome = clock_only_genome(spec, frequency_gene=0.3, lag_gene=0.4)
  frequency, lag = controller.clock(genome, spec)
  assert 0 < frequency < spec.clock_max_hz and 0 < lag < 0.5
  still = np.zeros((n_segments, 2), np.float32)

  def at(time):
    return commands(genome, still, still, spec, time=time)

  now, later = at(0.7), at(0.7 + lag / frequency)
  # Segment i+1 does, lag cycles later, what segment i does now.
  np.testing.assert_allclose(later[1:], now[:-1], atol=2e-5)
  if n_segments > 1:
    assert not np.allclose(now[1:], now[:-1], atol=1e-3)


def test_clock_genes_follow_the_layout():
  spec = ControllerSpec(oscillator='clock', clock_max_hz=3.0)
  assert controller.genome_size(spec) == 20 * 20 + 20 + 40 + 2 + 2
  genome = set_genes(np.zeros(controller.genome_size(spec)), spec,
                     frequency=10.0, lag=-10.0)
  assert [name for name, _ in controller.layout(spec)][-2:] == ['frequency',
                                                               'lag']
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
  driven = commands(genome, still, still, spec, contact=contact)
  np.testing.assert_array_equal(driven > 0.5, contact)
  np.testing.assert_array_equal(driven[~contact], 0.0)


COUPLED = ControllerSpec(oscillator='coupled')


def coupled_genes(genome, frequency=0.3, lag=0.4, coupling=-50.0,
                  reset=-50.0):
  """genome with its four oscillator genes set (-50: a strength of 0)."""
  return set_genes(genome, COUPLED, frequency=frequency, lag=lag,
                   coupling=coupling, reset=reset)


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
  lags = []
  for gene in (-20.0, -1.0, 0.0, 1.0, 20.0):
    genome = set_genes(genome, free, lag=gene)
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
  driven = commands(genome, angles, velocities, ANTIPHASE, contact=contact,
                    phases=phases)
  assert driven.shape == (n_segments, 2)
  # The right leg does what the left would do on the mirrored body with its
  # phase half a cycle on, and the other way round.
  mirrored = commands(
      genome, angles[:, ::-1], velocities[:, ::-1], ANTIPHASE,
      contact=contact[:, ::-1], phases=phases + np.float32(np.pi))
  np.testing.assert_allclose(mirrored[:, 0], driven[:, 1], atol=1e-5)
  np.testing.assert_allclose(mirrored[:, 1], driven[:, 0], atol=1e-5)
  assert not np.allclose(driven[:, 0], driven[:, 1], atol=1e-3)


def test_antiphase_sides_put_the_legs_of_a_pair_half_a_cycle_apart():
  spec = ControllerSpec(oscillator='clock', sides='antiphase')
  h = spec.n_hidden
  w1 = np.zeros((controller.n_inputs(spec), h), np.float32)
  w1[controller.N_INPUTS, 0] = w1[controller.N_INPUTS + 1, 1] = 1.0
  w2 = np.array([[1.0], [0.5]] + [[0.0]] * (h - 2), np.float32)
  genome = set_genes(hand_genome(spec, w1, w2), spec, frequency=0.3, lag=0.4)
  frequency, _ = controller.clock(genome, spec)
  still = np.zeros((4, 2), np.float32)
  now = commands(genome, still, still, spec, time=0.7)
  later = commands(genome, still, still, spec,
                                  time=0.7 + 0.5 / frequency)
  np.testing.assert_allclose(later[:, 0], now[:, 1], atol=2e-5)
  np.testing.assert_allclose(later[:, 1], now[:, 0], atol=2e-5)
  assert np.abs(now[:, 0] - now[:, 1]).min() > 0.1


def test_antiphase_sides_run_the_same_in_numpy_and_jitted_jax():
  genome = np.random.default_rng(3).normal(
      0, 1, controller.genome_size(ANTIPHASE)).astype(np.float32)
  state = random_state(5, 4)

  def drive(genome, angles, velocities, contact, phases):
    return commands(genome, angles, velocities, ANTIPHASE, contact=contact,
                    phases=phases)

  in_numpy = drive(genome, *state)
  assert isinstance(in_numpy, np.ndarray)
  np.testing.assert_allclose(jax.jit(drive)(genome, *state), in_numpy,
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
  driven = commands(genome, angles, velocities, independent,
                    contact=contact, phases=phases)
  lead = angles - np.stack([phases, phases + np.pi], axis=-1)
  np.testing.assert_allclose(driven, np.tanh(np.tanh(np.sin(lead))),
                             atol=1e-6)


def test_relative_phases_let_a_network_make_each_leg_follow_its_phase():
  genome = phase_reader(TRACKING)
  phases = np.array([0.3, -1.2, 2.8], np.float32)
  still = np.zeros((3, 2), np.float32)
  contact = np.zeros((3, 2), bool)

  def leading(lead):
    """The commands with the left leg lead rad ahead of its phase and the
    right leg lead ahead of its own, half a cycle on."""
    angles = np.stack([phases + lead, phases + np.pi + lead], axis=-1)
    return commands(genome, angles.astype(np.float32), still, TRACKING,
                    contact=contact, phases=phases)

  np.testing.assert_allclose(leading(0.0), 0.0, atol=1e-5)
  assert (leading(0.4) < -0.5).all() and (leading(-0.4) > 0.5).all()


BUEHLER = dataclasses.replace(ANTIPHASE, phase_input='buehler')


def test_buehler_genes_follow_the_layout():
  assert controller.genome_size(BUEHLER) == (
      controller.genome_size(TRACKING) + 2) == 527
  genome = np.zeros(controller.genome_size(BUEHLER), np.float32)
  share, arc = controller.buehler(genome, BUEHLER)
  assert (share, arc) == (pytest.approx(0.5), pytest.approx(np.pi / 2))
  genome = set_genes(genome, BUEHLER, stance_share=20.0, half_arc=-20.0)
  share, arc = controller.buehler(genome, BUEHLER)
  assert (share, arc) == (pytest.approx(0.95), pytest.approx(0.0))
  # The oscillator's own genes come first, as without the Buehler clock.
  genome = set_genes(genome, BUEHLER, frequency=0.3, lag=0.4, coupling=0.5,
                     reset=0.6)
  tracking = np.delete(genome, [controller.gene_index(BUEHLER, 'stance_share'),
                                controller.gene_index(BUEHLER, 'half_arc')])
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
  genome = set_genes(phase_reader(BUEHLER), BUEHLER, stance_share=1.0,
                     half_arc=-0.5)
  phases = np.array([0.3, -1.2, 2.8], np.float32)
  references = controller.leg_references(genome, phases, BUEHLER)
  share, arc = controller.buehler(genome, BUEHLER)
  np.testing.assert_allclose(
      references, controller.buehler_angle(
          np.stack([phases, phases + np.pi], axis=-1), share, arc))
  still = np.zeros((3, 2), np.float32)
  driven = commands(genome, references.astype(np.float32), still, BUEHLER,
                    phases=phases)
  np.testing.assert_allclose(driven, 0.0, atol=1e-5)


@pytest.mark.parametrize('field, default, value', [
    ('wave', 'free', 'retrograde'), ('sides', 'independent', 'antiphase'),
    ('phase_input', 'absolute', 'relative'),
    ('phase_input', 'absolute', 'buehler'), ('law', 'network', 'tracking')])
def test_the_oscillator_settings_need_an_oscillator(field, default, value):
  with pytest.raises(ValueError, match=rf"ControllerSpec\.{field} must be "
                                       rf"'{default}' without an oscillator"):
    ControllerSpec(**{field: value})
  with pytest.raises(ValueError, match=rf'ControllerSpec\.{field} must be one '):
    ControllerSpec(oscillator='clock', **{field: 'sideways'})


@pytest.mark.parametrize('spec', [TRACKING, BUEHLER],
                         ids=['relative', 'buehler'])
def test_the_tracking_law_is_the_two_weight_network_it_stands_for(spec):
  """The fixed law gives the commands of the network that reads only sin of
  each leg's lead (gain 3 into a hidden unit, -3 out), whatever the
  genome's own network genes."""
  rng = np.random.default_rng(11)
  evolved = rng.normal(0, 1, controller.genome_size(spec)).astype(np.float32)
  oscillator = {name: evolved[controller.gene_index(spec, name)]
                for name, _ in controller.layout(spec)[4:]}
  reader = set_genes(phase_reader(spec), spec, **oscillator)
  law = dataclasses.replace(spec, law='tracking', tracking_gain=3.0)
  angles, velocities, contact, phases = random_state(5, 12)
  tracked = commands(evolved, angles, velocities, law, contact=contact,
                     phases=phases)
  np.testing.assert_allclose(
      tracked, commands(reader, angles, velocities, spec, contact=contact,
                        phases=phases), atol=1e-5)
  assert np.abs(tracked).max() > 0.5
  jitted = jax.jit(lambda *state: commands(evolved, *state[:2], law,
                                           contact=state[2],
                                           phases=state[3]))
  np.testing.assert_allclose(jitted(angles, velocities, contact, phases),
                             tracked, atol=1e-5)


def test_a_zero_network_keeps_the_oscillator_and_commands_nothing():
  rng = np.random.default_rng(4)
  genome = rng.normal(0, 1, controller.genome_size(BUEHLER)).astype(
      np.float32)
  zeroed = controller.zero_network(genome, BUEHLER)
  network = controller.unpack(zeroed, BUEHLER)
  assert all(not np.any(block) for block in network)
  assert all(zeroed[controller.gene_index(BUEHLER, name)]
             == genome[controller.gene_index(BUEHLER, name)]
             for name, _ in controller.layout(BUEHLER)[4:])
  angles, velocities, contact, phases = random_state(3, 6)
  np.testing.assert_array_equal(
      commands(zeroed, angles, velocities, BUEHLER, contact=contact,
               phases=phases), 0.0)
  with pytest.raises(ValueError, match='genome must have shape'):
    controller.zero_network(genome[:-1], BUEHLER)


def test_the_tracking_law_turns_each_leg_toward_its_phase():
  """With the clock's absolute phases, each leg is driven toward its phase
  (the right leg's half a cycle on), -tanh(3 tanh(k sin(lead))), on either
  side, and the network's genes do nothing."""
  spec = ControllerSpec(oscillator='clock', law='tracking',
                        tracking_gain=10.0)
  genome = set_genes(np.random.default_rng(2).normal(
      0, 1, controller.genome_size(spec)), spec, frequency=0.3, lag=0.4)
  frequency, lag = controller.clock(genome, spec)
  phases = 2 * np.pi * (frequency * 0.7 - lag * np.arange(4))
  lead = np.array([[0.2, -0.1], [-0.5, 0.05], [1.0, -2.0], [0.0, 3.0]],
                  np.float32)
  angles = (np.stack([phases, phases + np.pi], axis=-1) + lead).astype(
      np.float32)
  still = np.zeros((4, 2), np.float32)
  driven = commands(genome, angles, still, spec, time=0.7)
  np.testing.assert_allclose(
      driven, -np.tanh(3 * np.tanh(10 * np.sin(lead))), atol=1e-4)
  other = set_genes(np.zeros(controller.genome_size(spec)), spec,
                    frequency=0.3, lag=0.4)
  np.testing.assert_allclose(commands(other, angles, still, spec, time=0.7),
                             driven, atol=1e-6)


@pytest.mark.parametrize('n_segments', [1, 2, 5, 50])
def test_uncoupled_oscillators_are_the_clock(n_segments):
  genome = coupled_genes(np.zeros(controller.genome_size(COUPLED)))
  frequency, lag = controller.clock(genome, COUPLED)
  genes = controller.split_genes(genome, COUPLED)
  phases = controller.init(genome, COUPLED, n_segments).phases
  contact = np.ones((n_segments, 2), bool)
  dt = 1 / 60
  for _ in range(30):
    phases = controller.advance_phases(genes, COUPLED, phases, contact, dt)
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
  genes = controller.split_genes(genome, COUPLED)
  for _ in range(20000):  # a chain of 50 settles slowly (time ~ N^2 / K)
    phases = controller.advance_phases(genes, COUPLED, phases, no_contact,
                                       1 / 60)
  # Each segment ends lag cycles behind the one in front: the clock's wave.
  behind = np.angle(np.exp(1j * (phases[:-1] - phases[1:])))
  np.testing.assert_allclose(behind, 2 * np.pi * lag, atol=1e-3)


def test_a_foot_on_the_floor_resets_its_segment_s_phase():
  genome = coupled_genes(np.zeros(controller.genome_size(COUPLED)),
                         frequency=-50.0, reset=1.0)  # no turning, no coupling
  phases = np.array([1.0, -2.0, 2.5])
  contact = np.array([[True, False], [False, True], [False, False]])
  genes = controller.split_genes(genome, COUPLED)
  for _ in range(600):
    phases = controller.advance_phases(genes, COUPLED, phases, contact, 1 / 60)
  # Left stance pulls toward 0, right stance toward pi; no contact, nothing.
  np.testing.assert_allclose(np.cos(phases[:2]), [1.0, -1.0], atol=1e-4)
  assert phases[2] == pytest.approx(2.5)


def test_the_phases_reach_the_network():
  genome = clock_only_genome(COUPLED, 0.0, 0.0)
  still = np.zeros((3, 2), np.float32)
  phases = np.array([0.5, -1.0, 2.0], np.float32)
  driven = commands(genome, still, still, COUPLED, phases=phases)
  # The test network's outputs are tanh(tanh(sin)) and tanh(tanh(cos)).
  np.testing.assert_allclose(driven[:, 0], np.tanh(np.tanh(np.sin(phases))),
                             atol=1e-6)
  np.testing.assert_allclose(driven[:, 1], np.tanh(np.tanh(np.cos(phases))),
                             atol=1e-6)


def test_the_coupled_phases_move_on_between_steps_and_start_as_the_clock():
  """init gives the clock's phases at time 0; each later step first moves
  them on by one Euler step with the contact it observes."""
  genome = coupled_genes(np.zeros(controller.genome_size(COUPLED)),
                         coupling=0.0, reset=0.0)
  genes = controller.split_genes(genome, COUPLED)
  state = controller.init(genome, COUPLED, 4)
  frequency, lag = controller.clock(genome, COUPLED)
  np.testing.assert_array_equal(
      state.phases, controller.clock_phases(frequency, lag, 0.0, 4))
  still = np.zeros((4, 2), np.float32)
  contact = np.array([[True, False]] * 4)
  first = controller.Observation(still, still, contact, 0.0, 1 / 60)
  _, after_first = controller.step(genome, COUPLED, state, first)
  np.testing.assert_array_equal(after_first.phases, state.phases)
  second = first._replace(time=1 / 60)
  _, after_second = controller.step(genome, COUPLED, after_first, second)
  np.testing.assert_array_equal(
      after_second.phases, controller.advance_phases(
          genes, COUPLED, state.phases, contact, 1 / 60))
  for spec in (ControllerSpec(), ControllerSpec(oscillator='clock')):
    empty = controller.init(np.zeros(controller.genome_size(spec)), spec, 4)
    assert empty.phases.shape == (0,)


@pytest.mark.parametrize('spec', [
    ControllerSpec(), ControllerSpec(oscillator='clock', foot_contact=True),
    ANTIPHASE, BUEHLER, dataclasses.replace(BUEHLER, law='tracking')],
    ids=['paper', 'clock', 'antiphase', 'buehler', 'tracking'])
def test_a_batch_is_each_individual_in_one_call(spec):
  """The native engine's one NumPy call per control step for a whole
  population gives each individual's own commands and state."""
  rng = np.random.default_rng(7)
  genomes = rng.normal(0, 1, (4, controller.genome_size(spec))).astype(
      np.float32)
  angles = rng.uniform(-3, 3, (4, 5, 2)).astype(np.float32)
  velocities = rng.normal(0, 5, (4, 5, 2)).astype(np.float32)
  contact = rng.random((4, 5, 2)) < 0.5
  state = controller.init(genomes, spec, 5)
  observation = controller.Observation(angles, velocities, contact, 0.5,
                                       1 / 60)
  batch, batch_state = controller.step(genomes, spec, state, observation)
  for i in range(4):
    one = controller.Observation(angles[i], velocities[i], contact[i], 0.5,
                                 1 / 60)
    single, single_state = controller.step(
        genomes[i], spec, controller.init(genomes[i], spec, 5), one)
    np.testing.assert_allclose(batch[i], single, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(batch_state.phases[i], single_state.phases,
                               rtol=1e-6, atol=1e-6)


def test_the_tables_name_what_the_config_accepts_and_derive_the_layout():
  from centipede import config
  assert tuple(controller.OSCILLATORS) == config.OSCILLATORS
  assert tuple(controller.PHASE_INPUTS) == config.PHASE_INPUTS
  assert tuple(controller.LAWS) == config.LAWS
  spec = dataclasses.replace(BUEHLER, n_hidden=3)
  names = [name for name, _ in controller.layout(spec)]
  assert names == ['w1', 'b1', 'w2', 'b2', 'frequency', 'lag', 'coupling',
                   'reset', 'stance_share', 'half_arc']
  assert controller.gene_index(spec, 'half_arc') == (
      controller.genome_size(spec) - 1)
  with pytest.raises(ValueError, match="no gene 'coupling'"):
    controller.gene_index(ControllerSpec(oscillator='clock'), 'coupling')


# --- per-leg oscillators: nothing couples them -----------------------------

PER_LEG = ControllerSpec(oscillator='per_leg', foot_contact=True)


def per_leg_genes(genome, frequency=0.3, feedback=0.5, hinges=1):
  genome = np.array(genome, np.float32)
  for name, value in (('frequency', frequency), ('feedback', feedback)):
    genome[..., controller.gene_index(PER_LEG, name, hinges)] = value
  return genome


@pytest.mark.parametrize('n_segments, hinges', [(2, 1), (5, 2)])
def test_the_per_leg_start_carries_no_lag_and_no_side_offset(n_segments,
                                                             hinges):
  """Whatever the genome, every leg's phase starts at the same value: no
  lag from segment to segment, no left-right offset."""
  genomes = np.random.default_rng(0).normal(
      size=(6, controller.genome_size(PER_LEG, hinges))).astype(np.float32)
  state = controller.init(genomes, PER_LEG, n_segments, hinges)
  assert state.phases.shape == (6, n_segments, 2)
  assert np.all(state.phases == state.phases[:, :1, :1])
  assert np.all(state.phases == 0)


def test_a_legs_phase_moves_with_its_own_foot_alone():
  """Changing one foot's contact changes that leg's phase and no other; a
  foot in the air lets its phase run at 2 pi f; a loaded one is pulled
  toward 3 pi / 2 by sigma cos(phi)."""
  genome = per_leg_genes(np.zeros(controller.genome_size(PER_LEG)))
  genes = controller.split_genes(genome, PER_LEG)
  frequency, sigma = controller.feedback_parameters(genes, PER_LEG)
  phases = np.array([[0.3, -1.0], [2.0, 0.7], [-2.5, 1.5]], np.float32)
  air = np.zeros((3, 2), bool)
  free = controller.advance_leg_phases(genes, PER_LEG, phases, air, 0.01)
  np.testing.assert_allclose(free - phases, 2 * np.pi * frequency * 0.01,
                             rtol=1e-5)
  for segment in range(3):
    for side in range(2):
      touch = air.copy()
      touch[segment, side] = True
      moved = controller.advance_leg_phases(genes, PER_LEG, phases, touch,
                                            0.01)
      differs = moved != free
      assert differs[segment, side] and differs.sum() == 1
      np.testing.assert_allclose(
          free[segment, side] - moved[segment, side],
          0.01 * sigma * np.cos(phases[segment, side]), rtol=1e-4)
  assert sigma > 0


def test_per_leg_phases_advance_between_steps_and_feed_the_network():
  """The State carries a phase a leg; the network sees its segment's two
  (sin, cos) with the contacts, 4 + 2 inputs beyond the paper's 18."""
  assert controller.n_inputs(PER_LEG) == 18 + 4 + 2
  genome = per_leg_genes(np.random.default_rng(1).normal(
      size=controller.genome_size(PER_LEG)).astype(np.float32))
  state = controller.init(genome, PER_LEG, 3)
  contact = np.array([[True, False], [False, False], [False, True]])
  observation = controller.Observation(
      np.zeros((3, 2), np.float32), np.zeros((3, 2), np.float32), contact,
      0.0, 1 / 60)
  _, state = controller.step(genome, PER_LEG, state, observation)
  assert np.all(state.phases == 0)  # no interval before the first step
  _, state = controller.step(genome, PER_LEG, state,
                             observation._replace(time=1 / 60))
  assert state.phases.shape == (3, 2)
  loaded, free = state.phases[contact], state.phases[~contact]
  # Loaded or not, nothing else: the loaded legs held back alike.
  assert len(set(loaded)) == len(set(free)) == 1
  assert loaded[0] < free[0] and free[0] > 0


@pytest.mark.parametrize('field, value', [
    ('sides', 'antiphase'), ('phase_input', 'relative'), ('law', 'tracking'),
    ('wave', 'retrograde')])
def test_per_leg_oscillators_refuse_the_options_that_need_a_segment_phase(
    field, value):
  with pytest.raises(ValueError, match=f"{field} must be .* with oscillator "
                                       "'per_leg'"):
    ControllerSpec(oscillator='per_leg', **{field: value})


def test_the_per_leg_oscillators_run_alike_in_numpy_and_jax():
  genomes = np.random.default_rng(2).normal(
      size=(3, controller.genome_size(PER_LEG, 2))).astype(np.float32)
  state = controller.init(genomes, PER_LEG, 4, 2)
  rng = np.random.default_rng(3)
  observation = controller.Observation(
      rng.normal(size=(3, 4, 4)).astype(np.float32),
      rng.normal(size=(3, 4, 4)).astype(np.float32),
      rng.random((3, 4, 2)) < 0.5, 0.5, 1 / 60)
  numpy_commands, numpy_state = controller.step(genomes, PER_LEG, state,
                                                observation)
  jax_commands, jax_state = controller.step(
      jnp.asarray(genomes), PER_LEG, controller.State(jnp.asarray(
          state.phases)), observation._replace(
              angles=jnp.asarray(observation.angles),
              velocities=jnp.asarray(observation.velocities),
              contact=jnp.asarray(observation.contact)))
  np.testing.assert_allclose(numpy_commands, jax_commands, atol=1e-5)
  np.testing.assert_allclose(numpy_state.phases, jax_state.phases, atol=1e-5)


DESIGNED = ControllerSpec(oscillator='clock', law='designed')


def _designed_genome(frequency_hz=1.0, lag=0.0, duty=0.5, left_right=0.5,
                     sweep_deg=22.5, lift_deg=15.0, press_deg=7.5,
                     spec=DESIGNED):
  """The designed genome of these parameters (each gene the inverse of its
  map in ``controller.designed_parameters`` and ``clock_parameters``)."""
  genes = {'frequency': 2 * frequency_hz / spec.clock_max_hz - 1,
           'lag': 2 * lag, 'duty': (duty - 0.5) / 0.4,
           'left_right': 2 * left_right - 1,
           'sweep': 2 * sweep_deg / spec.designed_sweep_max_deg - 1,
           'lift': 2 * lift_deg / spec.designed_lift_max_deg - 1,
           'press': 2 * press_deg / spec.designed_press_max_deg - 1}
  return np.array([np.arctanh(genes[name]) for name, _ in
                   controller.layout(spec, 2)], np.float32)


def test_the_designed_law_has_seven_genes_and_no_network():
  assert controller.layout(DESIGNED, 2) == tuple(
      (name, 1) for name in ('frequency', 'lag', 'duty', 'left_right',
                             'sweep', 'lift', 'press'))
  genome = _designed_genome(0.8, -0.2, 0.7, 0.25, 30.0, 20.0, 5.0)
  duty, left_right, sweep, lift, press = controller.designed(genome, DESIGNED)
  np.testing.assert_allclose(
      [duty, left_right, sweep, lift, press],
      [0.7, 0.25, *np.radians([30.0, 20.0, 5.0])], rtol=1e-5)
  np.testing.assert_allclose(controller.clock(genome, DESIGNED), (0.8, -0.2),
                             rtol=1e-5)
  with pytest.raises(ValueError, match="law is 'network'"):
    controller.designed(np.zeros(824, np.float32), ControllerSpec())


def test_a_designed_leg_stands_its_duty_share_and_swings_the_rest():
  genome = _designed_genome(duty=0.7, left_right=0.25, sweep_deg=30.0,
                            lift_deg=20.0, press_deg=5.0)
  genes = controller.split_genes(genome, DESIGNED, 2)
  cycle = np.linspace(0, 1, 200, endpoint=False) + 0.0025  # off the edges
  hips, lifts = controller.designed_targets(genes, DESIGNED,
                                            2 * np.pi * cycle[:, None])
  sweep, lift, press = np.radians([30.0, 20.0, 5.0])
  left_hip, left_lift = hips[:, 0, 0], lifts[:, 0, 0]
  stance = cycle < 0.7
  # Stance: the hip sweeps backward at one speed, the foot pressed down.
  np.testing.assert_allclose(left_hip[stance], sweep * (2 * cycle[stance]
                                                        / 0.7 - 1), atol=1e-5)
  np.testing.assert_allclose(left_lift[stance], -press, atol=1e-6)
  # Swing: the hip comes forward with the foot up, highest half way.
  assert np.all(np.diff(left_hip[~stance]) < 0)
  assert np.all(left_lift[~stance] >= 0)
  np.testing.assert_allclose(left_lift[~stance].max(), lift, rtol=1e-3)
  # The right leg does what the left did a quarter cycle earlier.
  np.testing.assert_allclose(hips[50:, 0, 1], hips[:150, 0, 0], atol=1e-5)


def test_the_designed_law_is_a_pd_law_within_the_torque_limit():
  genome = _designed_genome(lag=0.1)
  n = 5
  rng = np.random.default_rng(0)
  angles = rng.uniform(-0.5, 0.5, (n, 4)).astype(np.float32)
  velocities = rng.uniform(-5, 5, (n, 4)).astype(np.float32)
  observation = controller.Observation(angles, velocities,
                                       np.zeros((n, 2), bool), 0.3, 1 / 60)
  state = controller.init(genome, DESIGNED, n, 2)
  commands, _ = controller.step(genome, DESIGNED, state, observation)
  genes = controller.split_genes(genome, DESIGNED, 2)
  phase = controller.clock_phases(*controller.clock_parameters(genes, DESIGNED),
                                  0.3, n)
  targets = np.concatenate(controller.designed_targets(genes, DESIGNED, phase),
                           axis=-1)
  expected = np.clip(DESIGNED.designed_kp * (targets - angles)
                     - DESIGNED.designed_kd * velocities, -1, 1)
  np.testing.assert_allclose(commands, expected, atol=1e-6)
  assert np.abs(commands).max() == 1.0  # these velocities saturate it
  jitted = jax.jit(lambda g, o: controller.step(g, DESIGNED, state, o)[0])(
      jnp.asarray(genome), controller.Observation(
          jnp.asarray(angles), jnp.asarray(velocities),
          jnp.zeros((n, 2), bool), 0.3, 1 / 60))
  np.testing.assert_allclose(jitted, commands, atol=1e-5)


@pytest.mark.parametrize('field, value', [
    ('oscillator', 'coupled'), ('wave', 'retrograde'),
    ('sides', 'antiphase'), ('phase_input', 'relative'),
    ('foot_contact', True)])
def test_the_designed_law_refuses_what_it_cannot_follow(field, value):
  with pytest.raises(ValueError, match=f"{field} must be .* with law "
                                       "'designed'"):
    dataclasses.replace(DESIGNED, **{field: value})


def test_the_designed_law_needs_stepping_legs():
  from centipede.config import BodySpec, RunConfig
  RunConfig(body=BodySpec(n_segments=2, legs='stepping'), controller=DESIGNED)
  with pytest.raises(ValueError, match=r"law 'designed' needs BodySpec\.legs "
                                       r"'stepping'.*'crank'"):
    RunConfig(body=BodySpec(n_segments=2), controller=DESIGNED)


LOCAL = ControllerSpec(oscillator='per_leg', foot_contact=True,
                       neighbours=False)


@pytest.mark.parametrize('hinges', [1, 2])
def test_a_strictly_local_network_sees_its_own_segment_alone(hinges):
  n_genes = controller.genome_size(LOCAL, hinges)
  assert controller.n_inputs(LOCAL, hinges) == 6 * hinges + 4 + 2
  rng = np.random.default_rng(0)
  genome = rng.normal(0, 1, n_genes).astype(np.float32)
  n = 5
  angles = rng.uniform(-1, 1, (n, 2 * hinges)).astype(np.float32)
  velocities = rng.uniform(-3, 3, (n, 2 * hinges)).astype(np.float32)
  contact = rng.random((n, 2)) < 0.5
  state = controller.State(rng.uniform(-3, 3, (n, 2)).astype(np.float32))

  def outputs(angles, velocities, contact, state):
    observation = controller.Observation(angles, velocities, contact, 0.0,
                                         1 / 60)
    return controller.step(genome, LOCAL, state, observation)[0]

  before = outputs(angles, velocities, contact, state)
  # Every state of segment 2's (its hinges, its contacts, its phases)
  # changes: the outputs of every other segment stay, bit for bit.
  angles[2] += 0.7
  velocities[2] -= 2.0
  contact[2] = ~contact[2]
  phases = state.phases.copy()
  phases[2] += 1.0
  after = outputs(angles, velocities, contact, controller.State(phases))
  others = np.arange(n) != 2
  np.testing.assert_array_equal(after[others], before[others])
  assert not np.array_equal(after[2], before[2])
  # The paper's network, given the same change, moves its neighbours'.
  paper = dataclasses.replace(LOCAL, neighbours=True)
  genome = rng.normal(0, 1, controller.genome_size(paper, hinges)).astype(
      np.float32)
  moved = [controller.step(genome, paper, s, controller.Observation(
      a, v, c, 0.0, 1 / 60))[0] for a, v, c, s in (
          (angles - 0.7 * (np.arange(n) == 2)[:, None], velocities, contact,
           state), (angles, velocities, contact, state))]
  assert not np.array_equal(moved[0][1], moved[1][1])


def test_the_local_network_runs_the_same_in_numpy_and_jitted_jax():
  rng = np.random.default_rng(3)
  genome = rng.normal(0, 1, controller.genome_size(LOCAL, 2)).astype(
      np.float32)
  angles = rng.uniform(-1, 1, (4, 4)).astype(np.float32)
  velocities = rng.uniform(-3, 3, (4, 4)).astype(np.float32)
  contact = rng.random((4, 2)) < 0.5
  state = controller.State(rng.uniform(-3, 3, (4, 2)).astype(np.float32))
  numpy_out = controller.step(genome, LOCAL, state, controller.Observation(
      angles, velocities, contact, 0.5, 1 / 60))[0]
  jax_out = jax.jit(lambda g, s, a, v, c: controller.step(
      g, LOCAL, s, controller.Observation(a, v, c, 0.5, 1 / 60))[0])(
          genome, jax.tree.map(jnp.asarray, state), angles, velocities,
          contact)
  np.testing.assert_allclose(jax_out, numpy_out, atol=1e-5)


@pytest.mark.parametrize('oscillator, shape', [('per_leg', (3, 2)),
                                               ('coupled', (3,))])
def test_the_start_phases_are_drawn_from_their_seed_in_every_namespace(
    oscillator, shape):
  own = ControllerSpec(oscillator=oscillator)
  genomes = np.random.default_rng(1).normal(
      0, 1, (4, controller.genome_size(own, 2))).astype(np.float32)
  default = controller.init(genomes, own, 3, 2).phases
  drawn = [controller.init(genomes, dataclasses.replace(
      own, start_phase_seed=seed), 3, 2).phases for seed in (0, 0, 1)]
  assert drawn[0].shape == (4, *shape)
  np.testing.assert_array_equal(drawn[0], drawn[1])
  assert not np.array_equal(drawn[0], drawn[2])
  assert not np.array_equal(drawn[0], default)
  # Each phase its own draw in [0, 2 pi), the same for every genome.
  assert np.unique(drawn[0][0]).size == drawn[0][0].size
  assert ((drawn[0] >= 0) & (drawn[0] < 2 * np.pi)).all()
  np.testing.assert_array_equal(drawn[0], np.broadcast_to(drawn[0][0],
                                                          drawn[0].shape))
  in_jax = controller.init(jnp.asarray(genomes), dataclasses.replace(
      own, start_phase_seed=0), 3, 2).phases
  np.testing.assert_array_equal(np.asarray(in_jax), drawn[0])


@pytest.mark.parametrize('oscillator', ['none', 'clock'])
def test_a_start_phase_seed_needs_phases_of_the_oscillators_own(oscillator):
  with pytest.raises(ValueError, match=r'start_phase_seed must be -1 unless'
                                       r".*got 0"):
    ControllerSpec(oscillator=oscillator, start_phase_seed=0)
  with pytest.raises(ValueError, match=r'an integer >= -1, got -2'):
    ControllerSpec(oscillator='per_leg', start_phase_seed=-2)


@pytest.mark.parametrize('xp', [np, jnp])
def test_frozen_neighbours_are_seen_at_rest_whatever_they_do(xp):
  frozen = ControllerSpec(frozen_neighbours=True)
  rng = np.random.default_rng(2)
  angles = rng.uniform(-1, 1, (4, 4)).astype(np.float32)
  velocities = rng.uniform(-3, 3, (4, 4)).astype(np.float32)
  seen = np.asarray(controller.observations(xp.asarray(angles),
                                            xp.asarray(velocities), frozen))
  paper = np.asarray(controller.observations(xp.asarray(angles),
                                             xp.asarray(velocities)))
  width = 12  # two hinges a leg: 2 legs x 2 hinges x (sin, cos, speed)
  np.testing.assert_array_equal(seen[:, width:2 * width],
                                paper[:, width:2 * width])
  rest = np.tile(np.array([0.0, 1.0, 0.0], np.float32), 4)
  for i in range(4):  # zeros where there is no neighbour, as the paper's
    for block, neighbour in ((0, i - 1), (2, i + 1)):
      expected = rest if 0 <= neighbour < 4 else np.zeros(width)
      np.testing.assert_array_equal(
          seen[i, block * width:(block + 1) * width], expected)
  moved = np.asarray(controller.observations(
      xp.asarray(angles + 0.5), xp.asarray(velocities), frozen))
  np.testing.assert_array_equal(moved[:, :width], seen[:, :width])
  with pytest.raises(ValueError, match='frozen_neighbours must be False '
                                       'with neighbours False'):
    ControllerSpec(neighbours=False, frozen_neighbours=True)
