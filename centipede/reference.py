"""The same trial in C MuJoCo (``mujoco.mj_step``, float64), for checking MJX.

This is not the training path: it runs one individual at a time on the CPU.
Tests use it to compare MJX with C MuJoCo step by step, and
``experiments/physics_fidelity.py`` uses it, with a fine physics setting, as
the reference the default setting must rank individuals like.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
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


_leg_commands = jax.jit(controller.leg_commands, static_argnums=3)


def run_trial_c(genome: np.ndarray, body: BodySpec = BodySpec(),
                task: TaskSpec = TaskSpec(),
                ctrl_spec: ControllerSpec = ControllerSpec()
                ) -> CTrial:
  """Runs one trial in C MuJoCo with the same controller and start as MJX.

  Args:
    genome: f32[G] one individual.
    body: the body and physics setting (timestep, solver) to simulate with.
    task: trial length and light.
    ctrl_spec: the controller setting.

  Returns:
    The CTrial; its fitness is the summed head-to-light distance.
  """
  compiled = body_lib.compile_body(body)
  model, data = compiled.model, rollout.settled_start(compiled, task)
  light = rollout.light_position(compiled, data, task)

  heads = np.full((task.n_steps, 3), np.nan)
  leg_angles = np.full((task.n_steps, body.n_segments, 2), np.nan)
  for t in range(task.n_steps):
    angles = data.qpos[compiled.hip_qpos]
    velocities = data.qvel[compiled.hip_dof]
    commands = _leg_commands(genome, angles.astype(np.float32),
                             velocities.astype(np.float32), ctrl_spec)
    data.ctrl[compiled.motor] = body.torque_limit * np.asarray(commands)
    for _ in range(body.substeps):
      mujoco.mj_step(model, data)
    if (not np.all(np.isfinite(data.qpos))
        or np.max(np.abs(data.qvel)) >= task.max_speed):
      return CTrial(float('inf'), heads, leg_angles)
    heads[t] = compiled.head_position(data.xipos)
    leg_angles[t] = data.qpos[compiled.hip_qpos]
  return CTrial(float(np.linalg.norm(heads - light, axis=1).sum()), heads,
                leg_angles)
