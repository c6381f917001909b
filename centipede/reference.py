"""The same trial in C MuJoCo (``mujoco.mj_step``, float64), for checking MJX.

This is not the training path: it runs one individual at a time on the CPU,
with the same controller (``controller.leg_commands`` in NumPy, float32
like MJX's), the same settled start, the same divergence rule and the same
fitness (``fitness.score``) as the MJX trial. Tests use it to compare MJX
with C MuJoCo step by step, ``experiments/physics_fidelity.py`` uses it,
with a fine physics setting, as the reference the default setting must rank
individuals like, and ``experiments/benchmark.py`` times it as the native
baseline.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from centipede import body as body_lib
from centipede import controller
from centipede import fitness as fitness_lib
from centipede import rollout
from centipede.config import BodySpec, ControllerSpec, TaskSpec


class CTrial(NamedTuple):
  """A C MuJoCo trial: its fitness (+inf if it diverged) and its record, a
  ``rollout.Trajectory`` of NumPy arrays with leading axis T; rows from a
  divergence on are NaN (False for the contacts)."""

  fitness: float
  trajectory: rollout.Trajectory

  @property
  def head_position(self) -> np.ndarray:
    return self.trajectory.head_position

  @property
  def leg_angles(self) -> np.ndarray:
    return self.trajectory.leg_angles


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
    self.compiled = body_lib.compile_body(body, task)
    self.start = rollout.settled_start(self.compiled, task)
    self.light = rollout.light_position(self.compiled, self.start, task)
    self._data = mujoco.MjData(self.compiled.model)

  def run(self, genome: np.ndarray) -> CTrial:
    """One trial of ``genome`` f32[G] from the settled start."""
    compiled, body, task = self.compiled, self.body, self.task
    model, data = compiled.model, self._data
    mujoco.mj_copyData(data, model, self.start)
    genome = np.asarray(genome, np.float32)
    record = _empty_record(task.n_steps, body.n_segments, model.nq)
    leg_contact = compiled.floor_contacts(data)[0]
    phases = None
    if self.ctrl_spec.oscillator == 'coupled':
      phases = controller.initial_phases(genome, self.ctrl_spec,
                                         body.n_segments)
    for t in range(task.n_steps):
      commands = controller.leg_commands(
          genome, data.qpos[compiled.hip_qpos].astype(np.float32),
          data.qvel[compiled.hip_dof].astype(np.float32), self.ctrl_spec,
          time=t * body.control_dt, contact=leg_contact, phases=phases)
      torques = body.torque_limit * commands.astype(np.float64)
      data.ctrl[compiled.motor] = torques
      work = 0.0
      for _ in range(body.substeps):
        mujoco.mj_step(model, data)
        power = torques * data.qvel[compiled.hip_dof]
        work += np.maximum(power, 0.0).sum() * body.timestep
      if rollout.has_diverged(data.qpos, data.qvel, task.max_speed):
        record.unstable[t:] = True
        break
      leg_contact, torso_contact = compiled.floor_contacts(data)
      head = compiled.head_position(data.xipos)
      record.head_position[t] = head
      record.light_distance[t] = np.linalg.norm(head - self.light)
      record.leg_angles[t] = data.qpos[compiled.hip_qpos]
      record.leg_contact[t] = leg_contact
      record.torso_contact[t] = torso_contact
      record.hip_work[t] = work
      record.qpos[t] = data.qpos
      if phases is not None:
        phases = controller.advance_phases(phases, genome, leg_contact,
                                           self.ctrl_spec, body.control_dt)
    return CTrial(float(fitness_lib.score(record, task)), record)


def _empty_record(n_steps: int, n_segments: int,
                  nq: int) -> rollout.Trajectory:
  nan = lambda *shape: np.full(shape, np.nan)  # noqa: E731
  return rollout.Trajectory(
      head_position=nan(n_steps, 3), light_distance=nan(n_steps),
      leg_angles=nan(n_steps, n_segments, 2),
      leg_contact=np.zeros((n_steps, n_segments, 2), bool),
      torso_contact=np.zeros((n_steps, n_segments), bool),
      hip_work=nan(n_steps), unstable=np.zeros(n_steps, bool),
      qpos=nan(n_steps, nq))


def run_trial_c(genome: np.ndarray, body: BodySpec = BodySpec(),
                task: TaskSpec = TaskSpec(),
                ctrl_spec: ControllerSpec = ControllerSpec()) -> CTrial:
  """One trial in C MuJoCo with the same controller and start as MJX (builds
  a ``CReference``; build one yourself to run many genomes)."""
  return CReference(body, task, ctrl_spec).run(genome)
