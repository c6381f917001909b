"""The gait map (centipede.gait_map, centipede.map_gaits) on a tiny body in
the engine c: elites sit in the cells their descriptors name, a cell's
best never worsens, a killed map resumes bit for bit, and bad settings
are refused by name."""

import copy
import json
import signal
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
      lambda s: snapshots.append(gait_map.elites(s.archive)))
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
  for snapshot in mapped['snapshots']:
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
  done = gait_map.load(killed).iterations
  assert 2 <= done < 10
  # The resume runs the command in this process: its start is not what is
  # tested, and a second process costs a cold start.
  assert map_gaits.main([str(killed), '--threads', '2']) == 0
  progress = capsys.readouterr().err
  assert f'iteration {done}: ' in progress
  assert 'iteration 9: 120/120 evaluations' in progress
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
  study = gait_study.MapStudy(tmp_path, 'tiny', variants, (('tiny', ()),),
                              (), 120, spec)
  config = study.config('tiny')
  assert config == CONFIG
  directory = study.map_dir('tiny')
  n_genes = trials_genes()
  search = gait_map.open_map(directory, config, spec, n_genes)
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
                                                 0.5)]))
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
  assert '12 evaluations in 1 iterations' in (
      built_study.folder / 'results.md').read_text()


def test_without_pyribs_the_command_names_the_extra(tmp_path, capsys,
                                                    monkeypatch):
  monkeypatch.setitem(sys.modules, 'ribs.archives', None)
  status = map_gaits.main([str(tmp_path / 'm'), *FLAGS])
  assert status == 2
  err = capsys.readouterr().err
  assert "a gait map needs ribs: pip install -e '.[qd]'" in err
  assert not (tmp_path / 'm').exists()
