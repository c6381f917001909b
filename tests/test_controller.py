"""The shared segment MLP: genome layout, inputs, padding, any body size."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from centipede import controller
from centipede.config import ControllerSpec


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
  commands = controller.leg_commands(genome, angles, velocities)
  assert commands.shape == (n_segments, 2)
  assert np.all(np.abs(commands) <= 1)


def test_every_segment_shares_one_network():
  """Interior segments in the same state, with neighbours in the same state,
  get the same command; the ends differ only by their zero padding."""
  genome = _random(3, (422,))
  angles = jnp.tile(jnp.array([[0.4, -1.1]]), (50, 1))
  velocities = jnp.tile(jnp.array([[3.0, 2.0]]), (50, 1))
  commands = np.asarray(controller.leg_commands(genome, angles, velocities))
  np.testing.assert_allclose(commands[1:-1], np.broadcast_to(commands[1],
                                                             (48, 2)),
                             rtol=1e-6)
  assert not np.allclose(commands[0], commands[1])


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
  commands = controller.leg_commands(jnp.zeros(422), _random(6, (8, 2)),
                                     _random(7, (8, 2)))
  np.testing.assert_array_equal(commands, 0)


def test_jit_equals_eager():
  genome = _random(8, (422,))
  angles, velocities = _random(9, (8, 2)), _random(10, (8, 2))
  eager = controller.leg_commands(genome, angles, velocities)
  jitted = jax.jit(controller.leg_commands)(genome, angles, velocities)
  np.testing.assert_allclose(eager, jitted, rtol=1e-6, atol=1e-7)


def test_numpy_inputs_run_the_same_controller_in_numpy():
  """The C reference drives MuJoCo with NumPy arrays: the same function then
  computes in NumPy, and agrees with JAX to float32 rounding."""
  genome = np.asarray(_random(11, (422,)))
  angles = np.asarray(_random(12, (5, 2)))
  velocities = np.asarray(_random(13, (5, 2)))
  in_numpy = controller.leg_commands(genome, angles, velocities)
  assert isinstance(in_numpy, np.ndarray) and in_numpy.dtype == np.float32
  in_jax = controller.leg_commands(jnp.asarray(genome), angles, velocities)
  assert isinstance(in_jax, jax.Array)
  np.testing.assert_allclose(in_numpy, in_jax, rtol=1e-5, atol=1e-6)


def test_bad_controller_spec():
  with pytest.raises(ValueError, match=r'ControllerSpec\.n_hidden .*0'):
    ControllerSpec(n_hidden=0)
  with pytest.raises(ValueError, match=r'ControllerSpec\.velocity_scale'):
    ControllerSpec(velocity_scale=-1.0)
