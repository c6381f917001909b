"""evosax as the optimiser: its evolution strategies and GAs on the fitness.

``centipede.make_fitness`` is a pure JAX function of a population, so an
evosax algorithm can drive it directly: ask for a population, score it,
tell (``centipede.strategies``, the generation that ``train --set
ga.strategy=NAME`` runs). Here the whole search, every generation's ask,
trials and tell, runs inside one ``jit`` through ``lax.scan``: one
compile, one call.

    python -m experiments.evosax_search              # both, 3 segments
    python -m experiments.evosax_search --algorithm SimpleGA --segments 8 \
        --steps 500

Needs the evosax extra (``pip install -e '.[evosax]'``). Prints the
best fitness found by each generation, and the wall times of the compile and
of the run. Fitness is minimised, as evosax does.
"""

from __future__ import annotations

import argparse
import time

import jax

import centipede

from centipede import ga
from centipede import strategies
from centipede.config import GASpec

# One evolution strategy and one GA; any algorithm of evosax.algorithms fits
# the same ask/tell loop (centipede.strategies).
ALGORITHMS = ('Open_ES', 'SimpleGA')


def make_algorithm(name: str, population_size: int, n_genes: int,
                   sigma: float, learning_rate: float) -> GASpec:
  """The GASpec of an evosax algorithm over flat genomes f32[n_genes]
  (``centipede.strategies``): Open_ES (antithetic Gaussian perturbations of
  std sigma, Adam steps of learning_rate on the mean) or SimpleGA
  (truncation to the best half, Gaussian mutation of std sigma). SystemExit
  naming the extra if evosax is missing."""
  if name not in ALGORITHMS:
    raise ValueError(f'algorithm must be one of {ALGORITHMS}, got {name!r}')
  spec = GASpec(population_size=population_size, strategy=name,
                strategy_std=sigma, strategy_learning_rate=learning_rate)
  try:
    strategies.make_algorithm(spec, n_genes)
  except ValueError as error:
    raise SystemExit(f'evosax_search.py: {error}') from None
  return spec


def make_search(spec: GASpec, fitness, n_genes: int, n_generations: int):
  """Builds ``search(key) -> (best genome f32[G], best fitness f32[],
  best so far per generation f32[n_generations])``, pure JAX: jit it.

  The start is ``strategies.init``'s: uniform in [-init_range,
  init_range], as the project's GA draws it; each generation is
  ``strategies.make_step``'s, the one ``train`` runs.
  """
  step = strategies.make_step(fitness, spec, n_genes)

  def generation(state, _):
    state, metrics = step(ga.generation_key(state), state)
    return state, metrics.best_so_far

  def search(key):
    state, history = jax.lax.scan(
        generation, strategies.init(key, n_genes, spec), None,
        length=n_generations)
    return state.best_genome, state.best_fitness, history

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
