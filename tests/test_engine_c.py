"""The engine 'c' (centipede.engine_c): a population's trials in C MuJoCo's
threaded batch, held bit for bit to the engine 'reference' (one MjData per
trial, mj_step), and wrapped for JAX (jit, vmap, shapes, refusals). Its
physics does not depend on the kernels NumPy and XLA choose per CPU. (A
killed run of it resumes bit-identical: test_reliability.py.)"""

import dataclasses
import os
import subprocess
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from centipede import controller
from centipede import evolution
from centipede import fitness as fitness_lib
from centipede import engine_c
from centipede import parallel
from centipede import replay
from centipede import train
from centipede.config import BodySpec, ControllerSpec, RunConfig, TaskSpec
from experiments.benchmark import NativePopulation

pytestmark = pytest.mark.usefixtures('keep_xla_flags')

BODY = BodySpec(n_segments=3, engine='c')
TASK = TaskSpec(n_steps=40)
# The foot-contact input makes each step's commands depend on the contacts
# the engine reads.
CONTACT_SPEC = ControllerSpec(oscillator='coupled', foot_contact=True)
# Each body option changes which geoms meet the floor, or the tree.
BODIES = {
    'default': BODY,
    'no proxies': dataclasses.replace(BODY, collision_proxies=False),
    'compliant, passive trunk': dataclasses.replace(
        BODY, leg_spring_stiffness=200.0, trunk='passive'),
    'stepping legs': dataclasses.replace(BODY, legs='stepping'),
}


def random_genomes(spec: ControllerSpec, n: int, seed: int = 0,
                   scale: float = 2.0, hinges: int = 1) -> np.ndarray:
  rng = np.random.default_rng(seed)
  return (scale * rng.normal(size=(n, controller.genome_size(spec, hinges)))
          ).astype(np.float32)


def assert_same_trajectory(a, b):
  for name, x, y in zip(a._fields, a, b, strict=True):
    assert x.dtype == y.dtype and x.shape == y.shape, name
    np.testing.assert_array_equal(x, y, err_msg=name)


@pytest.mark.parametrize('body', BODIES.values(), ids=BODIES.keys())
def test_c_trials_are_the_reference_engines_bit_for_bit(body):
  genomes = random_genomes(CONTACT_SPEC, 5, hinges=body.leg_hinges)
  _, expected = NativePopulation(body, TASK, CONTACT_SPEC).run(genomes)
  for threads in (1, 2):
    got = engine_c.Trials(body, TASK, CONTACT_SPEC, threads).run(genomes)
    assert_same_trajectory(got, expected)
  assert got.leg_contact.any() and not got.leg_contact.all()
  assert np.ptp(got.head_position[..., 0]) > 1e-3  # it moved


def test_per_leg_oscillators_run_in_c_as_in_the_reference():
  """The per-leg oscillators on stepping legs: the engine c's trials are
  the reference's, bit for bit, and the legs' own contacts drive them."""
  spec = ControllerSpec(oscillator='per_leg', foot_contact=True)
  body = BODIES['stepping legs']
  genomes = random_genomes(spec, 4, seed=5, hinges=2)
  _, expected = NativePopulation(body, TASK, spec).run(genomes)
  got = engine_c.Trials(body, TASK, spec, threads=2).run(genomes)
  assert_same_trajectory(got, expected)
  assert got.leg_contact.any() and not got.leg_contact.all()


def test_rough_terrain_trials_are_the_reference_engines():
  task = dataclasses.replace(TASK, terrain_amplitude=0.02)
  genomes = random_genomes(CONTACT_SPEC, 3, seed=1)
  _, expected = NativePopulation(BODY, task, CONTACT_SPEC).run(genomes)
  got = engine_c.Trials(BODY, task, CONTACT_SPEC, 2).run(genomes)
  assert_same_trajectory(got, expected)


def test_diverged_trials_hold_the_start_as_in_the_reference():
  # A speed bound that fast legs pass: some trials diverge mid-trial.
  task = dataclasses.replace(TASK, max_speed=12.0)
  genomes = random_genomes(ControllerSpec(), 6, seed=2, scale=4.0)
  _, expected = NativePopulation(BODY, task).run(genomes)
  got = engine_c.Trials(BODY, task, threads=2).run(genomes)
  assert_same_trajectory(got, expected)
  final = got.unstable[:, -1]
  assert final.any() and not final.all()
  assert not got.unstable[:, 0].all()


def test_a_world_that_mujoco_resets_steps_as_mj_step_steps_it():
  """Torques far past any body's make MuJoCo warn of a bad acceleration
  and reset those worlds (no speed bound stops them first); a rollout
  would stop them instead, so the engine steps them again with mj_step:
  the trials stay the reference's."""
  body = dataclasses.replace(BODY, torque_limit=1e9)
  task = dataclasses.replace(TASK, max_speed=1e300)
  genomes = random_genomes(ControllerSpec(), 3)
  _, expected = NativePopulation(body, task).run(genomes)
  trials = engine_c.Trials(body, task, threads=2)
  got = trials.run(genomes)
  assert_same_trajectory(got, expected)
  warned = [engine.batch.warning[..., 1].sum()
            for engine in trials._engines.values()]
  assert all(count > 0 for count in warned)


def test_the_slices_python_takes_turns(monkeypatch):
  """On two threads, one slice's controller runs while the other's physics
  steps, never while the other's controller runs: the controller here lets
  go of the GIL (a sleep, as NumPy may), and still no two run at once. The
  trials are the same as without the turns."""
  genomes = random_genomes(ControllerSpec(), 4, seed=6)
  expected = engine_c.Trials(BODY, TASK, threads=1).run(genomes)
  running, most = [0], [0]
  step = controller.step

  def slow_step(*args):
    running[0] += 1
    most[0] = max(most[0], running[0])
    time.sleep(1e-4)
    running[0] -= 1
    return step(*args)

  monkeypatch.setattr(controller, 'step', slow_step)
  got = engine_c.Trials(BODY, TASK, threads=2).run(genomes)
  assert most[0] == 1
  assert_same_trajectory(got, expected)


def test_a_population_of_one_replays_like_the_reference():
  genome = random_genomes(CONTACT_SPEC, 1, seed=3)[0]
  config = RunConfig(body=BODY, task=TASK, controller=CONTACT_SPEC)
  fitness, trajectory = replay.replay_trial(genome, config)
  expected_fitness, expected = replay.replay_trial(
      genome, config.replace('body.engine', 'reference'))
  assert fitness == expected_fitness
  assert_same_trajectory(trajectory, expected)


@pytest.fixture(scope='module')
def c_fitness():
  return fitness_lib.make_fitness(BODY, TASK, CONTACT_SPEC, threads=2)


def test_the_jax_fitness_is_the_c_trials_in_float32(c_fitness):
  genomes = random_genomes(CONTACT_SPEC, 4, seed=4)
  got = jax.jit(c_fitness)(genomes)
  expected, _ = NativePopulation(BODY, TASK, CONTACT_SPEC).run(genomes)
  assert got.dtype == jnp.float32 and got.shape == (4,)
  np.testing.assert_array_equal(got, expected.astype(np.float32))


def test_a_nan_genome_scores_worst_and_leaves_the_others_alone(c_fitness):
  """C MuJoCo would zero a NaN command and step on; the trial's divergence
  rule catches the command, as MJX's NaN physics is caught."""
  genomes = random_genomes(CONTACT_SPEC, 3, seed=6)
  alone = np.asarray(c_fitness(genomes))
  genomes[1] = np.nan
  got = np.asarray(c_fitness(genomes))
  assert got[1] == np.inf
  np.testing.assert_array_equal(got[[0, 2]], alone[[0, 2]])


def test_under_vmap_each_population_scores_as_on_its_own(c_fitness):
  populations = random_genomes(CONTACT_SPEC, 6, seed=5).reshape(2, 3, -1)
  got = jax.jit(jax.vmap(c_fitness))(populations)
  assert got.shape == (2, 3)
  for batch, population in zip(got, populations, strict=True):
    np.testing.assert_array_equal(batch, c_fitness(population))


@pytest.mark.slow
def test_the_c_trial_has_mjx_shapes_and_dtypes():
  genomes = random_genomes(ControllerSpec(), 2)
  mjx_body = dataclasses.replace(BODY, engine='mjx')
  expected = jax.eval_shape(fitness_lib.make_trial(mjx_body, TASK), genomes)
  got = jax.eval_shape(fitness_lib.make_trial(BODY, TASK), genomes)
  assert got == expected


def test_gradients_are_refused_in_one_line(c_fitness):
  genomes = random_genomes(CONTACT_SPEC, 2)
  with pytest.raises(ValueError, match="engine 'c' runs outside JAX and has "
                                       'no derivatives'):
    jax.grad(lambda g: c_fitness(g).sum())(genomes)


def test_another_backend_is_refused_in_one_line(monkeypatch):
  monkeypatch.setattr(jax, 'default_backend', lambda: 'gpu')
  with pytest.raises(ValueError, match="runs C MuJoCo on the CPU, but JAX's "
                                       "backend is 'gpu'"):
    fitness_lib.make_fitness(BODY, TASK)


def test_bad_genomes_and_threads_are_named(c_fitness):
  with pytest.raises(ValueError, match=r'genomes must have shape'):
    c_fitness(jnp.zeros((2, 3)))
  with pytest.raises(ValueError, match='threads must be an integer >= 1, '
                                       'got 0'):
    engine_c.Trials(BODY, TASK, threads=0)


def test_a_controller_the_legs_cannot_run_is_named_before_any_trial():
  """Without a RunConfig to check them, the library's trial builders refuse
  a phase-reading controller on stepping legs in one line (not a broadcast
  error from inside the first control step)."""
  spec = ControllerSpec(oscillator='clock', phase_input='relative')
  stepping = BODIES['stepping legs']
  message = "ControllerSpec.phase_input must be 'absolute' with stepping legs"
  with pytest.raises(ValueError, match=message):
    engine_c.Trials(stepping, TASK, spec)
  with pytest.raises(ValueError, match=message):
    fitness_lib.make_trial(dataclasses.replace(stepping, engine='mjx'), TASK,
                           spec)


def test_a_generation_over_several_devices_is_refused():
  config = RunConfig(body=BODY, task=TASK)
  mesh = parallel.population_mesh(1)
  evolution.compile_generation(config, mesh)  # one device: fine
  fake_mesh = dataclasses.make_dataclass('Mesh', [('size', int)])(2)
  with pytest.raises(ValueError, match='its mesh must be one device, not 2'):
    evolution.compile_generation(config, fake_mesh)


def test_train_refuses_devices_for_the_c_engine(tmp_path, capsys):
  out = tmp_path / 'run'
  status = train.main(['--set', 'body.engine=c', '--devices', '2', '--out',
                       str(out)])
  assert status == 2
  assert ('--devices 2: the engine c runs the whole population on one '
          'device') in capsys.readouterr().err
  assert not out.exists()


# Kernels that NumPy and XLA choose per CPU kind, set to an older x86-64's.
# (glibc's libm, which MuJoCo calls, also has variants per CPU: with
# GLIBC_TUNABLES=glibc.cpu.hwcaps=-FMA the physics differs in the last bit
# after a few dozen steps, docs/performance.md.)
OLDER_KERNELS = {
    'NPY_DISABLE_CPU_FEATURES': 'X86_V3',
    'XLA_FLAGS': '--xla_cpu_max_isa=SSE4_2',
}
# The engine's physics alone, under given torques: one batch of trials
# advanced control step by control step, its readings saved.
PHYSICS_SCRIPT = """
import sys, numpy as np
from centipede import engine_c, trial
from centipede.config import BodySpec, TaskSpec
setup = trial.build_setup(BodySpec(n_segments=3), TaskSpec())
ctrl = np.load(sys.argv[1])
engine = engine_c.BatchEngine(setup, ctrl.shape[1], threads=2)
state, readings = engine.start(), []
for step_ctrl in ctrl:
  state, _ = engine.advance(state, step_ctrl, 3,
                            lambda qvel: np.zeros(qvel.shape[:-1]), 0.0)
  readings.append(engine.read(state))
np.savez(sys.argv[2], **{name: np.stack(field) for name, field
                        in zip(readings[0]._fields, zip(*readings))})
"""


@pytest.mark.slow
def test_c_physics_does_not_depend_on_numpy_or_xla_kernels(tmp_path):
  """The engine's physics is MuJoCo's compiled library alone: under the same
  torques it gives the same bits with an older CPU's NumPy and XLA
  kernels. (Its trials do not: the controller's float32 sin, cos, tanh and
  exp are NumPy kernels chosen per CPU kind; docs/performance.md.)"""
  rng = np.random.default_rng(6)
  ctrl = rng.uniform(-0.3, 0.3, (60, 4, 6))  # 1 s, 4 trials, 6 hips
  np.save(tmp_path / 'ctrl.npy', ctrl)
  outputs = {}
  for name, extra in (('here', {}), ('older', OLDER_KERNELS)):
    outputs[name] = tmp_path / f'{name}.npz'
    done = subprocess.run(
        [sys.executable, '-c', PHYSICS_SCRIPT, str(tmp_path / 'ctrl.npy'),
         str(outputs[name])], capture_output=True, text=True, timeout=300,
        env={**os.environ, **extra})
    assert done.returncode == 0, done.stderr
  with np.load(outputs['here']) as here, np.load(outputs['older']) as older:
    assert here['qpos'].std(axis=0).max() > 1e-3  # the torques moved it
    for name in here.files:
      np.testing.assert_array_equal(here[name], older[name], err_msg=name)
