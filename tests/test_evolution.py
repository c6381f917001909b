"""The GA on the real fitness: a short evolution of a 2-segment body improves.

The paper's GA settings, a 2-segment body and a 1 s trial (60 steps), 12
generations: one compile of the generation step, then about 0.1 s per
generation on one CPU core.
"""

import jax
import numpy as np

import centipede
from centipede import ga
from centipede import evolution
from centipede.config import GASpec, TaskSpec

BODY = centipede.BodySpec(n_segments=2)
TASK = TaskSpec(n_steps=60)
SPEC = GASpec()


def test_a_short_evolution_improves_the_best_fitness():
  step = ga.make_step(centipede.make_fitness(BODY, TASK), SPEC)
  run_generation = jax.jit(lambda state: step(ga.generation_key(state), state))
  history = []
  state = evolution.evolve(
      run_generation, ga.init(jax.random.key(0), centipede.genome_size(), SPEC),
      12, lambda state, metrics, seconds: history.append(metrics))

  assert [int(m.generation) for m in history] == list(range(12))
  best = np.array([float(m.best) for m in history])
  assert np.all(np.diff(best) <= 0)
  # Standing still scores 60 x 2.0 m; the initial random best is near that.
  assert best[-1] < best[0] - 1.0, best
  assert float(state.best_fitness) == best[-1]
  assert all(int(m.n_unstable) == 0 for m in history)
