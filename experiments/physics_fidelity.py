"""Does the default physics setting rank individuals as a fine reference does?

SPEC.md §3 accepts a physics setting only if, over random genomes, the
Spearman rank correlation between its fitness and a fine reference's is at
least 0.9. The reference here is C MuJoCo in float64 with a 1/2400 s step,
100 Newton iterations and the full collision shapes (torso box, leg capsule);
the candidates are MJX (float32) settings, the default among them. The script
also reports what the default costs: the JAX compile time and the time to
evaluate one population of 20 on this machine.

    python experiments/physics_fidelity.py                 # default only
    python experiments/physics_fidelity.py --substeps 1 2 4 --proxies both \
        --genomes 100 --ceiling
    python experiments/physics_fidelity.py --genomes 100 --solver 4:8 2:4 1:2
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import jax
import numpy as np
from scipy import stats

import centipede
from centipede.config import BodySpec, TaskSpec
from centipede.reference import run_trial_c

REFERENCE = BodySpec(collision_proxies=False, substeps=40,
                     solver_iterations=100, linesearch_iterations=50)
RHO_REQUIRED = 0.9


def random_genomes(seed: int, count: int) -> np.ndarray:
  """GA-style initial individuals: genes uniform in [-1, 1]."""
  key = jax.random.key(seed)
  return np.asarray(jax.random.uniform(
      key, (count, centipede.genome_size()), minval=-1.0, maxval=1.0))


def time_population(body: BodySpec, task: TaskSpec, genomes: np.ndarray
                    ) -> tuple[np.ndarray, float, float]:
  """MJX fitness of ``genomes``; returns (fitness, compile s, run s)."""
  fitness = jax.jit(centipede.make_fitness(body, task))
  start = time.perf_counter()
  compiled = fitness.lower(genomes).compile()
  compile_s = time.perf_counter() - start
  start = time.perf_counter()
  values = np.asarray(compiled(genomes).block_until_ready())
  return values, compile_s, time.perf_counter() - start


def main() -> None:
  parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
  parser.add_argument('--genomes', type=int, default=40,
                      help='random genomes to rank (default %(default)s)')
  parser.add_argument('--seed', type=int, default=0)
  parser.add_argument('--substeps', type=int, nargs='+',
                      default=[BodySpec().substeps],
                      help='candidate substeps per 1/60 s control step')
  parser.add_argument('--solver', nargs='+', metavar='ITER:LS',
                      default=[f'{BodySpec().solver_iterations}:'
                               f'{BodySpec().linesearch_iterations}'],
                      help='candidate most Newton iterations : most line-'
                      'search iterations (default %(default)s)')
  parser.add_argument('--ceiling', action='store_true',
                      help='also rank with a reference of half its step, to '
                      'show how far the ranking itself is reproducible')
  parser.add_argument('--proxies', choices=['on', 'off', 'both'],
                      default='on' if BodySpec().collision_proxies else 'off',
                      help='collision proxies in the candidates')
  args = parser.parse_args()

  task = TaskSpec()
  genomes = random_genomes(args.seed, args.genomes)
  print(f'{args.genomes} random genomes (seed {args.seed}), '
        f'{task.n_steps} steps, body of {BodySpec().n_segments} segments')

  start = time.perf_counter()
  reference = np.array([run_trial_c(g, REFERENCE, task).fitness for g in genomes])
  print(f'reference: C MuJoCo float64, step {REFERENCE.timestep:.3g} s, '
        f'{REFERENCE.solver_iterations} iterations, full shapes: '
        f'{time.perf_counter() - start:.1f} s; fitness '
        f'{np.min(reference):.0f}..{np.max(reference):.0f}')

  if args.ceiling:
    finer = dataclasses.replace(REFERENCE, substeps=2 * REFERENCE.substeps)
    values = np.array([run_trial_c(g, finer, task).fitness for g in genomes])
    rho = stats.spearmanr(values, reference).statistic
    print(f'ceiling: reference at step {finer.timestep:.3g} s against the '
          f'reference: rho {rho:.3f}')

  proxies = {'on': [True], 'off': [False], 'both': [True, False]}[args.proxies]
  solvers = [tuple(int(n) for n in text.split(':')) for text in args.solver]
  print(f'{"substeps":>8} {"step (s)":>9} {"proxies":>7} {"iter:ls":>7} '
        f'{"rho":>6} {"compile":>8} {"run":>7}')
  for proxy in proxies:
    for substeps in args.substeps:
      for iterations, linesearch in solvers:
        body = dataclasses.replace(
            BodySpec(), substeps=substeps, collision_proxies=proxy,
            solver_iterations=iterations, linesearch_iterations=linesearch)
        values, compile_s, run_s = time_population(body, task, genomes)
        rho = stats.spearmanr(values, reference).statistic
        verdict = 'ok' if rho >= RHO_REQUIRED else 'BELOW 0.9'
        print(f'{substeps:>8} {body.timestep:>9.4g} {str(proxy):>7} '
              f'{f"{iterations}:{linesearch}":>7} {rho:>6.3f} '
              f'{compile_s:>7.1f}s {run_s:>6.1f}s  {verdict}', flush=True)

  default = BodySpec()
  population = genomes[:20]
  _, compile_s, run_s = time_population(default, task, population)
  print(f'default setting, population of {len(population)}: compile '
        f'{compile_s:.1f} s, evaluation {run_s:.2f} s '
        f'({jax.device_count()} {jax.default_backend()} device(s))')


if __name__ == '__main__':
  main()
