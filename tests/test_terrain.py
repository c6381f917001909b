"""Rough terrain: the seeded heightfield, the creature resting on it, MJX
against C MuJoCo on it."""

import dataclasses
import pathlib

import mujoco
import numpy as np
import pytest

import centipede
from centipede import body as body_lib
from centipede import engine_mjx
from centipede import trial
from centipede.config import BodySpec, TaskSpec
from centipede.engine_reference import CReference
from conftest import SMALL_BODY

ROUGH = TaskSpec(n_steps=30, terrain_amplitude=0.02, terrain_seed=4)


def test_the_terrain_is_seeded_and_spans_the_body_and_the_light():
  from centipede import terrain
  field = terrain.heightfield(SMALL_BODY, ROUGH)
  again = terrain.heightfield(SMALL_BODY, ROUGH)
  other = terrain.heightfield(SMALL_BODY, dataclasses.replace(
      ROUGH, terrain_seed=5))
  np.testing.assert_array_equal(field.heights, again.heights)
  assert not np.array_equal(field.heights, other.heights)
  assert field.heights.min() >= 0 and field.heights.max() <= 1
  assert field.heights.max() - field.heights.min() > 0.5
  x_min = field.centre[0] - field.half_size[0]
  x_max = field.centre[0] + field.half_size[0]
  assert x_min < -3 * SMALL_BODY.segment_spacing and x_max > 2.0
  assert terrain.heightfield(SMALL_BODY, TaskSpec()) is None  # flat: paper


def test_the_heightfield_compiles_and_matches_its_heights():
  from centipede import terrain
  compiled = body_lib.compile_body(SMALL_BODY, ROUGH)
  model = compiled.model
  assert model.geom('floor').type == mujoco.mjtGeom.mjGEOM_HFIELD
  field = terrain.heightfield(SMALL_BODY, ROUGH)
  data = mujoco.MjData(model)
  mujoco.mj_forward(model, data)
  for x, y in [(0.4, 0.3), (1.5, -0.6), (-0.25, 0.1)]:
    hit = np.zeros(1, np.int32)
    distance = mujoco.mj_ray(model, data, np.array([x, y, 1.0]),
                             np.array([0.0, 0.0, -1.0]), None, 1, -1, hit)
    assert hit[0] == model.geom('floor').id
    assert 1.0 - distance == pytest.approx(float(field.height_at(x, y)),
                                           abs=1e-6)


def test_the_creature_rests_on_the_terrain():
  compiled = body_lib.compile_body(SMALL_BODY, ROUGH)
  start = trial.settled_start(compiled, ROUGH)
  legs, torsos = trial.c_floor_contacts(compiled, start)
  assert legs.sum() >= 2 and not torsos.any()
  assert np.abs(start.qvel).max() == 0.0  # settled, then stopped
  # Left alone for another half second it stays up on its feet (its free
  # legs may roll it a little down a slope, but it neither sinks nor falls).
  data = mujoco.MjData(compiled.model)
  mujoco.mj_copyData(data, compiled.model, start)
  for _ in range(round(0.5 / compiled.model.opt.timestep)):
    mujoco.mj_step(compiled.model, data)
  assert data.qpos[2] == pytest.approx(start.qpos[2], abs=2e-3)
  assert not trial.c_floor_contacts(compiled, data)[1].any()
  # It stands higher than on the flat floor only by the ground under it.
  flat = trial.settled_start(body_lib.compile_body(SMALL_BODY), ROUGH)
  assert 0 < start.qpos[2] - flat.qpos[2] < ROUGH.terrain_amplitude + 2e-3


@pytest.mark.slow
def test_mjx_matches_c_on_the_terrain(genomes):
  """MJX's heightfield contacts are computed differently from C MuJoCo's,
  so on rough ground the two trials part sooner than on the flat floor
  (measured: head within 6 um and hips within 3e-4 rad over the first 10
  steps, head 4 mm apart by step 30):
  they must agree closely at first and score alike over a second."""
  body = dataclasses.replace(SMALL_BODY, linesearch_iterations=8)
  task = dataclasses.replace(ROUGH, n_steps=60)
  genome = np.asarray(genomes[1])
  mjx_fitness, mjx_trial = engine_mjx.replay(
      genome, centipede.RunConfig(body=body, task=task))
  c_fitness, c_trial = CReference(body, task).run(genome)
  np.testing.assert_allclose(mjx_trial.head_position[:10],
                             c_trial.head_position[:10], atol=2e-5)
  np.testing.assert_allclose(mjx_trial.leg_angles[:10],
                             c_trial.leg_angles[:10], atol=1e-3)
  assert mjx_fitness == pytest.approx(c_fitness, rel=5e-3)
  assert np.abs(np.diff(c_trial.head_position[:, 2])).sum() > 1e-3


def test_an_ellipsoid_torso_is_refused_on_rough_terrain():
  from centipede.config import RunConfig
  with pytest.raises(ValueError, match='torso_proxy must be capsule on rough '
                                       'terrain'):
    RunConfig(body=BodySpec(torso_proxy='ellipsoid'),
              task=TaskSpec(terrain_amplitude=0.01))


# The walking study's stepping gait closest to the bar, committed.
STEPPING_RUN = (pathlib.Path(__file__).parents[1] / 'experiments' /
                'emergence' / 'runs' / 'stepping_weak_hip_lift_far_oscillator'
                / 'seed0')


def test_a_stepping_gait_walks_on_a_flat_heightfield_as_on_the_floor():
  """At the stepping bodies' training physics (12 substeps, docs/physics.md)
  a genome that walks on the floor walks on a heightfield 0.01 mm high
  within 5 % of its distance, its torsos up: the heightfield's prisms hold
  a foot up once it does not sink past their inner walls (at 3 substeps it
  does, and the body falls, docs/physics.md)."""
  from centipede import analysis, rundir
  from centipede.replay import replay_trial
  config = (rundir.read_config(STEPPING_RUN).replace('body.engine', 'c')
            .replace('body.substeps', 12))
  genome = np.load(STEPPING_RUN / rundir.BEST_GENOME)
  rows = []
  for amplitude in (0.0, 1e-5):
    trial_config = config.replace('task.terrain_amplitude', amplitude)
    score, trajectory = replay_trial(genome, trial_config)
    rows.append(analysis.walking_row(
        analysis.measure(trial_config, score, trajectory)))
  flat, field = rows
  assert flat['moved_m'] > 2.0  # it walks on the floor
  assert abs(field['moved_m'] - flat['moved_m']) <= 0.05 * flat['moved_m']
  assert field['torso_contact_fraction'] <= 0.05


PER_LEG_RUN = (pathlib.Path(__file__).parents[1] / 'experiments' /
               'emergence' / 'runs' / 'stepping_weak_hip_lift_far_per_leg'
               / 'seed4')


def test_a_flat_heightfield_tilts_the_feet_contacts_at_its_inner_edges():
  """Why a heightfield 0.01 mm high is not the plane: it is a union of
  triangular prisms, and a foot near an inner edge touches several, some
  through their side walls. The per-leg seed 4's trial on the plane gives
  each touching foot one contact, along the vertical; on the flat
  heightfield its feet have about two, a third or more leaning over 5
  degrees, their slides grow, and the gait goes 5 % less far or more
  (experiments/heightfield_parity.py)."""
  from experiments import heightfield_parity
  row = heightfield_parity.parity_row(PER_LEG_RUN.resolve())
  assert (row['per_foot_plane'], row['tilted_share_plane']) == (1.0, 0.0)
  assert row['per_foot_field'] > 1.5
  assert row['tilted_share_field'] > 0.3
  assert row['slip_fraction_field'] > row['slip_fraction_plane']
  assert row['moved_m_field'] < 0.95 * row['moved_m_plane']
