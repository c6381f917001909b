"""The engine-neutral trial: one trial through MJX's JAX implementation,
MJX's Warp implementation and C MuJoCo side by side, and the rules the trial
holds (contacts, divergence)."""

import dataclasses

import jax
import numpy as np
import pytest

from centipede import controller
from centipede import replay
from centipede import trial
from centipede.config import BodySpec, ControllerSpec, RunConfig, TaskSpec

# Warp's float32 kernels differ from MJX-JAX's in their summation order, and
# C MuJoCo computes in float64; over 20 control steps of the converged
# 2-segment body the three stay this close (measured on a 2-core AMD EPYC,
# 2026-12-17: see the test's assertions for the figures it allows).
TINY = BodySpec(n_segments=2, linesearch_iterations=8)
SHORT = TaskSpec(n_steps=20)
HEAD_TOLERANCE_M = 1e-4
ANGLE_TOLERANCE_RAD = 2e-3


@pytest.mark.slow
def test_one_trial_through_every_engine():
  pytest.importorskip('mujoco_warp')
  spec = ControllerSpec(oscillator='coupled', foot_contact=True)
  genome = np.asarray(jax.random.uniform(
      jax.random.key(3), (controller.genome_size(spec),), minval=-1,
      maxval=1))
  trials = {engine: replay.replay_trial(genome, RunConfig(
      body=dataclasses.replace(TINY, engine=engine), task=SHORT,
      controller=spec)) for engine in ('mjx', 'warp', 'reference')}
  _, mjx = trials['mjx']
  moved = np.abs(mjx.head_position - mjx.head_position[0]).max()
  assert moved > 2e-3  # the creature moved: not a trivial agreement
  for engine in ('warp', 'reference'):
    fitness, other = trials[engine]
    np.testing.assert_allclose(other.head_position, mjx.head_position,
                               atol=HEAD_TOLERANCE_M, err_msg=engine)
    np.testing.assert_allclose(other.leg_angles, mjx.leg_angles,
                               atol=ANGLE_TOLERANCE_RAD, err_msg=engine)
    assert fitness == pytest.approx(trials['mjx'][0], rel=1e-4)
    assert not other.unstable.any()


def test_the_contact_rule_marks_geoms_in_penetrating_contacts():
  dist = np.array([-1e-3, 2e-3, -5e-4, -1.0])
  geom1, geom2 = np.array([0, 0, 3, 4]), np.array([1, 2, 0, 5])
  valid = np.array([True, True, True, False])
  expected = [True, True, False, True, False, False]
  np.testing.assert_array_equal(
      trial.touching(6, dist, geom1, geom2, valid), expected)
  in_jax = trial.touching(6, jax.numpy.asarray(dist), geom1, geom2, valid)
  np.testing.assert_array_equal(np.asarray(in_jax), expected)


def test_the_divergence_rule_flags_each_trial_of_a_batch():
  qpos = np.zeros((3, 4))
  qvel = np.zeros((3, 5))
  torques = np.zeros((3, 2, 2))
  qpos[1, 2] = np.nan
  qvel[2, 0] = -1000.0
  np.testing.assert_array_equal(
      trial.has_diverged(qpos, qvel, 1000.0, torques), [False, True, True])
  assert not trial.has_diverged(qpos[0], qvel[0], 1000.0, torques[0])
  torques[0, 1, 0] = np.nan  # a command C MuJoCo would quietly zero
  np.testing.assert_array_equal(
      trial.has_diverged(qpos, qvel, 1000.0, torques), [True, True, True])
  assert not trial.has_diverged(qpos[0], qvel[0], 1000.0, torques[1])


@pytest.mark.parametrize('legs', ['crank', 'stepping'])
def test_the_record_of_a_whole_trial_is_its_steps_records(legs):
  """A NumPy trial makes its Trajectory once, of all its steps' Rows: the
  same numbers, bit for bit, as a record made step by step."""
  setup = trial.build_setup(BodySpec(n_segments=3, legs=legs))
  rng = np.random.default_rng(0)
  steps = 6
  rows = trial.Row(qpos=rng.normal(size=(4, steps, setup.compiled.model.nq)),
                   head_position=rng.normal(size=(4, steps, 3)),
                   leg_contact=rng.random((4, steps, 3, 2)) < 0.5,
                   torso_contact=rng.random((4, steps, 3)) < 0.5,
                   hip_work=rng.random((4, steps)),
                   unstable=rng.random((4, steps)) < 0.5)
  whole = trial.record(setup, rows, np.float64)
  for step in range(steps):
    alone = trial.record(setup, trial.Row(*(field[:, step] for field in rows)),
                         np.float64)
    for name, at_once, by_step in zip(whole._fields, whole, alone,
                                      strict=True):
      np.testing.assert_array_equal(at_once[:, step], by_step, err_msg=name)


@pytest.mark.parametrize('legs', ['crank', 'stepping'])
def test_the_motors_commands_gather_as_they_scatter(legs):
  """``CompiledBody.motor_order`` puts each leg's torque (N, 2 H) on its
  motor's actuator, as writing them at ``motor`` does."""
  compiled = trial.build_setup(BodySpec(n_segments=3, legs=legs)).compiled
  torques = np.random.default_rng(1).normal(size=(5, *compiled.motor.shape))
  scattered = np.zeros((5, compiled.model.nu))
  scattered[:, compiled.motor] = torques
  gathered = torques.reshape(5, -1)[:, compiled.motor_order]
  np.testing.assert_array_equal(gathered, scattered)
  assert legs == 'crank' or not np.array_equal(
      compiled.motor_order, np.arange(compiled.model.nu))
