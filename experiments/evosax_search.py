"""evosax as the optimiser: its evolution strategies and GAs on the fitness.

``centipede.make_fitness`` is a pure JAX function of a population, so an
evosax algorithm can drive it directly: ask for a population, score it,
tell. Here the whole search, every generation's ask, trials and tell, runs
inside one ``jit`` through ``lax.scan``: one compile, one call.

    python experiments/evosax_search.py              # both, 3 segments
    python experiments/evosax_search.py --algorithm SimpleGA --segments 8 \
        --steps 500

Needs the experiments extra (``pip install -e '.[experiments]'``). Prints the
best fitness found by each generation, and the wall times of the compile and
of the run. Fitness is minimised, as evosax does.
"""

from __future__ import annotations

import argparse
import time

import jax
import jax.numpy as jnp

import centipede

try:
  import evosax.algorithms as evosax_algorithms
  import optax
except ImportError as error:  # pragma: no cover - a message, not a traceback
  raise SystemExit(f'evosax_search.py needs evosax: pip install -e '
                   f"'.[experiments]' ({error})") from None

# One evolution strategy and one GA; any algorithm of evosax.algorithms fits
# the same ask/tell loop.
ALGORITHMS = ('Open_ES', 'SimpleGA')
# evosax starts these from a scored population, the others from a mean.
POPULATION_BASED = (
    evosax_algorithms.population_based.base.PopulationBasedAlgorithm)


def make_algorithm(name: str, population_size: int, n_genes: int,
                   sigma: float, learning_rate: float):
  """An evosax algorithm over flat genomes f32[n_genes]: Open_ES (antithetic
  Gaussian perturbations of std sigma, Adam steps of learning_rate on the
  mean) or SimpleGA (truncation to the best half, Gaussian mutation of std
  sigma)."""
  solution = jnp.zeros(n_genes)
  sigma_schedule = optax.constant_schedule(sigma)
  if name == 'Open_ES':
    return evosax_algorithms.Open_ES(
        population_size, solution, optimizer=optax.adam(learning_rate),
        std_schedule=sigma_schedule)
  if name == 'SimpleGA':
    return evosax_algorithms.SimpleGA(population_size, solution,
                                      std_schedule=sigma_schedule)
  raise ValueError(f'algorithm must be one of {ALGORITHMS}, got {name!r}')


def make_search(algorithm, fitness, n_genes: int, n_generations: int,
                init_range: float = 1.0):
  """Builds ``search(key) -> (best genome f32[G], best fitness f32[],
  best so far per generation f32[n_generations])``, pure JAX: jit it.

  The start is uniform in [-init_range, init_range], as the project's GA
  draws it: a population for a population-based algorithm (scored before
  the first generation, as evosax's init wants), a mean for a
  distribution-based one.
  """
  params = algorithm.default_params
  population_based = isinstance(algorithm, POPULATION_BASED)

  def start(key):
    init_key, draw_key = jax.random.split(key)
    if population_based:
      population = jax.random.uniform(
          draw_key, (algorithm.population_size, n_genes),
          minval=-init_range, maxval=init_range)
      return algorithm.init(init_key, population, fitness(population), params)
    mean = jax.random.uniform(draw_key, (n_genes,), minval=-init_range,
                              maxval=init_range)
    return algorithm.init(init_key, mean, params)

  def generation(state, key):
    ask_key, tell_key = jax.random.split(key)
    population, state = algorithm.ask(ask_key, state, params)
    state, _ = algorithm.tell(tell_key, population, fitness(population),
                              state, params)
    return state, state.best_fitness

  def search(key):
    start_key, run_key = jax.random.split(key)
    state, history = jax.lax.scan(generation, start(start_key),
                                  jax.random.split(run_key, n_generations))
    return state.best_solution, state.best_fitness, history

  return search


def main() -> None:
  parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
  add = parser.add_argument
  add('--algorithm', choices=ALGORITHMS, nargs='+', default=list(ALGORITHMS))
  add('--segments', type=int, default=3)
  add('--steps', type=int, default=200)
  add('--generations', type=int, default=20)
  add('--population', type=int, default=16)
  add('--sigma', type=float, default=0.1)
  add('--learning-rate', type=float, default=0.05,
      help='Open_ES only (default %(default)s)')
  add('--seed', type=int, default=0)
  args = parser.parse_args()

  body = centipede.BodySpec(n_segments=args.segments)
  task = centipede.TaskSpec(n_steps=args.steps)
  fitness = centipede.make_fitness(body, task)
  n_genes = centipede.genome_size()
  key = jax.random.key(args.seed)
  for name in args.algorithm:
    algorithm = make_algorithm(name, args.population, n_genes, args.sigma,
                               args.learning_rate)
    search = jax.jit(make_search(algorithm, fitness, n_genes,
                                 args.generations))
    started = time.perf_counter()
    compiled = search.lower(key).compile()
    compile_s = time.perf_counter() - started
    started = time.perf_counter()
    _, best, history = jax.block_until_ready(compiled(key))
    run_s = time.perf_counter() - started
    print(f'evosax {name} on {args.segments} segments, {args.steps} steps: '
          f'{args.generations} generations x {args.population} trials, '
          f'sigma {args.sigma}')
    print('generation  best fitness so far')
    for generation, value in enumerate(history.tolist()):
      print(f'{generation:10d}  {value:19.2f}')
    print(f'best {float(best):.2f}; standing still scores about '
          f'{args.steps * task.light_distance:.2f}; compile {compile_s:.1f} s, '
          f'run {run_s:.1f} s (one call)\n')


if __name__ == '__main__':
  main()
