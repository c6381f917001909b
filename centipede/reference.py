"""The same trial in C MuJoCo (``mujoco.mj_step``, float64), for checking MJX.

This is not the training path: it runs one individual at a time on the CPU,
with the same controller (``controller.leg_commands`` in NumPy, float32
like MJX's), the same settled start and the same divergence rule as the MJX
trial. Tests use it to compare MJX with C MuJoCo step by step,
``experiments/physics_fidelity.py`` uses it, with a fine physics setting, as
the reference the default setting must rank individuals like, and
``experiments/benchmark.py`` times it as the native baseline.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from centipede import body as body_lib
from centipede import controller
from centipede import rollout
from centipede.config import BodySpec, ControllerSpec, TaskSpec


class CTrial(NamedTuple):
  """A C MuJoCo trial: fitness (+inf if it diverged), head_position
  (n_steps, 3) in m and leg_angles (n_steps, N, 2) in rad; rows from a
  divergence on are NaN."""

  fitness: float
  head_position: np.ndarray
  leg_angles: np.ndarray


class CReference:
  """A body and task compiled once in C MuJoCo; ``run(genome)`` is a trial.

  Attributes:
    compiled: the C model and its index maps.
    start: the settled start (``rollout.settled_start``), never modified.
    light: (3,) where the light stands, m.
  """

  def __init__(self, body: BodySpec = BodySpec(), task: TaskSpec = TaskSpec(),
               ctrl_spec: ControllerSpec = ControllerSpec()):
    self.body, self.task, self.ctrl_spec = body, task, ctrl_spec
    self.compiled = body_lib.compile_body(body)
    self.start = rollout.settled_start(self.compiled, task)
    self.light = rollout.light_position(self.compiled, self.start, task)
    self._data = mujoco.MjData(self.compiled.model)

  def run(self, genome: np.ndarray) -> CTrial:
    """One trial of ``genome`` f32[G] from the settled start."""
    compiled, body, task = self.compiled, self.body, self.task
    model, data = compiled.model, self._data
    mujoco.mj_copyData(data, model, self.start)
    genome = np.asarray(genome, np.float32)
    heads = np.full((task.n_steps, 3), np.nan)
    leg_angles = np.full((task.n_steps, body.n_segments, 2), np.nan)
    for t in range(task.n_steps):
      commands = controller.leg_commands(
          genome, data.qpos[compiled.hip_qpos].astype(np.float32),
          data.qvel[compiled.hip_dof].astype(np.float32), self.ctrl_spec)
      data.ctrl[compiled.motor] = body.torque_limit * commands
      for _ in range(body.substeps):
        mujoco.mj_step(model, data)
      if rollout.has_diverged(data.qpos, data.qvel, task.max_speed):
        return CTrial(float('inf'), heads, leg_angles)
      heads[t] = compiled.head_position(data.xipos)
      leg_angles[t] = data.qpos[compiled.hip_qpos]
    return CTrial(float(np.linalg.norm(heads - self.light, axis=1).sum()),
                  heads, leg_angles)


def run_trial_c(genome: np.ndarray, body: BodySpec = BodySpec(),
                task: TaskSpec = TaskSpec(),
                ctrl_spec: ControllerSpec = ControllerSpec()) -> CTrial:
  """One trial in C MuJoCo with the same controller and start as MJX (builds
  a ``CReference``; build one yourself to run many genomes)."""
  return CReference(body, task, ctrl_spec).run(genome)
