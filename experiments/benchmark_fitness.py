"""Time the fitness: JAX compile and one population's evaluation.

Prints, for the default body and physics with and without collision proxies,
the compile time and the wall time to evaluate one population (the paper's
20 individuals, 500 steps), the best of --repeats runs. With --devices 2 the
population is sharded over two XLA CPU devices, which is how both cores of a
2-core machine get used (the flag must be set before JAX starts, so the
script sets it itself).

    python experiments/benchmark_fitness.py
    python experiments/benchmark_fitness.py --devices 2
"""

from __future__ import annotations

import argparse
import os
import time


def parse_args() -> argparse.Namespace:
  parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
  parser.add_argument('--population', type=int, default=20)
  parser.add_argument('--segments', type=int, default=8)
  parser.add_argument('--devices', type=int, default=1,
                      help='XLA CPU devices to shard the population over')
  parser.add_argument('--repeats', type=int, default=3)
  return parser.parse_args()


def main() -> None:
  args = parse_args()
  if args.devices > 1:
    os.environ['XLA_FLAGS'] = (
        os.environ.get('XLA_FLAGS', '')
        + f' --xla_force_host_platform_device_count={args.devices}')
  import dataclasses  # pylint: disable=g-import-not-at-top
  import jax  # pylint: disable=g-import-not-at-top
  from jax.sharding import Mesh, NamedSharding, PartitionSpec  # pylint: disable=g-import-not-at-top
  import numpy as np  # pylint: disable=g-import-not-at-top
  import centipede  # pylint: disable=g-import-not-at-top

  if args.population % args.devices:
    raise SystemExit(f'--population {args.population} must be a multiple of '
                     f'--devices {args.devices}')
  mesh = Mesh(np.array(jax.devices()[:args.devices]), ('population',))
  sharding = NamedSharding(mesh, PartitionSpec('population'))
  genomes = jax.device_put(
      jax.random.uniform(jax.random.key(0),
                         (args.population, centipede.genome_size()),
                         minval=-1.0, maxval=1.0), sharding)
  task = centipede.TaskSpec()
  print(f'{args.population} individuals x {task.n_steps} steps, '
        f'{args.segments} segments, {args.devices} {jax.default_backend()} '
        f'device(s)')
  for proxies in (True, False):
    body = dataclasses.replace(centipede.BodySpec(), n_segments=args.segments,
                               collision_proxies=proxies)
    fitness = jax.jit(centipede.make_fitness(body, task),
                      in_shardings=sharding, out_shardings=sharding)
    start = time.perf_counter()
    compiled = fitness.lower(genomes).compile()
    compile_s = time.perf_counter() - start
    runs = []
    for _ in range(args.repeats):
      start = time.perf_counter()
      compiled(genomes).block_until_ready()
      runs.append(time.perf_counter() - start)
    steps = args.population * task.n_steps * body.substeps
    print(f'collision proxies {str(proxies):5}: compile {compile_s:5.1f} s, '
          f'population {min(runs):5.2f} s '
          f'({min(runs) / steps * 1e6:.0f} us per physics step per '
          f'individual)')


if __name__ == '__main__':
  main()
