"""The MJX engines: XLA options per body (``trial.compiler_options``, which
every engine's compiled generation uses), the start as MJX reads it."""

import numpy as np

from centipede import engine_mjx
from centipede import trial
from centipede.config import BodySpec, TaskSpec
from conftest import SMALL_BODY


def test_only_a_passive_trunk_compiles_without_the_algebraic_simplifier():
  assert trial.compiler_options(BodySpec()) is None
  assert trial.compiler_options(BodySpec(leg_spring_stiffness=400.0)) is None
  options = trial.compiler_options(BodySpec(trunk='passive'))
  assert 'algsimp' in options['xla_disable_hlo_passes'].split(',')


def test_the_start_contacts_are_what_mjx_and_c_say():
  setup = trial.build_setup(SMALL_BODY, TaskSpec(n_steps=10))
  engine = engine_mjx.MjxEngine(setup)
  reading = engine.read(engine.start())
  mjx_legs, _ = trial.floor_contacts(setup.compiled, reading.touching)
  np.testing.assert_array_equal(setup.start_leg_contact, np.asarray(mjx_legs))
  assert setup.start_leg_contact.all()  # the settled creature stands
