"""Shared, compiled-once fixtures: MJX compiles take seconds, so every test of
a trial uses one of these small bodies and the functions jitted here."""

import jax
import pytest

import centipede
from centipede.config import BodySpec, TaskSpec

# A 3-segment body over the paper's full 500-step trial: small enough to
# compile in seconds, long enough for the paper's fitness to mean something.
SMALL_BODY = BodySpec(n_segments=3)
FULL_TASK = TaskSpec()


@pytest.fixture(scope='session')
def small_trial():
  """jit(make_trial) for SMALL_BODY and FULL_TASK: genomes -> (fit, traj)."""
  return jax.jit(centipede.make_trial(SMALL_BODY, FULL_TASK))


@pytest.fixture(scope='session')
def genomes():
  """Five individuals f32[5, 422]: all-zero (no torque), two random, one with
  huge weights, and one that drives every leg with ~full forward torque."""
  size = centipede.genome_size()
  random = jax.random.uniform(jax.random.key(0), (3, size), minval=-1.0,
                              maxval=1.0)
  spin = jax.numpy.zeros(size).at[-2:].set(3.0)  # b2 = 3: tanh(3) = 0.995
  return jax.numpy.stack([
      jax.numpy.zeros(size), random[0], random[1], 1e6 * random[2], spin,
  ])
