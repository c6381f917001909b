"""The MJCF generator: validity, structure, geometry, bad specs, model files."""

import dataclasses
import math
import pathlib

import mujoco
import numpy as np
import pytest

from centipede import body as body_lib
from centipede import make_models
from centipede import trial
from centipede.config import BodySpec, TaskSpec

SEGMENT_COUNTS = (1, 3, 8, 50)
REPO_MODELS = pathlib.Path(__file__).resolve().parent.parent / 'models'


@pytest.fixture(scope='module', params=SEGMENT_COUNTS, ids=lambda n: f'N{n}')
def compiled(request):
  return body_lib.compile_body(BodySpec(n_segments=request.param))


def _forward(model):
  data = mujoco.MjData(model)
  mujoco.mj_forward(model, data)
  return data


def _name(model, obj, index):
  return mujoco.mj_id2name(model, obj, index)


def test_counts(compiled):
  n, model = compiled.spec.n_segments, compiled.model
  assert model.nbody == 1 + 3 * n  # world, then a torso and two legs each
  assert model.njnt == 1 + 2 * n
  assert model.nu == 2 * n
  assert model.nq == 7 + 2 * n and model.nv == 6 + 2 * n
  assert model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
  assert np.all(model.jnt_type[1:] == mujoco.mjtJoint.mjJNT_HINGE)


def test_stable_names(compiled):
  model = compiled.model
  for i in range(compiled.spec.n_segments):
    for kind, name in [(mujoco.mjtObj.mjOBJ_BODY, f'seg{i}'),
                       (mujoco.mjtObj.mjOBJ_BODY, f'leg_L{i}'),
                       (mujoco.mjtObj.mjOBJ_JOINT, f'hip_R{i}'),
                       (mujoco.mjtObj.mjOBJ_ACTUATOR, f'motor_L{i}'),
                       (mujoco.mjtObj.mjOBJ_SITE, f'tip_R{i}')]:
      assert mujoco.mj_name2id(model, kind, name) >= 0, name


def test_hinges_unlimited_on_lateral_axis(compiled):
  model, data = compiled.model, _forward(compiled.model)
  hinges = compiled.hip_qpos.ravel() - 6  # joint ids: qposadr 7.. -> 1..
  assert np.array_equal(model.jnt_qposadr[hinges], compiled.hip_qpos.ravel())
  assert not np.any(model.jnt_limited[hinges])
  np.testing.assert_allclose(data.xaxis[hinges],
                             np.tile([0.0, 1.0, 0.0], (len(hinges), 1)),
                             atol=1e-12)


def test_every_motor_drives_its_own_hip(compiled):
  model = compiled.model
  driven = model.actuator_trnid[compiled.motor.ravel(), 0]
  hips = [_name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in driven]
  expected = [f'hip_{s}{i}' for i in range(compiled.spec.n_segments)
              for s in 'LR']
  assert hips == expected
  np.testing.assert_allclose(
      model.actuator_ctrlrange[compiled.motor.ravel()],
      np.tile([-compiled.spec.torque_limit, compiled.spec.torque_limit],
              (2 * compiled.spec.n_segments, 1)))


def test_leg_tilt_measured_from_compiled_model(compiled):
  model, data = compiled.model, _forward(compiled.model)
  for i in range(compiled.spec.n_segments):
    for side, outward in (('L', 1.0), ('R', -1.0)):
      joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT,
                                f'hip_{side}{i}')
      tip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE,
                              f'tip_{side}{i}')
      leg = data.site_xpos[tip] - data.xanchor[joint]
      cosine = abs(leg @ data.xaxis[joint]) / np.linalg.norm(leg)
      assert math.degrees(math.acos(cosine)) == pytest.approx(15.0, abs=1e-6)
      assert np.sign(leg[1]) == outward and leg[2] < 0  # outward, downward
      assert np.linalg.norm(leg) == pytest.approx(compiled.spec.leg_length)


def test_masses_positive(compiled):
  model, spec = compiled.model, compiled.spec
  assert np.all(model.body_mass[1:] > 0)
  assert np.all(model.body_inertia[1:] > 0)
  total = spec.n_segments * (spec.torso_mass + 2 * spec.leg_mass)
  assert model.body_subtreemass[1] == pytest.approx(total)


def test_segments_are_welded_into_one_chain(compiled):
  """Every segment but the head hangs from the head with no joint, one
  segment_spacing behind the one before: one rigid chain."""
  model, spec = compiled.model, compiled.spec
  for i in range(spec.n_segments):
    seg = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f'seg{i}')
    assert model.body_jntnum[seg] == (1 if i == 0 else 0)
    if i:
      parent = _name(model, mujoco.mjtObj.mjOBJ_BODY,
                     model.body_parentid[seg])
      assert parent == 'seg0'
      np.testing.assert_allclose(model.body_pos[seg],
                                 [-i * spec.segment_spacing, 0, 0])
      np.testing.assert_array_equal(model.body_quat[seg], [1, 0, 0, 0])
  assert model.body_weldid[1:1 + 3 * spec.n_segments:3].tolist() == [
      1] * spec.n_segments  # seg{i} ids are 1, 4, 7, ...; all welded to seg0


def _collides(model, g1, g2):
  return bool(model.geom_contype[g1] & model.geom_conaffinity[g2]
              or model.geom_contype[g2] & model.geom_conaffinity[g1])


def test_floor_contact_only(compiled):
  model, floor = compiled.model, compiled.floor_geom
  creature = [g for g in range(model.ngeom) if g != floor]
  for a in creature:
    for b in creature:
      assert not _collides(model, a, b), (a, b)
  contact_geoms = set(compiled.leg_geoms.ravel()) | set(compiled.torso_geoms)
  for g in creature:
    assert _collides(model, g, floor) == (g in contact_geoms)


def test_model_pose_stands_on_its_feet(compiled):
  """In the MJCF pose (legs at 0) the feet just touch, the torsos do not."""
  data = _forward(compiled.model)
  touching = {int(g) for c in data.contact[:data.ncon] for g in c.geom
              if abs(c.dist) < 1e-9}
  assert touching - {compiled.floor_geom} == set(compiled.leg_geoms.ravel())


def test_proxies_change_contact_shapes_not_inertia():
  with_proxies = body_lib.compile_body(BodySpec(n_segments=3))
  full = body_lib.compile_body(BodySpec(n_segments=3, collision_proxies=False))
  np.testing.assert_allclose(with_proxies.model.body_mass,
                             full.model.body_mass)
  np.testing.assert_allclose(with_proxies.model.body_inertia,
                             full.model.body_inertia)
  full_types = full.model.geom_type[full.leg_geoms.ravel()]
  assert np.all(full_types == mujoco.mjtGeom.mjGEOM_CAPSULE)
  assert np.all(full.model.geom_type[full.torso_geoms]
                == mujoco.mjtGeom.mjGEOM_BOX)


def test_torso_proxy_shapes():
  ellipsoid = body_lib.compile_body(BodySpec(n_segments=2,
                                             torso_proxy='ellipsoid'))
  model = ellipsoid.model
  assert np.all(model.geom_type[ellipsoid.torso_geoms]
                == mujoco.mjtGeom.mjGEOM_ELLIPSOID)
  # Inscribed in the torso box: its semi-axes are the box's half sizes.
  torso_box = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, 'torso0')
  np.testing.assert_allclose(model.geom_size[ellipsoid.torso_geoms[0]],
                             model.geom_size[torso_box])
  capsule = body_lib.compile_body(BodySpec(n_segments=2))  # the default
  assert np.all(capsule.model.geom_type[capsule.torso_geoms]
                == mujoco.mjtGeom.mjGEOM_CAPSULE)
  spec = capsule.spec
  # Its length spans the torso's width, its radius is half the height.
  assert capsule.model.geom_size[capsule.torso_geoms[0]][:2] == pytest.approx(
      [spec.torso_height / 2, (spec.torso_width - spec.torso_height) / 2])


def test_physics_setting_reaches_the_model():
  spec = BodySpec(n_segments=2, substeps=5, solver_iterations=7,
                  linesearch_iterations=3)
  model = body_lib.compile_body(spec).model
  assert model.opt.timestep == pytest.approx(1 / 300)
  assert model.opt.iterations == 7 and model.opt.ls_iterations == 3
  assert model.opt.solver == mujoco.mjtSolver.mjSOL_NEWTON
  cg = body_lib.compile_body(BodySpec(n_segments=2, solver='CG')).model
  assert cg.opt.solver == mujoco.mjtSolver.mjSOL_CG


@pytest.mark.parametrize('field, value', [
    ('n_segments', 0),
    ('n_segments', 2.5),
    ('n_segments', True),
    ('torso_mass', -1.0),
    ('leg_length', float('nan')),
    ('leg_tilt_deg', 90.0),
    ('torque_limit', 0.0),
    ('hip_damping', -0.1),
    ('substeps', 0),
    ('solver_iterations', '4'),
    ('collision_proxies', 'yes'),
    ('torso_proxy', 'box'),
    ('solver', 'PGS'),
    ('torso_height', 0.5),  # taller than wide: the torso capsule cannot fit
])
def test_bad_spec_is_rejected_naming_field_and_value(field, value):
  with pytest.raises(ValueError, match=rf'BodySpec\.{field} .*{value!r}'):
    BodySpec(**{field: value})


def test_generator_rejects_non_spec():
  with pytest.raises(ValueError, match='BodySpec'):
    body_lib.centipede_mjcf({'n_segments': 8})


@pytest.mark.parametrize('name, spec', make_models.MODEL_FILES)
def test_committed_models_match_generator(name, spec):
  path = REPO_MODELS / name
  assert path.read_text() == body_lib.centipede_mjcf(spec), (
      f'{path} drifted from the generator: run python -m centipede.make_models')


def test_write_models(tmp_path):
  paths = make_models.write_models(tmp_path)
  assert [p.name for p in paths] == [n for n, _ in make_models.MODEL_FILES]
  for path, (_, spec) in zip(paths, make_models.MODEL_FILES, strict=True):
    model = mujoco.MjModel.from_xml_path(str(path))
    assert model.nu == 2 * spec.n_segments


def test_make_models_writes_into_a_given_directory(tmp_path, capsys):
  assert make_models.main([str(tmp_path / 'out')]) == 0
  assert sorted(path.name for path in (tmp_path / 'out').iterdir()) == sorted(
      name for name, _ in make_models.MODEL_FILES)
  assert capsys.readouterr().out.count('wrote ') == 2


def test_make_models_defaults_to_the_repository_models(tmp_path, capsys,
                                                       monkeypatch):
  assert make_models.repository_models(REPO_MODELS.parent) == REPO_MODELS
  monkeypatch.chdir(tmp_path)  # as from an installed package, elsewhere
  assert make_models.main([]) == 2
  assert capsys.readouterr().err == (
      'centipede.make_models: error: not run from the centipede repository: '
      'give the directory to write into\n')
  assert not list(tmp_path.iterdir())


@pytest.mark.parametrize('pyproject', [
    '[project]\nname = "centipede"\n',  # the unrelated project of that name
    '[project]\nname = "centipede-evo"\n[project',  # not TOML
    '[tool.ruff]\nline-length = 80\n',  # no project table
])
def test_only_this_project_is_taken_for_the_repository(tmp_path, pyproject):
  (tmp_path / 'pyproject.toml').write_text(pyproject)
  assert make_models.repository_models(tmp_path) is None
  (tmp_path / 'pyproject.toml').write_text(
      f'[project]\nname = "{make_models.DISTRIBUTION}"\n')
  assert make_models.repository_models(tmp_path) == tmp_path / 'models'


def test_spec_replace_keeps_validation():
  with pytest.raises(ValueError, match='n_segments'):
    dataclasses.replace(BodySpec(), n_segments=-3)


# ----------------------------------------------------------- compliant legs

COMPLIANT = BodySpec(n_segments=3, leg_spring_stiffness=400.0)


def test_compliant_legs_put_each_foot_on_a_spring_slide():
  compiled = body_lib.compile_body(COMPLIANT)
  model = compiled.model
  for i in range(3):
    for side in 'LR':
      joint = model.joint(f'spring_{side}{i}')
      assert joint.type == mujoco.mjtJoint.mjJNT_SLIDE
      assert joint.stiffness == 400.0
      np.testing.assert_allclose(joint.range, [0, COMPLIANT.leg_spring_travel])
      assert model.body(f'foot_{side}{i}').mass == COMPLIANT.foot_mass
  assert model.nv == 6 + 2 * 3 + 2 * 3
  rigid = body_lib.compile_body(dataclasses.replace(COMPLIANT,
                                                    leg_spring_stiffness=0.0))
  assert compiled.mass == pytest.approx(rigid.mass + 6 * COMPLIANT.foot_mass)


def test_the_compliant_creature_stands_on_compressed_springs():
  compiled = body_lib.compile_body(COMPLIANT)
  start = trial.settled_start(compiled, TaskSpec(settle_time=1.0))
  springs = np.array([start.qpos[compiled.model.joint(f'spring_{s}{i}').qposadr]
                      for i in range(3) for s in 'LR']).ravel()
  legs, torsos = trial.c_floor_contacts(compiled, start)
  assert legs.all() and not torsos.any()
  weight_per_foot = compiled.weight / 6
  np.testing.assert_allclose(springs, weight_per_foot / 400.0, rtol=0.3)


def test_a_spring_too_stiff_for_the_step_is_refused():
  with pytest.raises(ValueError, match='leg_spring_stiffness must be small '
                                       'enough for the explicit spring'):
    BodySpec(leg_spring_stiffness=2000.0)
  with pytest.raises(ValueError, match='collision proxies'):
    BodySpec(leg_spring_stiffness=100.0, collision_proxies=False)
  # The stability check needs a valid step: a bad one is named first.
  with pytest.raises(ValueError, match=r'^BodySpec\.control_dt must be'):
    BodySpec(control_dt=float('nan'))


# ----------------------------------------------------------- passive trunk


def test_a_passive_trunk_chains_the_segments_on_pitch_and_yaw_hinges():
  spec = BodySpec(n_segments=3, trunk='passive', trunk_stiffness=0.7)
  compiled = body_lib.compile_body(spec)
  model = compiled.model
  for i in (1, 2):
    assert model.body(f'seg{i}').parentid == model.body(f'seg{i - 1}').id
    for name, axis in ((f'pitch{i}', [0, 1, 0]), (f'yaw{i}', [0, 0, 1])):
      joint = model.joint(name)
      assert joint.bodyid == model.body(f'seg{i}').id
      np.testing.assert_array_equal(joint.axis, axis)
      assert joint.stiffness == 0.7
  assert model.nv == 6 + 2 * 3 + 2 * 2
  rigid = body_lib.compile_body(BodySpec(n_segments=3))
  assert compiled.mass == pytest.approx(rigid.mass)
  start = trial.settled_start(compiled, TaskSpec(settle_time=1.0))
  legs, torsos = trial.c_floor_contacts(compiled, start)
  assert legs.all() and not torsos.any()
  # The hips are still found by name: their qpos follow the trunk hinges.
  assert compiled.hip_qpos.shape == (3, 2)
  assert len(set(compiled.hip_qpos.ravel().tolist())) == 6
