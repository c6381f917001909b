"""GA invariants (docs/spec.md §4) on cheap stand-in fitness functions.

The operators never look at the physics, so these tests drive them with
closed-form fitness (the sphere function) and populations whose genes name
the individual they came from: in ``labelled`` below, every gene of
individual i has integer part i, so a child's genes tell which parent each
one was copied from.
"""

import dataclasses
import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from centipede import ga
from centipede.config import GASpec

PAPER = GASpec()
NO_MUTATION = dataclasses.replace(PAPER, mutation_rate=0.0)
N_GENES = 422


def sphere(genomes):
  """f32[P, G] -> f32[P], minimised at the origin, always positive."""
  return 1.0 + jnp.sum(genomes ** 2, axis=1)


# ga.breed compiled once per spec and shape, for the tests that breed many
# seeds (test_breed_is_the_same_jitted_and_not holds it to the eager one).
BREED = jax.jit(ga.breed, static_argnums=3)


def labelled(size=PAPER.population_size, n_genes=N_GENES):
  """f32[size, n_genes]: gene j of individual i is i + 0.5 j / n_genes."""
  return (jnp.arange(size, dtype=jnp.float32)[:, None]
          + 0.5 * jnp.arange(n_genes, dtype=jnp.float32) / n_genes)


def origin(genes):
  """Which individual of ``labelled`` each gene was copied from."""
  return np.floor(np.asarray(genes)).astype(int)


# A fitness for ``labelled`` that puts the individuals in a shuffled order,
# so "the 5 best" are not simply the first 5 rows.
SHUFFLED_FITNESS = jnp.array(
    np.random.default_rng(0).permutation(PAPER.population_size) + 1.0,
    jnp.float32)
POOL = set(np.argsort(np.asarray(SHUFFLED_FITNESS))[:PAPER.parent_pool])


@pytest.fixture(scope='module')
def paper_step():
  return jax.jit(ga.make_step(sphere, PAPER))


@pytest.fixture(scope='module')
def run(paper_step):
  """Eleven states (before and after ten generations) and ten Metrics."""
  state = ga.init(jax.random.key(0), N_GENES, PAPER)
  states, metrics = [state], []
  for _ in range(10):
    state, m = paper_step(ga.generation_key(state), state)
    states.append(state)
    metrics.append(m)
  return states, metrics


def test_elite_is_bit_identical_in_the_next_generation(run):
  states, _ = run
  for before, after in itertools.pairwise(states[1:]):
    best = int(np.argmin(before.fitness))
    np.testing.assert_array_equal(after.population[0],
                                  before.population[best])
    assert after.fitness[0] == before.fitness[best]


def test_best_fitness_never_gets_worse_and_improves(run):
  _, metrics = run
  best = np.array([float(m.best) for m in metrics])
  best_so_far = np.array([float(m.best_so_far) for m in metrics])
  assert np.all(np.diff(best) <= 0)
  np.testing.assert_array_equal(best, best_so_far)
  assert best[-1] < best[0]


def test_state_tracks_the_best_genome(run):
  states, metrics = run
  final = states[-1]
  assert final.best_fitness == metrics[-1].best_so_far
  # Rescored alone, in another compiled program than the step's batch: the
  # same to float32 rounding, which differs between CPUs (one ulp with
  # --xla_cpu_max_isa=AVX).
  assert float(sphere(final.best_genome[None])[0]) == pytest.approx(
      float(final.best_fitness), rel=1e-6)
  assert int(final.generation) == 10


def test_population_size_and_genome_length_are_constant(run):
  for state in run[0]:
    assert state.population.shape == (PAPER.population_size, N_GENES)
    assert state.population.dtype == jnp.float32
    assert state.fitness.shape == (PAPER.population_size,)


@pytest.mark.parametrize('spec', [
    PAPER,
    GASpec(population_size=7, n_elites=2, parent_pool=3, n_random=1),
    GASpec(population_size=5, n_elites=0, parent_pool=5, n_random=0),
    GASpec(population_size=5),  # no children: 1 elite and 4 newcomers
])
def test_breed_keeps_population_size(spec):
  population = labelled(spec.population_size, 10)
  fitness = jnp.arange(spec.population_size, dtype=jnp.float32) + 1
  bred = jax.jit(ga.breed, static_argnums=3)(jax.random.key(1), population,
                                              fitness, spec)
  assert bred.shape == population.shape


@pytest.mark.slow
def test_children_take_each_gene_from_one_of_two_parents_at_two_cuts():
  children_seen = 0
  for seed in range(20):
    bred = BREED(jax.random.key(seed), labelled(), SHUFFLED_FITNESS,
                 NO_MUTATION)
    for child in np.asarray(bred[1:1 + PAPER.n_children]):
      sources = origin(child)
      # Same index: the gene equals the source parent's gene there exactly.
      np.testing.assert_array_equal(child, labelled()[sources,
                                                      np.arange(N_GENES)])
      assert set(sources) <= POOL
      switches = np.count_nonzero(np.diff(sources))
      assert switches <= 2
      # Two cut points: the outer part comes from one parent.
      assert sources[0] == sources[-1] or switches == 1
      children_seen += 1
  assert children_seen == 20 * PAPER.n_children


def test_two_point_crossover_swaps_one_contiguous_block():
  first, second = jnp.zeros(50), jnp.ones(50)
  lengths = []
  for key in jax.random.split(jax.random.key(2), 200):
    child = np.asarray(ga.two_point_crossover(key, first, second))
    inside = np.flatnonzero(child == 1)
    if inside.size:
      assert np.all(np.diff(inside) == 1)
    lengths.append(inside.size)
  assert 0 < np.mean(lengths) < 50 and max(lengths) > 25


def test_crossover_rate_controls_how_many_children_are_copies():
  keys = jax.random.split(jax.random.key(3), 4000)
  first, second = jnp.zeros(100), jnp.ones(100)
  make_children = jax.jit(jax.vmap(ga.make_child, in_axes=(0, None, None, None)))
  children = make_children(keys, first, second, 0.95)
  crossed = np.mean(np.any(np.asarray(children) != 0, axis=1))
  # A crossover can pick an empty block (cuts equal), about 1 % of the time.
  assert 0.92 < crossed <= 0.95 + 5 * np.sqrt(0.95 * 0.05 / 4000)
  copies = make_children(keys[:100], first, second, 0.0)
  np.testing.assert_array_equal(copies, np.zeros((100, 100)))


def test_parents_come_only_from_the_five_best():
  parents = jax.jit(jax.vmap(ga.select_parents, in_axes=(0, None, None)),
                    static_argnums=2)(
      jax.random.split(jax.random.key(4), 500), SHUFFLED_FITNESS, PAPER)
  assert parents.shape == (500, PAPER.n_children, 2)
  assert set(np.unique(np.asarray(parents))) == POOL


def test_roulette_draws_in_proportion_to_inverse_fitness():
  pool_fitness = jnp.array([1.0, 2.0, 4.0, 8.0, 16.0])
  draws = 40000
  picks = jax.jit(jax.vmap(ga.roulette, in_axes=(0, None)))(
      jax.random.split(jax.random.key(5), draws), pool_fitness)
  observed = np.bincount(np.asarray(picks), minlength=5) / draws
  expected = (1 / pool_fitness) / np.sum(1 / pool_fitness)
  bound = 5 * np.sqrt(expected * (1 - expected) / draws)
  np.testing.assert_array_less(np.abs(observed - expected), bound)


def test_roulette_never_picks_unusable_fitness_unless_all_are():
  keys = jax.random.split(jax.random.key(6), 2000)
  pick = jax.jit(jax.vmap(ga.roulette, in_axes=(0, None)))
  some_bad = np.asarray(pick(keys, jnp.array([jnp.nan, 3.0, jnp.inf, 5.0])))
  assert set(np.unique(some_bad)) == {1, 3}
  all_bad = np.asarray(pick(keys, jnp.array([jnp.nan, jnp.inf, jnp.inf])))
  assert set(np.unique(all_bad)) == {0, 1, 2}


def test_new_individuals_lie_in_the_initial_range():
  for seed in range(10):
    bred = np.asarray(BREED(jax.random.key(seed), labelled() + 5,
                            SHUFFLED_FITNESS, NO_MUTATION))
    newcomers = bred[-PAPER.n_random:]
    assert np.all((newcomers >= -1) & (newcomers <= 1))
    assert np.all(origin(bred[:-PAPER.n_random]) >= 5)  # the others are bred
    assert np.std(newcomers) > 0.5  # spread over the range, not a constant


def test_mutation_hits_about_one_gene_in_ten_with_the_given_sigma():
  genome = jnp.zeros(200 * N_GENES)
  mutated = np.asarray(ga.mutate(jax.random.key(7), genome, 0.1, 0.1))
  hit = mutated != 0
  bound = 5 * np.sqrt(0.1 * 0.9 / genome.size)
  assert abs(hit.mean() - 0.1) < bound
  assert abs(mutated[hit].std() - 0.1) < 0.005


def test_breed_mutates_every_individual_but_the_elite():
  key = jax.random.key(8)
  unmutated = np.asarray(BREED(key, labelled(), SHUFFLED_FITNESS,
                                NO_MUTATION))
  mutated = np.asarray(BREED(key, labelled(), SHUFFLED_FITNESS, PAPER))
  best = int(np.argmin(SHUFFLED_FITNESS))
  np.testing.assert_array_equal(mutated[0], labelled()[best])
  changed = mutated[1:] != unmutated[1:]
  bound = 5 * np.sqrt(0.1 * 0.9 / changed.size)
  assert abs(changed.mean() - 0.1) < bound
  assert np.all(changed.mean(axis=1) > 0.03)  # every non-elite, newcomers too


def test_nan_and_inf_rank_worst_and_ties_keep_order():
  fitness = jnp.array([3.0, jnp.nan, 1.0, jnp.inf, 1.0, 2.0])
  np.testing.assert_array_equal(ga.ranking(fitness), [2, 4, 5, 0, 1, 3])


def test_nan_fitness_never_wins_and_is_stored_as_inf():
  def nan_for_small(genomes):
    # The individuals a minimiser would like best are made NaN.
    value = sphere(genomes)
    return jnp.where(value < jnp.median(value), jnp.nan, value)

  step = jax.jit(ga.make_step(nan_for_small, PAPER))
  state = ga.init(jax.random.key(9), 16, PAPER)
  for _ in range(3):
    state, metrics = step(ga.generation_key(state), state)
    assert not np.any(np.isnan(state.fitness))
    assert int(metrics.n_unstable) == np.sum(np.isinf(state.fitness)) > 0
    assert np.isfinite(metrics.best) and np.isfinite(metrics.mean)
    assert np.isfinite(state.best_fitness)
    assert float(nan_for_small(state.best_genome[None])[0]) == pytest.approx(
        float(state.best_fitness), rel=1e-6)  # rescored alone: float32 rounding


def test_a_wholly_unstable_population_gives_inf_not_nan():
  step = jax.jit(ga.make_step(lambda g: jnp.full(g.shape[0], jnp.nan), PAPER))
  state = ga.init(jax.random.key(10), 16, PAPER)
  for _ in range(2):
    state, metrics = step(ga.generation_key(state), state)
  assert [float(m) for m in metrics[1:5]] == [np.inf, np.inf, np.inf, 20]
  assert state.population.shape == (20, 16)
  assert np.all(np.isfinite(state.population))


@pytest.mark.slow
def test_the_generation_step_traces_once():
  traces = []

  def counted(genomes):
    traces.append(genomes.shape)
    return sphere(genomes)

  step = jax.jit(ga.make_step(counted, PAPER))
  state = ga.init(jax.random.key(11), 8, PAPER)
  for _ in range(5):
    state, _ = step(ga.generation_key(state), state)
  assert traces == [(PAPER.population_size, 8)]


def test_breed_is_the_same_jitted_and_not():
  args = (jax.random.key(12), labelled(), SHUFFLED_FITNESS)
  np.testing.assert_array_equal(ga.breed(*args, NO_MUTATION),
                                BREED(*args, NO_MUTATION))
  # Compiled, gene + sigma * noise may fuse into one multiply-add: 1 ulp.
  np.testing.assert_allclose(ga.breed(*args, PAPER), BREED(*args, PAPER),
                             rtol=2e-7, atol=6e-8)


def test_the_same_seed_gives_the_same_run(run, paper_step):
  state = ga.init(jax.random.key(0), N_GENES, PAPER)
  for _ in range(3):
    state, _ = paper_step(ga.generation_key(state), state)
  expected = run[0][3]
  for name in ('population', 'fitness', 'best_genome', 'best_fitness'):
    np.testing.assert_array_equal(getattr(state, name),
                                  getattr(expected, name))
  other = ga.init(jax.random.key(1), N_GENES, PAPER)
  assert not np.array_equal(other.population, run[0][0].population)


def test_init_draws_uniformly_in_range_and_is_unevaluated():
  state = ga.init(jax.random.key(13), N_GENES, PAPER)
  assert np.all(np.abs(state.population) <= 1)
  assert np.all(np.isinf(state.fitness)) and np.isinf(state.best_fitness)
  assert int(state.generation) == 0
  with pytest.raises(ValueError, match='n_genes must be an integer >= 1, got 0'):
    ga.init(jax.random.key(0), 0, PAPER)


@pytest.mark.parametrize('changes, message', [
    ({'population_size': 0}, 'GASpec.population_size must be an integer >= 1'),
    ({'parent_pool': 21},
     r'GASpec.population_size must be >= parent_pool \(21\), the individuals '
     r'the parents are drawn from, got 20'),
    ({'n_random': 20},
     r'GASpec.population_size must be >= n_elites \+ n_random \(1 \+ 20\)'),
    ({'mutation_rate': 1.5}, 'GASpec.mutation_rate must be a probability'),
    ({'crossover_rate': -0.1}, 'GASpec.crossover_rate must be a probability'),
    ({'mutation_sigma': float('nan')}, 'GASpec.mutation_sigma must be'),
    ({'n_elites': -1}, 'GASpec.n_elites must be an integer >= 0'),
])
def test_bad_ga_settings_raise_naming_the_field(changes, message):
  with pytest.raises(ValueError, match=message):
    dataclasses.replace(PAPER, **changes)


def test_the_paper_defaults():
  assert (PAPER.population_size, PAPER.n_generations, PAPER.n_elites,
          PAPER.parent_pool, PAPER.n_children, PAPER.n_random) == (
              20, 300, 1, 5, 15, 4)
  assert (PAPER.crossover_rate, PAPER.mutation_rate) == (0.95, 0.1)


# ------------------------------------------------------------------ ask/tell


def test_ask_then_tell_is_the_compiled_step(run):
  """The same run driven by ask, the fitness and tell as three calls ends
  where the one-call make_step run ended (XLA may fuse the one call
  differently, so equal to float32 rounding)."""
  states, metrics = run
  ask, tell = jax.jit(ga.ask, static_argnums=2), jax.jit(ga.tell)
  state = ga.init(jax.random.key(0), N_GENES, PAPER)
  for generation in range(10):
    population = ask(ga.generation_key(state), state, PAPER)
    state, told = tell(state, population, sphere(population))
    assert int(told.generation) == generation
    np.testing.assert_allclose(float(told.best),
                               float(metrics[generation].best), rtol=1e-5)
  np.testing.assert_allclose(state.population, states[-1].population,
                             rtol=1e-5, atol=1e-6)
  np.testing.assert_allclose(state.best_fitness, states[-1].best_fitness,
                             rtol=1e-5)


def test_the_first_ask_is_the_initial_population_and_later_ones_breed():
  state = ga.init(jax.random.key(5), N_GENES, PAPER)
  first = ga.ask(jax.random.key(1), state, PAPER)
  np.testing.assert_array_equal(first, state.population)
  state, _ = ga.tell(state, first, sphere(first))
  second = ga.ask(jax.random.key(1), state, PAPER)
  assert second.shape == first.shape
  np.testing.assert_array_equal(second[0], first[int(np.argmin(sphere(first)))])
  assert not np.array_equal(second[1:], first[1:])


@pytest.mark.slow
def test_the_c_reference_can_drive_the_paper_ga():
  """Any fitness can drive the GA through ask/tell: here C MuJoCo on a tiny
  body, one genome at a time."""
  from centipede.config import BodySpec, TaskSpec
  from centipede.controller import genome_size
  from centipede.engine_reference import CReference
  spec = dataclasses.replace(PAPER, population_size=6, parent_pool=3,
                             n_random=1)
  reference = CReference(BodySpec(n_segments=2), TaskSpec(n_steps=20))
  state = ga.init(jax.random.key(0), genome_size(), spec)
  history = []
  for _ in range(3):
    population = np.asarray(ga.ask(ga.generation_key(state), state, spec))
    scores = [reference.run(genome).fitness for genome in population]
    state, metrics = ga.tell(state, population, np.array(scores, np.float32))
    history.append(metrics)
  assert int(state.generation) == 3
  best_so_far = [float(m.best_so_far) for m in history]
  assert best_so_far == sorted(best_so_far, reverse=True)
  assert float(state.best_fitness) == min(float(m.best) for m in history)
  assert float(state.best_fitness) == pytest.approx(
      reference.run(np.asarray(state.best_genome)).fitness, rel=1e-6)


# ------------------------------------------- counts that scale with P


def test_fractions_scale_the_parent_pool_and_the_newcomers():
  large = GASpec(population_size=4096, parent_fraction=0.25,
                 random_fraction=0.2)
  assert (large.n_parents, large.n_newcomers, large.n_children) == (
      1024, 819, 4096 - 1 - 819)
  paper_shares = GASpec(parent_fraction=0.25, random_fraction=0.2)
  assert (paper_shares.n_parents, paper_shares.n_newcomers) == (
      PAPER.parent_pool, PAPER.n_random)
  assert (PAPER.n_parents, PAPER.n_newcomers) == (5, 4)
  assert GASpec(population_size=3, parent_fraction=0.01,
                n_random=0).n_parents == 1


def test_with_a_parent_fraction_parents_come_from_that_many_best():
  spec = GASpec(population_size=40, parent_fraction=0.25, random_fraction=0.1)
  fitness = jax.random.permutation(jax.random.key(8),
                                   jnp.arange(40, dtype=jnp.float32) + 1)
  parents = jax.jit(jax.vmap(ga.select_parents, in_axes=(0, None, None)),
                    static_argnums=2)(
      jax.random.split(jax.random.key(4), 300), fitness, spec)
  assert parents.shape == (300, 40 - 1 - 4, 2)
  best_ten = set(np.asarray(jnp.argsort(fitness)[:10]))
  assert set(np.unique(np.asarray(parents))) == best_ten


@pytest.mark.slow
def test_with_a_random_fraction_that_many_newcomers_are_drawn():
  spec = dataclasses.replace(NO_MUTATION, population_size=40,
                             random_fraction=0.25)
  population = labelled(40) + 5
  fitness = jnp.arange(40, dtype=jnp.float32) + 1
  bred = np.asarray(BREED(jax.random.key(2), population, fitness, spec))
  fresh = np.all(np.abs(bred) <= 1, axis=1)
  np.testing.assert_array_equal(fresh, np.arange(40) >= 30)


@pytest.mark.parametrize('changes, message', [
    ({'parent_fraction': 0.0}, 'GASpec.parent_fraction must be null'),
    ({'parent_fraction': 1.5}, 'GASpec.parent_fraction must be null'),
    ({'random_fraction': float('nan')}, 'GASpec.random_fraction must be null'),
    ({'random_fraction': 1.0},
     r'GASpec.random_fraction must be <= population_size - n_elites \(19\) '
     r'\(it makes 20 newcomers\)'),
])
def test_bad_fractions_raise_naming_the_field(changes, message):
  with pytest.raises(ValueError, match=message):
    dataclasses.replace(PAPER, **changes)
