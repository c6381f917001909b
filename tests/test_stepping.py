"""Stepping legs (BodySpec.legs 'stepping'): each leg on a limited hip
hinge about the vertical axis and a limited lift hinge, both driven by the
shared network. The MJCF for any N, the hinges' limits and mirrored axes,
a body that stands without torque, a leg that cannot turn round, the
network's grown inputs and outputs, the options it refuses, and MJX
against C MuJoCo over a short trial."""

import dataclasses
import math

import jax
import mujoco
import numpy as np
import pytest

import centipede
from centipede import body as body_lib
from centipede import controller
from centipede import engine_mjx
from centipede import trial
from centipede.config import BodySpec, ControllerSpec, RunConfig, TaskSpec
from centipede.engine_reference import run_trial_c
from centipede.replay import replay_trial

STEPPING = BodySpec(n_segments=3, legs='stepping')


@pytest.mark.parametrize('n_segments', [1, 2, 5])
def test_the_mjcf_builds_for_any_n_with_limited_hinges(n_segments):
  spec = dataclasses.replace(STEPPING, n_segments=n_segments)
  compiled = body_lib.compile_body(spec)
  model = compiled.model
  assert model.nu == 4 * n_segments
  assert compiled.joint_qpos.shape == (n_segments, 4)
  assert compiled.motor.shape == (n_segments, 4)
  np.testing.assert_array_equal(compiled.torque_limits,
                                [0.3, 0.3, 0.8, 0.8])
  for i in range(n_segments):
    for side in 'LR':
      hip, lift = model.joint(f'hip_{side}{i}'), model.joint(f'lift_{side}{i}')
      assert hip.limited and lift.limited
      np.testing.assert_allclose(hip.range, np.radians([-45, 45]))
      np.testing.assert_allclose(lift.range, np.radians([-15, 30]))
      assert float(lift.stiffness[0]) == spec.lift_stiffness
      lift_motor = model.actuator(f'lift_motor_{side}{i}')
      np.testing.assert_allclose(lift_motor.ctrlrange, [-0.8, 0.8])
  # The committed default bodies keep the paper's crank legs.
  crank = body_lib.compile_body(BodySpec(n_segments=2)).model
  assert not crank.joint('hip_L0').limited
  assert mujoco.mj_name2id(crank, mujoco.mjtObj.mjOBJ_JOINT, 'lift_L0') == -1


def tip_positions(compiled, qpos_changes):
  """Both tips of segment 0 (2, 3) after setting the given qpos entries."""
  data = mujoco.MjData(compiled.model)
  for address, value in qpos_changes.items():
    data.qpos[address] = value
  mujoco.mj_kinematics(compiled.model, data)
  return data.site_xpos[compiled.tip_sites[0]]


def test_positive_angles_swing_both_legs_back_and_raise_both_feet():
  compiled = body_lib.compile_body(STEPPING)
  hips, lifts = compiled.joint_qpos[0, :2], compiled.joint_qpos[0, 2:]
  rest = tip_positions(compiled, {})
  back = tip_positions(compiled, dict.fromkeys(hips, 0.4))
  up = tip_positions(compiled, dict.fromkeys(lifts, 0.3))
  assert np.all(back[:, 0] < rest[:, 0] - 0.03)  # both tips go to -x
  assert np.all(up[:, 2] > rest[:, 2] + 0.02)    # both feet rise
  np.testing.assert_allclose(back[0, [0, 2]], back[1, [0, 2]], atol=1e-9)
  np.testing.assert_allclose(back[0, 1], -back[1, 1], atol=1e-9)  # mirrored


def test_the_body_stands_without_torque():
  setup = trial.build_setup(STEPPING, TaskSpec())
  assert setup.start_leg_contact.all()
  _, torso_contact = trial.c_floor_contacts(setup.compiled, setup.start)
  assert not torso_contact.any()
  bent = setup.start.qpos[setup.compiled.joint_qpos[:, 2:]]
  # The weight bends each lift spring up by a few degrees, not to its stop.
  assert np.all((np.radians(1) < bent) & (bent < np.radians(10)))


def test_a_stepping_leg_cannot_turn_round():
  """Full torque on every hip for two seconds: the crank legs turn round,
  the stepping legs stop at their range."""
  for spec in (STEPPING, dataclasses.replace(STEPPING, legs='crank')):
    compiled = body_lib.compile_body(spec)
    model, data = compiled.model, mujoco.MjData(compiled.model)
    data.ctrl[compiled.motor[:, :2].ravel()] = spec.torque_limit
    for _ in range(round(2.0 / model.opt.timestep)):
      mujoco.mj_step(model, data)
    angles = data.qpos[compiled.hip_qpos]
    if spec.stepping_legs:
      assert np.all(np.abs(angles) < math.radians(spec.swing_range_deg) + 0.05)
    else:
      assert np.all(np.abs(angles) > 2 * np.pi)


def test_the_network_sees_and_drives_every_hinge():
  spec = ControllerSpec()
  assert controller.n_inputs(spec, 2) == 36
  assert controller.n_outputs(spec, 2) == 4
  assert controller.genome_size(spec, 2) == 36 * 20 + 20 + 20 * 4 + 4
  rng = np.random.default_rng(0)
  genome = rng.uniform(-1, 1, controller.genome_size(spec, 2)).astype(
      np.float32)
  angles = rng.uniform(-0.5, 0.5, (3, 4)).astype(np.float32)
  velocities = rng.uniform(-2, 2, (3, 4)).astype(np.float32)
  observation = controller.Observation(angles, velocities,
                                       np.zeros((3, 2), bool), 0.0, 1 / 60)
  state = controller.init(genome, spec, 3, hinges=2)
  commands, _ = controller.step(genome, spec, state, observation)
  assert commands.shape == (3, 4)
  # The lift hinges' inputs matter: change one, and the commands change.
  lifted = angles.copy()
  lifted[1, 2] += 0.3
  changed, _ = controller.step(
      genome, spec, state, observation._replace(angles=lifted))
  assert not np.allclose(changed, commands)
  inputs = controller.observations(angles, velocities, spec)
  assert inputs.shape == (3, 36)
  np.testing.assert_allclose(inputs[1, 12 + 6:12 + 9],  # segment 1, lift L
                             [np.sin(angles[1, 2]), np.cos(angles[1, 2]),
                              0.1 * velocities[1, 2]], rtol=1e-6)
  with pytest.raises(ValueError, match='2 hinge'):
    controller.split_genes(genome[:422], spec, 2)


@pytest.mark.parametrize('field, value', [
    ('sides', 'antiphase'), ('law', 'tracking'), ('phase_input', 'buehler'),
    ('phase_input', 'relative')])
def test_options_that_read_a_turning_leg_are_refused(field, value):
  ctrl = dataclasses.replace(ControllerSpec(oscillator='clock'),
                             **{field: value})
  with pytest.raises(ValueError, match=f"ControllerSpec.{field} must be .* "
                                       'with stepping legs'):
    RunConfig(body=STEPPING, controller=ctrl)
  RunConfig(body=dataclasses.replace(STEPPING, legs='crank'), controller=ctrl)


@pytest.mark.parametrize('field, value', [
    ('legs', 'hexapod'), ('swing_range_deg', 95.0), ('lift_up_deg', 0.0),
    ('lift_down_deg', 80.0), ('lift_down_deg', 95.0),
    ('lift_torque_limit', 0.0),
    ('lift_stiffness', -1.0)])
def test_bad_stepping_settings_are_named(field, value):
  with pytest.raises(ValueError, match=f'BodySpec.{field} must be'):
    dataclasses.replace(STEPPING, **{field: value})


@pytest.mark.slow
def test_mjx_matches_c_mujoco_on_stepping_legs():
  """A random genome of the clock and contact inputs: over 30 steps MJX
  and C MuJoCo agree on the hinges, the head and the work."""
  body = dataclasses.replace(STEPPING, linesearch_iterations=8)
  spec = ControllerSpec(oscillator='clock', foot_contact=True)
  task = TaskSpec(n_steps=30)
  genome = np.asarray(jax.random.uniform(
      jax.random.key(2), (controller.genome_size(spec, 2),), minval=-1,
      maxval=1))
  config = centipede.RunConfig(body=body, task=task, controller=spec)
  engine_mjx.jitted_trial.cache_clear()
  _, mjx_trial = replay_trial(genome, config)
  # A second replay of the same setting reuses the compiled trial.
  other, _ = replay_trial(-genome, config)
  cache = engine_mjx.jitted_trial.cache_info()
  assert (cache.misses, cache.hits) == (1, 1)
  assert engine_mjx.jitted_trial(body, task, spec)._cache_size() == 1
  assert other != centipede.fitness.score(mjx_trial, task, body.control_dt)
  c_trial = run_trial_c(genome, body, task, spec).trajectory
  hinges = c_trial.qpos[:, body_lib.compile_body(body).joint_qpos]
  assert np.abs(hinges - hinges[0]).max() > 0.2  # the hinges moved
  np.testing.assert_allclose(mjx_trial.qpos, c_trial.qpos, atol=1e-3)
  np.testing.assert_allclose(mjx_trial.head_position, c_trial.head_position,
                             atol=1e-4)
  np.testing.assert_allclose(mjx_trial.hip_work, c_trial.hip_work,
                             rtol=0.05, atol=1e-4)
