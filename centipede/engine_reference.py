"""The engine 'reference': the trial in C MuJoCo (``mujoco.mj_step``,
float64), one individual at a time, for checking the other engines.

It runs ``centipede.trial`` (the same control step, divergence rule and
contact rule as MJX) with the controller in NumPy (float32, like MJX's) and
scores with ``fitness.score``. ``CReference`` runs one individual at a time:
tests compare MJX with it step by step, ``experiments/physics_fidelity.py``
uses it with a fine physics setting as the reference that the default
setting must rank individuals like, and ``evaluate`` replays with it when
``BodySpec.engine`` is 'reference'. ``CEngine`` with n_worlds steps a whole
population's MjData in lockstep (the benchmark's baseline).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import mujoco
import numpy as np

from centipede import fitness as fitness_lib
from centipede import trial
from centipede.config import BodySpec, ControllerSpec, TaskSpec


class CTrial(NamedTuple):
  """A C MuJoCo trial: its fitness (+inf if it diverged) and its record, a
  ``trial.Trajectory`` of NumPy arrays with leading axis T."""

  fitness: float
  trajectory: trial.Trajectory

  @property
  def head_position(self) -> np.ndarray:
    return self.trajectory.head_position

  @property
  def leg_angles(self) -> np.ndarray:
    return self.trajectory.leg_angles


class CEngine:
  """C MuJoCo's physics for a trial (``trial.Engine``): P MjData stepped
  one after another, P = n_worlds (1 for one trial, whose arrays then have
  no batch axis). A state is the list of MjData, changed in place."""

  xp = np
  dtype = np.float64

  def __init__(self, setup: trial.Setup, n_worlds: int | None = None):
    self.setup = setup
    self.batched = n_worlds is not None
    self._data = [mujoco.MjData(setup.compiled.model)
                  for _ in range(n_worlds or 1)]
    self._reading = None  # the state's Reading until the state changes

  def start(self, world: Any = 0) -> list[mujoco.MjData]:
    model = self.setup.compiled.model
    for data in self._data:
      mujoco.mj_copyData(data, model, self.setup.start)
    self._reading = None
    return self._data

  def _each(self, values: np.ndarray) -> np.ndarray:
    return values if self.batched else values[None]

  def advance(self, state, ctrl, n_steps, substep_work, total):
    model = self.setup.compiled.model
    ctrl, total = self._each(ctrl), self._each(total)
    for data, row in zip(state, ctrl, strict=True):
      data.ctrl[:] = row
    qvel = np.empty((len(state), model.nv))
    self._reading = None
    for _ in range(n_steps):
      for i, data in enumerate(state):
        mujoco.mj_step(model, data)
        qvel[i] = data.qvel
      total = total + substep_work(qvel)
    return state, total if self.batched else total[0]

  def read(self, state) -> trial.Reading:
    if self._reading is None:
      model = self.setup.compiled.model
      rows = [(data.qpos, data.qvel, data.xipos,
               trial.c_touching(model, data)) for data in state]
      # np.stack copies: the reading outlives the MjData's next step.
      fields = [np.stack(field) for field in zip(*rows, strict=True)]
      self._reading = trial.Reading(*(f if self.batched else f[0]
                                      for f in fields))
    return self._reading

  def hold(self, diverged, state):
    model = self.setup.compiled.model
    diverged = self._each(np.asarray(diverged))
    for data, gone in zip(state, diverged, strict=True):
      if gone:
        mujoco.mj_copyData(data, model, self.setup.start)
        self._reading = None
    return state


class CReference:
  """A body and task compiled once in C MuJoCo; ``run(genome)`` is a trial.

  Attributes:
    setup: the trial's set-up (its ``start`` is never modified).
    compiled: the C model and its index maps.
    light: (3,) where the light stands, m.
  """

  def __init__(self, body: BodySpec = BodySpec(), task: TaskSpec = TaskSpec(),
               ctrl_spec: ControllerSpec = ControllerSpec()):
    self.body, self.task, self.ctrl_spec = body, task, ctrl_spec
    self.setup = trial.build_setup(body, task)
    self.compiled = self.setup.compiled
    self.light = self.setup.light_position
    self._engine = CEngine(self.setup)

  def run(self, genome: np.ndarray) -> CTrial:
    """One trial of ``genome`` f32[G] from the settled start."""
    record = trial.run(self.setup, self._engine, self.ctrl_spec,
                       np.asarray(genome, np.float32))
    return CTrial(float(fitness_lib.score(
        record, self.task, self.setup.body.control_dt)), record)


def run_trial_c(genome: np.ndarray, body: BodySpec = BodySpec(),
                task: TaskSpec = TaskSpec(),
                ctrl_spec: ControllerSpec = ControllerSpec()) -> CTrial:
  """One trial in C MuJoCo with the same controller and start as MJX (builds
  a ``CReference``; build one yourself to run many genomes)."""
  return CReference(body, task, ctrl_spec).run(genome)


def replay(genome: np.ndarray, config) -> tuple[float, trial.Trajectory]:
  """(fitness, Trajectory with leading axis T) of the genome f32[G]'s trial
  of config (a RunConfig), in this engine."""
  run = CReference(config.body, config.task, config.controller).run(genome)
  return run.fitness, run.trajectory


def population_trials(body: BodySpec, task: TaskSpec,
                      ctrl_spec: ControllerSpec, threads: int | None = None):
  """``engines.Engine.population_trials`` in this engine: one ``CReference``
  running the genomes one after another (threads: ignored)."""
  reference = CReference(body, task, ctrl_spec)

  def run(genomes: np.ndarray) -> tuple[np.ndarray, trial.Trajectory]:
    runs = [reference.run(genome) for genome in np.asarray(genomes)]
    return (np.array([one.fitness for one in runs]),
            trial.Trajectory(*(np.stack(field) for field in zip(
                *(one.trajectory for one in runs), strict=True))))

  return run


def make_trial(body, task, ctrl_spec, threads=None):
  """The engine 'reference' runs outside JAX: a ValueError that names the
  engines that run inside it."""
  from centipede import engines
  raise ValueError(f'BodySpec.engine {body.engine!r} runs outside JAX: '
                   f'make_trial and make_fitness need one of '
                   f'{engines.IN_JAX} (for one trial in C MuJoCo, '
                   'centipede.engine_reference.CReference)')
