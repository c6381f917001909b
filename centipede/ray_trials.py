"""The engine c's trials on Ray actors (the ``ray`` extra): a population cut
into sub-batches, one per actor, each actor a process of its own that
holds the body's ``engine_c.Trials``, built once. Processes are the way past
the threads' turns for Python's lock, and past one machine.

    trials = ray_trials.RayTrials(config, actors=4, address='auto')
    scores = trials.scores(genomes)                  # f64[P], nothing more
    judged = trials.apply(genomes, reduce)           # reduce on the actors

Every row's trial is the same whichever sub-batch holds it (``Trials``
works row by row), so the results are those of the local engine c, bit for
bit, at any actor count. Only what the caller asks for crosses between
processes: the genomes out, and back the fitness alone (``scores``) or what
``reduce(record, scores)`` makes of a sub-batch on its actor (a gait map's
judgements); the whole record only from ``run``. An actor that dies
(killed, or its machine lost) is restarted by Ray and its sub-batch run
again (``max_restarts``, ``max_task_retries``): the results stay the same.

``address``: None or 'local' starts a Ray of this machine's cores bound to
the loopback address (nothing listens on or sends to another); 'auto' joins
the cluster this machine is part of (``ray start --head`` on one machine,
``ray start --address HEAD:6379`` on the others); any other value is a
cluster's address. A process already connected to Ray keeps its session.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable
from typing import Any

import numpy as np

from centipede import extras
from centipede import fitness as fitness_lib
from centipede import trial as trial_lib
from centipede.config import RunConfig

LOOPBACK = '127.0.0.1'
# Ray 2.61 replaces a loopback node address by the machine's own unless
# this switch (meant for machines without clusters) is off: then every
# server of a local Ray listens on the loopback address alone.
_CLUSTER_SWITCH = 'RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER'
# Ray lowers its workers' priority by default; a local Ray's actors run at
# the priority of the command that started them, as its threads would.
_NICENESS = 'RAY_worker_niceness'


def require():
  """The ray module; ImportError in one line with the install hint."""
  return extras.require('ray', 'the engine c on Ray actors', extra='ray')


def connect(address: str | None = None, num_cpus: int | None = None) -> None:
  """Connects this process to Ray (see the module docstring) unless it is
  connected already."""
  ray = require()
  if ray.is_initialized():
    return
  if address in (None, 'local'):
    from ray._private import ray_constants
    saved_env = {name: os.environ.get(name)
                 for name in (_CLUSTER_SWITCH, _NICENESS)}
    saved_switch = ray_constants.ENABLE_RAY_CLUSTER
    os.environ.update({_CLUSTER_SWITCH: '0', _NICENESS: '0'})  # Ray's own
    ray_constants.ENABLE_RAY_CLUSTER = False  # this one's, read at import
    try:
      ray.init(num_cpus=num_cpus, include_dashboard=False,
               log_to_driver=False, configure_logging=False)
    finally:
      ray_constants.ENABLE_RAY_CLUSTER = saved_switch
      for name, value in saved_env.items():
        if value is None:
          os.environ.pop(name, None)
        else:
          os.environ[name] = value
  else:
    ray.init(address=address, log_to_driver=False, configure_logging=False)


class _TrialsActor:
  """One actor: a config's ``engine_c.population_trials`` on one thread."""

  def __init__(self, config: dict[str, Any]):
    from centipede import engine_c
    config = RunConfig.from_dict(config)
    self._trials = engine_c.population_trials(config.body, config.task,
                                              config.controller, threads=1)

  def scores(self, genomes: np.ndarray) -> np.ndarray:
    return self._trials(genomes)[0]

  def apply(self, genomes: np.ndarray, reduce: Callable[..., list]) -> list:
    scores, record = self._trials(genomes)
    return list(reduce(record, scores))

  def run(self, genomes: np.ndarray):
    return self._trials(genomes)

  def pid(self) -> int:
    return os.getpid()


@functools.cache
def _actor_class():
  ray = require()
  return ray.remote(num_cpus=1, max_restarts=-1,
                    max_task_retries=-1)(_TrialsActor)


def check(config: RunConfig, actors: int, address: str | None = None
          ) -> None:
  """ValueError naming the bad value if config's trials cannot run on
  actors actors of the Ray at address (which it joins, or starts): another
  engine than c, a bad count, fewer free CPUs; ImportError without Ray.
  Call it before anything is written."""
  if config.body.engine != 'c':
    raise ValueError(f'Ray actors run the engine c, not BodySpec.engine '
                     f'{config.body.engine!r}')
  if not isinstance(actors, int) or isinstance(actors, bool) or actors < 1:
    raise ValueError(f'actors must be an integer >= 1, got {actors!r}')
  require()
  connect(address)
  free = _free_cpus(actors)
  if free < actors:
    raise ValueError(f'the Ray session has {free:g} CPU(s) free for '
                     f'{actors} actors (each actor holds one until it is '
                     'closed)')


class RayTrials:
  """A config's trials (its body must run in the engine c) on ``actors``
  Ray actors; see the module docstring. Each actor holds a CPU of the Ray
  session until ``close`` (or the end of the session); a context manager
  closes them on exit.

  Attributes:
    config: the RunConfig whose trials these are.
    actors: the actors' handles.
  """

  def __init__(self, config: RunConfig, actors: int,
               address: str | None = None):
    check(config, actors, address)
    self.config = config
    actor = _actor_class()
    self.actors = [actor.remote(config.to_dict()) for _ in range(actors)]
    _OPEN.append(self)

  def _map(self, method: str, genomes: np.ndarray, *args) -> list:
    ray = require()
    genomes = np.asarray(genomes, np.float32)
    parts = [rows for rows in np.array_split(genomes, len(self.actors))
             if len(rows)]
    return ray.get([getattr(actor, method).remote(rows, *args)
                    for actor, rows in zip(self.actors, parts, strict=False)])

  def scores(self, genomes: np.ndarray) -> np.ndarray:
    """f64[P]: the fitness of each of genomes f32[P, G]."""
    return np.concatenate(self._map('scores', genomes))

  def apply(self, genomes: np.ndarray, reduce: Callable[..., list]) -> list:
    """P values: ``reduce(record, scores)`` of each sub-batch (its
    Trajectory (p, T, ...) and fitness f64[p]), one value per genome, run
    on the actors and joined in order; reduce must pickle."""
    return [value for part in self._map('apply', genomes, reduce)
            for value in part]

  def run(self, genomes: np.ndarray
          ) -> tuple[np.ndarray, trial_lib.Trajectory]:
    """(fitness f64[P], the whole record, Trajectory (P, T, ...)), as
    ``engines.Engine.population_trials`` gives them."""
    parts = self._map('run', genomes)
    scores = np.concatenate([s for s, _ in parts])
    return scores, trial_lib.Trajectory(*(
        np.concatenate(field, axis=0)
        for field in zip(*(record for _, record in parts), strict=True)))

  def pids(self) -> list[int]:
    """Each actor's process id (its current one, after a restart)."""
    return require().get([actor.pid.remote() for actor in self.actors])

  def close(self) -> None:
    """Ends the actors, freeing their CPUs (Ray's session stays)."""
    ray = require()
    for actor in self.actors:
      ray.kill(actor, no_restart=True)
    self.actors = []
    if self in _OPEN:
      _OPEN.remove(self)

  def __enter__(self) -> RayTrials:
    return self

  def __exit__(self, *exc) -> None:
    self.close()


_OPEN: list[RayTrials] = []  # this process's RayTrials not yet closed
# Closed actors give their CPUs back a moment later: how long to wait.
FREE_WAIT_S = 30.0


def _free_cpus(wanted: int) -> float:
  """The Ray session's free CPUs once wanted are free, or after
  FREE_WAIT_S."""
  import time
  ray = require()
  deadline = time.monotonic() + FREE_WAIT_S
  while True:
    free = ray.available_resources().get('CPU', 0)
    if free >= wanted or time.monotonic() > deadline:
      return free
    time.sleep(0.1)


def close_all() -> None:
  """Closes every RayTrials of this process (``make_fitness``'s too)."""
  for trials in list(_OPEN):
    trials.close()


def make_fitness(config: RunConfig, actors: int, address: str | None = None
                 ) -> fitness_lib.FitnessFn:
  """``fitness.make_fitness`` of config on Ray actors: a JAX function
  genomes f32[P, G] -> f32[P] behind ``jax.pure_callback``, whose trials
  run on the actors and only their fitness comes back. Its actors live
  until ``close_all`` (``evolution.run`` calls it at its end)."""
  import jax
  import jax.numpy as jnp

  from centipede import controller, engine_c
  engine_c.check_cpu_backend()
  trials = RayTrials(config, actors, address)
  n_genes = controller.genome_size(config.controller, config.body.leg_hinges)

  def on_host(genomes: np.ndarray) -> np.ndarray:
    lead = genomes.shape[:-1]
    scores = trials.scores(genomes.reshape(-1, n_genes))
    return scores.astype(np.float32).reshape(lead)

  return engine_c.host_call(
      on_host, lambda lead: jax.ShapeDtypeStruct(lead, jnp.float32), n_genes)
