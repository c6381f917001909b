"""MJX (float32) against C MuJoCo (mj_step, float64) on the same trial.

Both run the same genome, settled start and physics setting (the default
one); the C loop in centipede.reference calls the same controller. Over the
first COMPARED_STEPS control steps contact dynamics have not yet amplified
float32 rounding (measured: head within 1.2 um, hip angles within 7e-5 rad),
so the two must agree within the stated tolerances. Later, as in any
contact-rich simulation, the trajectories part.
"""

import numpy as np

from centipede.config import TaskSpec
from centipede.reference import run_trial_c
from conftest import RANDOM_A, RANDOM_B, SMALL_BODY

COMPARED_STEPS = 60  # 1 s
HEAD_TOLERANCE_M = 1e-5
ANGLE_TOLERANCE_RAD = 5e-4
FITNESS_RTOL = 1e-5


def test_mjx_matches_c_mujoco(small_result, genomes):
  _, traj = small_result
  task = TaskSpec(n_steps=COMPARED_STEPS)
  for i in (RANDOM_A, RANDOM_B):
    c_trial = run_trial_c(np.asarray(genomes[i]), SMALL_BODY, task)
    heads = np.asarray(traj.head_position[i, :COMPARED_STEPS])
    angles = np.asarray(traj.leg_angles[i, :COMPARED_STEPS])
    moved = np.max(np.abs(c_trial.head_position - c_trial.head_position[0]))
    assert moved > 0.01  # the creature moved at least 1 cm: not trivial
    assert np.max(np.abs(heads - c_trial.head_position)) < HEAD_TOLERANCE_M
    assert np.max(np.abs(angles - c_trial.leg_angles)) < ANGLE_TOLERANCE_RAD
    mjx_fitness = np.asarray(traj.light_distance[i, :COMPARED_STEPS]).sum()
    assert abs(mjx_fitness / c_trial.fitness - 1) < FITNESS_RTOL
