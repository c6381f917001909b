"""``python -m centipede.train``: flags and their refusals, and the run
files' formats. Runs of the real command, resumes and faults are in
test_reliability.py."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from centipede import cli
from centipede import rundir
from centipede import train
from centipede.config import ControllerSpec, GASpec, RunConfig

def run_cli(*args, timeout=300):
  return subprocess.run([sys.executable, '-m', 'centipede.train', *args],
                        capture_output=True, text=True, timeout=timeout)


def test_help_shows_the_paper_defaults():
  done = run_cli('--help')
  assert done.returncode == 0
  text = ' '.join(done.stdout.split())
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
     '--population 3: GASpec.parent_pool must be <= population_size (3), got 5'),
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
  with pytest.raises(ValueError, match=r"section 'ga': unknown fields \['elitism'\]"):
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
