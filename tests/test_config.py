"""RunConfig as data: paths, typed assignments, partial JSON, the one
"same run" rule, and the docs naming every field."""

import dataclasses
import json
import pathlib

import numpy as np
import pytest

from centipede.config import (SECTIONS, BodySpec, GASpec, RunConfig,
                              body_options)
from centipede.config_text import ADDED_LATER

DOCS = pathlib.Path(__file__).parents[1] / 'docs'


def test_every_field_has_a_path():
  paths = RunConfig.field_paths()
  assert paths[0] == 'body.n_segments' and paths[-1] == 'seed'
  expected = sum(len(dataclasses.fields(cls)) for cls in SECTIONS.values())
  assert len(paths) == len(set(paths)) == expected + 1
  config = RunConfig()
  assert config.get('ga.population_size') == 20
  assert config.replace('task.n_steps', 30).task.n_steps == 30


@pytest.mark.parametrize('assignment, path, value', [
    ('body.n_segments=3', 'body.n_segments', 3),
    ('body.friction=0.5', 'body.friction', 0.5),
    ('body.torso_length=1', 'body.torso_length', 1.0),
    ('body.control_dt=1/120', 'body.control_dt', 1 / 120),
    ('body.collision_proxies=False', 'body.collision_proxies', False),
    ('body.torso_proxy=ellipsoid', 'body.torso_proxy', 'ellipsoid'),
    (' seed = 7 ', 'seed', 7),
])
def test_assignments_are_typed_by_the_field(assignment, path, value):
  config = RunConfig().with_assignment(assignment)
  assert config.get(path) == value
  assert type(config.get(path)) is type(value)


@pytest.mark.parametrize('assignment, message', [
    ('body.wings=3', "body.wings=3: unknown setting 'body.wings': body has"),
    ('bodies.n_segments=3', "unknown setting 'bodies.n_segments': a path is "
                            'seed or section.field'),
    ('body.n_segments', 'body.n_segments: expected section.field=value'),
    ('body.n_segments=3.5', "expected an integer, got '3.5'"),
    ('body.friction=much', "expected a number, got 'much'"),
    ('body.collision_proxies=yes', "expected true or false, got 'yes'"),
    ('body.n_segments=0', 'BodySpec.n_segments must be an integer >= 1, got 0'),
    ('body.torso_proxy=cube', "BodySpec.torso_proxy must be one of"),
])
def test_bad_assignments_name_the_key_or_value(assignment, message):
  with pytest.raises(ValueError) as error:
    RunConfig().with_assignment(assignment)
  assert message in str(error.value)
  assert '\n' not in str(error.value)


def test_a_partial_dict_takes_the_rest_from_its_base():
  base = RunConfig(seed=3)
  config = RunConfig.from_dict({'body': {'n_segments': 2, 'friction': 1},
                                'ga': {}}, base=base)
  assert config == dataclasses.replace(
      base, body=BodySpec(n_segments=2, friction=1.0))
  assert isinstance(config.body.friction, float)  # 1 in JSON is 1.0 here


@pytest.mark.parametrize('data, message', [
    ({'bodies': {}}, 'run config: unknown section bodies'),
    ({'body': {'wings': 4}}, "run config section 'body': unknown field wings"),
    ({'body': []}, "run config section 'body' must be a JSON object"),
    ({'body': {'n_segments': 'three'}},
     "BodySpec.n_segments must be an integer >= 1, got 'three'"),
    ({'ga': {'mutation_rate': 2}},
     'GASpec.mutation_rate must be a probability in [0, 1], got 2'),
    ([1, 2], 'a run config must be a JSON object'),
])
def test_bad_dicts_are_refused_by_name(data, message):
  with pytest.raises(ValueError) as error:
    RunConfig.from_dict(data, base=RunConfig())
  assert message in str(error.value)


def test_a_stored_config_must_be_whole():
  data = RunConfig().to_dict()
  del data['task']['settle_time']
  with pytest.raises(ValueError, match="section 'task': missing field "
                                       'settle_time'):
    RunConfig.from_dict(data)
  assert RunConfig.from_dict(json.loads(json.dumps(
      RunConfig().to_dict()))) == RunConfig()


def test_one_rule_says_what_continues_a_run():
  run = RunConfig()
  longer = run.replace('ga.n_generations', 400)
  assert run.same_run_differences(longer) == []
  assert run.differences(longer) == ['ga.n_generations 300 vs 400']
  other = dataclasses.replace(longer, ga=GASpec(mutation_sigma=0.2), seed=1)
  assert run.same_run_differences(other) == ['ga.mutation_sigma 0.1 vs 0.2',
                                             'seed 0 vs 1']


def test_the_spec_in_docs_names_every_field():
  spec = (DOCS / 'spec.md').read_text()
  missing = [path for path in RunConfig.field_paths()
             if f'`{path}`' not in spec]
  assert not missing, f'docs/spec.md does not name {missing}'


def test_a_stored_config_without_a_field_added_later_takes_its_listed_value():
  stored = RunConfig().to_dict()
  for path in ADDED_LATER:
    section, _, field = path.partition('.')
    del stored[section][field]
  loaded = RunConfig.from_dict(stored)
  for path, value in ADDED_LATER.items():
    assert loaded.get(path) == value
  assert loaded == RunConfig()
  del stored['ga']['n_random']  # not added later: still refused
  with pytest.raises(ValueError, match="section 'ga': missing field n_random"):
    RunConfig.from_dict(stored)


def test_an_optional_field_takes_null_or_a_number_from_set():
  shares = RunConfig().with_assignment('ga.parent_fraction=0.25')
  assert shares.ga.parent_fraction == 0.25 and shares.ga.n_parents == 5
  assert shares.with_assignment('ga.parent_fraction=null').ga.parent_fraction \
      is None
  whole_pool = RunConfig.from_dict({'ga': {'parent_fraction': 1}},
                                   base=RunConfig()).ga
  assert isinstance(whole_pool.parent_fraction, float)
  assert whole_pool.n_parents == 20
  with pytest.raises(ValueError, match=r"ga\.parent_fraction=lots: expected "
                                       r"a number, got 'lots'"):
    RunConfig().with_assignment('ga.parent_fraction=lots')


EXPERIMENTS = pathlib.Path(__file__).parents[1] / 'experiments'


def test_every_committed_run_config_still_loads():
  # The committed runs (the paper's baseline, the walking study) must stay
  # readable by evaluate, view and --resume as fields are added.
  stored = [json.loads(path.read_text())
            for path in sorted(EXPERIMENTS.rglob('config.json'))]
  for path in sorted(EXPERIMENTS.rglob('checkpoint.npz')):
    with np.load(path) as saved:
      if 'config' in saved.files:  # a training run's
        stored.append(json.loads(str(saved['config'])))
      else:  # a gait map's (centipede.gait_map)
        stored.append(json.loads(str(saved['meta']))['config'])
  assert len(stored) >= 4
  for data in stored:
    assert RunConfig.from_dict(data).body.n_segments >= 1


def test_body_options_parse_each_field_by_its_type_and_name_a_bad_one():
  assert body_options(['torque_limit=0.1', 'lift_stiffness=0',
                       'legs=stepping']) == {
      'torque_limit': 0.1, 'lift_stiffness': 0.0, 'legs': 'stepping'}
  assert body_options([]) == {}
  with pytest.raises(ValueError, match='torque_limt'):
    body_options(['torque_limt=0.1'])
  with pytest.raises(ValueError, match='torque_limit'):
    body_options(['torque_limit=-1'])
  stepping = BodySpec(legs='stepping')
  assert body_options(['legs=crank', 'torso_mass=0.2'], stepping) == {
      'legs': 'crank'}
