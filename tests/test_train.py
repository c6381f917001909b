"""``python -m centipede.train``: flags and their refusals, and the run
files' formats. Runs of the real command, resumes and faults are in
test_reliability.py."""

import json
import os
import pathlib
import signal
import subprocess
import sys

import numpy as np
import pytest

from centipede import cli
from centipede import rundir
from centipede import train
from centipede.config import ControllerSpec, GASpec, RunConfig
from run_files import assert_follows_reference, command, signal_at_generation

BASELINE = pathlib.Path(__file__).parents[1] / 'experiments' / 'paper_baseline'

def run_cli(*args, timeout=300):
  return subprocess.run([sys.executable, '-m', 'centipede.train', *args],
                        capture_output=True, text=True, timeout=timeout)


def test_help_shows_the_paper_defaults(capsys):
  with pytest.raises(SystemExit) as done:
    train.main(['--help'])
  assert done.value.code == 0
  text = ' '.join(capsys.readouterr().out.split())
  for default in ('segments (default 8)', 'generation (default 20)',
                  'evaluate (default 300)', 'trial (default 500)',
                  'seed (default 0)'):
    assert default in text, default


@pytest.mark.parametrize('argv, message', [
    (['--population', '0'], 'argument --population: must be >= 1, got 0'),
    (['--generations', '-3'], 'argument --generations: must be >= 1, got -3'),
    (['--segments', 'two'], "argument --segments: must be an integer, got 'two'"),
    (['--frobnicate'], 'unrecognized arguments: --frobnicate'),
    (['--population', '3'],
     '--population 3: GASpec.population_size must be >= parent_pool (5), the '
     'individuals the parents are drawn from, got 3'),
    (['--out', 'a', '--resume', 'b'], 'give --resume DIR or --out DIR, not both'),
])
def test_bad_flags_exit_with_one_line(argv, message, capsys, tmp_path):
  assert train.main(argv) == 2
  err = capsys.readouterr().err
  assert err == f'centipede.train: error: {message}\n'
  assert not list(tmp_path.iterdir())


def test_more_devices_than_there_are_is_refused(tmp_path):
  # The user's own XLA_FLAGS device count wins over --devices.
  env = {**os.environ,
         'XLA_FLAGS': '--xla_force_host_platform_device_count=1'}
  done = subprocess.run(
      [sys.executable, '-m', 'centipede.train', '--devices', '2', '--out',
       str(tmp_path / 'run')], capture_output=True, text=True, timeout=120,
      env=env)
  assert done.returncode == 2
  assert done.stderr == ('centipede.train: error: --devices 2: devices must '
                         'be an integer in [1, 1] (the cpu devices JAX has), '
                         'got 2\n')
  assert not (tmp_path / 'run').exists()


def test_a_bad_flag_in_a_real_process_has_no_traceback():
  done = run_cli('--population', '0')
  assert done.returncode == 2
  assert done.stderr.count('\n') == 1 and 'Traceback' not in done.stderr


def test_checkpoint_round_trips_bit_for_bit(tmp_path):
  import jax
  from centipede import ga
  state = ga.init(jax.random.key(3), 23)  # 18-1-2 network: 23 genes
  state = state.replace(fitness=state.fitness.at[2].set(1.5))
  config = RunConfig(controller=ControllerSpec(n_hidden=1),
                     ga=GASpec(population_size=20))
  rundir.save_checkpoint(tmp_path, state, config)
  loaded = rundir.load_checkpoint(tmp_path, config)
  for name in ('population', 'fitness', 'best_genome', 'best_fitness',
               'generation'):
    np.testing.assert_array_equal(getattr(loaded, name), getattr(state, name))
  np.testing.assert_array_equal(jax.random.key_data(loaded.key),
                                jax.random.key_data(state.key))
  assert not list(tmp_path.glob('.*.tmp'))


def test_config_round_trips_and_refuses_unknown_fields():
  config = RunConfig(seed=4)
  assert RunConfig.from_dict(json.loads(json.dumps(config.to_dict()))) == config
  data = config.to_dict()
  data['ga']['elitism'] = True
  with pytest.raises(ValueError, match=r"section 'ga': unknown field elitism "):
    RunConfig.from_dict(data)


def test_log_numbers_are_float32_exact():
  from centipede.ga import Metrics
  value = np.float32(612.34567)
  row = rundir.log_row(Metrics(3, value, value, value, 0, value), 1.0)
  assert np.float32(row['best']) == value
  assert rundir.log_row(Metrics(0, np.inf, np.inf, np.inf, 6, np.inf),
                        0.0)['best'] == 'inf'


def test_compile_cache_goes_under_the_user_cache_home(tmp_path):
  assert cli.default_cache_dir({'XDG_CACHE_HOME': str(tmp_path)}) == (
      tmp_path / 'centipede' / 'jax')
  home = cli.default_cache_dir({})
  assert home.parts[-3:] == ('.cache', 'centipede', 'jax')


@pytest.mark.parametrize('environ, expected', [
    ({cli.CACHE_ENV: '/somewhere/else'}, '/somewhere/else'),
    ({cli.CACHE_ENV: ''}, None),  # the user turned it off
])
def test_a_cache_dir_the_user_set_wins(environ, expected):
  import jax
  before = jax.config.jax_compilation_cache_dir
  assert cli.use_compile_cache(environ) == expected
  assert jax.config.jax_compilation_cache_dir == before


def test_an_unwritable_cache_home_means_no_cache(tmp_path):
  import jax
  before = jax.config.jax_compilation_cache_dir
  not_a_dir = tmp_path / 'file'
  not_a_dir.write_text('')
  assert cli.use_compile_cache({'XDG_CACHE_HOME': str(not_a_dir)}) is None
  assert jax.config.jax_compilation_cache_dir == before


# ------------------------------------------------- --config, --set, printing


def printed_config(capsys, *argv) -> dict:
  assert train.main([*argv, '--print-config']) == 0
  return json.loads(capsys.readouterr().out)


def write_json(path, data):
  path.write_text(json.dumps(data))
  return path


def test_a_partial_config_file_keeps_the_other_defaults(tmp_path, capsys):
  partial = write_json(tmp_path / 'partial.json',
                       {'body': {'n_segments': 3}, 'task': {'n_steps': 30}})
  printed = printed_config(capsys, '--config', str(partial))
  expected = RunConfig().replace('body.n_segments', 3).replace(
      'task.n_steps', 30)
  assert RunConfig.from_dict(printed) == expected
  assert not list(tmp_path.glob('runs'))  # printing starts no run


def test_set_goes_over_the_config_file_and_the_shorthands(tmp_path, capsys):
  partial = write_json(tmp_path / 'partial.json',
                       {'body': {'n_segments': 3, 'friction': 0.8}})
  printed = printed_config(capsys, '--config', str(partial), '--segments',
                           '4', '--set', 'body.n_segments=5', '--set',
                           'ga.mutation_sigma=0.2')
  config = RunConfig.from_dict(printed)
  assert (config.body.n_segments, config.body.friction,
          config.ga.mutation_sigma) == (5, 0.8, 0.2)
  # Without --set the shorthand flag wins over the file.
  printed = printed_config(capsys, '--config', str(partial), '--segments', '4')
  assert printed['body']['n_segments'] == 4


def test_print_config_round_trips_through_config(tmp_path, capsys):
  first = printed_config(capsys, '--set', 'body.torso_proxy=ellipsoid',
                         '--seed', '9')
  saved = write_json(tmp_path / 'whole.json', first)
  assert printed_config(capsys, '--config', str(saved)) == first
  assert RunConfig.from_dict(first).body.torso_proxy == 'ellipsoid'


@pytest.mark.parametrize('content, message', [
    ({'body': {'wings': 4}},
     "--config {file}: run config section 'body': unknown field wings"),
    ({'body': {'n_segments': 'three'}},
     "--config {file}: BodySpec.n_segments must be an integer >= 1, got "
     "'three'"),
    ({'ga': {'mutation_rate': 1.5}},
     '--config {file}: GASpec.mutation_rate must be a probability in [0, 1], '
     'got 1.5'),
    ('{"body": ', '--config {file}: not JSON: '),
])
def test_a_bad_config_file_is_refused_in_one_line(tmp_path, capsys, content,
                                                  message):
  path = tmp_path / 'bad.json'
  path.write_text(content if isinstance(content, str) else json.dumps(content))
  assert train.main(['--config', str(path), '--out',
                     str(tmp_path / 'run')]) == 2
  err = capsys.readouterr().err
  assert err.startswith('centipede.train: error: '
                        + message.format(file=path))
  assert err.count('\n') == 1
  assert not (tmp_path / 'run').exists()


@pytest.mark.parametrize('assignment, message', [
    ('body.wings=4', "--set body.wings=4: unknown setting 'body.wings'"),
    ('body.n_segments=two', "--set body.n_segments=two: expected an integer, "
                            "got 'two'"),
    ('task.n_steps=0', '--set task.n_steps=0: TaskSpec.n_steps must be an '
                       'integer >= 1, got 0'),
])
def test_a_bad_set_is_refused_in_one_line(capsys, assignment, message):
  assert train.main(['--set', assignment]) == 2
  err = capsys.readouterr().err
  assert err.startswith(f'centipede.train: error: {message}')
  assert err.count('\n') == 1


def test_a_resume_takes_a_config_file_that_only_extends_the_run(tmp_path,
                                                                capsys):
  run_dir = tmp_path / 'run'
  stored = RunConfig().replace('body.n_segments', 2)
  rundir.write_config(run_dir.mkdir() or run_dir, stored)
  longer = write_json(tmp_path / 'longer.json',
                      {'ga': {'n_generations': 400}})
  args = train.parse_args(['--resume', str(run_dir), '--config', str(longer)])
  config = train.resolve_config(args)
  assert config == stored.replace('ga.n_generations', 400)
  assert train.open_run_dir(args, config) == rundir.Start(run_dir, None, [])
  assert rundir.read_config(run_dir) == config
  other = write_json(tmp_path / 'other.json', {'body': {'n_segments': 3}})
  before = (run_dir / rundir.CONFIG).read_bytes()
  assert train.main(['--resume', str(run_dir), '--config', str(other)]) == 2
  assert capsys.readouterr().err == (
      f'centipede.train: error: --resume {run_dir}: the run was made with '
      "another config (the run's vs the one asked for): body.n_segments 2 "
      'vs 3\n')
  assert (run_dir / rundir.CONFIG).read_bytes() == before


@pytest.mark.slow
def test_the_paper_default_follows_the_committed_log(tmp_path):
  """The paper's run (``train`` with no setting), stopped with Ctrl-C once
  it has saved its first generation, against the committed baseline, which
  another CPU made: a reference to a tolerance, not bit for bit. The
  population is split over 2 devices, as in the baseline: a different split
  is a different program. (That a stopped or killed run resumes bit for bit
  is test_reliability.py's.)"""
  out = tmp_path / 'paper'
  process = subprocess.Popen(command('--devices', '2', '--out', str(out)),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
  signal_at_generation([(process, out, signal.SIGINT)], 1, timeout=1200)
  _, err = process.communicate(timeout=600)
  assert process.returncode == 130, err
  rows = rundir.read_log(out)
  assert len(rows) >= 1
  assert_follows_reference(rows, rundir.read_log(BASELINE))
  assert rundir.read_config(out) == RunConfig()  # the paper's


def test_print_config_into_a_reader_that_stops_early_has_no_traceback():
  # The reader is gone before the command prints (it imports JAX first),
  # as with ``--print-config | head -1``.
  process = subprocess.Popen(command('--print-config'),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
  process.stdout.close()
  err = process.stderr.read()
  assert process.wait(timeout=300) == 0, err
  assert 'Traceback' not in err and 'BrokenPipe' not in err


def test_the_warp_engine_without_mujoco_warp_names_the_extra(
    tmp_path, capsys, monkeypatch):
  monkeypatch.setitem(sys.modules, 'mujoco_warp', None)  # import raises
  out = tmp_path / 'run'
  assert train.main(['--segments', '2', '--set', 'body.engine=warp',
                     '--out', str(out)]) == 2
  assert capsys.readouterr().err == (
      "centipede.train: error: BodySpec.engine 'warp' needs mujoco_warp: "
      "pip install -e '.[warp]' in the centipede checkout (or, from a wheel "
      "built there, pip install '<the centipede-evo wheel>[warp]')\n")
  assert not out.exists()  # nothing written: the same command may run later


def test_flags_that_would_do_nothing_or_slow_the_run_are_warned_of():
  def warnings(argv, n_devices, engine='mjx'):
    args = train.parse_args(argv)
    config = train.resolve_config(args).replace('body.engine', engine)
    return train.setting_warnings(args, config, n_devices, n_cores=2)

  assert warnings([], 2) == []
  assert warnings(['--threads', '2'], 1, engine='c') == []
  assert warnings(['--threads', '2'], 2) == [
      '--threads 2: only the engine c runs threads; the engine mjx ignores '
      'it']
  [line] = warnings(['--devices', '5'], 5)
  assert line.startswith('--devices 5: more CPU devices than the 2 cores')


def test_train_and_evaluate_take_the_designed_gait_as_any_controller(
    tmp_path):
  from centipede import evaluate
  out = tmp_path / 'designed'
  assert train.main([
      '--segments', '2', '--population', '10', '--generations', '2',
      '--set', 'body.engine=c', '--set', 'body.legs=stepping',
      '--set', 'task.n_steps=30', '--set', 'controller.oscillator=clock',
      '--set', 'controller.law=designed', '--out', str(out)]) == 0
  genome = np.load(out / 'best_genome.npy')
  assert genome.shape == (7,)  # frequency, lag and the law's five genes
  assert evaluate.main([str(out)]) == 0
  figures = json.loads((out / 'eval' / 'evaluation.json').read_text())
  assert np.isfinite(figures['fitness'])
