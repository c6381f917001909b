"""The optimiser of a run: the paper's GA (centipede.ga) or an evosax one.

``GASpec.strategy`` names it: 'paper', the project's own real-coded GA
(docs/spec.md §4), or the name of an algorithm of ``evosax.algorithms``
(for example 'CMA_ES', 'SNES', 'Open_ES', 'SimpleGA'), run by evosax's own
code. Either way a run's state is a ``ga.GAState`` and a generation one
``step(key, state) -> (state, Metrics)``; an evosax algorithm's own state
rides in ``GAState.strategy`` (a pytree of arrays, saved in the
checkpoint), and ``ga.tell`` keeps the best and the metrics as for the GA:

    state = strategies.init(jax.random.key(0), n_genes, spec)
    step = jax.jit(strategies.make_step(fitness, spec, n_genes))
    state, metrics = step(ga.generation_key(state), state)

evosax is an optional extra (``evosax``: ``pip install -e '.[evosax]'`` in
the checkout); it is imported only when a strategy other than 'paper'
is asked for.

Fitness is minimised, as evosax does. Non-finite fitness (a diverged
trial) reaches the evosax algorithm as the largest float32, the worst.
"""

from __future__ import annotations

import inspect
import json
from types import ModuleType
from typing import Any

import jax
import jax.numpy as jnp

from centipede import extras
from centipede import ga
from centipede.config import GASpec

PAPER = 'paper'
EXTRA = 'evosax'
# An individual an evosax algorithm has not seen scored: the worst fitness.
WORST = float(jnp.finfo(jnp.float32).max)


def _require(module: str) -> ModuleType:
  """``module``, a library of the evosax extra; ValueError naming the extra
  to install if it is missing."""
  try:
    return extras.require(module, f"GASpec.strategy other than {PAPER!r}",
                          EXTRA)
  except ImportError as error:
    raise ValueError(str(error)) from None


def evosax_algorithms() -> ModuleType:
  """``evosax.algorithms``; ValueError naming the extra to install if
  evosax is missing."""
  return _require('evosax.algorithms')


def _algorithm_class(name: str):
  """The evosax algorithm class of that name; ValueError naming the
  known ones otherwise."""
  known = evosax_algorithms().algorithms  # name -> class
  if name not in known:
    raise ValueError(f'GASpec.strategy must be {PAPER!r} or an algorithm of '
                     f'evosax ({", ".join(sorted(known))}), got {name!r}')
  return known[name]


def _population_based(algorithm) -> bool:
  base = evosax_algorithms().population_based.base
  return isinstance(algorithm, base.PopulationBasedAlgorithm)


def make_algorithm(spec: GASpec, n_genes: int):
  """(the evosax algorithm of spec.strategy over genomes f32[n_genes], its
  params). The constructor gets the population size, an optax Adam of
  spec.strategy_learning_rate where it takes an optimizer and a constant
  std schedule of spec.strategy_std where it takes one; the params are the
  algorithm's defaults with std_init = spec.strategy_std where it has one,
  then spec.strategy_settings (a JSON object of params fields) over them.

  Raises:
    ValueError: naming a strategy evosax does not have, a setting its
      params lack, or what its constructor refused.
  """
  cls = _algorithm_class(spec.strategy)  # names the extra without evosax
  optax = _require('optax')  # evosax's own dependency
  accepted = inspect.signature(cls.__init__).parameters
  options: dict[str, Any] = {}
  if 'optimizer' in accepted:
    options['optimizer'] = optax.adam(spec.strategy_learning_rate)
  if 'std_schedule' in accepted:
    options['std_schedule'] = optax.constant_schedule(spec.strategy_std)
  try:
    algorithm = cls(spec.population_size, jnp.zeros(n_genes, jnp.float32),
                    **options)
  except (ValueError, TypeError, AssertionError) as error:
    raise ValueError(f'GASpec.strategy {spec.strategy!r} refused population '
                     f'{spec.population_size}: {error}') from None
  params = algorithm.default_params
  settings = dict(strategy_settings(spec))
  if hasattr(params, 'std_init'):
    settings = {'std_init': spec.strategy_std, **settings}
  unknown = sorted(set(settings) - set(vars(params)))
  if unknown:
    raise ValueError(
        f'GASpec.strategy_settings names {unknown}, which '
        f'{spec.strategy} has not; its settings are {sorted(vars(params))}')
  params = params.replace(**{
      name: jnp.asarray(value, jnp.asarray(getattr(params, name)).dtype)
      for name, value in settings.items()})
  return algorithm, params


def strategy_settings(spec: GASpec) -> dict[str, Any]:
  """spec.strategy_settings read as a JSON object ({} when empty)."""
  return json.loads(spec.strategy_settings) if spec.strategy_settings else {}


def init(key: jax.Array, n_genes: int, spec: GASpec = GASpec()) -> ga.GAState:
  """The state a run starts from, as ``ga.init``: the population uniform in
  [-init_range, init_range]; for an evosax algorithm also its state, from a
  mean drawn the same way (distribution-based) or from that population,
  not yet scored (population-based)."""
  state = ga.init(key, n_genes, spec)
  if spec.strategy == PAPER:
    return state
  algorithm, params = make_algorithm(spec, n_genes)
  init_key, _ = jax.random.split(state.key)
  if _population_based(algorithm):
    strategy = algorithm.init(
        init_key, state.population,
        jnp.full(spec.population_size, WORST, jnp.float32), params)
  else:
    strategy = algorithm.init(init_key, state.population[0], params)
  return state.replace(strategy=strategy)


def make_step(fitness_fn, spec: GASpec, n_genes: int):
  """``step(key, state) -> (state, Metrics)``, one generation of
  spec.strategy on fitness_fn (f32[P, G] -> f32[P], lower is better). Jit
  it; it traces once per run."""
  if spec.strategy == PAPER:
    return ga.make_step(fitness_fn, spec)
  algorithm, params = make_algorithm(spec, n_genes)

  def step(key: jax.Array, state: ga.GAState):
    ask_key, tell_key = jax.random.split(key)
    population, strategy = algorithm.ask(ask_key, state.strategy, params)
    fitness = fitness_fn(population)
    told = jnp.where(jnp.isfinite(fitness), fitness, WORST)
    strategy, _ = algorithm.tell(tell_key, population, told, strategy,
                                 params)
    return ga.tell(state.replace(strategy=strategy), population, fitness)

  return step
