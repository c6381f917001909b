"""Shared, compiled-once fixtures: MJX compiles take seconds, so every test of
a trial uses one of these small bodies and the functions jitted here."""

import os

import jax
import jax.numpy as jnp
from mujoco import mjx
import numpy as np
import pytest

import centipede
from centipede import body as body_lib
from centipede import cli
from centipede import controller
from centipede.config import BodySpec, ControllerSpec, TaskSpec


# Fixtures that train, replay or compile an MJX trial for real: every test
# built on one is slow, however quick its own body.
SLOW_FIXTURES = {'runs', 'c_runs', 'evaluated', 'shots',
                 'small_trial', 'small_result', 'tiny_scores', 'mapped'}


def pytest_collection_modifyitems(items):
  for item in items:
    if SLOW_FIXTURES & set(getattr(item, 'fixturenames', ())):
      item.add_marker(pytest.mark.slow)


@pytest.fixture(scope='session', autouse=True)
def compile_cache(tmp_path_factory):
  """A compilation cache of the session's own for every command the tests run
  (in subprocesses, which inherit it), so that none touches the user's."""
  with pytest.MonkeyPatch.context() as patch:
    patch.setenv(cli.CACHE_ENV, str(tmp_path_factory.mktemp('jax-cache')))
    yield


@pytest.fixture
def keep_xla_flags(monkeypatch):
  """For the tests that call a command's main() in this process: main()
  sets XLA_FLAGS for its devices; this keeps that out of other tests."""
  monkeypatch.setenv('XLA_FLAGS', os.environ.get('XLA_FLAGS', ''))


# A 3-segment body over the paper's full 500-step trial: small enough to
# compile in seconds, long enough for the paper's fitness to mean something.
SMALL_BODY = BodySpec(n_segments=3)
FULL_TASK = TaskSpec()


@pytest.fixture(scope='session')
def small_trial():
  """jit(make_trial) for SMALL_BODY and FULL_TASK: genomes -> (fit, traj)."""
  return jax.jit(centipede.make_trial(SMALL_BODY, FULL_TASK))


# A 2-segment body over 20 steps, the smallest trial that moves: for the
# tests of how the MJX fitness is called (eagerly, inside jit, vmap and
# scan, in chunks), each compiled once on tiny_genomes' shape.
TINY_BODY = BodySpec(n_segments=2)
TINY_TASK = TaskSpec(n_steps=20)


@pytest.fixture(scope='session')
def tiny_fitness():
  """The fitness of TINY_BODY and TINY_TASK, not jitted."""
  return centipede.make_fitness(TINY_BODY, TINY_TASK)


@pytest.fixture(scope='session')
def tiny_genomes():
  """Five random individuals f32[5, 422], uniform in [-1, 1]."""
  return jax.random.uniform(jax.random.key(3), (5, centipede.genome_size()),
                            minval=-1.0, maxval=1.0)


@pytest.fixture(scope='session')
def tiny_scores(tiny_fitness, tiny_genomes):
  """f32[5]: tiny_fitness of tiny_genomes, called eagerly (outside any
  jit), the reference of the tests that call it otherwise."""
  return np.asarray(tiny_fitness(tiny_genomes))


def jacobian_bytes(spec, task=None):
  """One trial's MJX constraint Jacobian, bytes, as parallel.batch_size
  is given it."""
  return mjx.make_data(
      body_lib.compile_body(spec, task).model)._impl.efc_J.nbytes


# Rows of the shared population.
ZERO, RANDOM_A, RANDOM_B, HUGE, SPIN, NAN = range(6)


@pytest.fixture(scope='session')
def genomes():
  """Six individuals f32[6, 422]: all-zero (no torque), two random, one with
  huge weights, one that drives every leg with ~full forward torque, and one
  whose genes are all NaN."""
  size = centipede.genome_size()
  random = jax.random.uniform(jax.random.key(0), (3, size), minval=-1.0,
                              maxval=1.0)
  spin = jnp.zeros(size).at[-2:].set(3.0)  # b2 = 3: tanh(3) = 0.995
  return jnp.stack([jnp.zeros(size), random[0], random[1], 1e6 * random[2],
                    spin, jnp.full(size, jnp.nan)])


@pytest.fixture(scope='session')
def small_result(small_trial, genomes):
  """(fitness f32[6], Trajectory) of the shared population, as NumPy."""
  fit, trajectory = small_trial(genomes)
  return np.asarray(fit), jax.tree.map(np.asarray, trajectory)


def commands(genome, angles, velocities, spec=ControllerSpec(), time=0.0,
             contact=None, phases=None):
  """The (N, 2) commands of one ``controller.step`` in a hand-made state:
  contact defaults to no foot down, phases (the coupled oscillators') to
  their initial ones; at time 0 the given phases are used as they are."""
  if contact is None:
    contact = np.zeros(angles.shape, bool)
  state = (controller.init(genome, spec, angles.shape[0]) if phases is None
           else controller.State(phases))
  observation = controller.Observation(angles, velocities, contact, time,
                                       1 / 60)
  return controller.step(genome, spec, state, observation)[0]


def hand_genome(spec: ControllerSpec, w1: np.ndarray,
                w2: np.ndarray) -> np.ndarray:
  """f32[genome_size(spec)]: the network's weights w1 (I, H) and w2 (H, O),
  every bias and every oscillator gene 0."""
  genome = np.zeros(controller.genome_size(spec), np.float32)
  network = np.concatenate([np.ravel(w1), np.zeros(spec.n_hidden),
                            np.ravel(w2), np.zeros(controller.n_outputs(spec))])
  genome[:network.size] = network
  return genome


def set_genes(genome, spec: ControllerSpec, **genes) -> np.ndarray:
  """A copy of genome with the named single genes of ``controller.layout``
  set, e.g. set_genes(g, spec, frequency=0.3, lag=0.4)."""
  genome = np.array(genome, np.float32)
  for name, value in genes.items():
    genome[controller.gene_index(spec, name)] = value
  return genome
