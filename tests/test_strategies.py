"""evosax's algorithms as a run's optimiser (centipede.strategies): they
search, rank NaN worst, checkpoint and resume bit for bit, and say which
extra to install without evosax. (A stopped run and a killed training
command of one resume bit-identical: test_reliability.py.)"""

import functools
import json
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from centipede import ga
from centipede import rundir
from centipede import strategies
from centipede import train
from centipede.config import GASpec, RunConfig

pytestmark = pytest.mark.usefixtures('keep_xla_flags')

N_GENES = 6
TARGET = 0.3


def sphere(population):
  """A fitness with its minimum 0 at every gene = TARGET."""
  return jnp.sum((population - TARGET) ** 2, axis=-1)


@functools.cache
def compiled_step(spec: GASpec, fitness=sphere):
  """jit(strategies.make_step) of spec and fitness, compiled once for the
  module's tests."""
  return jax.jit(strategies.make_step(fitness, spec, N_GENES))


def evolve(spec, n_generations, fitness=sphere, state=None):
  if state is None:
    state = strategies.init(jax.random.key(0), N_GENES, spec)
  step = compiled_step(spec, fitness)
  for _ in range(n_generations):
    state, metrics = step(ga.generation_key(state), state)
  return state, metrics


@pytest.mark.parametrize('name', ['CMA_ES', 'SNES', 'Open_ES', 'SimpleGA'])
def test_an_evosax_algorithm_searches(name):
  spec = GASpec(population_size=16, strategy=name)
  start = strategies.init(jax.random.key(0), N_GENES, spec)
  first = float(sphere(start.population).min())
  state, metrics = evolve(spec, 40)
  assert int(state.generation) == 40
  assert float(state.best_fitness) < 0.5 * first
  assert float(sphere(state.best_genome)) == pytest.approx(
      float(state.best_fitness), rel=1e-5)
  assert float(metrics.best_so_far) == float(state.best_fitness)
  assert jax.tree.leaves(state.strategy)  # evosax's own state rides along


def test_the_paper_strategy_is_the_projects_ga():
  spec = GASpec(population_size=8)
  state = strategies.init(jax.random.key(3), N_GENES, spec)
  ours = jax.jit(strategies.make_step(sphere, spec, N_GENES))
  paper = jax.jit(ga.make_step(sphere, spec))
  key = ga.generation_key(state)
  (ours_state, ours_metrics), (paper_state, paper_metrics) = (
      ours(key, state), paper(key, state))
  for a, b in zip(jax.tree.leaves((plain(ours_state), ours_metrics)),
                  jax.tree.leaves((plain(paper_state), paper_metrics)),
                  strict=True):
    np.testing.assert_array_equal(a, b)
  assert state.strategy == ()


def test_nan_fitness_ranks_worst():
  def half_nan(population):  # every even individual diverges
    values = sphere(population)
    return jnp.where(jnp.arange(values.shape[0]) % 2 == 0, jnp.nan, values)

  state, metrics = evolve(GASpec(population_size=16, strategy='CMA_ES'), 10,
                          half_nan)
  assert np.isfinite(float(state.best_fitness))
  assert int(metrics.n_unstable) == 8
  assert all(np.all(np.isfinite(leaf))
             for leaf in jax.tree.leaves(state.strategy))


def plain(state):
  """The state with its PRNG key as the key's raw data."""
  return state.replace(key=jax.random.key_data(state.key))


def test_a_checkpoint_resumes_bit_for_bit(tmp_path):
  spec = GASpec(population_size=10, strategy='SNES')
  config = RunConfig(ga=spec)
  state, _ = evolve(spec, 5)
  rundir.save_checkpoint(tmp_path, state, config)
  template = strategies.init(jax.random.key(9), N_GENES, spec)
  loaded = rundir.state_from_checkpoint(
      dict(np.load(tmp_path / rundir.CHECKPOINT)), template)
  for a, b in zip(jax.tree.leaves(plain(state)), jax.tree.leaves(plain(loaded)),
                  strict=True):
    np.testing.assert_array_equal(a, b)
  straight, _ = evolve(spec, 5, state=state)
  resumed, _ = evolve(spec, 5, state=loaded)
  np.testing.assert_array_equal(straight.population, resumed.population)
  np.testing.assert_array_equal(straight.best_genome, resumed.best_genome)


def test_a_checkpoint_of_another_algorithm_is_refused(tmp_path):
  spec = GASpec(population_size=10, strategy='SNES')
  state, _ = evolve(spec, 2)
  rundir.save_checkpoint(tmp_path, state, RunConfig(ga=spec))
  other = strategies.init(jax.random.key(0), N_GENES,
                          GASpec(population_size=10, strategy='CMA_ES'))
  with pytest.raises(rundir.CheckpointError, match='optimiser arrays'):
    rundir.state_from_checkpoint(dict(np.load(tmp_path / rundir.CHECKPOINT)),
                                 other)


@pytest.mark.parametrize('spec, message', [
    (GASpec(strategy='NoSuchES'), "got 'NoSuchES'"),
    (GASpec(strategy='CMA_ES', strategy_settings='{"sigma_zero": 1}'),
     "names ['sigma_zero'], which CMA_ES has not"),
])
def test_a_bad_strategy_is_named(spec, message):
  with pytest.raises(ValueError, match=message.replace('[', r'\[')):
    strategies.make_algorithm(spec, N_GENES)


def test_strategy_settings_must_be_a_json_object():
  with pytest.raises(ValueError, match='strategy_settings must be'):
    GASpec(strategy_settings='[1, 2]')


def test_strategy_settings_reach_the_algorithm():
  spec = GASpec(strategy='CMA_ES', strategy_std=0.25,
                strategy_settings=json.dumps({'c_mean': 0.5}))
  _, params = strategies.make_algorithm(spec, N_GENES)
  assert float(params.std_init) == 0.25
  assert float(params.c_mean) == 0.5


def test_without_evosax_train_names_the_extra(tmp_path, monkeypatch, capsys):
  for name in [m for m in sys.modules if m.split('.')[0] == 'evosax']:
    monkeypatch.delitem(sys.modules, name)
  # Without the extra neither evosax nor its optax is there: import raises.
  monkeypatch.setitem(sys.modules, 'evosax', None)
  monkeypatch.setitem(sys.modules, 'optax', None)
  out = tmp_path / 'run'
  status = train.main(['--segments', '2', '--steps', '10', '--population',
                       '6', '--generations', '2', '--out', str(out),
                       '--set', 'ga.strategy=CMA_ES'])
  error = capsys.readouterr().err.strip().splitlines()
  assert status == 2
  assert len(error) == 1
  assert ("needs evosax: pip install -e '.[evosax]' in the centipede "
          "checkout (or, from a wheel built there, pip install '<the centipede-evo wheel>[evosax]')" in error[0])
  with pytest.raises(ValueError, match=r'needs evosax: .*centipede-evo'):
    strategies.make_step(sphere, GASpec(strategy='SNES'), N_GENES)
  assert not out.exists()  # nothing written before the refusal
