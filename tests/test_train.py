"""``python -m centipede.train``: flags, refusals, run files and resume.

The resume check runs the real command three times on a tiny body (2
segments, population 6, 30 steps): straight to 4 generations, and to 2 then
resumed to 4. Each process compiles its own step, so it is the slowest test
here (about a minute).
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from centipede import rundir
from centipede import train
from centipede.config import RunConfig

TINY = ['--segments', '2', '--population', '6', '--steps', '30']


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


def test_refuses_an_out_directory_that_holds_a_run(tmp_path, capsys):
  rundir.write_config(tmp_path, RunConfig())
  before = (tmp_path / rundir.CONFIG).read_bytes()
  assert train.main(['--out', str(tmp_path)]) == 2
  assert 'already holds a run; continue it with --resume' in capsys.readouterr().err
  assert (tmp_path / rundir.CONFIG).read_bytes() == before


def test_resume_refuses_a_missing_checkpoint_or_another_config(tmp_path, capsys):
  assert train.main(['--resume', str(tmp_path)]) == 2
  assert 'no config.json there' in capsys.readouterr().err
  rundir.write_config(tmp_path, RunConfig())
  (tmp_path / rundir.CHECKPOINT).write_bytes(b'')
  assert train.main(['--resume', str(tmp_path), '--segments', '3']) == 2
  assert ('the run was made with another config: --segments 3 (the run has 8)'
          in capsys.readouterr().err)
  assert train.main(['--resume', str(tmp_path)]) == 2
  assert 'unreadable checkpoint.npz' in capsys.readouterr().err
  assert (tmp_path / rundir.CHECKPOINT).read_bytes() == b''


def test_resume_refuses_to_go_back(runs, capsys):
  _, resumed, _ = runs
  before = (resumed / rundir.CHECKPOINT).read_bytes()
  assert train.main(['--resume', str(resumed), '--generations', '3']) == 2
  assert capsys.readouterr().err == (
      f'centipede.train: error: --generations 3: the run in {resumed} has '
      'already evaluated 4\n')
  assert (resumed / rundir.CHECKPOINT).read_bytes() == before


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
  """Run directories of a straight 4-generation run and a 2 + 2 resumed one."""
  base = tmp_path_factory.mktemp('runs')
  straight, resumed = base / 'straight', base / 'resumed'
  done = run_cli(*TINY, '--generations', '4', '--out', str(straight))
  assert done.returncode == 0, done.stderr
  done = run_cli(*TINY, '--generations', '2', '--out', str(resumed))
  assert done.returncode == 0, done.stderr
  done = run_cli('--resume', str(resumed), '--generations', '4')
  assert done.returncode == 0, done.stderr
  return straight, resumed, done


def test_resume_ends_where_an_uninterrupted_run_does(runs):
  straight, resumed, _ = runs
  with np.load(straight / rundir.CHECKPOINT) as a, \
       np.load(resumed / rundir.CHECKPOINT) as b:
    assert sorted(a.files) == sorted(b.files)
    for name in a.files:
      np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    assert int(a['generation']) == 4
  np.testing.assert_array_equal(np.load(straight / rundir.BEST_GENOME),
                                np.load(resumed / rundir.BEST_GENOME))
  drop_wall = lambda rows: [{k: v for k, v in row.items() if k != 'wall_s'}
                            for row in rows]
  straight_log = rundir.read_log(straight)
  assert [row['generation'] for row in straight_log] == ['0', '1', '2', '3']
  assert drop_wall(straight_log) == drop_wall(rundir.read_log(resumed))
  assert rundir.read_config(straight) == rundir.read_config(resumed)


def test_run_files_hold_the_config_log_and_summary(runs):
  straight, _, resumed_process = runs
  config = rundir.read_config(straight)
  assert (config.body.n_segments, config.ga.population_size,
          config.ga.n_generations, config.task.n_steps) == (2, 6, 4, 30)
  log = rundir.read_log(straight)
  best = [float(row['best']) for row in log]
  assert all(later <= earlier for earlier, later in zip(best, best[1:]))
  for row in log:
    assert float(row['best']) <= float(row['mean']) <= float(row['worst'])
  summary = json.loads((straight / rundir.SUMMARY).read_text())
  assert summary['best_fitness'] == pytest.approx(best[-1], rel=1e-7)
  assert summary['replayed_fitness'] == pytest.approx(best[-1], rel=1e-5)
  assert summary['moved_toward_light_m'] == pytest.approx(
      2.0 - summary['final_distance_m'])
  assert 'resuming at generation 2' in resumed_process.stderr
  assert 'toward the light' in resumed_process.stdout


def test_checkpoint_round_trips_bit_for_bit(tmp_path):
  import jax
  from centipede import ga
  state = ga.init(jax.random.key(3), 7)
  state = state.replace(fitness=state.fitness.at[2].set(1.5))
  rundir.save_checkpoint(tmp_path, state)
  loaded = rundir.load_checkpoint(tmp_path)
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
