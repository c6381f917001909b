"""The engines' table and the leg kinds' table: every caller's one source
of what an engine or a leg is."""

import dataclasses
import importlib

import mujoco
import numpy as np
import pytest

from centipede import body as body_lib
from centipede import config
from centipede import engines
from centipede import evolution
from centipede import legs
from centipede.config import BodySpec, ControllerSpec, RunConfig, TaskSpec


def test_every_engine_a_body_may_name_has_an_entry_and_a_module():
  assert config.ENGINES == engines.NAMES == ('mjx', 'warp', 'c', 'reference')
  for engine in engines.ENGINES.values():
    module = importlib.import_module(f'centipede.{engine.module}')
    assert callable(module.make_trial) and callable(module.replay)
  assert engines.IN_JAX == ('mjx', 'warp', 'c')
  assert [name for name, engine in engines.ENGINES.items()
          if engine.on_host] == ['c', 'reference']
  assert {engines.label(BodySpec(engine=name)) for name in ('c', 'reference')
          } == {'C MuJoCo'}
  assert engines.label(BodySpec()) == 'MJX'
  with pytest.raises(ValueError, match=r"one of .*'mjx'.*, got 'bullet'"):
    engines.get('bullet')
  with pytest.raises(ValueError, match="engine must be one of"):
    BodySpec(engine='bullet')


def test_an_engine_outside_jax_refuses_to_build_a_jax_trial():
  with pytest.raises(ValueError, match=r"'reference' runs outside JAX: .*"
                                       r"\('mjx', 'warp', 'c'\)"):
    engines.get('reference').make_trial(BodySpec(engine='reference'),
                                        TaskSpec(), ControllerSpec())


def test_the_engines_replay_one_genome_alike():
  """The engine c's replay (a population of one) and the reference's (one
  MjData) are C MuJoCo's same trial."""
  run = RunConfig(body=BodySpec(n_segments=2, engine='c'),
                  task=TaskSpec(n_steps=20))
  genome = np.linspace(-1, 1, evolution.n_genes(run), dtype=np.float32)
  c_fitness, c_trial = engines.get('c').replay(genome, run)
  reference = run.replace('body.engine', 'reference')
  r_fitness, r_trial = engines.get('reference').replay(genome, reference)
  assert c_fitness == r_fitness
  np.testing.assert_array_equal(c_trial.qpos, r_trial.qpos)


@pytest.mark.parametrize('kind', legs.NAMES)
def test_a_leg_kind_is_its_joints_and_motors_in_the_model(kind):
  spec = BodySpec(n_segments=2, legs=kind, torque_limit=0.2,
                  lift_torque_limit=0.3)
  entry = legs.KINDS[kind]
  assert spec.leg_hinges == entry.hinges == len(entry.motors)
  model = body_lib.compile_body(spec).model
  for i in range(2):
    for side in 'LR':
      for joint in entry.joints:
        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT,
                          f'{joint}_{side}{i}')
      for motor, joint, limit in entry.motors:
        actuator = model.actuator(f'{motor}_{side}{i}')
        assert model.joint(actuator.trnid[0]).name == f'{joint}_{side}{i}'
        np.testing.assert_allclose(actuator.ctrlrange,
                                   [-getattr(spec, limit), getattr(spec, limit)])
  driven = {model.joint(j).name.split('_')[0] for j in range(model.njnt)
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE}
  assert driven == set(entry.joints)


@pytest.mark.parametrize('field, value', [('sides', 'antiphase'),
                                          ('law', 'tracking')])
def test_only_a_leg_that_turns_round_takes_the_options_that_read_its_phase(
    field, value):
  ctrl = dataclasses.replace(ControllerSpec(oscillator='clock'),
                             **{field: value})
  for name, kind in legs.KINDS.items():
    body = BodySpec(n_segments=2, legs=name)
    if kind.turns_round:
      RunConfig(body=body, controller=ctrl)
    else:
      with pytest.raises(ValueError, match=f'{field} must be'):
        RunConfig(body=body, controller=ctrl)
  assert field in dict(legs.PHASE_READERS)
