"""The paper's real-coded genetic algorithm in pure JAX (docs/spec.md §4).

Operators are small pure functions, key first, on one individual; ``breed``
vmaps them over the population. The whole generation (breed, evaluate, keep
the best) is one function ``step(key, state) -> (state, metrics)`` that jits
into one compiled call:

    step = jax.jit(ga.make_step(centipede.make_fitness(body), GASpec()))
    state = ga.init(jax.random.key(0), centipede.genome_size(), GASpec())
    for _ in range(300):
      state, metrics = step(ga.generation_key(state), state)

The same generation is also ``ask`` then ``tell``, for a fitness that is not
JAX (the C-MuJoCo reference, a user's own):

    population = ga.ask(ga.generation_key(state), state, spec)
    state, metrics = ga.tell(state, population, my_fitness(population))

Fitness is minimised. NaN fitness is stored and ranked as +inf (worst).
Static settings (GASpec, the fitness function) are closed over; only the
state is traced.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any, NamedTuple

import jax
import jax.numpy as jnp

from centipede.config import GASpec

if TYPE_CHECKING:
  from centipede.fitness import FitnessFn


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class GAState:
  """Everything a run needs to continue, as a pytree.

  Attributes:
    population: f32[P, G], the current generation.
    fitness: f32[P], its fitness (+inf before it has been evaluated; never
      NaN).
    best_genome: f32[G], the best individual found so far.
    best_fitness: f32[], its fitness (+inf before the first evaluation).
    generation: i32[], how many generations have been evaluated.
    key: the run's root PRNG key; generation g draws from
      ``jax.random.fold_in(key, g)`` (see ``generation_key``), so a run
      resumed from any state continues exactly as it would have.
    strategy: the state of an evosax algorithm driving the run
      (centipede.strategies), a pytree of arrays; () for the paper's GA,
      whose state is the population itself.
  """

  population: jax.Array
  fitness: jax.Array
  best_genome: jax.Array
  best_fitness: jax.Array
  generation: jax.Array
  key: jax.Array
  strategy: Any = ()

  def replace(self, **changes) -> GAState:
    return dataclasses.replace(self, **changes)


class Metrics(NamedTuple):
  """One generation's figures, all scalars.

  generation is the index of the evaluated generation (0 = the initial
  random population); mean and worst are over the finite fitness values
  (+inf if there are none); n_unstable counts individuals with non-finite
  fitness; best_so_far is the best fitness of the run up to and including
  this generation.
  """

  generation: jax.Array
  best: jax.Array
  mean: jax.Array
  worst: jax.Array
  n_unstable: jax.Array
  best_so_far: jax.Array


# ---------------------------------------------------------------- operators


def random_genome(key: jax.Array, n_genes: int,
                  init_range: float) -> jax.Array:
  """f32[n_genes] uniform in [-init_range, init_range]."""
  return jax.random.uniform(key, (n_genes,), minval=-init_range,
                            maxval=init_range)


def ranking(fitness: jax.Array) -> jax.Array:
  """i32[P]: indices of f32[P] fitness, best (lowest) first; NaN ranks as
  +inf, and ties keep index order."""
  return jnp.argsort(jnp.where(jnp.isnan(fitness), jnp.inf, fitness),
                     stable=True)


def roulette(key: jax.Array, pool_fitness: jax.Array) -> jax.Array:
  """i32[]: an index into f32[K] pool_fitness, drawn with probability
  proportional to 1 / fitness.

  Only finite, positive fitness gets weight; if no member has any, the draw
  is uniform over the pool.
  """
  usable = jnp.isfinite(pool_fitness) & (pool_fitness > 0)
  weights = jnp.where(usable, 1.0 / jnp.where(usable, pool_fitness, 1.0), 0.0)
  weights = jnp.where(weights.sum() > 0, weights, 1.0)
  return jax.random.choice(key, pool_fitness.shape[0],
                           p=weights / weights.sum())


def two_point_crossover(key: jax.Array, first: jax.Array,
                        second: jax.Array) -> jax.Array:
  """f32[G]: ``first`` with the genes between two random cut points, drawn
  uniformly from 0..G, taken from ``second`` at the same indices."""
  n_genes = first.shape[0]
  cuts = jnp.sort(jax.random.randint(key, (2,), 0, n_genes + 1))
  index = jnp.arange(n_genes)
  return jnp.where((index >= cuts[0]) & (index < cuts[1]), second, first)


def make_child(key: jax.Array, first: jax.Array, second: jax.Array,
               crossover_rate: float) -> jax.Array:
  """f32[G]: two-point crossover of the parents with probability
  crossover_rate, else a copy of ``first``."""
  cross_key, cut_key = jax.random.split(key)
  child = two_point_crossover(cut_key, first, second)
  return jnp.where(jax.random.bernoulli(cross_key, crossover_rate), child,
                   first)


def mutate(key: jax.Array, genome: jax.Array, rate: float,
           sigma: float) -> jax.Array:
  """f32[G]: each gene, with probability ``rate``, plus N(0, sigma^2)."""
  hit_key, noise_key = jax.random.split(key)
  hit = jax.random.bernoulli(hit_key, rate, genome.shape)
  noise = sigma * jax.random.normal(noise_key, genome.shape)
  return jnp.where(hit, genome + noise, genome)


def select_parents(key: jax.Array, fitness: jax.Array,
                   spec: GASpec) -> jax.Array:
  """i32[n_children, 2]: population indices of each child's two parents,
  each drawn independently by roulette among the spec.n_parents best."""
  pool = ranking(fitness)[:spec.n_parents]
  keys = jax.random.split(key, (spec.n_children, 2))
  picks = jax.vmap(jax.vmap(roulette, in_axes=(0, None)), in_axes=(0, None))(
      keys, fitness[pool])
  return pool[picks]


def breed(key: jax.Array, population: jax.Array, fitness: jax.Array,
          spec: GASpec) -> jax.Array:
  """The next generation, f32[P, G], from an evaluated one.

  Rows: the n_elites best unchanged, then the n_children children, then the
  n_newcomers new individuals; every row but the elites is then mutated.
  """
  n_genes = population.shape[1]
  parent_key, child_key, random_key, mutate_key = jax.random.split(key, 4)
  elites = population[ranking(fitness)[:spec.n_elites]]
  parents = select_parents(parent_key, fitness, spec)
  children = jax.vmap(make_child, in_axes=(0, 0, 0, None))(
      jax.random.split(child_key, spec.n_children),
      population[parents[:, 0]], population[parents[:, 1]],
      spec.crossover_rate)
  newcomers = jax.vmap(random_genome, in_axes=(0, None, None))(
      jax.random.split(random_key, spec.n_newcomers), n_genes,
      spec.init_range)
  offspring = jnp.concatenate([children, newcomers]).astype(population.dtype)
  offspring = jax.vmap(mutate, in_axes=(0, 0, None, None))(
      jax.random.split(mutate_key, offspring.shape[0]), offspring,
      spec.mutation_rate, spec.mutation_sigma)
  return jnp.concatenate([elites, offspring])


# ------------------------------------------------------------ the generation


def init(key: jax.Array, n_genes: int, spec: GASpec = GASpec()) -> GAState:
  """A state whose population, f32[P, n_genes], is uniform in
  [-init_range, init_range] and not yet evaluated. ``key`` seeds the whole
  run: one half draws the population, the other is the state's root key."""
  if not isinstance(n_genes, int) or n_genes < 1:
    raise ValueError(f'n_genes must be an integer >= 1, got {n_genes!r}')
  init_key, run_key = jax.random.split(key)
  population = jax.vmap(random_genome, in_axes=(0, None, None))(
      jax.random.split(init_key, spec.population_size), n_genes,
      spec.init_range)
  return GAState(
      population=population,
      fitness=jnp.full(spec.population_size, jnp.inf, jnp.float32),
      best_genome=population[0],
      best_fitness=jnp.array(jnp.inf, jnp.float32),
      generation=jnp.array(0, jnp.int32),
      key=run_key,
  )


def generation_key(state: GAState) -> jax.Array:
  """The key for the state's next generation: fold_in(root key, generation)."""
  return jax.random.fold_in(state.key, state.generation)


def ask(key: jax.Array, state: GAState,
        spec: GASpec = GASpec()) -> jax.Array:
  """f32[P, G]: the population to evaluate next. Before the first
  evaluation (generation 0) the state's initial population, later the next
  generation bred from the evaluated one with ``key``."""
  bred = breed(key, state.population, state.fitness, spec)
  return jnp.where(state.generation == 0, state.population, bred)


def tell(state: GAState, population: jax.Array,
         fitness: jax.Array) -> tuple[GAState, Metrics]:
  """The state after evaluating ``population`` (from ``ask``) to ``fitness``
  f32[P] (lower is better; NaN is stored as +inf), and that generation's
  Metrics. Pure JAX: jit it, or call it on host arrays."""
  fitness = jnp.asarray(fitness, jnp.float32)
  fitness = jnp.where(jnp.isnan(fitness), jnp.inf, fitness)
  best = jnp.argmin(fitness)
  improved = fitness[best] < state.best_fitness
  best_fitness = jnp.where(improved, fitness[best], state.best_fitness)
  finite = jnp.isfinite(fitness)
  n_finite = finite.sum()
  metrics = Metrics(
      generation=state.generation,
      best=fitness[best],
      mean=jnp.where(n_finite > 0,
                     jnp.where(finite, fitness, 0).sum() / n_finite,
                     jnp.inf),
      worst=jnp.where(n_finite > 0,
                      jnp.where(finite, fitness, -jnp.inf).max(), jnp.inf),
      n_unstable=fitness.shape[0] - n_finite,
      best_so_far=best_fitness,
  )
  new_state = state.replace(
      population=population,
      fitness=fitness,
      best_genome=jnp.where(improved, population[best], state.best_genome),
      best_fitness=best_fitness,
      generation=state.generation + 1,
  )
  return new_state, metrics


def make_step(fitness_fn: FitnessFn, spec: GASpec = GASpec()):
  """Builds ``step(key, state) -> (state, Metrics)``, one generation:
  ``ask``, evaluate with fitness_fn, ``tell``. Jit the result; it traces
  once per run.

  Args:
    fitness_fn: f32[P, G] -> f32[P], lower is better (NaN counts as +inf).
    spec: the GA's settings, static.
  """

  def step(key: jax.Array, state: GAState) -> tuple[GAState, Metrics]:
    population = ask(key, state, spec)
    return tell(state, population, fitness_fn(population))

  return step
