"""The engine c on Ray actors (centipede.ray_trials): the same trials, bit
for bit, at any actor count and as the local threads; an actor killed
during a population's trials costs nothing; train and a gait map on actors
run as they do locally. One Ray session for the module, on this machine's
loopback address only."""

import functools
import os
import signal
import threading

import numpy as np
import pytest

from centipede import controller, engine_c, gait_map, ray_trials, rundir
from centipede import train
from centipede import fitness as fitness_lib
from centipede.config import RunConfig

ray = pytest.importorskip('ray')

ASSIGNMENTS = ('body.n_segments=3', 'body.legs=stepping', 'body.engine=c',
               'task.n_steps=60', 'controller.oscillator=per_leg',
               'controller.foot_contact=true')
CONFIG = RunConfig()
for _assignment in ASSIGNMENTS:
  CONFIG = CONFIG.with_assignment(_assignment)
GENOMES = np.random.default_rng(0).uniform(
    -1, 1, (7, controller.genome_size(CONFIG.controller, 2))).astype(
        np.float32)


@pytest.fixture(scope='module')
def session():
  ray_trials.connect(None, num_cpus=2)
  assert ray.get_runtime_context().gcs_address.startswith(
      ray_trials.LOOPBACK)
  assert all(node['NodeManagerAddress'] == ray_trials.LOOPBACK
             for node in ray.nodes())
  yield
  ray.shutdown()


@pytest.fixture(scope='module')
def local():
  record = engine_c.Trials(CONFIG.body, CONFIG.task, CONFIG.controller,
                           1).run(GENOMES)
  return fitness_lib.score(record, CONFIG.task, CONFIG.body.control_dt), record


@pytest.fixture
def two(session):
  """Two actors, the session's two CPUs, closed after the test."""
  trials = ray_trials.RayTrials(CONFIG, 2)
  yield trials
  trials.close()


@pytest.mark.parametrize('actors', [1, 2])
def test_the_trials_are_the_local_ones_at_any_actor_count(
    session, local, actors):
  with ray_trials.RayTrials(CONFIG, actors) as trials:
    check_trials(trials, local)


def test_more_actors_than_free_cpus_are_refused(session, two, monkeypatch):
  monkeypatch.setattr(ray_trials, 'FREE_WAIT_S', 0.5)
  with pytest.raises(ValueError, match=r'the Ray session has 0 CPU\(s\) '
                                       r'free for 9 actors'):
    ray_trials.RayTrials(CONFIG, 9)


def check_trials(trials, local):
  scores, record = local
  np.testing.assert_array_equal(trials.scores(GENOMES), scores)
  remote_scores, remote_record = trials.run(GENOMES)
  np.testing.assert_array_equal(remote_scores, scores)
  for ours, theirs in zip(remote_record, record, strict=True):
    np.testing.assert_array_equal(ours, theirs)
  judge = functools.partial(gait_map.judge_record, CONFIG, gait_map.MapSpec())
  for ours, theirs in zip(trials.apply(GENOMES, judge), judge(record, scores),
                          strict=True):
    for a, b in zip(ours, theirs, strict=True):
      np.testing.assert_array_equal(a, b)


def test_an_actor_killed_during_the_trials_costs_nothing(session, local,
                                                         two):
  before = two.pids()
  found = {}
  worker = threading.Thread(
      target=lambda: found.setdefault('scores', two.scores(GENOMES)))
  worker.start()
  os.kill(before[0], signal.SIGKILL)
  worker.join(timeout=300)
  np.testing.assert_array_equal(found['scores'], local[0])
  after = two.pids()
  assert after[0] != before[0] and after[1] == before[1]


def test_a_map_on_actors_is_the_local_map(session, tmp_path):
  spec = gait_map.MapSpec(bins=(5, 4), emitters=2, batch_size=6,
                          evaluations=24, min_moved_m=0.02)
  straight = gait_map.run(CONFIG, spec, tmp_path / 'local')
  halted = gait_map.MapSpec(**{**spec.to_dict(), 'evaluations': 12})
  gait_map.run(CONFIG, halted, tmp_path / 'actors', actors=2)
  resumed = gait_map.run(CONFIG, spec, tmp_path / 'actors', actors=2)
  ours, theirs = (gait_map.elites(s.archive) for s in (straight, resumed))
  for name in ours:
    np.testing.assert_array_equal(ours[name], theirs[name], err_msg=name)


def test_train_on_actors_is_train_on_threads(session, tmp_path):
  flags = ['--segments', '2', '--population', '10', '--generations', '2',
           '--set', 'body.engine=c', '--set', 'task.n_steps=30']
  assert train.main([*flags, '--threads', '1', '--out',
                     str(tmp_path / 'threads')]) == 0
  assert train.main([*flags, '--actors', '2', '--out',
                     str(tmp_path / 'actors')]) == 0
  np.testing.assert_array_equal(
      np.load(tmp_path / 'threads' / rundir.BEST_GENOME),
      np.load(tmp_path / 'actors' / rundir.BEST_GENOME))
  logs = [[row.rsplit(',', 1)[0] for row in (  # all but wall_s
      tmp_path / name / rundir.LOG).read_text().splitlines()]
          for name in ('threads', 'actors')]
  assert logs[0] == logs[1]


def test_actors_refuse_another_engine_before_anything_is_written(
    tmp_path, capsys):
  out = tmp_path / 'run'
  assert train.main(['--segments', '2', '--actors', '2', '--out',
                     str(out)]) == 2
  assert "--actors 2: Ray actors run the engine c, not BodySpec.engine " \
         "'mjx'" in capsys.readouterr().err
  assert not out.exists()


def test_more_actors_than_free_cpus_are_refused_before_a_run_is_written(
    session, tmp_path, capsys, monkeypatch):
  monkeypatch.setattr(ray_trials, 'FREE_WAIT_S', 0.5)
  out = tmp_path / 'run'
  assert train.main(['--segments', '2', '--set', 'body.engine=c',
                     '--actors', '9', '--out', str(out)]) == 2
  assert ('--actors 9: the Ray session has 2 CPU(s) free for 9 actors'
          in capsys.readouterr().err)
  assert not out.exists()


def test_the_fitness_on_actors_runs_inside_jit_and_vmap_and_refuses_grad(
    session, local):
  import jax
  import jax.numpy as jnp
  fitness = ray_trials.make_fitness(CONFIG, 2)
  try:
    scores = np.asarray(jax.jit(fitness)(jnp.asarray(GENOMES)))
    np.testing.assert_array_equal(scores, local[0].astype(np.float32))
    batched = np.asarray(jax.vmap(fitness)(jnp.stack([GENOMES, GENOMES])))
    np.testing.assert_array_equal(batched, np.stack([scores, scores]))
    with pytest.raises(ValueError, match="has no derivatives"):
      jax.grad(lambda g: fitness(g).sum())(jnp.asarray(GENOMES))
  finally:
    ray_trials.close_all()
