"""The C MuJoCo engines: MJX (float32) against C MuJoCo (mj_step, float64)
on the same trial, with each controller option and body option, and the
lockstep native population against one trial at a time.

Both run the same genome, settled start and physics setting (the default
one); the C loop in centipede.engine_reference calls the same controller. Over the
first COMPARED_STEPS control steps contact dynamics have not yet amplified
float32 rounding (measured: head within 1.2 um, hip angles within 7e-5 rad),
so the two must agree within the stated tolerances. Later, as in any
contact-rich simulation, the trajectories part.
"""

import dataclasses

import jax
import numpy as np
import pytest

import centipede
from centipede import controller
from centipede import engine_mjx
from centipede.config import BodySpec, ControllerSpec, TaskSpec
from centipede.engine_reference import CReference, run_trial_c
from experiments.benchmark import NativePopulation
from conftest import RANDOM_A, RANDOM_B, SMALL_BODY

# The default's 4 line-search steps leave each engine's Newton solve a little
# unconverged, and the two engines' line searches differ, so their states
# part by ~0.5 mm within a second. With 8 steps both converge and agree; that
# is the setting compared here.
CONVERGED_BODY = dataclasses.replace(SMALL_BODY, linesearch_iterations=8)

COMPARED_STEPS = 60  # 1 s
HEAD_TOLERANCE_M = 1e-5
ANGLE_TOLERANCE_RAD = 5e-4
FITNESS_RTOL = 1e-5


@pytest.fixture(scope='module')
def converged_trial():
  """jit(make_trial) of CONVERGED_BODY over COMPARED_STEPS: pairs of genomes
  f32[2, G] -> (fitness, Trajectory), compiled once for the module."""
  return jax.jit(centipede.make_trial(CONVERGED_BODY,
                                      TaskSpec(n_steps=COMPARED_STEPS)))


@pytest.mark.slow
def test_mjx_matches_c_mujoco(genomes, converged_trial):
  task = TaskSpec(n_steps=COMPARED_STEPS)
  pair = genomes[np.array([RANDOM_A, RANDOM_B])]
  _, traj = converged_trial(pair)
  for row, i in enumerate((RANDOM_A, RANDOM_B)):
    c_trial = run_trial_c(np.asarray(genomes[i]), CONVERGED_BODY, task)
    heads = np.asarray(traj.head_position[row])
    angles = np.asarray(traj.leg_angles[row])
    moved = np.max(np.abs(c_trial.head_position - c_trial.head_position[0]))
    assert moved > 0.01  # the creature moved at least 1 cm: not trivial
    assert np.max(np.abs(heads - c_trial.head_position)) < HEAD_TOLERANCE_M
    assert np.max(np.abs(angles - c_trial.leg_angles)) < ANGLE_TOLERANCE_RAD
    mjx_fitness = np.asarray(traj.light_distance[row]).sum()
    assert abs(mjx_fitness / c_trial.fitness - 1) < FITNESS_RTOL


@pytest.mark.slow
def test_mjx_and_c_give_the_same_gait_figures(converged_trial):
  """The slip-aware gait measures on the two engines' trials of the same
  genomes over the steps where the trials agree: the same stance and
  contact records but for a step here and there at the slip threshold.
  (Random genomes of keys 3 and 4: feet that both slide and stand.)"""
  from centipede import analysis
  from centipede.config import RunConfig
  task = TaskSpec(n_steps=COMPARED_STEPS)
  config = RunConfig(body=CONVERGED_BODY, task=task)
  pair = np.stack([np.asarray(jax.random.uniform(
      jax.random.key(seed), (controller.genome_size(),), minval=-1,
      maxval=1)) for seed in (3, 4)])
  fitness, traj = converged_trial(pair)
  one_leg_step = 1 / (COMPARED_STEPS * 2 * CONVERGED_BODY.n_segments)
  for row, genome in enumerate(pair):
    mjx_trial = jax.tree.map(lambda x, row=row: np.asarray(x[row]), traj)
    c_run = run_trial_c(genome, CONVERGED_BODY, task)
    mjx = analysis.measure(config, float(fitness[row]), mjx_trial)['gait']
    c = analysis.measure(config, c_run.fitness, c_run.trajectory)['gait']
    assert 0 < c['mean_contact_duty_factor'] < 1
    assert 0 < c['slip_fraction'] < 1  # some contact steps slide, some stand
    assert c['mean_duty_factor'] > 0
    for name in ('mean_duty_factor', 'mean_contact_duty_factor'):
      assert abs(mjx[name] - c[name]) <= 2 * one_leg_step, name
    assert mjx['slip_fraction'] == pytest.approx(c['slip_fraction'],
                                                 abs=0.02)
    assert mjx['slip_threshold_m_s'] == pytest.approx(
        c['slip_threshold_m_s'], rel=1e-3)
    assert mjx['strides_per_leg'] == c['strides_per_leg']


def mjx_and_c_trials(spec: ControllerSpec, seed: int,
                     body: BodySpec = SMALL_BODY):
  """(MJX, C) trajectories of one random genome of ``spec``: 20 steps of
  ``body``, with the line search both engines agree on."""
  body = dataclasses.replace(body, linesearch_iterations=8)
  task = TaskSpec(n_steps=20)
  genome = np.asarray(jax.random.uniform(
      jax.random.key(seed), (controller.genome_size(spec),), minval=-1,
      maxval=1))
  _, mjx_trial = engine_mjx.replay(genome, centipede.RunConfig(
      body=body, task=task, controller=spec))
  return mjx_trial, CReference(body, task, spec).run(genome).trajectory


@pytest.mark.slow
def test_mjx_and_c_agree_with_coupled_oscillators_antiphase_and_buehler():
  """The coupled oscillators with the options laid over them (the sides
  in antiphase, the Buehler clock's phase input): one program holds them
  all."""
  mjx_trial, c_trial = mjx_and_c_trials(
      ControllerSpec(oscillator='coupled', foot_contact=True,
                     sides='antiphase', phase_input='buehler'), seed=6)
  np.testing.assert_allclose(mjx_trial.leg_angles, c_trial.leg_angles,
                             atol=1e-3)


@pytest.mark.slow
def test_mjx_and_c_agree_with_per_leg_oscillators():
  """Each leg's phase, pulled by its own foot's contact, is read alike by
  both engines: over the first steps their trials agree."""
  mjx_trial, c_trial = mjx_and_c_trials(
      ControllerSpec(oscillator='per_leg', foot_contact=True), seed=7)
  np.testing.assert_allclose(mjx_trial.leg_angles, c_trial.leg_angles,
                             atol=1e-3)
  np.testing.assert_array_equal(mjx_trial.leg_contact, c_trial.leg_contact)


# ---------------------------------------------------------- compliant legs


@pytest.mark.slow
def test_mjx_and_c_agree_on_a_passive_trunk_with_the_clock_and_contacts():
  """The trunk's program, compiled with its own XLA options, is still the
  physics C MuJoCo computes; and both engines feed the clock and the
  previous step's contacts the same way, and sum the same hip work."""
  body = dataclasses.replace(SMALL_BODY, trunk='passive', trunk_stiffness=0.7)
  mjx_trial, c_trial = mjx_and_c_trials(
      ControllerSpec(oscillator='clock', foot_contact=True), seed=5, body=body)
  np.testing.assert_allclose(mjx_trial.leg_angles, c_trial.leg_angles,
                             atol=1e-3)
  np.testing.assert_allclose(mjx_trial.qpos, c_trial.qpos, atol=1e-3)
  np.testing.assert_allclose(mjx_trial.hip_work, c_trial.hip_work,
                             rtol=0.05, atol=1e-4)
  assert np.asarray(mjx_trial.hip_work).sum() > 1e-3  # the hips did work


# ------------------------------------------------------------ rough terrain


def test_the_lockstep_population_is_each_trial_on_its_own():
  """NativePopulation steps every individual's MjData together and runs the
  controller once per control step for all of them: each trial and fitness
  is still the one CReference computes alone (the same float64 physics;
  float32 controller rounding may differ in a batch)."""
  spec = ControllerSpec(oscillator='coupled', foot_contact=True)
  body, task = SMALL_BODY, TaskSpec(n_steps=30, energy_cost=1.0)
  genomes = np.random.default_rng(0).uniform(
      -1, 1, (3, controller.genome_size(spec))).astype(np.float32)
  fitness, trajectory = NativePopulation(body, task, spec).run(genomes)
  one = CReference(body, task, spec)
  assert fitness.shape == (3,) and trajectory.qpos.shape[:2] == (3, 30)
  for i, genome in enumerate(genomes):
    alone = one.run(genome)
    assert fitness[i] == pytest.approx(alone.fitness, rel=1e-6)
    np.testing.assert_allclose(trajectory.qpos[i], alone.trajectory.qpos,
                               atol=1e-6)
  assert len({float(f) for f in fitness}) == 3
