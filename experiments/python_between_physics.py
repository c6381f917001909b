"""How long the engine c's Python and NumPy take between its physics steps.

Runs one slice of the engine c's trials (``engine_c.Trials`` on one thread)
and times everything but the physics, per control step, with each control
step's physics: the real one (MuJoCo's ``Batch.rollout``), none (a no-op
that returns zero velocities), or a sweep of a block of memory in place of
it, so that the caches hold what they would after that much traffic.
Interleaved, medians of --repeats trials each.

    python -m experiments.python_between_physics
    python -m experiments.python_between_physics --legs stepping
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from centipede import controller
from centipede import engine_c
from centipede.config import BodySpec, ControllerSpec, TaskSpec

SWEEPS_MB = (2, 32)


def parse_args() -> argparse.Namespace:
  parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
  parser.add_argument('--legs', choices=('crank', 'stepping'),
                      default='crank',
                      help="crank: the paper's body; stepping: the weak-hip "
                           'stepping body with coupled oscillators')
  parser.add_argument('--population', type=int, default=20)
  parser.add_argument('--repeats', type=int, default=5)
  return parser.parse_args()


def physics_stand_ins(engine: engine_c.BatchEngine, n_worlds: int):
  """{name: a replacement for ``engine._physics``}: none, and a memory
  sweep of each of SWEEPS_MB; each returns zero velocities (P, S, nv)."""
  nv = engine.compiled.model.nv

  def sweeping(megabytes: float):
    block = np.ones(int(megabytes * 1e6 / 8)) if megabytes else None

    def physics(state, n_steps):
      if block is not None:
        block.sum()
      return np.zeros((n_worlds, n_steps, nv))
    return physics

  return {'none': sweeping(0), **{f'a {mb} MB sweep': sweeping(mb)
                                  for mb in SWEEPS_MB}}


def main() -> None:
  args = parse_args()
  if args.legs == 'crank':
    body, spec = BodySpec(engine='c'), ControllerSpec()
  else:
    body = BodySpec(engine='c', legs='stepping', torque_limit=0.1)
    spec = ControllerSpec(oscillator='coupled', foot_contact=True)
  task = TaskSpec()
  genomes = np.random.default_rng(0).uniform(
      -1, 1, (args.population, controller.genome_size(spec, body.leg_hinges))
  ).astype(np.float32)
  trials = engine_c.Trials(body, task, spec, threads=1)
  engine = trials.engine(args.population)
  real = engine._physics
  in_physics = [0.0]

  def timed(physics):
    def run(state, n_steps):
      start = time.perf_counter()
      try:
        return physics(state, n_steps)
      finally:
        in_physics[0] += time.perf_counter() - start
    return run

  kinds = {'the real physics': real,
           **physics_stand_ins(engine, args.population)}
  trials.run(genomes)  # builds and warms the slice
  outside = {name: [] for name in kinds}
  for _ in range(args.repeats):
    for name, physics in kinds.items():
      engine._physics = timed(physics)
      in_physics[0] = 0.0
      start = time.perf_counter()
      trials.run(genomes)
      outside[name].append((time.perf_counter() - start - in_physics[0])
                           / task.n_steps)
  engine._physics = real
  print(f'{args.legs} legs, population {args.population}, one thread: the '
        f'trial outside its physics, per control step (median of '
        f'{args.repeats}):')
  for name, seconds in outside.items():
    print(f'  with {name}: {statistics.median(seconds) * 1e3:.3f} ms')


if __name__ == '__main__':
  main()
