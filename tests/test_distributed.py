"""A killed MJX run of the command resumes bit for bit (the project's
``kill -9`` test of the MJX engine; the engine c's is in
test_reliability.py): two processes on jax.distributed (one CPU device each,
Gloo collectives over 127.0.0.1) against one straight process with 2 CPU
devices, on a tiny body.

The ``runs`` fixture starts, at once: the straight process to 24
generations, and two processes to 24 whose writer (process 0) is killed
with SIGKILL after a few generations, which the other must notice. That
pair is then resumed by two processes, the writer loading its compiled
step from the compile cache (read from JAX's log); they must end
bit-identical to the straight process: the rows the killed pair wrote and
those the resumed pair wrote are all the straight run's.
"""

import itertools
import json
import os
import signal
import socket
import subprocess
import sys
import time

import jax
import numpy as np
import pytest

from centipede import cli
from centipede import distributed
from centipede import parallel
from centipede import rundir
from centipede import train
import run_files
from run_files import (assert_resumed_bit_identical, build_run,
                       signal_at_generation)

# Some tests call train.main() in this process (conftest.py).
pytestmark = pytest.mark.usefixtures('keep_xla_flags')

TINY = [*run_files.TINY, '--generations', str(run_files.GENERATIONS),
        '--devices', '2']
# How long the survivor of a killed process may take to stop: a dead peer
# breaks its next collective at once (measured: well under a second); the
# bound only keeps a hung run from hanging the suite.
SURVIVOR_BOUND_S = 120


def free_port() -> int:
  with socket.socket() as probe:
    probe.bind(('127.0.0.1', 0))
    return probe.getsockname()[1]


def start_processes(env, *args, writer_env=None):
  """Both processes of a 2-process run of the tiny config; the writer
  (process 0) with writer_env laid over env."""
  port = free_port()
  return [subprocess.Popen(
      [sys.executable, '-m', 'centipede.train', *TINY, *args,
       '--coordinator', f'127.0.0.1:{port}', '--processes', '2',
       '--process-id', str(index)],
      stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
      env={**env, **(writer_env or {})} if index == 0 else env)
      for index in range(2)]


def finish(processes, timeout=900):
  outcomes = [process.communicate(timeout=timeout) for process in processes]
  for process, (_, err) in zip(processes, outcomes, strict=True):
    assert process.returncode == 0, err
  return outcomes


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
  base = tmp_path_factory.mktemp('distributed')
  single, killed = base / 'single', base / 'killed'
  env = {name: value for name, value in os.environ.items()
         if name not in (cli.CACHE_ENV, 'XLA_FLAGS')}
  # The commands' own compile cache, in its default place under this home.
  env['XDG_CACHE_HOME'] = str(base / 'cache-home')
  # At once: tracing MJX, which no cache keeps, takes as long as compiling.
  single_run = subprocess.Popen(
      [sys.executable, '-m', 'centipede.train', *TINY, '--out', str(single)],
      stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
  killed_run = start_processes(env, '--out', str(killed))

  signal_at_generation([(killed_run[0], killed, signal.SIGKILL)], 3)
  killed_at = time.monotonic()
  _, survivor_err = killed_run[1].communicate(timeout=SURVIVOR_BOUND_S)
  survivor = dict(status=killed_run[1].returncode, err=survivor_err,
                  seconds=time.monotonic() - killed_at,
                  saved=rundir.checkpoint_generation(killed))
  killed_run[0].wait()

  finish([single_run])
  cached = sorted(path.name.split('-')[0] for path in
                  cli.default_cache_dir(env).glob('*-cache'))
  # JAX_LOG_COMPILES makes JAX say which programs came from the cache.
  pair = start_processes(env, '--resume', str(killed),
                         writer_env={'JAX_LOG_COMPILES': '1'})
  outcomes = finish(pair)
  return dict(single=single, killed=killed, survivor=survivor,
              resumed=[err for _, err in outcomes],
              resumed_writer=subprocess.CompletedProcess(
                  pair[0].args, pair[0].returncode, *outcomes[0]),
              cached=cached)


def test_only_process_0_reports_and_writes(runs):
  writer_err, other_err = runs['resumed']
  assert '2 cpu device(s) in 2 processes' in writer_err
  assert 'generation 23 (24/24)' in writer_err
  assert 'gen ' not in other_err
  assert not list(runs['killed'].glob('.*.tmp'))


def test_a_killed_process_stops_the_other_with_a_message(runs):
  survivor = runs['survivor']
  assert survivor['status'] == 1
  assert survivor['seconds'] < SURVIVOR_BOUND_S
  assert 'process 1 of 2: the run broke off' in survivor['err']
  assert f'--resume {runs["killed"]}' in survivor['err']
  assert 'Traceback' not in survivor['err']
  assert 3 <= survivor['saved'] < 24


def test_two_processes_killed_and_resumed_end_bit_identical_to_one(runs):
  assert_resumed_bit_identical(runs['single'], runs['killed'],
                               runs['survivor']['saved'],
                               runs['resumed_writer'])
  with np.load(runs['killed'] / rundir.CHECKPOINT) as saved:
    assert int(saved[rundir.DEVICES]) == 2


def test_the_resumed_run_loaded_its_compiled_step_from_the_cache(runs):
  # The killed pair compiled its generation step into the default cache;
  # the resumed writer loaded it instead of compiling it, and still ended
  # bit-identical to the straight run (test above). (The summary's replay
  # is another program in a 2-process run than in the straight one, which
  # cached its own.) Whatever else the cache holds depends on compile
  # times: JAX keeps only programs that took over a second to compile.
  assert {'jit_run_generation', 'jit_trial'} <= set(runs['cached'])
  assert ("Persistent compilation cache hit for 'jit_run_generation'"
          in runs['resumed'][0])


def test_run_files_hold_the_config_log_and_summary(runs):
  single = runs['single']
  assert rundir.read_config(single) == run_files.TINY_CONFIG
  best = [float(row['best']) for row in rundir.read_log(single)]
  assert all(later <= earlier for earlier, later in itertools.pairwise(best))
  for row in rundir.read_log(single):
    assert float(row['best']) <= float(row['mean']) <= float(row['worst'])
  summary = json.loads((single / rundir.SUMMARY).read_text())
  assert summary['best_fitness'] == pytest.approx(best[-1], rel=1e-7)
  assert summary['replayed_fitness'] == pytest.approx(best[-1], rel=1e-5)
  assert summary['moved_toward_light_m'] == pytest.approx(
      2.0 - summary['final_distance_m'])
  assert 'toward the light' in runs['resumed_writer'].stdout


# ------------------------------------------------------ without processes


@pytest.mark.parametrize('argv, message', [
    (['--cluster', '--processes', '2'], '--cluster takes the addresses'),
    (['--coordinator', '127.0.0.1:1234'], 'give all three or none'),
    (['--coordinator', 'nowhere', '--processes', '2', '--process-id', '0'],
     "host:port, got 'nowhere'"),
    (['--coordinator', 'h:1', '--processes', '2', '--process-id', '2'],
     'process id must be an integer in [0, 1], got 2'),
    (['--coordinator', 'h:1', '--processes', '2', '--process-id', '0',
      '--devices', '3'], '--devices 3: must be a multiple of --processes 2'),
])
def test_bad_multi_process_flags_exit_with_one_line(argv, message, capsys):
  assert train.main(argv) == 2
  err = capsys.readouterr().err
  assert message in err
  assert len(err.strip().splitlines()) == 1


@pytest.fixture
def split_run(tmp_path):
  """A finished run of the TINY config, split over 2 devices, built."""
  return build_run(tmp_path / 'run', run_files.TINY_CONFIG,
                   run_files.GENERATIONS, n_devices=2)


def test_a_resume_on_another_device_count_is_refused(split_run, capsys):
  before = {path.name: path.read_bytes() for path in split_run.iterdir()}
  assert train.main(['--resume', str(split_run), '--generations', '30',
                     '--devices', '1']) == 2
  err = capsys.readouterr().err
  assert ('the run was split over 2 devices and must go on over as many '
          '(--devices 2), not 1') in err
  assert {path.name: path.read_bytes()
          for path in split_run.iterdir()} == before


def test_a_resume_defaults_to_the_recorded_device_count(split_run):
  args = train.parse_args(['--resume', str(split_run)])
  assert train._device_count(args) == 2


def test_put_replicated_keeps_values_and_keys():
  mesh = parallel.population_mesh(1)
  tree = {'genes': np.arange(6, dtype=np.float32).reshape(2, 3),
          'key': jax.random.key(7)}
  placed = parallel.put_replicated(tree, mesh)
  np.testing.assert_array_equal(placed['genes'], tree['genes'])
  np.testing.assert_array_equal(jax.random.key_data(placed['key']),
                                jax.random.key_data(tree['key']))
  assert placed['genes'].sharding == parallel.replicated(mesh)


def test_on_one_process_the_collectives_are_the_identity():
  assert distributed.share_from_writer(b'payload') == b'payload'
  assert distributed.any_process(True) and not distributed.any_process(False)
  assert distributed.is_writer()


def test_a_resume_on_fewer_devices_than_it_recorded_says_so(split_run, capsys,
                                                            monkeypatch):
  monkeypatch.setattr(rundir, 'checkpoint_devices', lambda run_dir: 64)
  assert train.main(['--resume', str(split_run)]) == 2
  err = capsys.readouterr().err
  assert (f'--resume {split_run}: the run was split over 64 devices and '
          'must go on over as many, but JAX has') in err


@pytest.mark.slow
def test_cluster_without_a_launcher_is_refused_in_one_line(tmp_path):
  env = {name: value for name, value in os.environ.items()
         if not name.startswith(('SLURM_', 'OMPI_', 'KUBERNETES_'))}
  result = subprocess.run(
      [sys.executable, '-m', 'centipede.train', *TINY, '--cluster',
       '--out', str(tmp_path / 'run')],
      capture_output=True, text=True, timeout=300, env=env)
  assert result.returncode == 2
  assert result.stderr == (
      'centipede.train: error: --cluster: no cluster launcher found here (JAX '
      'reads SLURM, Open MPI, Kubernetes and Cloud TPU): start the command '
      'under one, or give --coordinator, --processes and --process-id\n')
  assert not (tmp_path / 'run').exists()
