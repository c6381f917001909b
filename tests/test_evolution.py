"""The GA on the real fitness: a short evolution of a 2-segment body
improves (the paper's GA settings, a 1 s trial of 60 steps, 12 generations,
in the engine c); and a compiled MJX generation keeps no per-step
trajectory in memory.
"""

import jax
import numpy as np
import pytest

import centipede
from centipede import evolution
from centipede import ga
from centipede import parallel
from centipede import rundir
from centipede.config import GASpec, TaskSpec

BODY = centipede.BodySpec(n_segments=2)
TASK = TaskSpec(n_steps=60)
SPEC = GASpec()


def test_a_short_evolution_improves_the_best_fitness():
  body = centipede.BodySpec(n_segments=2, engine='c')
  step = ga.make_step(centipede.make_fitness(body, TASK, threads=1), SPEC)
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


def generation_bytes(n_steps: int, population: int = 4) -> int:
  """Scratch memory (XLA's own figure) of a compiled generation of the
  2-segment body with trials of n_steps, every fitness term on."""
  config = centipede.RunConfig(
      body=BODY, ga=GASpec(population_size=population, parent_pool=2,
                           n_random=1),
      task=TaskSpec(n_steps=n_steps, torso_contact_cost=1.0, energy_cost=1.0,
                    bobbing_cost=1.0, support_cost=1.0,
                    double_support_cost=1.0))
  mesh = parallel.population_mesh(1)
  state = parallel.put_replicated(
      evolution.initial_state(config, rundir.Start(None, None, [])), mesh)
  compiled = evolution.compile_generation(config, mesh).lower(state).compile()
  return compiled.memory_analysis().temp_size_in_bytes


@pytest.mark.slow
def test_training_keeps_no_per_step_trajectory():
  # Memory may grow with the trial only by the per-step terms the score
  # sums (distance, torso flags, hip work, head position, foot flags: 27
  # bytes measured here, 5 with the paper's fitness alone); the whole trajectory per step
  # (hip angles, contacts, qpos...: 141 bytes for this body) would
  # exceed the bound of 8 numbers.
  short, long = generation_bytes(20), generation_bytes(220)
  per_step_and_individual = (long - short) / (200 * 4)
  assert per_step_and_individual <= 8 * 4, per_step_and_individual
