"""Does the default physics setting rank individuals as a fine reference does?

docs/spec.md §3 accepts a physics setting only if, over random genomes, the
Spearman rank correlation between its fitness and a fine reference's is at
least 0.9. The reference here is C MuJoCo in float64 with a 1/2400 s step,
100 Newton iterations and the full collision shapes (torso box, leg capsule);
the candidates are settings of a training engine, MJX (float32) by default
or the engine c (C MuJoCo in float64 at the training step, ``--engine c``),
the default setting among them. The script
also reports what the default costs: the JAX compile time and the time to
evaluate one population of 20 on this machine. With several --seed values
the verdict is on the rho of all their genomes pooled, which is steadier: on
100 genomes, rho moves by up to 0.02 between programs that differ only in
float32 rounding (such as another batch split).

    python -m experiments.physics_fidelity                 # default only
    python -m experiments.physics_fidelity --genomes 100 --seed 0 1 2
    python -m experiments.physics_fidelity --substeps 1 2 4 --proxies both \
        --genomes 100 --ceiling
    python -m experiments.physics_fidelity --genomes 100 --solver 4:8 2:4 CG:8:4
    python -m experiments.physics_fidelity --genomes 100 \
        --torso capsule ellipsoid
    python -m experiments.physics_fidelity --genomes 100 --terrain 0.01
    python -m experiments.physics_fidelity --genomes 100 --seed 0 1 2 \
        --engine mjx c
    python -m experiments.physics_fidelity --genomes 100 --seed 0 1 2 \
        --legs stepping

``--legs stepping`` checks the stepping-legs body (BodySpec.legs), in the
reference and in every candidate; ``--friction MU`` another floor friction
(BodySpec.friction) likewise, and ``--body FIELD=VALUE ...`` any other
body option (``--body torque_limit=0.1``).
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import jax
import numpy as np
from scipy import stats

import centipede
from centipede.config import (LEGS, SOLVERS, TORSO_PROXIES, BodySpec,
                              RunConfig, TaskSpec, body_options)
from centipede.replay import replay_trial
from centipede.engine_reference import CReference, run_trial_c

REFERENCE = BodySpec(collision_proxies=False, substeps=40, solver='Newton',
                     solver_iterations=100, linesearch_iterations=50)
RHO_REQUIRED = 0.9


def random_genomes(seed: int, count: int, hinges: int = 1) -> np.ndarray:
  """GA-style initial individuals for legs of ``hinges`` hinges: genes
  uniform in [-1, 1]."""
  key = jax.random.key(seed)
  return np.asarray(jax.random.uniform(
      key, (count, centipede.genome_size(hinges=hinges)), minval=-1.0,
      maxval=1.0))


def time_population(body: BodySpec, task: TaskSpec, genomes: np.ndarray
                    ) -> tuple[np.ndarray, float, float]:
  """The fitness of ``genomes`` in body.engine, jitted; returns (fitness,
  compile s, run s)."""
  fitness = jax.jit(centipede.make_fitness(body, task))
  start = time.perf_counter()
  compiled = fitness.lower(genomes).compile()
  compile_s = time.perf_counter() - start
  start = time.perf_counter()
  values = np.asarray(compiled(genomes).block_until_ready())
  return values, compile_s, time.perf_counter() - start


def parse_solver(parser: argparse.ArgumentParser,
                 text: str) -> tuple[str, int, int]:
  """'[SOLVER:]ITER:LS' -> (solver, iterations, line-search iterations)."""
  parts = text.split(':')
  if len(parts) == 2:
    parts.insert(0, BodySpec().solver)
  if (len(parts) != 3 or parts[0] not in SOLVERS
      or not all(part.isdigit() and int(part) > 0 for part in parts[1:])):
    parser.error(f'--solver {text}: expected [SOLVER:]ITER:LS with SOLVER one '
                 f'of {SOLVERS} and positive integers, e.g. Newton:4:4')
  return parts[0], int(parts[1]), int(parts[2])


def candidates(proxies: list[bool], torsos: list[str], substeps: list[int],
               solvers: list[tuple[str, int, int]],
               engines: list[str], base: BodySpec = BodySpec()
               ) -> list[BodySpec]:
  """Every combination of the candidate settings; the torso proxy only
  varies where the collision proxies are on."""
  bodies = []
  for engine in engines:
    for proxy in proxies:
      for torso in (torsos if proxy else [BodySpec().torso_proxy]):
        for steps in substeps:
          for solver, iterations, linesearch in solvers:
            bodies.append(dataclasses.replace(
                base, collision_proxies=proxy, torso_proxy=torso,
                substeps=steps, solver=solver, solver_iterations=iterations,
                linesearch_iterations=linesearch, engine=engine))
  return bodies


def torso_and_solver(body: BodySpec) -> tuple[str, str]:
  """How a candidate's torso contact and solver are printed: ('capsule',
  'Newton:4:4'); the torso is 'box' without the collision proxies."""
  torso = body.torso_proxy if body.collision_proxies else 'box'
  return torso, (f'{body.solver}:{body.solver_iterations}:'
                 f'{body.linesearch_iterations}')


def report_evolved(path: str, bodies: list[BodySpec], task: TaskSpec,
                   reference: BodySpec = REFERENCE) -> None:
  """Prints an evolved genome's fitness, and how far its head moved along
  +x, in the reference and in each candidate (in its engine): an evolved
  motion can exploit a cheap setting where random genomes do not."""
  genome = np.load(path).astype(np.float32)
  trial = run_trial_c(genome, reference, task)
  moved = trial.head_position[-1, 0] - trial.head_position[0, 0]
  print(f'{path}: reference fitness {trial.fitness:.1f}, moved {moved:.2f} m')
  for body in bodies:
    fitness, trajectory = replay_trial(genome, RunConfig(body=body,
                                                          task=task))
    moved = trajectory.head_position[-1, 0] - trajectory.head_position[0, 0]
    torso, solver = torso_and_solver(body)
    print(f'  {body.engine} {torso} {solver} at {body.timestep:.4g} s: '
          f'fitness '
          f'{fitness:.1f}, moved {moved:.2f} m', flush=True)


def main() -> None:
  parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
  parser.add_argument('--genomes', type=int, default=40,
                      help='random genomes per seed (default %(default)s)')
  parser.add_argument('--seed', type=int, nargs='+', default=[0],
                      help='one set of random genomes per seed; rho is '
                      'reported per seed and over all of them pooled')
  parser.add_argument('--substeps', type=int, nargs='+',
                      default=[BodySpec().substeps],
                      help='candidate substeps per 1/60 s control step')
  parser.add_argument('--solver', nargs='+', metavar='[SOLVER:]ITER:LS',
                      default=[f'{BodySpec().solver}:'
                               f'{BodySpec().solver_iterations}:'
                               f'{BodySpec().linesearch_iterations}'],
                      help=f'candidate solver (one of {SOLVERS}, default '
                      f'{BodySpec().solver}) : most iterations : most line-'
                      'search iterations (default %(default)s)')
  parser.add_argument('--torso', nargs='+', choices=TORSO_PROXIES,
                      default=[BodySpec().torso_proxy],
                      help='candidate torso proxies (default %(default)s)')
  parser.add_argument('--evolved', nargs='+', default=[], metavar='GENOME',
                      help='best_genome.npy files of evolved runs: also '
                      'score each in the reference and in every candidate')
  parser.add_argument('--ceiling', action='store_true',
                      help='also rank with a reference of half its step, to '
                      'show how far the ranking itself is reproducible')
  parser.add_argument('--terrain', type=float, default=0.0, metavar='M',
                      help='rough terrain of this amplitude, m, for the '
                      'reference and every candidate (default: flat)')
  parser.add_argument('--terrain-seed', type=int, default=0,
                      help='the terrain\'s seed (default %(default)s)')
  parser.add_argument('--engine', nargs='+', choices=('mjx', 'c'),
                      default=['mjx'],
                      help='candidate engines (default %(default)s)')
  parser.add_argument('--legs', choices=LEGS, default=BodySpec().legs,
                      help='the body\'s legs (default %(default)s)')
  parser.add_argument('--friction', type=float, default=BodySpec().friction,
                      metavar='MU',
                      help='the floor\'s sliding friction coefficient '
                      '(default %(default)s)')
  parser.add_argument('--body', nargs='+', default=[],
                      metavar='FIELD=VALUE',
                      help='other body options, in the reference and every '
                      'candidate (BodySpec fields, e.g. torque_limit=0.1)')
  parser.add_argument('--proxies', choices=['on', 'off', 'both'],
                      default='on' if BodySpec().collision_proxies else 'off',
                      help='collision proxies in the candidates')
  args = parser.parse_args()
  solvers = [parse_solver(parser, text) for text in args.solver]

  task = TaskSpec(terrain_amplitude=args.terrain,
                  terrain_seed=args.terrain_seed)
  try:
    options = {'legs': args.legs, 'friction': args.friction,
               **body_options(args.body)}
    base = dataclasses.replace(BodySpec(), **options)
    reference_body = dataclasses.replace(REFERENCE, **options)
  except ValueError as error:
    parser.error(str(error))
  sets = [random_genomes(seed, args.genomes, base.leg_hinges)
          for seed in args.seed]
  genomes = np.concatenate(sets)
  print(f'{args.genomes} random genomes for each seed {args.seed}, '
        f'{task.n_steps} steps, body of {base.n_segments} segments with '
        f'{base.legs} legs, friction {base.friction:g}, '
        + ''.join(f'{text}, ' for text in args.body)
        + (f'terrain {task.terrain_amplitude} m (seed {task.terrain_seed})'
           if task.terrain_amplitude else 'flat floor'))

  start = time.perf_counter()
  fine = CReference(reference_body, task)
  reference = np.array([fine.run(genome).fitness for genome in genomes])
  print(f'reference: C MuJoCo float64, step {reference_body.timestep:.3g} '
        f's, {reference_body.solver_iterations} iterations, full shapes: '
        f'{time.perf_counter() - start:.1f} s; fitness '
        f'{np.min(reference):.0f}..{np.max(reference):.0f}')

  def rhos(values: np.ndarray) -> str:
    """Spearman rho of values against the reference: per seed, pooled."""
    parts = [stats.spearmanr(v, r).statistic for v, r in
             zip(np.split(values, len(sets)), np.split(reference, len(sets)),
                 strict=True)]
    if len(sets) > 1:
      parts.append(stats.spearmanr(values, reference).statistic)
    return ' '.join(f'{rho:>6.3f}' for rho in parts)

  if args.ceiling:
    finer = dataclasses.replace(reference_body,
                                substeps=2 * reference_body.substeps)
    ceiling = CReference(finer, task)
    values = np.array([ceiling.run(genome).fitness for genome in genomes])
    print(f'ceiling: reference at step {finer.timestep:.3g} s against the '
          f'reference: rho {rhos(values)}')

  proxies = {'on': [True], 'off': [False], 'both': [True, False]}[args.proxies]
  columns = ' '.join(f'{f"rho s{seed}":>6}' for seed in args.seed)
  if len(sets) > 1:
    columns += f' {"pooled":>6}'
  print(f'{"engine":>6} {"substeps":>8} {"step (s)":>9} {"torso":>9} '
        f'{"solver":>12} {columns} {"compile":>8} {"run":>7}')
  bodies = candidates(proxies, args.torso, args.substeps, solvers,
                      args.engine, base)
  for body in bodies:
    values, compile_s, run_s = time_population(body, task, genomes)
    rho = stats.spearmanr(values, reference).statistic
    verdict = 'ok' if rho >= RHO_REQUIRED else 'BELOW 0.9'
    torso, solver = torso_and_solver(body)
    print(f'{body.engine:>6} {body.substeps:>8} {body.timestep:>9.4g} '
          f'{torso:>9} {solver:>12} {rhos(values)} {compile_s:>7.1f}s '
          f'{run_s:>6.1f}s  {verdict}', flush=True)

  for path in args.evolved:
    report_evolved(path, bodies, task, reference_body)

  default = base
  population = genomes[:20]
  _, compile_s, run_s = time_population(default, task, population)
  print(f'default setting, population of {len(population)}: compile '
        f'{compile_s:.1f} s, evaluation {run_s:.2f} s '
        f'({jax.device_count()} {jax.default_backend()} device(s))')


if __name__ == '__main__':
  main()
