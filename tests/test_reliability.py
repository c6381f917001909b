"""Faults and bad input lose nothing: kills, Ctrl-C, damaged or foreign
checkpoints, occupied or unwritable directories, unstable physics.

A stopped run resumes bit for bit: in process through ``evolution.run``'s
stop, for the paper's GA and an evosax algorithm (engine c); and for real,
one ``kill -9`` of the command per kind of engine: the host engine c here
(``c_runs``: straight, killed and Ctrl-C'd at once, an evosax algorithm,
the resume on another thread count), MJX in test_distributed.py (the
writer of a two-process run killed, the pair resumed, against one
straight run). The refusals read a run directory built without training
(``run_files.build_run``).
"""

import dataclasses
import json
import os
import pathlib
import signal
import subprocess

import jax
import mujoco
import numpy as np
import pytest

import centipede
from centipede import cli
from centipede import evolution
from centipede import ga
from centipede import parallel
from centipede import provenance
from centipede import rundir
from centipede import tensorboard
from centipede import train
from centipede.config import (BodySpec, ControllerSpec, GASpec, RunConfig,
                              TaskSpec)
from centipede.controller import genome_size
from centipede.fitness import make_fitness
from run_files import (GENERATIONS, TINY, TINY_CONFIG, assert_resumed_bit_identical,
                       assert_same_checkpoint, build_run, command,
                       holds_strategy, signal_at_generation,
                       tensorboard_scalars, without_wall_time)

# Some tests call train.main() in this process (conftest.py).
pytestmark = pytest.mark.usefixtures('keep_xla_flags')



# ------------------------------------------------- resumes, in process


@pytest.mark.slow
@pytest.mark.parametrize('strategy', ['paper', 'SNES'])
def test_a_stopped_run_resumes_bit_identical(tmp_path, strategy):
  """evolution.run stopped after a few generations and resumed from its
  files ends as the run that never stopped, to the bit: the paper's GA and
  an evosax algorithm (its state in the checkpoint), in the engine c."""
  config = TINY_CONFIG.replace('body.engine', 'c').replace(
      'ga.strategy', strategy).replace('ga.n_generations', 8)
  mesh = parallel.population_mesh(1)
  straight, stopped = tmp_path / 'straight', tmp_path / 'stopped'
  assert evolution.run(config, rundir.create(straight, config), mesh,
                       threads=1) is not None
  seen = []
  assert evolution.run(
      config, rundir.create(stopped, config), mesh,
      on_generation=lambda state, metrics, seconds: seen.append(
          int(state.generation)),
      stop=lambda: seen[-1] >= 3, threads=1) is None
  assert rundir.checkpoint_generation(stopped) == 3
  assert not (stopped / rundir.SUMMARY).exists()
  summary = evolution.run(config, rundir.resume(stopped, config), mesh,
                          threads=2)  # the engine c's trials at any count
  assert summary['generations'] == 8
  assert_same_checkpoint(straight, stopped)
  np.testing.assert_array_equal(np.load(straight / rundir.BEST_GENOME),
                                np.load(stopped / rundir.BEST_GENOME))
  assert without_wall_time(rundir.read_log(straight)) == without_wall_time(
      rundir.read_log(stopped))
  assert holds_strategy(stopped) == (strategy != 'paper')


# ----------------------------------------- kill -9 of the real command


def start_runs(base: pathlib.Path, flags: list[str], interrupt: bool):
  """Starts the command at once to GENERATIONS in 'straight', 'killed'
  (SIGKILL once it has saved 3 generations) and, if ``interrupt``,
  'interrupted' (SIGINT then), each with ``flags``, all under one cache
  home of their own (at once: tracing MJX, which no cache keeps, takes
  as long as compiling it); waits for all. Returns (env, run directories,
  the generation the killed run had saved, the interrupted process's
  (status, out, err))."""
  dirs = {name: base / name for name in ('straight', 'killed', 'interrupted')}
  # The commands' own compile cache, in its default place under this home.
  env = {name: value for name, value in os.environ.items()
         if name != cli.CACHE_ENV}
  env['XDG_CACHE_HOME'] = str(base / 'cache-home')
  pipes = dict(stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
               env=env)
  names = ('straight', 'killed', 'interrupted') if interrupt else (
      'straight', 'killed')
  processes = {name: subprocess.Popen(command(
      *flags, '--generations', str(GENERATIONS), '--out', str(dirs[name])),
      **pipes) for name in names}
  targets = [(processes['killed'], dirs['killed'], signal.SIGKILL)]
  if interrupt:
    targets.append((processes['interrupted'], dirs['interrupted'],
                    signal.SIGINT))
  signal_at_generation(targets, 3)
  processes['killed'].communicate(timeout=600)
  killed_at = rundir.checkpoint_generation(dirs['killed'])
  interrupted = None
  if interrupt:
    out, err = processes['interrupted'].communicate(timeout=600)
    interrupted = (processes['interrupted'].returncode, out, err)
  straight = processes['straight']
  assert straight.wait(timeout=900) == 0, straight.communicate()
  return env, dirs, killed_at, interrupted


# The engine c (the host's threads) with an evosax algorithm.
C_FLAGS = [*TINY, '--set', 'body.engine=c', '--set', 'ga.strategy=SNES',
           '--threads', '2', '--tensorboard']


@pytest.fixture(scope='module')
def c_runs(tmp_path_factory):
  """The engine c's command run straight, killed and Ctrl-C'd at once, the
  killed one then resumed on another thread count."""
  _, dirs, killed_at, interrupted = start_runs(
      tmp_path_factory.mktemp('c'), C_FLAGS, interrupt=True)
  resumed = subprocess.run(
      command('--resume', str(dirs['killed']), '--threads', '1',
              '--tensorboard'),
      capture_output=True, text=True, timeout=900)
  return dict(dirs, killed_at=killed_at, interrupted_process=interrupted,
              resumed=resumed)


def test_a_killed_c_run_resumes_bit_identical_on_other_threads(c_runs):
  assert_resumed_bit_identical(c_runs['straight'], c_runs['killed'],
                               c_runs['killed_at'], c_runs['resumed'])
  assert 'engine c on 1 thread(s)' in c_runs['resumed'].stderr
  assert 'evosax SNES' in c_runs['resumed'].stderr
  summary = json.loads((c_runs['straight'] / rundir.SUMMARY).read_text())
  assert summary['replayed_fitness'] == pytest.approx(
      summary['best_fitness'], rel=1e-6)
  assert holds_strategy(c_runs['killed'])


def test_each_start_and_resume_records_its_software_and_machine(c_runs):
  [straight] = provenance.read(c_runs['straight'])
  started, resumed = provenance.read(c_runs['killed'])
  assert (straight['event'], started['event'], resumed['event']) == (
      'start', 'start', 'resume')
  assert straight['packages']['mujoco'] == mujoco.__version__
  assert straight['packages']['jax'] == jax.__version__
  assert straight['packages']['evosax'] is not None  # the run uses it
  assert straight['centipede'] == centipede.__version__
  assert straight['jax_backend'] == 'cpu' and straight['devices']
  assert straight['cpu'] == provenance.cpu_model()
  # Which kernels NumPy and OpenBLAS pick, which a model name does not say.
  assert straight['cpu_kind'] == provenance.cpu_kind()
  assert straight['kernel_env'] == {name: os.environ[name] for name in
                                    provenance.KERNEL_ENV
                                    if name in os.environ}
  assert 'resume' in provenance.describe(resumed)


def test_the_figures_go_to_tensorboard_numbered_as_the_log(c_runs):
  log = rundir.read_log(c_runs['straight'])
  best = [(step, value) for tag, step, value
          in tensorboard_scalars(c_runs['straight']) if tag == 'fitness/best']
  assert best == [(int(row['generation']), float(np.float32(row['best'])))
                  for row in log]
  # The killed run's two event files hold every generation (the one in
  # flight at the kill perhaps twice, with the same figures).
  resumed = {(step, value) for tag, step, value
             in tensorboard_scalars(c_runs['killed'])
             if tag == 'fitness/best'}
  assert resumed == set(best)
  assert len(list((c_runs['killed'] / tensorboard.FOLDER).iterdir())) == 2


def test_ctrl_c_keeps_the_checkpoint_and_says_how_to_resume(c_runs):
  status, _, err = c_runs['interrupted_process']
  interrupted = c_runs['interrupted']
  assert status == 130
  done = rundir.checkpoint_generation(interrupted)
  assert 3 <= done < GENERATIONS
  assert (f'interrupted with {done} of {GENERATIONS} generations saved in '
          f'{interrupted}; continue with: python -m centipede.train '
          f'--resume {interrupted}') in err
  assert 'Traceback' not in err
  log = rundir.read_log(interrupted)
  assert without_wall_time(log) == without_wall_time(
      rundir.read_log(c_runs['straight']))[:done]
  assert not (interrupted / rundir.SUMMARY).exists()
  config = rundir.read_config(interrupted)
  template = evolution.initial_state(config, rundir.Start(None, None, []))
  state = rundir.load_checkpoint(interrupted, config, template)
  assert int(state.generation) == done


# ------------------------------------------------------------- refusals


def snapshot(directory: pathlib.Path) -> dict[str, bytes]:
  return {path.name: path.read_bytes() for path in directory.iterdir()}


@pytest.fixture
def finished(tmp_path):
  """A finished run of the TINY command's config, built, to spoil."""
  return build_run(tmp_path / 'run', TINY_CONFIG, GENERATIONS)


def refusal(capsys, argv) -> str:
  assert train.main(argv) == 2
  err = capsys.readouterr().err
  assert err.startswith('centipede.train: error: ') and err.count('\n') == 1
  return err


def spoil_checkpoint(run_dir: pathlib.Path, how: str) -> None:
  path = run_dir / rundir.CHECKPOINT
  data = bytearray(path.read_bytes())
  if how == 'truncated':
    del data[len(data) // 2:]
  elif how == 'corrupted':  # flip bytes inside the population's data
    for offset in range(len(data) // 3, len(data) // 3 + 16):
      data[offset] ^= 0xFF
  elif how == 'empty':
    data = bytearray()
  path.write_bytes(bytes(data))


@pytest.mark.parametrize('how', ['truncated', 'corrupted', 'empty'])
def test_resume_refuses_a_damaged_checkpoint(finished, capsys, how):
  spoil_checkpoint(finished, how)
  before = snapshot(finished)
  err = refusal(capsys, ['--resume', str(finished), '--generations', '30'])
  assert f'--resume {finished}: unreadable checkpoint.npz' in err
  assert snapshot(finished) == before


def test_resume_refuses_a_checkpoint_of_another_body(finished, capsys):
  config = rundir.read_config(finished)
  rundir.write_config(finished, dataclasses.replace(
      config, body=BodySpec(n_segments=3)))
  before = snapshot(finished)
  err = refusal(capsys, ['--resume', str(finished)])
  assert ('checkpoint.npz was made for another run than config.json '
          'describes (checkpoint vs config.json): body.n_segments 2 vs 3'
          in err)
  assert snapshot(finished) == before


def test_resume_refuses_a_checkpoint_of_another_genome_length(finished,
                                                              capsys):
  config = rundir.read_config(finished)
  wrong = ga.init(jax.random.key(0), 100, config.ga)
  rundir.save_checkpoint(finished, wrong, config)
  before = snapshot(finished)
  err = refusal(capsys, ['--resume', str(finished)])
  assert ('checkpoint.npz: population has shape (6, 100), a run of population '
          f'6 and genome length {genome_size()} needs (6, {genome_size()})'
          in err)
  assert snapshot(finished) == before


def test_resume_refuses_a_checkpoint_of_another_network(finished, capsys):
  config = rundir.read_config(finished)
  rundir.write_config(finished, dataclasses.replace(
      config, controller=ControllerSpec(n_hidden=10)))
  before = snapshot(finished)
  err = refusal(capsys, ['--resume', str(finished)])
  assert 'controller.n_hidden 20 vs 10' in err
  assert snapshot(finished) == before


def test_resume_refuses_flags_that_differ_from_the_run(finished, capsys):
  before = snapshot(finished)
  err = refusal(capsys, ['--resume', str(finished), '--segments', '3',
                         '--seed', '5'])
  assert ("the run was made with another config (the run's vs the one "
          'asked for): body.n_segments 2 vs 3; seed 0 vs 5' in err)
  assert snapshot(finished) == before


def test_resume_refuses_to_go_back(finished, capsys):
  before = snapshot(finished)
  err = refusal(capsys, ['--resume', str(finished), '--generations', '3'])
  assert err == (f'centipede.train: error: --resume {finished}: the run has '
                 f'already evaluated {GENERATIONS} generations, more than '
                 'ga.n_generations 3\n')
  assert snapshot(finished) == before


def test_resume_refuses_a_log_that_misses_generations(finished, capsys):
  rundir.write_log(finished, rundir.read_log(finished)[:5])
  before = snapshot(finished)
  err = refusal(capsys, ['--resume', str(finished), '--generations', '30'])
  assert (f'log.csv does not hold the {GENERATIONS} generations of '
          'checkpoint.npz' in err)
  assert snapshot(finished) == before


def test_resume_refuses_a_directory_without_a_run(tmp_path, capsys):
  err = refusal(capsys, ['--resume', str(tmp_path)])
  assert (f'--resume {tmp_path}: no config.json there (not a run directory)'
          in err)
  assert not list(tmp_path.iterdir())


def test_resume_refuses_a_log_without_its_checkpoint(finished, capsys):
  (finished / rundir.CHECKPOINT).unlink()
  before = snapshot(finished)
  err = refusal(capsys, ['--resume', str(finished)])
  assert (f'log.csv has {GENERATIONS} generations but there is no '
          'checkpoint.npz' in err)
  assert snapshot(finished) == before


def test_a_run_stopped_before_its_first_generation_starts_afresh(tmp_path):
  config = RunConfig(ga=GASpec(population_size=6))
  rundir.write_config(tmp_path, config)
  args = train.parse_args(['--resume', str(tmp_path)])
  start = train.open_run_dir(args, train.resolve_config(args))
  assert start == rundir.Start(tmp_path, None, [])


@pytest.mark.parametrize('name', rundir.RUN_FILES)
def test_refuses_an_out_directory_that_holds_a_run(finished, capsys, name):
  for other in rundir.RUN_FILES:
    if other != name:
      (finished / other).unlink(missing_ok=True)
  before = snapshot(finished)
  err = refusal(capsys, ['--out', str(finished)])
  assert (f'--out {finished}: already holds a run ({name}); continue it '
          f'with --resume {finished} or choose another --out') in err
  assert snapshot(finished) == before


def test_refuses_an_out_directory_of_other_files(tmp_path, capsys):
  mine = tmp_path / 'mine'
  mine.mkdir()
  (mine / 'notes.txt').write_text('my notes')
  err = refusal(capsys, ['--out', str(mine)])
  assert err == (f'centipede.train: error: --out {mine}: holds 1 file(s) of '
                 'no run (notes.txt, ...): choose a new or empty directory, '
                 'so that the run files land among none of yours\n')
  assert snapshot(mine) == {'notes.txt': b'my notes'}


def test_refuses_an_out_directory_that_cannot_be_written(tmp_path, capsys):
  blocker = tmp_path / 'a-file'
  blocker.write_text('not a directory')
  err = refusal(capsys, ['--out', str(blocker / 'run')])
  assert err == (f'centipede.train: error: --out {blocker / "run"}: cannot '
                 'write there: Not a directory\n')
  assert snapshot(tmp_path) == {'a-file': b'not a directory'}


# --------------------------------------------------------- unstable physics


def test_unstable_individuals_are_counted_never_nan(genomes):
  """The shared population holds genomes of huge weights and of full
  torque, whose trials pass a low speed bound (they diverge), and one of
  NaN genes: the GA stores +inf, never NaN, and the log row counts the
  unstable (in the engine c, whose divergence rule is MJX's:
  test_native.py)."""
  spec = GASpec(population_size=genomes.shape[0])
  fitness = make_fitness(BodySpec(n_segments=2, engine='c'),
                         TaskSpec(n_steps=60, max_speed=0.5), threads=1)
  step = jax.jit(ga.make_step(fitness, spec))
  state = ga.init(jax.random.key(0), genomes.shape[1], spec).replace(
      population=genomes)
  state, metrics = step(ga.generation_key(state), state)
  n_unstable = int(np.sum(~np.isfinite(np.asarray(state.fitness))))
  assert n_unstable >= 1
  assert int(metrics.n_unstable) == n_unstable
  assert not np.isnan(np.asarray(state.fitness)).any()
  row = rundir.log_row(metrics, 0.0)
  assert row['unstable'] == str(n_unstable)
  assert not any('nan' in value.lower() for value in row.values())
  assert np.isfinite(float(row['mean'])) and np.isfinite(float(row['best']))


def test_resume_refuses_a_log_that_is_not_text(finished, capsys):
  (finished / rundir.LOG).write_bytes(b'\xff\xfe\x00garbage')
  before = snapshot(finished)
  err = refusal(capsys, ['--resume', str(finished), '--generations', '30'])
  assert f'--resume {finished}: unreadable log.csv' in err
  assert snapshot(finished) == before


def test_a_run_another_process_writes_is_refused(tmp_path):
  run_dir = tmp_path / 'run'
  config = RunConfig(body=BodySpec(n_segments=2),
                     ga=GASpec(population_size=6))
  rundir.create(run_dir, config)  # this process now holds the run
  before = snapshot(run_dir)
  other = subprocess.run(command('--resume', str(run_dir)),
                         capture_output=True, text=True, timeout=600)
  assert other.returncode == 2, other.stderr
  assert other.stderr == (
      f'centipede.train: error: --resume {run_dir}: another process is '
      "writing this run (it holds the run directory's lock); let it finish "
      'or stop it first\n')
  assert snapshot(run_dir) == before
  # The process that holds the run may go on with it.
  assert rundir.resume(run_dir, config) == rundir.Start(run_dir, None, [])
