"""The experiment scripts' building blocks still work (tiny settings)."""

import importlib.util
import pathlib

import jax
import numpy as np

import centipede

EXPERIMENTS = pathlib.Path(__file__).parent.parent / 'experiments'


def load(name):
  spec = importlib.util.spec_from_file_location(name, EXPERIMENTS / f'{name}.py')
  module = importlib.util.module_from_spec(spec)
  spec.loader.exec_module(module)
  return module


def test_the_evolution_strategy_runs_the_fitness_inside_one_jit():
  es = load('evolution_strategy')
  fitness = centipede.make_fitness(centipede.BodySpec(n_segments=2),
                                   centipede.TaskSpec(n_steps=20))
  search = jax.jit(es.make_search(fitness, centipede.genome_size(),
                                  n_iterations=3, n_pairs=2, sigma=0.1,
                                  learning_rate=0.1))
  mean, history = search(jax.random.key(0))
  assert mean.shape == (centipede.genome_size(),)
  history = np.asarray(history)
  assert history.shape == (3, 2)
  assert np.all(np.isfinite(history))
  # The best of each batch is no worse than the mean it was drawn around.
  assert np.all(history[:, 1] <= history[:, 0])
  # The mean moved: each iteration's mean scores differently.
  assert len(set(history[:, 0].tolist())) == 3


def test_the_native_baseline_times_the_c_reference():
  """The benchmark's (b) runs centipede.reference's trial, one genome after
  another, and returns each genome's fitness with the time."""
  from centipede.reference import CReference, run_trial_c
  benchmark = load('benchmark')
  body = centipede.BodySpec(n_segments=2)
  task = centipede.TaskSpec(n_steps=40)
  genomes = np.asarray(jax.random.uniform(
      jax.random.key(1), (2, centipede.genome_size()), minval=-1, maxval=1))
  values, seconds = benchmark.time_native(
      CReference(body, task, centipede.ControllerSpec()), genomes)
  assert seconds > 0
  assert values == [run_trial_c(genome, body, task).fitness
                    for genome in genomes]
  assert values[0] != values[1] and np.isfinite(values).all()
