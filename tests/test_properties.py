"""Property-based tests (hypothesis): the MJCF generator for any spec, the GA
operators for arbitrary populations and fitness values (NaN, inf, ties).

The GA operators run jitted, as the generation step runs them: every example
has a shape or spec of its own, and one compile of an operator takes a
fraction of the many small compiles that running it eagerly would (the
eager path is test_ga.py's). Example counts are kept modest to keep the
suite fast.
"""

import dataclasses
import math

from hypothesis import HealthCheck, given, settings, strategies as st
import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from centipede import body
from centipede import ga
from centipede.config import SOLVERS, TORSO_PROXIES, BodySpec, GASpec

# derandomize: the same examples on every run, so CI cannot flake.
SETTINGS = settings(max_examples=30, deadline=None, derandomize=True,
                    database=None,
                    suppress_health_check=[HealthCheck.too_slow])
# Breeding and a whole generation compile per new shape and spec (a second
# or more each).
FEW = settings(SETTINGS, max_examples=10)
ranking = jax.jit(ga.ranking)
roulette = jax.jit(ga.roulette)
two_point_crossover = jax.jit(ga.two_point_crossover)
mutate = jax.jit(ga.mutate)
select_parents = jax.jit(ga.select_parents, static_argnums=2)
breed = jax.jit(ga.breed, static_argnums=3)


def reals(low, high):
  return st.floats(low, high, allow_nan=False, allow_infinity=False)


@st.composite
def body_specs(draw):
  width = draw(reals(0.02, 0.3))
  length = draw(reals(0.02, 0.3))
  return BodySpec(
      n_segments=draw(st.integers(1, 6)),
      torso_length=length,
      torso_width=width,
      torso_height=draw(reals(0.005, 1.0)) * width,
      segment_spacing=draw(reals(0.01, 0.5)),
      torso_mass=draw(reals(0.01, 2.0)),
      leg_length=(leg := draw(reals(0.02, 0.3))),
      leg_radius=draw(reals(0.01, 0.9)) * leg,
      leg_mass=draw(reals(0.001, 0.5)),
      leg_tilt_deg=draw(reals(0.0, 89.0)),
      torque_limit=draw(reals(0.01, 5.0)),
      hip_damping=draw(reals(0.0, 1.0)),
      hip_armature=draw(reals(0.0, 1e-2)),
      friction=draw(reals(0.0, 2.0)),
      collision_proxies=draw(st.booleans()),
      torso_proxy=draw(st.sampled_from(TORSO_PROXIES)),
      substeps=draw(st.integers(1, 8)),
      solver=draw(st.sampled_from(SOLVERS)),
      solver_iterations=draw(st.integers(1, 20)),
      linesearch_iterations=draw(st.integers(1, 20)),
  )


@SETTINGS
@given(body_specs())
def test_every_valid_body_spec_compiles_to_the_described_model(spec):
  compiled = body.compile_body(spec)
  model, n = compiled.model, spec.n_segments
  assert (model.nbody, model.njnt, model.nu) == (1 + 3 * n, 1 + 2 * n, 2 * n)
  assert model.nv == 6 + 2 * n
  assert math.isclose(model.opt.timestep, spec.control_dt / spec.substeps,
                      rel_tol=1e-6)
  total_mass = n * (spec.torso_mass + 2 * spec.leg_mass)
  assert math.isclose(model.body_mass.sum(), total_mass, rel_tol=1e-6)
  for i in range(n):
    for name, kind in ((f'seg{i}', mujoco.mjtObj.mjOBJ_BODY),
                       (f'hip_L{i}', mujoco.mjtObj.mjOBJ_JOINT),
                       (f'motor_R{i}', mujoco.mjtObj.mjOBJ_ACTUATOR),
                       (f'tip_L{i}', mujoco.mjtObj.mjOBJ_SITE)):
      assert mujoco.mj_name2id(model, kind, name) >= 0, name
  np.testing.assert_allclose(model.actuator_ctrlrange[:, 1], spec.torque_limit,
                             rtol=1e-6)


_BAD_VALUES = {
    'positive_int': [0, -1, 2.5, True, '3', None],
    'positive_real': [0.0, -0.1, math.nan, math.inf, True, 'x', None],
    'nonnegative_real': [-0.1, math.nan, -math.inf, math.inf, False, 'x'],
}
_FIELD_KINDS = {
    'n_segments': 'positive_int', 'substeps': 'positive_int',
    'solver_iterations': 'positive_int',
    'linesearch_iterations': 'positive_int',
    'torso_length': 'positive_real', 'torso_width': 'positive_real',
    'torso_height': 'positive_real', 'segment_spacing': 'positive_real',
    'torso_mass': 'positive_real', 'leg_length': 'positive_real',
    'leg_radius': 'positive_real', 'leg_mass': 'positive_real',
    'torque_limit': 'positive_real', 'control_dt': 'positive_real',
    'hip_damping': 'nonnegative_real', 'hip_armature': 'nonnegative_real',
    'friction': 'nonnegative_real',
}


@st.composite
def one_bad_field(draw):
  field = draw(st.sampled_from([
      *sorted(_FIELD_KINDS), 'leg_tilt_deg', 'collision_proxies',
      'torso_proxy', 'solver']))
  if field == 'leg_tilt_deg':
    value = draw(st.sampled_from([90.0, -1.0, 180.0, math.nan, 'steep']))
  elif field == 'collision_proxies':
    value = draw(st.sampled_from([1, 0, 'yes', None]))
  elif field in ('torso_proxy', 'solver'):
    value = draw(st.sampled_from(['box', 'PGS', 'newton', '', 1, None]))
  else:
    value = draw(st.sampled_from(_BAD_VALUES[_FIELD_KINDS[field]]))
  return field, value


@SETTINGS
@given(body_specs(), one_bad_field())
def test_every_invalid_body_spec_raises_naming_the_field(spec, bad):
  field, value = bad
  with pytest.raises(ValueError, match=rf'^BodySpec\.{field} must be .*, got'):
    dataclasses.replace(spec, **{field: value})


@SETTINGS
@given(body_specs(), reals(1.01, 10.0))
def test_inconsistent_sizes_raise_naming_the_field(spec, factor):
  with pytest.raises(ValueError, match=r'^BodySpec\.torso_height must be <='):
    dataclasses.replace(spec, torso_height=spec.torso_width * factor)
  with pytest.raises(ValueError, match=r'^BodySpec\.leg_radius must be <'):
    dataclasses.replace(spec, leg_radius=spec.leg_length * factor)


# ------------------------------------------------------------------ the GA

FITNESS_VALUE = st.one_of(
    st.sampled_from([0.0, 1.0, 2.0, -1.0, math.inf, -math.inf, math.nan]),
    st.floats(-1e6, 1e6, width=32))


@st.composite
def populations(draw, min_size=2, max_size=8):
  """(f32[P, G] population, f32[P] fitness, P, G)."""
  p = draw(st.integers(min_size, max_size))
  g = draw(st.integers(1, 8))
  seed = draw(st.integers(0, 2**31 - 1))
  # NumPy's generator: a JAX draw would compile anew for every shape.
  population = jnp.asarray(np.random.default_rng(seed).uniform(
      -1, 1, (p, g)).astype(np.float32))
  fitness = np.array(draw(st.lists(FITNESS_VALUE, min_size=p, max_size=p)),
                     np.float32)
  return population, jnp.asarray(fitness), p, g


@st.composite
def ga_specs(draw, population_size):
  n_elites = draw(st.integers(0, population_size))
  return GASpec(
      population_size=population_size,
      n_elites=n_elites,
      n_random=draw(st.integers(0, population_size - n_elites)),
      parent_pool=draw(st.integers(1, population_size)),
      crossover_rate=draw(reals(0.0, 1.0)),
      mutation_rate=draw(reals(0.0, 1.0)),
      mutation_sigma=draw(reals(0.0, 1.0)),
  )


def as_key(fitness):
  """NaN ranks as +inf."""
  return np.where(np.isnan(fitness), np.inf, fitness)


@SETTINGS
@given(populations())
def test_ranking_sorts_best_first_nan_last_ties_in_order(data):
  _, fitness, p, _ = data
  order = np.asarray(ranking(fitness))
  assert sorted(order) == list(range(p))
  ranked = as_key(np.asarray(fitness))[order]
  assert np.all(ranked[:-1] <= ranked[1:])
  ties = ranked[:-1] == ranked[1:]
  assert np.all(order[:-1][ties] < order[1:][ties])


@SETTINGS
@given(populations(min_size=1), st.integers(0, 2**31 - 1))
@pytest.mark.slow
def test_roulette_picks_a_usable_member_whenever_there_is_one(data, seed):
  _, fitness, p, _ = data
  pick = int(roulette(jax.random.key(seed), fitness))
  assert 0 <= pick < p
  values = np.asarray(fitness)
  usable = np.isfinite(values) & (values > 0)
  if usable.any():
    assert usable[pick]


@FEW
@given(st.data())
@pytest.mark.slow
def test_parents_come_from_the_pool_of_the_best(data):
  _, fitness, p, _ = data.draw(populations())
  spec = data.draw(ga_specs(p))
  parents = np.asarray(select_parents(jax.random.key(1), fitness, spec))
  assert parents.shape == (spec.n_children, 2)
  pool = np.asarray(ranking(fitness))[:spec.parent_pool]
  assert np.isin(parents, pool).all()


@SETTINGS
@given(st.sampled_from([1, 2, 3, 8, 30]), st.integers(0, 2**31 - 1))
def test_crossover_takes_one_contiguous_block_from_the_second(g, seed):
  # A few genome lengths (each compiles once), the shortest among them;
  # the cut points vary with the seed.
  first, second = jnp.arange(g) + 0.5, -jnp.arange(g) - 0.5
  child = np.asarray(two_point_crossover(jax.random.key(seed), first,
                                            second))
  from_second = child == np.asarray(second)
  assert np.all(from_second | (child == np.asarray(first)))
  taken = np.flatnonzero(from_second)
  if taken.size:
    assert np.array_equal(taken, np.arange(taken[0], taken[-1] + 1))


@FEW
@given(st.data())
@pytest.mark.slow
def test_breed_keeps_elites_and_takes_genes_from_parents(data):
  population, fitness, p, g = data.draw(populations())
  spec = dataclasses.replace(data.draw(ga_specs(p)), mutation_rate=0.0)
  bred = np.asarray(breed(jax.random.key(2), population, fitness, spec))
  assert bred.shape == (p, g) and np.all(np.isfinite(bred))
  elites = np.asarray(population)[np.asarray(ranking(fitness))]
  np.testing.assert_array_equal(bred[:spec.n_elites], elites[:spec.n_elites])
  pool = elites[:spec.parent_pool]
  children = bred[spec.n_elites:spec.n_elites + spec.n_children]
  for column in range(g):  # without mutation every gene is a parent's
    assert np.isin(children[:, column], pool[:, column]).all()
  newcomers = bred[p - spec.n_random:] if spec.n_random else bred[:0]
  assert np.all(np.abs(newcomers) <= spec.init_range)


@SETTINGS
@given(st.data())
def test_mutation_moves_only_hit_genes_and_keeps_them_finite(data):
  population, _, _, g = data.draw(populations())
  rate, sigma = data.draw(reals(0.0, 1.0)), data.draw(reals(0.0, 1.0))
  genome = population[0]
  mutated = np.asarray(mutate(jax.random.key(3), genome, rate, sigma))
  assert mutated.shape == (g,) and np.all(np.isfinite(mutated))
  if rate == 0.0 or sigma == 0.0:
    np.testing.assert_array_equal(mutated, np.asarray(genome))


@FEW
@given(st.data())
@pytest.mark.slow
def test_a_generation_keeps_the_best_and_never_stores_nan(data):
  population, fitness, p, g = data.draw(populations())
  spec = data.draw(ga_specs(p))
  previous_best = data.draw(FITNESS_VALUE.filter(lambda f: not math.isnan(f)))
  state = ga.init(jax.random.key(4), g, spec).replace(
      population=population, generation=jnp.array(0, jnp.int32),
      best_fitness=jnp.float32(previous_best))
  step = jax.jit(ga.make_step(lambda genomes: fitness, spec))
  new_state, metrics = step(jax.random.key(5), state)
  values = as_key(np.asarray(fitness))
  expected_best = min(np.float32(previous_best), values.min())
  assert float(new_state.best_fitness) == expected_best
  assert not np.isnan(np.asarray(new_state.fitness)).any()
  for name, value in metrics._asdict().items():
    assert not np.isnan(value), name
  assert int(metrics.n_unstable) == int((~np.isfinite(values)).sum())
  if values.min() < np.float32(previous_best):
    np.testing.assert_array_equal(new_state.best_genome,
                                  population[int(np.argmin(values))])
