"""The MJX trial and the paper's fitness: shapes, determinism, physics sense,
instability, reuse inside other JAX code, bad input."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import centipede
from centipede import fitness as fitness_lib
from centipede import parallel
from centipede import trial
from centipede.config import BodySpec, TaskSpec
from conftest import (FULL_TASK, HUGE, NAN, RANDOM_A, RANDOM_B, SMALL_BODY,
                      SPIN, TINY_BODY, TINY_TASK, ZERO, jacobian_bytes)


@pytest.fixture(scope='module')
def start_head():
  """The head's centre of mass (3,) in the settled start."""
  compiled = centipede.compile_body(SMALL_BODY)
  start = trial.settled_start(compiled, FULL_TASK)
  return compiled.head_position(start.xipos)


@pytest.fixture(scope='module')
def light():
  return trial.build_setup(SMALL_BODY, FULL_TASK).light_position


def test_shapes(small_result):
  fit, traj = small_result
  p, t, n = 6, FULL_TASK.n_steps, SMALL_BODY.n_segments
  assert fit.shape == (p,) and fit.dtype == np.float32
  assert traj.head_position.shape == (p, t, 3)
  assert traj.light_distance.shape == (p, t)
  assert traj.leg_angles.shape == (p, t, n, 2)
  assert traj.leg_contact.shape == (p, t, n, 2)
  assert traj.leg_contact.dtype == bool
  assert traj.torso_contact.shape == (p, t, n)
  assert traj.unstable.shape == (p, t)


def test_light_stands_two_metres_ahead_on_the_floor(light, start_head):
  np.testing.assert_allclose(light, [start_head[0] + 2.0, start_head[1], 0.0],
                             atol=1e-6)
  assert abs(start_head[1]) < 1e-9  # on the body axis


def test_settled_start_is_at_rest_on_its_feet(start_head):
  compiled = centipede.compile_body(SMALL_BODY)
  start = trial.settled_start(compiled, FULL_TASK)
  assert np.all(start.qvel == 0)
  np.testing.assert_allclose(start.qpos[compiled.hip_qpos], 0, atol=1e-12)
  feet = {g for c in start.contact[:start.ncon] for g in c.geom if c.dist < 0}
  assert feet - {compiled.floor_geom} == set(compiled.leg_geoms.ravel())
  # The feet sink a fraction of a millimetre into the soft floor, no more.
  standing = centipede.body.standing_height(SMALL_BODY)
  assert 0 < standing - start.qpos[2] < 1e-3


def test_fitness_is_summed_head_to_light_distance(small_result, light):
  fit, traj = small_result
  for i in (ZERO, RANDOM_A, RANDOM_B):
    distances = np.linalg.norm(traj.head_position[i] - light, axis=-1)
    assert fit[i] == pytest.approx(distances.sum(), rel=1e-5)


def test_deterministic(small_trial, genomes, small_result):
  fit, traj = small_trial(genomes)
  np.testing.assert_array_equal(np.asarray(fit), small_result[0])
  np.testing.assert_array_equal(np.asarray(traj.head_position),
                                small_result[1].head_position)


def test_zero_genome_stays_put(small_result, light, start_head):
  """No torque: the head stays at the start, so the fitness is n_steps x the
  starting distance to the light (about 2 m)."""
  fit, traj = small_result
  start_distance = np.linalg.norm(light - start_head)
  assert start_distance == pytest.approx(2.0, rel=1e-3)
  assert fit[ZERO] == pytest.approx(FULL_TASK.n_steps * start_distance,
                                    rel=1e-3)
  drift = traj.head_position[ZERO] - start_head
  assert np.max(np.abs(drift)) < 2e-3
  np.testing.assert_array_equal(traj.unstable[ZERO], False)


def test_starts_on_its_feet(small_result):
  _, traj = small_result
  assert np.all(traj.leg_contact[ZERO, :5])
  assert not np.any(traj.torso_contact[ZERO, :5])


def test_random_genomes_turn_their_legs_and_move(small_result):
  fit, traj = small_result
  for i in (RANDOM_A, RANDOM_B):
    swept = np.ptp(traj.leg_angles[i], axis=0)
    assert np.min(swept) > 0.2  # every leg is driven
    assert not np.all(traj.leg_contact[i])  # some leg lifts
    assert abs(fit[i] - fit[ZERO]) > 5.0  # it went somewhere


def test_full_torque_turns_the_legs_and_lifts_the_body(small_result):
  """The torque limit is enough to turn loaded legs and carry the body: under
  ~full torque every leg makes full turns, and after the first second there
  are steps where the legs alone hold every torso off the floor."""
  fit, traj = small_result
  turns = (traj.leg_angles[SPIN, -1] - traj.leg_angles[SPIN, 0]) / (2 * np.pi)
  assert np.all(turns > 3)
  carried = ~np.any(traj.torso_contact[SPIN, 60:], axis=-1)
  assert np.mean(carried) > 0.05
  assert abs(fit[SPIN] - fit[ZERO]) > 5.0


def test_huge_weights_never_nan(small_result):
  fit, traj = small_result
  assert not np.isnan(fit[HUGE])
  assert np.isfinite(fit[HUGE]) or fit[HUGE] == np.inf
  assert np.all(np.isfinite(traj.head_position[HUGE]))


def test_nan_genome_scores_worst_and_leaves_others_alone(small_result):
  fit, traj = small_result
  assert fit[NAN] == np.inf
  assert np.all(traj.unstable[NAN])
  assert np.all(np.isfinite(traj.head_position[NAN]))
  assert np.all(np.isfinite(fit[:NAN]))


@pytest.mark.slow
def test_divergence_bound_gives_inf():
  """A trial whose speed exceeds TaskSpec.max_speed is unstable: +inf."""
  task = TaskSpec(n_steps=20, max_speed=0.5)
  trial = jax.jit(centipede.make_trial(BodySpec(n_segments=1), task))
  genome = jnp.ones((1, centipede.genome_size()))  # full torque on both legs
  fit, traj = trial(genome)
  assert fit[0] == np.inf
  first = int(np.argmax(np.asarray(traj.unstable[0])))
  assert np.all(traj.unstable[0, first:])
  # From the divergence on, the state is held at the start.
  held = np.asarray(traj.head_position[0, first:])
  np.testing.assert_allclose(held, np.broadcast_to(held[0], held.shape))


def test_fitness_composes_with_user_jit_vmap_and_scan(tiny_fitness,
                                                      tiny_genomes,
                                                      tiny_scores):
  """Another optimiser can call the fitness inside its own compiled loop:
  a scan over batches, each batch vmapped as populations of one; it scores
  as the fitness called eagerly on the whole population."""
  batches = tiny_genomes[:4].reshape(2, 2, -1)

  @jax.jit
  def search(batches):
    def body(best, batch):
      scores = jax.vmap(tiny_fitness)(batch[:, None])[:, 0]
      return jnp.minimum(best, scores.min()), scores
    return jax.lax.scan(body, jnp.inf, batches)

  best, table = search(batches)
  direct = tiny_scores[:4].reshape(2, 2)
  np.testing.assert_allclose(table, direct, rtol=1e-5)
  assert best == pytest.approx(float(direct.min()), rel=1e-5)


def test_chunked_evaluation_scores_like_one_batch(monkeypatch, tiny_genomes,
                                                  tiny_scores):
  """The CPU's batch limit splits the population (here 4 into 2 and 2,
  ``jax.lax.map`` over chunks) inside one jitted call; each trial scores as
  in one eager batch. (An uneven split adds a second compile of the trial
  for the remainder: lax.map's own code.)"""
  jacobian = jacobian_bytes(TINY_BODY)
  monkeypatch.setattr(parallel, 'CPU_BATCH_LIMIT_BYTES', 2 * jacobian)
  assert parallel.batch_size(jacobian, 4) == 2
  chunked = np.asarray(jax.jit(centipede.make_fitness(TINY_BODY, TINY_TASK))(
      tiny_genomes[:4]))
  np.testing.assert_allclose(chunked, tiny_scores[:4], rtol=1e-5)


@pytest.mark.parametrize('bad, message', [
    (jnp.zeros(422), r'\(population, 422\), got \(422,\)'),
    (jnp.zeros((4, 421)), r'\(population, 422\), got \(4, 421\)'),
    (jnp.zeros((4, 422), jnp.int32), 'floating point, got int32'),
    (jnp.zeros((2, 3, 422)), r'got \(2, 3, 422\)'),
])
def test_bad_genomes_rejected(tiny_fitness, bad, message):
  with pytest.raises(ValueError, match=message):
    tiny_fitness(bad)


def test_score_gives_inf_only_for_unstable():
  traj = trial.Trajectory(
      head_position=None, leg_angles=None, leg_contact=None,
      torso_contact=None, hip_work=None, qpos=None,
      light_distance=jnp.ones((2, 4)),
      unstable=jnp.array([[False] * 4, [False, False, True, True]]))
  np.testing.assert_array_equal(fitness_lib.score(traj), [4.0, np.inf])


# ------------------------------------------------ the walking terms

COMPLIANT = BodySpec(n_segments=3, leg_spring_stiffness=400.0)


def constructed(light, torso, work, height, unstable=False, feet=None):
  """A one-trial Trajectory of T steps from per-step values (feet: bool[T,
  3, 2], every foot down by default)."""
  steps = len(light)
  if feet is None:
    feet = np.ones((steps, 3, 2), bool)
  return trial.Trajectory(
      head_position=np.stack([np.zeros(steps), np.zeros(steps),
                              np.asarray(height, float)], axis=-1),
      light_distance=np.asarray(light, float), leg_angles=None,
      leg_contact=np.asarray(feet, bool),
      torso_contact=np.asarray(torso, bool)[:, None].repeat(3, axis=1),
      hip_work=np.asarray(work, float),
      unstable=np.full(steps, unstable), qpos=None)


def test_each_fitness_term_adds_its_weighted_measure():
  trajectory = constructed(light=[2.0, 1.5, 1.0, 1.0],
                           torso=[True, False, True, True],
                           work=[0.5, 0.25, 0.0, 0.25],
                           height=[0.03, 0.04, 0.03, 0.03])
  paper = fitness_lib.score(trajectory, TaskSpec())
  assert paper == 5.5
  assert fitness_lib.score(
      trajectory, TaskSpec(torso_contact_cost=2.0)) == 5.5 + 2.0 * 3
  assert fitness_lib.score(
      trajectory, TaskSpec(energy_cost=4.0)) == 5.5 + 4.0 * 1.0
  assert fitness_lib.score(
      trajectory, TaskSpec(bobbing_cost=10.0)) == pytest.approx(
          5.5 + 10.0 * 0.02)
  unstable = trajectory._replace(unstable=np.array([False, False, True,
                                                    True]))
  assert fitness_lib.score(unstable, TaskSpec(energy_cost=1.0)) == np.inf


def test_the_support_terms_charge_segments_by_their_feet_down():
  # 3 segments x 4 steps; True = foot on the floor.
  feet = np.ones((4, 3, 2), bool)
  feet[0] = False                 # step 0: every segment in the air
  feet[1, 0] = False              # step 1: segment 0 in the air
  feet[2, :, 0] = False           # step 2: every left foot up, rights down
  trajectory = constructed(light=[1.0] * 4, torso=[False] * 4,
                           work=[0.0] * 4, height=[0.03] * 4, feet=feet)
  task = TaskSpec(support_cost=3.0)
  assert fitness_lib.score(trajectory, task) == pytest.approx(
      4.0 + 3.0 * (1.0 + 1 / 3))
  # Both feet down: segments 1 and 2 at step 1, every segment at step 3.
  doubled = TaskSpec(double_support_cost=3.0)
  assert fitness_lib.score(trajectory, doubled) == pytest.approx(
      4.0 + 3.0 * (2 / 3 + 1.0))


def test_the_support_terms_prefer_alternating_legs():
  # The same duty factor 0.5 on every foot; only the pairing differs.
  stance = np.arange(8) % 4 < 2                     # down, down, up, up
  in_phase = np.stack([stance, stance], axis=-1)
  antiphase = np.stack([stance, ~stance], axis=-1)
  dragging = np.ones((8, 2), bool)                  # feet never lift

  def cost(pairs, task):
    feet = np.repeat(pairs[:, None, :], 3, axis=1)
    return fitness_lib.score(constructed(
        light=[0.0] * 8, torso=[False] * 8, work=[0.0] * 8,
        height=[0.03] * 8, feet=feet), task)

  support = TaskSpec(support_cost=1.0)
  assert cost(antiphase, support) == 0.0
  assert cost(in_phase, support) == 4.0
  assert cost(dragging, support) == 0.0
  # Dragged feet pay the double-support cost every step; alternating legs
  # pay neither.
  both = TaskSpec(support_cost=1.0, double_support_cost=0.5)
  assert cost(antiphase, both) == 0.0
  assert cost(in_phase, both) == 4.0 + 0.5 * 4
  assert cost(dragging, both) == 0.5 * 8


def test_a_body_lying_on_the_floor_pays_the_torso_cost_every_step():
  lying = constructed(light=[2.0] * 5, torso=[True] * 5, work=[0.0] * 5,
                      height=[0.02] * 5)
  task = TaskSpec(torso_contact_cost=1.5)
  assert fitness_lib.score(lying, task) == 10.0 + 1.5 * 5


def test_the_speed_term_charges_the_miss_of_the_target_speed():
  """A head that comes 0.1 m nearer each 0.5 s step (0.2 m/s) scores its
  miss of the target per step, read over a 1 s window: the first steps
  read less (their window reaches back before the trial)."""
  light = 2.0 - 0.1 * np.arange(6)
  trajectory = constructed(light=light, torso=[False] * 6, work=[0.0] * 6,
                           height=[0.03] * 6)
  paper = fitness_lib.score(trajectory, TaskSpec())
  speeds = fitness_lib.window_speeds(light, TaskSpec(), 0.5)
  np.testing.assert_allclose(speeds, [0.0, 0.1, 0.2, 0.2, 0.2, 0.2])
  on_target = TaskSpec(target_speed=0.2, speed_cost=10.0)
  assert fitness_lib.score(trajectory, on_target, 0.5) == pytest.approx(
      paper + 10.0 * (0.2 + 0.1))
  slower = TaskSpec(target_speed=0.05, speed_cost=10.0)
  assert fitness_lib.score(trajectory, slower, 0.5) == pytest.approx(
      paper + 10.0 * (0.05 + 0.05 + 4 * 0.15))
  with pytest.raises(ValueError, match='needs control_dt'):
    fitness_lib.score(trajectory, slower)
  for bad in (0.0, -0.1, float('nan')):
    with pytest.raises(ValueError, match=r'TaskSpec\.target_speed must be '):
      TaskSpec(target_speed=bad)


def test_no_torque_does_no_work_and_work_is_reported(small_result):
  _, trajectory = small_result
  work = trajectory.hip_work[[ZERO, RANDOM_A, RANDOM_B]]
  assert work.shape == (3, FULL_TASK.n_steps)
  assert np.all(work[0] == 0.0)  # zero genome: zero torque
  assert np.all(work >= 0) and work[1:].sum(axis=1).min() > 0.1


TERMS = TaskSpec(torso_contact_cost=2.0, energy_cost=0.5, support_cost=1.0,
                 double_support_cost=0.5, target_speed=0.1, speed_window=0.25)


def test_the_fitness_terms_score_alike_traced_and_in_numpy(small_result):
  """The MJX trial scores its trajectory with ``fitness.score`` traced in
  JAX, the C engines in NumPy: every term the same in both."""
  _, trajectory = small_result
  record = jax.tree.map(lambda x: x[[ZERO, RANDOM_A, RANDOM_B]], trajectory)
  dt = SMALL_BODY.control_dt
  expected = fitness_lib.score(record, TERMS, dt)
  traced = jax.jit(lambda r: fitness_lib.score(r, TERMS, dt))(
      jax.tree.map(jnp.asarray, record))
  np.testing.assert_allclose(traced, expected, rtol=1e-6)
  # The speed term is in it: the zero genome stands, missing 0.1 m/s.
  without = fitness_lib.score(record, dataclasses.replace(
      TERMS, target_speed=None))
  np.testing.assert_allclose(expected[0] - without[0],
                             TERMS.speed_cost * 0.1 * FULL_TASK.n_steps,
                             rtol=1e-3)


# ------------------------------------------------------------ controllers
