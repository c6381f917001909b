"""The engines that run a trial's physics, each named once (BodySpec.engine).

    engine = engines.get(body.engine)
    trial = engine.make_trial(body, task, ctrl_spec, threads)   # JAX
    fitness, trajectory = engine.replay(genome, config)          # NumPy

Each engine is one module of the package (``engine_<name>``) with three
functions: ``make_trial(body, task, ctrl_spec, threads)``, the population's
trial as a JAX function (``fitness.make_trial``'s contract; an engine that
runs outside JAX raises ValueError), ``population_trials(body, task,
ctrl_spec, threads)``, the same trial as a NumPy function for a search
that runs outside JAX (a gait map), and ``replay(genome, config)``, one
genome's trial as NumPy arrays. Every caller asks this table: adding an
engine is one module and one entry of ``ENGINES``.

This module imports no engine until one is used (``Engine.module``), so
that ``centipede.config`` can take the names from it.
"""

from __future__ import annotations

import dataclasses
import importlib
import types

from centipede import extras


@dataclasses.dataclass(frozen=True)
class Engine:
  """One engine's entry.

  Attributes:
    name: its BodySpec.engine value.
    module: the centipede module that holds it.
    label: how figures name the physics it runs.
    in_jax: whether ``make_trial`` builds it (a JAX function, inside jit).
    on_host: whether its trials run on the host's threads, outside JAX's
      devices: one device then carries the whole population, and it has
      a thread count.
    needs: a library it imports that the base install lacks, with the
      extra that installs it (None: none).
  """

  name: str
  module: str
  label: str
  in_jax: bool
  on_host: bool
  needs: tuple[str, str] | None = None

  def load(self) -> types.ModuleType:
    """The engine's module (ImportError with the install hint when a
    library it needs is missing)."""
    self.check_installed()
    return importlib.import_module(f'centipede.{self.module}')

  def check_installed(self) -> None:
    """ImportError in one line, naming the engine and the extra to install,
    if a library it needs is missing; cheap, so callers check before they
    write anything."""
    if self.needs is not None:
      library, extra = self.needs
      extras.require(library, f'BodySpec.engine {self.name!r}', extra=extra)

  def make_trial(self, body, task, ctrl_spec, threads: int | None = None):
    """trial(genomes f32[P, G]) -> (fitness f32[P], Trajectory) in this
    engine (``fitness.make_trial``)."""
    return self.load().make_trial(body, task, ctrl_spec, threads)

  def population_trials(self, body, task, ctrl_spec,
                        threads: int | None = None):
    """run(genomes f32[P, G]) -> (fitness f[P], Trajectory of NumPy arrays
    with leading axes (P, task.n_steps)) in this engine, called from plain
    Python: each call is one population's trials."""
    return self.load().population_trials(body, task, ctrl_spec, threads)

  def replay(self, genome, config):
    """(fitness, Trajectory of NumPy arrays with leading axis T) of the
    genome f32[G]'s trial of config (a RunConfig) in this engine."""
    return self.load().replay(genome, config)


ENGINES = {engine.name: engine for engine in (
    Engine('mjx', 'engine_mjx', 'MJX', in_jax=True, on_host=False),
    Engine('warp', 'engine_mjx', 'MJX', in_jax=True, on_host=False,
           needs=('mujoco_warp', 'warp')),
    Engine('c', 'engine_c', 'C MuJoCo', in_jax=True, on_host=True),
    Engine('reference', 'engine_reference', 'C MuJoCo', in_jax=False,
           on_host=True),
)}
NAMES = tuple(ENGINES)
IN_JAX = tuple(name for name, engine in ENGINES.items() if engine.in_jax)


def get(name: str) -> Engine:
  """The engine of that name; ValueError naming it if there is none."""
  if name not in ENGINES:
    raise ValueError(f'BodySpec.engine must be one of {NAMES}, got {name!r}')
  return ENGINES[name]


def runs_on_host(body) -> bool:
  """Whether body.engine's trials run on the host's threads, outside the
  JAX devices (one device must then carry the whole population)."""
  return get(body.engine).on_host


def label(body) -> str:
  """How figures name the physics of body.engine."""
  return get(body.engine).label
