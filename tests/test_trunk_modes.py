"""The passive trunk's natural modes (experiments/emergence/trunk_modes.py)
and the trunk study's variants built on them."""

import dataclasses
import json
import math
import pathlib

import pytest

from centipede.config import BodySpec
from experiments.emergence import study, trunk_modes

TRUNK = BodySpec(n_segments=3, legs='stepping', trunk='passive')


def test_the_modes_grow_as_the_square_root_of_the_stiffness():
  soft = trunk_modes.trunk_modes(TRUNK)
  stiff = trunk_modes.trunk_modes(dataclasses.replace(
      TRUNK, trunk_stiffness=4 * TRUNK.trunk_stiffness))
  # Two hinges a joint, two joints: two yaw and two pitch modes.
  assert sorted(mode.plane for mode in soft) == ['pitch'] * 2 + ['yaw'] * 2
  for a, b in zip(soft, stiff, strict=True):
    assert b.frequency_hz == pytest.approx(2 * a.frequency_hz)
    assert a.plane == b.plane


def test_the_stiffness_puts_the_slowest_yaw_mode_where_asked():
  stiffness = trunk_modes.stiffness_for(TRUNK, 1.5)
  modes = trunk_modes.trunk_modes(dataclasses.replace(
      TRUNK, trunk_stiffness=stiffness))
  assert trunk_modes.slowest(modes) == pytest.approx(1.5)
  with pytest.raises(ValueError, match=r"trunk must be 'passive'.*'rigid'"):
    trunk_modes.trunk_modes(BodySpec(n_segments=3))
  with pytest.raises(ValueError, match='target_hz must be > 0, got 0'):
    trunk_modes.stiffness_for(TRUNK, 0)


def test_the_trunk_studys_variants_have_the_stiffness_of_their_frequency():
  body = dataclasses.replace(
      study.EMERGENCE.config(trunk_modes.BASE_VARIANT, 0).body,
      trunk='passive')
  variants = pathlib.Path(study.__file__).parent / 'variants'
  for label, target in zip(study.TRUNKS[1:], trunk_modes.TARGETS_HZ,
                           strict=True):
    for local in ('', '_local'):
      name = f'{trunk_modes.BASE_VARIANT}{label}{local}'
      config = study.EMERGENCE.config(name, 0)
      assert config.body.trunk == 'passive'
      assert config.controller.neighbours is (local == '')
      assert math.isclose(config.body.trunk_stiffness,
                          trunk_modes.stiffness_for(body, target),
                          rel_tol=1e-3)
      assert (variants / f'{name}.json').exists()
  local = study.EMERGENCE.config(f'{trunk_modes.BASE_VARIANT}_local', 0)
  assert (local.body.trunk, local.controller.neighbours) == ('rigid', False)
  assert json.loads((variants / f'{trunk_modes.BASE_VARIANT}.json')
                    .read_text())['body'].get('trunk', 'rigid') == 'rigid'


def test_the_trunk_studys_table_names_each_runs_trunk_and_what_it_sees(
    tmp_path):
  from centipede import rundir
  emergence = dataclasses.replace(study.EMERGENCE, folder=tmp_path,
                                  variants_from=study.EMERGENCE.variants)
  name = f'{study.TRUNK_BASE}_trunk1p5hz_local'
  directory = emergence.run_dir(name, 0)
  directory.mkdir(parents=True)
  rundir.write_config(directory, emergence.config(name, 0))
  row = {'variant': name, 'seed': 0, 'moved_m': 1.5, 'duty_factor': 0.45,
         'wave_L': 'none', 'wave_R': 'none', 'wave_consistency_L': 0.9,
         'wave_consistency_R': 0.9, 'antiphase_fraction': 1.0,
         'torso_contact_fraction': 0.0, 'dragging': False,
         'wave_L_N50': 'none', 'wave_R_N50': 'none',
         'gait_class_robust': 'none', 'gait_class_agree': '7/7',
         'neighbours_L_robust': 'alternation', 'neighbours_L_agree': '6/7',
         'neighbours_R_robust': 'unsettled', 'neighbours_R_agree': '3/7'}
  other = {**row, 'variant': 'crank_network'}
  lines = study.trunk_lines(emergence, [row, other])
  body = [line for line in lines if line.startswith(f'| {name} ')]
  assert body == [f'| {name} | 0 | 1.5 Hz (2.556 N·m/rad) | its own segment '
                  '| 1.5 | 0.45 | none 7/7 | alternation 6/7 | unsettled 3/7 '
                  '| 5 of 8 |']
  assert not any('crank_network' in line for line in lines)
  assert 'No run has finished yet.' in study.trunk_lines(emergence, [])[2]
