"""The gait map (centipede.gait_map, centipede.map_gaits) on a tiny body in
the engine c: elites sit in the cells their descriptors name, a cell's
best never worsens, a killed or interrupted map resumes bit for bit from
its own checkpoint format, every damaged or missing file is refused in
one line with no file changed, and bad settings are refused by name."""

import copy
import hashlib
import json
import os
import pickle
import signal
import threading
import subprocess
import sys
import time

import numpy as np
import pytest

pytest.importorskip('ribs')

from centipede import analysis, engine_c, gait_map, map_gaits, rundir
from centipede.config import RunConfig

ASSIGNMENTS = ('body.n_segments=3', 'body.legs=stepping', 'body.engine=c',
               'task.n_steps=60', 'task.light_distance=10',
               'controller.oscillator=per_leg', 'controller.foot_contact=true')
CONFIG = RunConfig()
for _assignment in ASSIGNMENTS:
  CONFIG = CONFIG.with_assignment(_assignment)
# Two emitters of 6: 12 trials an iteration, 10 iterations.
SPEC = gait_map.MapSpec(bins=(5, 4), emitters=2, batch_size=6,
                        evaluations=120, min_moved_m=0.02)
FLAGS = [*(f for a in ASSIGNMENTS for f in ('--set', a)), '--bins', '5', '4',
         '--emitters', '2', '--batch-size', '6', '--evaluations', '120',
         '--min-moved', '0.02']


@pytest.fixture(scope='module')
def mapped(tmp_path_factory):
  """The tiny map run straight in this process, with the archive's elites
  after every iteration."""
  directory = tmp_path_factory.mktemp('straight')
  snapshots = []
  search = gait_map.run(
      CONFIG, SPEC, directory,
      lambda s, row, seconds: snapshots.append(
          (gait_map.elites(s.archive), row)))
  return dict(directory=directory, search=search, snapshots=snapshots)


def test_the_map_stops_at_its_budget_and_logs_every_iteration(mapped):
  search = mapped['search']
  assert search.evaluations == 120 and search.iterations == 10
  rows = (mapped['directory'] / gait_map.LOG).read_text().splitlines()
  assert rows[0].split(',') == list(gait_map.LOG_COLUMNS)
  assert [int(r.split(',')[1]) for r in rows[1:]] == list(range(12, 121, 12))
  assert len(search.archive) >= 2


def test_elites_sit_in_the_cells_their_replayed_descriptors_name(mapped):
  found = gait_map.elites(mapped['search'].archive)
  (low1, high1), (low2, high2) = SPEC.ranges
  trials = engine_c.Trials(CONFIG.body, CONFIG.task, CONFIG.controller, 1)
  record = trials.run(found['genome'])
  judged = gait_map.judge_record(CONFIG, SPEC, record)
  for row, judgement in enumerate(judged):
    # The replay gives the descriptors, objective and cost stored.
    np.testing.assert_array_equal(judgement.measures, found['measures'][row])
    assert judgement.objective == found['objective'][row]
    assert judgement.passes == found['passes'][row]
    cell = [int(np.clip(np.floor((m - low) / (high - low) * bins), 0,
                        bins - 1))
            for m, low, high, bins in zip(
                judgement.measures, (low1, low2), (high1, high2), SPEC.bins,
                strict=True)]
    assert cell == found['index'][row].tolist()
  # One elite per cell.
  assert len({tuple(i) for i in found['index']}) == len(found['index'])


def test_a_cells_best_never_worsens(mapped):
  best = {}
  for snapshot, _ in mapped['snapshots']:
    cells = {tuple(i): o for i, o in zip(snapshot['index'],
                                         snapshot['objective'], strict=True)}
    assert set(best) <= set(cells)
    for cell, objective in best.items():
      assert cells[cell] >= objective
    best = cells
  assert len(mapped['snapshots']) == 10


def figures_of_one_trial():
  trials = engine_c.Trials(CONFIG.body, CONFIG.task, CONFIG.controller, 1)
  genome = np.random.default_rng(0).uniform(-1, 1, (1, trials_genes()))
  record = trials.run(genome.astype(np.float32))
  from centipede import trial as trial_lib
  one = trial_lib.Trajectory(*(field[0] for field in record))
  return analysis.measure_while_travelling(CONFIG, 0.0, one, 0.9)


def trials_genes():
  from centipede import controller
  return controller.genome_size(CONFIG.controller, CONFIG.body.leg_hinges)


def with_gait(figures, moved, dragging=False, torso=0.0, transport=1.0,
              travel_s=1.0):
  changed = copy.deepcopy(figures)
  changed['moved_toward_light_m'] = moved
  changed['travel_s'] = travel_s
  changed['gait']['dragging'] = dragging
  changed['gait']['strides_per_leg'] = 0.0 if dragging else 2.0
  changed['gait']['torso_contact_fraction'] = torso
  changed['cost_of_transport'] = transport
  return changed


def test_every_passing_gait_ranks_above_every_failing_one():
  figures = figures_of_one_trial()
  spec = gait_map.MapSpec(min_moved_m=0.2, min_travel_share=0.5)
  cheap = gait_map.judge(with_gait(figures, 0.5, transport=0.5), spec, 1.0)
  dear = gait_map.judge(with_gait(figures, 0.5, transport=50.0), spec, 1.0)
  assert cheap.passes and dear.passes
  assert cheap.objective > dear.objective > 0
  assert cheap.cost_of_transport == 0.5
  failing = [gait_map.judge(with_gait(figures, *args), spec, 1.0) for args in (
      (0.19,), (5.0, True), (5.0, False, 0.5), (0.0, True, 0.5),
      (5.0, False, 0.0, 1.0, 0.4))]
  assert not any(f.passes for f in failing)
  assert max(f.objective for f in failing) < dear.objective
  # The nearer to passing, the higher: nearly far enough, then standing,
  # dragging with a torso down half the time.
  assert failing[0].objective > failing[3].objective >= -4
  assert min(f.objective for f in failing) > gait_map.DIVERGED_OBJECTIVE


@pytest.mark.parametrize('field, value', [
    ('descriptors', ('speed', 'wobble')), ('bins', (0, 3)),
    ('ranges', ((0.5, 0.1), (0, 1))), ('min_moved_m', -1.0),
    ('emitters', 0), ('travel_share', 1.5), ('seed', -2)])
def test_a_bad_map_spec_is_refused_by_name(field, value):
  with pytest.raises(ValueError, match=f'MapSpec.{field} '):
    gait_map.MapSpec(**{field: value})


def command(*flags):
  return [sys.executable, '-m', 'centipede.map_gaits', *flags]


def test_a_killed_map_resumes_bit_identical(mapped, tmp_path, capsys):
  killed = tmp_path / 'killed'
  process = subprocess.Popen(command(str(killed), *FLAGS),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
  deadline = time.monotonic() + 600
  log = killed / gait_map.LOG
  while time.monotonic() < deadline:
    assert process.poll() is None, process.communicate()
    if log.exists() and len(log.read_text().splitlines()) > 2:
      process.send_signal(signal.SIGKILL)
      break
    time.sleep(0.002)
  process.communicate(timeout=60)
  assert process.returncode == -signal.SIGKILL
  done = gait_map.load(killed).iterations  # log.csv is written first
  assert 1 <= done < 10
  # The resume runs the command in this process: its start is not what is
  # tested, and a second process costs a cold start.
  assert map_gaits.main([str(killed), '--threads', '2']) == 0
  progress = capsys.readouterr().err
  assert f'iteration {done} ({done + 1}/10)' in progress
  assert 'iteration 9 (10/10)' in progress and '120 evaluations' in progress
  with (np.load(mapped['directory'] / gait_map.ELITES) as straight,
        np.load(killed / gait_map.ELITES) as again):
    assert straight.files == again.files
    for name in straight.files:
      np.testing.assert_array_equal(straight[name], again[name],
                                    err_msg=name)
  ours, theirs = (gait_map.load(d).scheduler for d in (mapped['directory'],
                                                        killed))
  for mine, other in zip(ours.emitters, theirs.emitters, strict=True):
    np.testing.assert_array_equal(mine._opt.mean, other._opt.mean)


def test_a_map_resumes_only_as_itself(mapped, tmp_path, capsys):
  directory = mapped['directory']
  status = map_gaits.main([str(directory), '--bins', '4', '4'])
  assert status == 2
  assert '--bins may not change on a resume' in capsys.readouterr().err
  with pytest.raises(gait_map.MapError, match='another config'):
    gait_map.run(CONFIG.replace('task.n_steps', 61), SPEC, directory)
  wider = gait_map.MapSpec(**{**SPEC.to_dict(), 'sigma0': 0.3})
  with pytest.raises(gait_map.MapError, match=r'MapSpec.sigma0 \(0.1'):
    gait_map.run(CONFIG, wider, directory)
  (tmp_path / 'notes.txt').write_text('mine')
  with pytest.raises(gait_map.MapError, match='holds other files'):
    gait_map.run(CONFIG, SPEC, tmp_path)
  assert (tmp_path / 'notes.txt').read_text() == 'mine'


def test_the_command_names_a_bad_descriptor(tmp_path, capsys):
  status = map_gaits.main([str(tmp_path / 'm'), '--descriptors', 'speed',
                           'wobble'])
  assert status == 2
  err = capsys.readouterr().err
  assert "MapSpec.descriptors must be two of" in err and 'wobble' in err
  assert not (tmp_path / 'm').exists()


def test_a_finished_map_is_not_run_again(mapped):
  before = (mapped['directory'] / gait_map.CHECKPOINT).read_bytes()
  search = gait_map.run(CONFIG, SPEC, mapped['directory'])
  assert search.iterations == 10
  assert (mapped['directory'] / gait_map.CHECKPOINT).read_bytes() == before



# ------------------------------------------------- the study's report


@pytest.fixture
def built_study(tmp_path):
  """A gait-map study of the tiny body whose one map is built, not
  searched: 12 random genomes told to its archive as passing, with their
  own replayed descriptors and costs."""
  from experiments.gait_map import study as gait_study
  variants = tmp_path / 'variants'
  variants.mkdir()
  (variants / 'tiny.json').write_text(json.dumps(CONFIG.to_dict()))
  spec = gait_map.MapSpec(**{**SPEC.to_dict(), 'evaluations': 12})
  study = gait_study.MapStudy(tmp_path, 'tiny', variants,
                              (('tiny', (), {}),), (), 120, spec, ('tiny',))
  config = study.config('tiny')
  assert config == CONFIG
  directory = study.map_dir('tiny')
  n_genes = trials_genes()
  search, _ = gait_map.open_map(directory, config, spec, n_genes)
  genomes = np.random.default_rng(1).uniform(
      -1, 1, (12, n_genes)).astype(np.float32)
  trials = engine_c.Trials(config.body, config.task, config.controller, 1)
  judged = gait_map.judge_record(config, spec, trials.run(genomes))
  costs = np.array([j.cost_of_transport if np.isfinite(j.cost_of_transport)
                    else 10.0 + i for i, j in enumerate(judged)])
  search.archive.add(genomes, 1 / (1 + costs),
                     np.stack([j.measures for j in judged]),
                     passes=np.ones(12, bool), cost_of_transport=costs,
                     moved_m=np.array([j.moved_m for j in judged]))
  gait_map.save(directory, gait_map.Search(
      search.scheduler, 12, 1, [gait_map.log_row(search.archive, 0, 12, 1.0,
                                                 0.5)]), config, spec)
  return study


def test_the_report_replays_each_speed_columns_cheapest_elite(built_study):
  from experiments.gait_map import study as gait_study
  reports = gait_study.write_report(built_study)
  found = reports['tiny']
  elites = gait_map.elites(gait_map.load(built_study.map_dir('tiny')).archive)
  columns = sorted(set(elites['index'][:, 0].tolist()))
  assert len(found['speed_bins']) == len(columns)
  for row, column in zip(found['speed_bins'], columns, strict=True):
    mine = elites['index'][:, 0] == column
    assert row['map_cost_of_transport'] == elites['cost_of_transport'][
        mine].min()
    replayed = [int(np.clip(np.floor((value - low) / (high - low) * bins),
                            0, bins - 1))
                for value, (low, high), bins in zip(
                    (row['speed'], row['duty_factor']), SPEC.ranges,
                    SPEC.bins, strict=True)]
    cell = elites['index'][mine][np.argmin(elites['cost_of_transport'][mine])]
    assert row['cell_shift'] == np.abs(np.array(replayed) - cell).max()
    if row['stride_frequency']:
      assert row['stance_s'] == pytest.approx(
          row['duty_factor'] / row['stride_frequency'])
  standing = elites['measures'][:, 1] >= 0.5
  assert len(found['walk_bins']) == len(set(elites['index'][standing, 0]))
  for row in found['walk_bins']:
    column = elites['index'][row['elite'], 0]  # every elite here passes
    mine = standing & (elites['index'][:, 0] == column)
    assert row['map_cost_of_transport'] == elites['cost_of_transport'][
        mine].min()
  fastest = found['fastest']
  assert fastest['map_speed'] == elites['measures'][:, 0].max()
  elite_dir = built_study.map_dir('tiny') / 'fastest'
  np.testing.assert_array_equal(
      np.load(elite_dir / 'best_genome.npy'),
      elites['genome'][elites['measures'][:, 0].argmax()])
  assert rundir.read_config(elite_dir).task.n_steps == 120
  fine = json.loads((elite_dir / 'fine_replay.json').read_text())
  assert fine['training']['moved_m'] == fastest['moved_m']
  assert set(fine['fine']) >= {'moved_m', 'gait_class', 'duty_factor'}
  for name in ('results.md', 'results.csv', 'map.png', 'speed_bins.png'):
    assert (built_study.folder / name).stat().st_size > 0
  results = (built_study.folder / 'results.md').read_text()
  assert '12 evaluations in 1 iterations' in results
  figures = gait_map.archive_figures(gait_map.load(
      built_study.map_dir('tiny')).archive)
  assert f'QD score {figures["qd_score"]:.2f}' in results
  assert f'coverage {figures["coverage"]:.1%}' in results


def test_without_pyribs_the_command_names_the_extra(tmp_path, capsys,
                                                    monkeypatch):
  monkeypatch.setitem(sys.modules, 'ribs.archives', None)
  status = map_gaits.main([str(tmp_path / 'm'), *FLAGS])
  assert status == 2
  err = capsys.readouterr().err
  assert "a gait map needs ribs: pip install -e '.[qd]'" in err
  assert not (tmp_path / 'm').exists()


# ------------------------------------------- the map's files and faults


def tree_digest(directory):
  """Each file under directory (its relative path) -> its bytes' digest."""
  return {str(path.relative_to(directory)): hashlib.sha256(
      path.read_bytes()).hexdigest()
      for path in sorted(directory.rglob('*')) if path.is_file()}


@pytest.fixture
def copied(mapped, tmp_path):
  """A copy of the finished tiny map, to damage."""
  import shutil
  directory = tmp_path / 'copy'
  shutil.copytree(mapped['directory'], directory)
  return directory


def refused(directory, capsys, *flags):
  """The command's stderr on directory (checked to exit 2, in one line,
  with no file changed)."""
  before = tree_digest(directory)
  status = map_gaits.main([str(directory), '--evaluations', '144', *flags])
  err = capsys.readouterr().err
  assert status == 2, err
  assert len(err.strip().splitlines()) == 1, err
  assert err.startswith('centipede.map_gaits: error: ')
  assert tree_digest(directory) == before
  return err


@pytest.mark.parametrize('damage, message', [
    (lambda p: p.write_bytes(p.read_bytes()[:1000]), 'unreadable'),
    (lambda p: p.write_bytes(b''), 'unreadable'),
    (lambda p: p.write_bytes(os.urandom(5000)),
     'unreadable (not an npz archive'),
    (lambda p: p.write_bytes(p.read_bytes()[:-300]), 'unreadable'),
])
def test_a_damaged_checkpoint_is_refused_in_one_line(copied, capsys, damage,
                                                     message):
  damage(copied / gait_map.CHECKPOINT)
  err = refused(copied, capsys)
  assert f'{gait_map.CHECKPOINT}: {message}' in err


@pytest.mark.parametrize('name, message', [
    (gait_map.CHECKPOINT, 'holds log.csv with 10 iterations but no '
                          'checkpoint.npz'),
    (gait_map.SPEC, 'map.json: missing'),
    (gait_map.CONFIG, 'holds checkpoint.npz but no config.json'),
])
def test_a_missing_file_is_refused_in_one_line(copied, capsys, name, message):
  (copied / name).unlink()
  assert message in refused(copied, capsys)


def test_a_bad_map_json_or_config_is_refused(copied, capsys):
  (copied / gait_map.SPEC).write_text('{"bins": [')
  assert 'map.json: Expecting value' in refused(copied, capsys)
  (copied / gait_map.SPEC).write_text('{"bins": [5, 4], "wobble": 1}')
  assert "MapSpec has no field 'wobble'" in refused(copied, capsys)
  (copied / gait_map.CONFIG).write_text('[1]')
  assert 'bad config.json' in refused(copied, capsys)


def test_a_checkpoint_of_another_map_or_layout_is_refused(copied, mapped,
                                                          capsys):
  path = copied / gait_map.CHECKPOINT
  with np.load(path, allow_pickle=False) as saved:
    arrays = {name: saved[name] for name in saved.files}
  meta = json.loads(str(arrays['meta']))

  def write(**changes):
    np.savez(path, **{**arrays, 'meta': np.array(json.dumps(
        {**meta, **changes}))})

  write(version=1)
  assert 'another layout (version 1' in refused(copied, capsys)
  write(spec={**meta['spec'], 'sigma0': 0.3})
  assert 'made for another MapSpec' in refused(copied, capsys)
  write(iterations=9)
  assert 'counts do not agree' in refused(copied, capsys)
  scheduler = copy.deepcopy(meta['scheduler'])
  emitter = scheduler['v']['_emitters']['v'][0]
  emitter['class'] = 'ribs.emitters.SomethingElse'
  write(scheduler=scheduler)
  assert 'does not fit pyribs' in refused(copied, capsys)


def test_fewer_evaluations_than_done_are_refused_and_an_inexact_stop_said(
    copied, capsys):
  err = refused(copied, capsys, '--evaluations', '60')
  assert 'has done 120 evaluations, more than the 60 asked for' in err
  assert map_gaits.main([str(copied), '--evaluations', '125']) == 0
  err = capsys.readouterr().err
  assert ('--evaluations 125 is not a whole number of iterations of 12: it '
          'stops at the first that reaches it') in err
  assert gait_map.load(copied).evaluations == 132
  assert gait_map.read_spec(copied).evaluations == 125


def test_the_checkpoint_is_arrays_and_json_and_restores_exactly(mapped,
                                                                tmp_path):
  path = mapped['directory'] / gait_map.CHECKPOINT
  with np.load(path, allow_pickle=False) as saved:
    assert all(saved[name].dtype != object for name in saved.files)
    meta = json.loads(str(saved['meta']))
  assert meta['version'] == gait_map.CHECKPOINT_VERSION
  assert meta['ribs'] and meta['iterations'] == 10
  search = gait_map.load(mapped['directory'])
  # Saved again, it is the same checkpoint.
  (tmp_path / 'again').mkdir()
  gait_map.save(tmp_path / 'again', search, CONFIG, SPEC)
  with (np.load(path) as first,
        np.load(tmp_path / 'again' / gait_map.CHECKPOINT) as second):
    assert first.files == second.files
    for name in first.files:
      np.testing.assert_array_equal(first[name], second[name], err_msg=name)


def test_a_pickle_checkpoint_converts_to_the_same_search(mapped, copied,
                                                         capsys):
  search = gait_map.load(copied)
  (copied / gait_map.CHECKPOINT).unlink()
  (copied / gait_map.PICKLE_CHECKPOINT).write_bytes(pickle.dumps(
      {'version': 1, 'search': tuple(search)}))
  assert 'is a pickle of the layout before version 2' in refused(copied,
                                                                  capsys)
  assert map_gaits.main([str(copied), '--convert-pickle']) == 0
  assert not (copied / gait_map.PICKLE_CHECKPOINT).exists()
  with (np.load(mapped['directory'] / gait_map.CHECKPOINT) as first,
        np.load(copied / gait_map.CHECKPOINT) as second):
    for name in first.files:
      np.testing.assert_array_equal(first[name], second[name], err_msg=name)


def test_the_log_holds_qd_score_and_coverage(mapped, built_study):
  # On an archive of 12 passing gaits (the built study's map) ...
  archive = gait_map.load(built_study.map_dir('tiny')).archive
  found = gait_map.elites(archive)
  figures = gait_map.archive_figures(archive)
  assert found['passes'].all() and len(found['passes']) >= 2
  assert figures['passing_cells'] == len(found['passes'])
  assert figures['coverage'] == len(found['passes']) / (5 * 4)
  assert figures['qd_score'] == pytest.approx(
      np.sum(1 / (1 + found['cost_of_transport'])), rel=1e-12)
  # ... and on the searched map's, after every iteration.
  for found, row in mapped['snapshots']:
    passing = found['passes']
    assert row['passing_cells'] == passing.sum()
    assert row['coverage'] == passing.sum() / (5 * 4)
    assert row['qd_score'] == pytest.approx(
        np.sum(1 / (1 + found['cost_of_transport'][passing])), rel=1e-12)
  lines = (mapped['directory'] / gait_map.LOG).read_text().splitlines()
  last = dict(zip(lines[0].split(','), lines[-1].split(','), strict=True))
  assert float(last['qd_score']) == mapped['snapshots'][-1][1]['qd_score']
  assert float(last['coverage']) == mapped['snapshots'][-1][1]['coverage']


def test_the_heatmap_shows_each_passing_elites_cost(built_study):
  from centipede import plots
  archive = gait_map.load(built_study.map_dir('tiny')).archive
  grid = gait_map.cost_grid(archive, SPEC)
  found = gait_map.elites(archive)
  assert grid.shape == SPEC.bins
  assert np.isfinite(grid).sum() == found['passes'].sum() >= 2
  for index, cost, passes in zip(found['index'], found['cost_of_transport'],
                                 found['passes'], strict=True):
    assert (grid[tuple(index)] == cost) if passes else np.isnan(
        grid[tuple(index)])
  plt = plots.pyplot()
  figure, ax = plt.subplots()
  image = gait_map.heatmap(ax, grid, SPEC)
  np.testing.assert_array_equal(image.get_array().filled(np.nan), grid.T)
  assert ax.get_xlabel() == gait_map.DESCRIPTORS['speed'].label
  plt.close(figure)


def interrupt_during(monkeypatch, iteration, times):
  """Sends this process SIGINT `times` times while the map's iteration
  `iteration` runs (as Ctrl-C at a terminal would)."""
  real = gait_map.iterate

  def iterate(search, *args):
    if search.iterations == iteration:
      for _ in range(times):
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)  # the handler runs between bytecodes
    return real(search, *args)

  monkeypatch.setattr(gait_map, 'iterate', iterate)


main_thread_only = pytest.mark.skipif(
    threading.current_thread() is not threading.main_thread(),
    reason='signals reach the main thread only')


@main_thread_only
@pytest.mark.parametrize('times, saved', [(1, 48), (2, 36)])
def test_ctrl_c_stops_as_train_does_and_the_map_resumes(
    mapped, tmp_path, capsys, monkeypatch, times, saved):
  directory = tmp_path / 'interrupted'
  interrupt_during(monkeypatch, 3, times)
  assert map_gaits.main([str(directory), *FLAGS]) == 130
  err = capsys.readouterr().err
  assert ('stopping after the iteration in progress (Ctrl-C again to stop '
          'at once)') in err
  assert 'Traceback' not in err
  assert (f'interrupted with {saved} of 120 evaluations saved in '
          f'{directory}; continue with: python -m centipede.map_gaits '
          f'{directory}') in err
  assert gait_map.load(directory).evaluations == saved
  monkeypatch.undo()
  assert map_gaits.main([str(directory)]) == 0
  with (np.load(mapped['directory'] / gait_map.ELITES) as straight,
        np.load(directory / gait_map.ELITES) as again):
    for name in straight.files:
      np.testing.assert_array_equal(straight[name], again[name],
                                    err_msg=name)


def test_the_map_runs_in_the_configs_engine(monkeypatch, tmp_path):
  from centipede import engine_reference
  calls = []
  real = engine_reference.population_trials

  def spy(*args):
    calls.append(args[0].engine)
    return real(*args)

  monkeypatch.setattr(engine_reference, 'population_trials', spy)
  config = CONFIG.replace('body.engine', 'reference')
  spec = gait_map.MapSpec(**{**SPEC.to_dict(), 'batch_size': 2,
                             'evaluations': 4})
  search = gait_map.run(config, spec, tmp_path / 'reference')
  assert calls == ['reference'] and search.evaluations == 4
  assert json.loads((tmp_path / 'reference' / gait_map.CONFIG).read_text(
      ))['body']['engine'] == 'reference'


@pytest.mark.parametrize('algorithm', gait_map.ALGORITHMS)
def test_each_algorithm_maps_and_resumes_bit_for_bit(algorithm, tmp_path):
  spec = gait_map.MapSpec(**{**SPEC.to_dict(), 'algorithm': algorithm,
                             'evaluations': 36})
  straight = gait_map.run(CONFIG, spec, tmp_path / 'straight')
  halted = gait_map.MapSpec(**{**spec.to_dict(), 'evaluations': 12})
  gait_map.run(CONFIG, halted, tmp_path / 'resumed')
  resumed = gait_map.run(CONFIG, spec, tmp_path / 'resumed')
  assert straight.evaluations == resumed.evaluations == 36
  ours, theirs = (gait_map.elites(s.archive) for s in (straight, resumed))
  for name in ours:
    np.testing.assert_array_equal(ours[name], theirs[name], err_msg=name)
  assert len(ours['genome']) >= 1
  np.testing.assert_array_equal(straight.scheduler.ask(),
                                resumed.scheduler.ask())


def test_tensorboard_gets_each_iterations_figures(tmp_path, capsys):
  from run_files import tensorboard_scalars
  directory = tmp_path / 'board'
  flags = ['36' if flag == '120' else flag for flag in FLAGS]  # 3 iterations
  assert map_gaits.main([str(directory), *flags, '--tensorboard']) == 0
  scalars = tensorboard_scalars(directory)
  rows = (directory / gait_map.LOG).read_text().splitlines()
  header = rows[0].split(',')
  for line in rows[1:]:
    row = dict(zip(header, line.split(','), strict=True))
    step = int(row['iteration'])
    for name in ('qd_score', 'coverage', 'cells', 'passing_cells'):
      assert (f'map/{name}', step, pytest.approx(float(row[name]))) in (
          scalars), name
  assert {s for _, s, _ in scalars} == {0, 1, 2}


class ChaoticTrials:
  """A stand-in for a map's judged trials (``gait_map.Evaluate``) on
  genomes of 4 genes: every gait passes, its speed |g1| and stance |g2|
  (clipped into the grid), except that a genome whose first gene is
  positive is chaotic: changed at all (any genome that was not in the
  last batch the scheduler asked for, as a nudged replay is), it lands
  one speed cell over (the last cell's in the first)."""

  def __init__(self, spec):
    self.spec, self.asked = spec, set()

  def __call__(self, genomes):
    genomes = np.asarray(genomes, np.float32)
    if len(genomes) == self.spec.per_iteration and not self.asked & {
        g.tobytes() for g in genomes}:
      self.asked = {g.tobytes() for g in genomes}
    (low, high), _ = self.spec.ranges
    width = (high - low) / self.spec.bins[0]
    judged = []
    for g in genomes:
      speed = float(np.clip(abs(g[1]), 0, high - width))
      if g[0] > 0 and g.tobytes() not in self.asked:
        speed = (speed + width) % (high - low)
      judged.append(gait_map.Judgement(
          0.5, np.array([speed, float(np.clip(abs(g[2]), 0, 0.99))]), True,
          1.0, 0.2))
    return judged


@pytest.mark.parametrize('replays', [0, 2])
def test_an_unstable_genome_is_kept_out_of_the_archive(replays):
  spec = gait_map.MapSpec(bins=(5, 4), ranges=((0.0, 1.0), (0.0, 1.0)),
                          emitters=2, batch_size=6, evaluations=60,
                          algorithm='map_elites', sigma0=0.3,
                          stable_replays=replays)
  trials = ChaoticTrials(spec)
  search = gait_map.new_search(4, spec)
  for _ in range(spec.n_iterations):
    search = gait_map.iterate(search, trials, spec)
  found = gait_map.elites(search.archive)['genome']
  chaotic = found[:, 0] > 0
  assert (~chaotic).sum() >= 3
  if replays:
    assert not chaotic.any()
    checked = sum(row['checked'] for row in search.log)
    unstable = sum(row['unstable'] for row in search.log)
    assert 0 < unstable < checked
  else:  # the check, and nothing else, keeps them out
    assert chaotic.any()
    assert 'checked' not in search.log[-1]


def test_a_nudge_moves_every_gene_by_its_relative_size_either_way():
  genomes = np.random.default_rng(0).uniform(-2, 2, (3, 50)).astype(
      np.float32)
  nudged = gait_map.nudge(np.random.default_rng(1), genomes, 1e-6)
  change = nudged.astype(np.float64) / genomes - 1
  assert nudged.dtype == np.float32
  np.testing.assert_allclose(np.abs(change), 1e-6, rtol=0.1)
  assert (change > 0).any() and (change < 0).any()
  np.testing.assert_array_equal(
      nudged, gait_map.nudge(np.random.default_rng(1), genomes, 1e-6))


def test_a_refused_genome_reaches_its_emitter_as_not_added():
  spec = gait_map.MapSpec(bins=(5, 4), emitters=1, batch_size=4,
                          evaluations=8, stable_replays=1)
  search = gait_map.new_search(3, spec)
  genomes = search.scheduler.ask()
  search.scheduler.admit = np.array([True, False, True, False])
  search.scheduler.tell(np.full(4, 0.5), np.array(
      [[0.05, 0.1], [0.25, 0.1], [0.45, 0.6], [0.65, 0.9]]),
      passes=np.ones(4, bool), cost_of_transport=np.ones(4),
      moved_m=np.ones(4))
  found = gait_map.elites(search.archive)['genome']
  np.testing.assert_array_equal(np.sort(found, axis=0),
                                np.sort(genomes[[0, 2]], axis=0))
  assert search.scheduler.admit is None  # the next tell admits all again


def test_the_search_comparison_tables_each_maps_cells_and_costs(built_study):
  import dataclasses

  from experiments.gait_map import study as gait_study
  compared = dataclasses.replace(built_study, compared=('tiny',))
  figures = gait_study.write_comparison(compared)['tiny']
  found = gait_map.elites(gait_map.load(built_study.map_dir('tiny')).archive)
  walks = found['measures'][:, 1] >= 0.5
  assert figures['passing_cells'] == len(found['genome'])
  assert figures['walk_cells'] == walks.sum()
  grid = gait_map.cost_grid(gait_map.load(built_study.map_dir('tiny')).archive,
                            built_study.spec)
  for column, cost in figures['cheapest'].items():
    assert cost == np.nanmin(grid[column])
  for column, cost in figures['cheapest_walk'].items():
    assert cost == min(found['cost_of_transport'][walks
                                                  & (found['index'][:, 0]
                                                     == column)])
  text = (built_study.folder / 'comparison.md').read_text()
  assert f'| tiny | cma_me | 12 | 0 |  | {figures["qd_score"]:.2f} | ' in text
