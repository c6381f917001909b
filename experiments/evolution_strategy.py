"""Reuse the fitness from another optimiser: an evolution strategy, in one jit.

``centipede.make_fitness`` is a pure JAX function, so any JAX optimiser can
call it inside its own compiled code. Here a plain OpenAI-style evolution
strategy (antithetic Gaussian perturbations, centred ranks, a gradient step
on the mean) runs its whole search, every iteration, inside one ``jit``
through ``lax.scan``: one compile, one call.

    python -m experiments.evolution_strategy
    python -m experiments.evolution_strategy --segments 8 --steps 500

Prints the fitness of the search mean and of the best perturbation at each
iteration, and the wall times of the compile and of the run.
"""

from __future__ import annotations

import argparse
import time

import jax
import jax.numpy as jnp

import centipede


def make_search(fitness, n_genes: int, n_iterations: int, n_pairs: int,
                sigma: float, learning_rate: float):
  """Builds ``search(key) -> (mean f32[G], history f32[n_iterations, 2])``.

  Each iteration evaluates the mean and 2 * n_pairs mirrored perturbations
  of it in one batch; history holds (mean's fitness, best fitness).
  """

  def iteration(mean, key):
    noise = jax.random.normal(key, (n_pairs, n_genes))
    genomes = jnp.concatenate([mean[None], mean + sigma * noise,
                               mean - sigma * noise])
    scores = fitness(genomes)
    worst = jnp.max(jnp.where(jnp.isfinite(scores), scores, -jnp.inf))
    perturbed = jnp.where(jnp.isfinite(scores[1:]), scores[1:], worst)
    ranks = jnp.argsort(jnp.argsort(perturbed)) / (2 * n_pairs - 1) - 0.5
    slope = (ranks[:n_pairs] - ranks[n_pairs:]) @ noise / (n_pairs * sigma)
    return mean - learning_rate * slope, jnp.stack([scores[0], scores.min()])

  def search(key):
    start = jax.random.uniform(jax.random.fold_in(key, 0), (n_genes,),
                               minval=-1.0, maxval=1.0)
    keys = jax.random.split(jax.random.fold_in(key, 1), n_iterations)
    return jax.lax.scan(iteration, start, keys)

  return search


def main() -> None:
  parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
  parser.add_argument('--segments', type=int, default=3)
  parser.add_argument('--steps', type=int, default=200)
  parser.add_argument('--iterations', type=int, default=20)
  parser.add_argument('--pairs', type=int, default=8)
  parser.add_argument('--sigma', type=float, default=0.1)
  parser.add_argument('--learning-rate', type=float, default=0.1)
  parser.add_argument('--seed', type=int, default=0)
  args = parser.parse_args()

  fitness = centipede.make_fitness(
      centipede.BodySpec(n_segments=args.segments),
      centipede.TaskSpec(n_steps=args.steps))
  search = jax.jit(make_search(fitness, centipede.genome_size(),
                               args.iterations, args.pairs, args.sigma,
                               args.learning_rate))
  key = jax.random.key(args.seed)
  start = time.perf_counter()
  compiled = search.lower(key).compile()
  compile_s = time.perf_counter() - start
  start = time.perf_counter()
  _, history = jax.block_until_ready(compiled(key))
  run_s = time.perf_counter() - start

  print(f'evolution strategy on {args.segments} segments, {args.steps} steps: '
        f'{args.iterations} iterations x {2 * args.pairs + 1} trials, '
        f'sigma {args.sigma}, learning rate {args.learning_rate}')
  print('iteration  mean fitness  best fitness')
  for i, (mean_fitness, best) in enumerate(history.tolist()):
    print(f'{i:9d}  {mean_fitness:12.2f}  {best:12.2f}')
  print(f'standing still scores {args.steps * 2.0:.2f}; compile '
        f'{compile_s:.1f} s, run {run_s:.1f} s (one call)')


if __name__ == '__main__':
  main()
