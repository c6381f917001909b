"""The experiment scripts' building blocks still work (tiny settings)."""

import csv
import dataclasses
import importlib
import json
import pathlib

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import centipede
from centipede import analysis
from centipede import controller
from centipede import engine_c
from centipede import gait
from centipede.replay import replay_trial

from experiments import studylib


def load(name):
  """The experiments module of that path ('walking/study')."""
  return importlib.import_module('experiments.' + name.replace('/', '.'))


# The searches' plumbing runs on the engine c's fitness, a JAX function
# like MJX's (inside jit, vmap and scan) that needs no compile of the
# physics; that MJX's composes the same way is test_fitness.py's.
TINY_C_BODY = centipede.BodySpec(n_segments=2, engine='c')


def test_the_evolution_strategy_runs_the_fitness_inside_one_jit():
  es = load('evolution_strategy')
  fitness = centipede.make_fitness(TINY_C_BODY,
                                   centipede.TaskSpec(n_steps=20), threads=1)
  search = jax.jit(es.make_search(fitness, centipede.genome_size(),
                                  n_iterations=3, n_pairs=2, sigma=0.1,
                                  learning_rate=0.1))
  mean, history = search(jax.random.key(0))
  assert mean.shape == (centipede.genome_size(),)
  history = np.asarray(history)
  assert history.shape == (3, 2)
  assert np.all(np.isfinite(history))
  # The best of each batch is no worse than the mean it was drawn around.
  assert np.all(history[:, 1] <= history[:, 0])
  # The mean moved: each iteration's mean scores differently.
  assert len(set(history[:, 0].tolist())) == 3


def test_the_native_baseline_and_the_reference_score_the_same_trials():
  """The benchmark's (b) steps the population in lockstep, its (r) runs the
  float64 reference one genome after another: each returns every genome's
  fitness with the time, and the two agree to float32 controller
  rounding."""
  from centipede.engine_reference import CReference, run_trial_c
  benchmark = load('benchmark')
  NativePopulation = benchmark.NativePopulation
  body = centipede.BodySpec(n_segments=2)
  task = centipede.TaskSpec(n_steps=40)
  ctrl = centipede.ControllerSpec()
  genomes = np.asarray(jax.random.uniform(
      jax.random.key(1), (3, centipede.genome_size()), minval=-1, maxval=1))
  values, seconds = benchmark.time_native(NativePopulation(body, task, ctrl),
                                          genomes)
  reference, reference_s = benchmark.time_reference(
      CReference(body, task, ctrl), genomes)
  assert seconds > 0 and reference_s > 0
  assert reference.tolist() == [run_trial_c(genome, body, task).fitness
                                for genome in genomes]
  np.testing.assert_allclose(values, reference, rtol=1e-6)
  assert len(set(values.tolist())) == 3 and np.isfinite(values).all()


def test_the_c_engine_timing_splits_its_generation():
  """The benchmark's (e) times the engine c's GA generation with MuJoCo's
  steps, the trials' slices and the trials timed inside the same calls, so
  that the parts add up to the generation; its fitness is the lockstep native population's,
  in float32; the bare stepping of the same model, interleaved with it on
  each timed generation's population, gives a rate with fixed controls and
  with the trials' own."""
  benchmark = load('benchmark')
  config = centipede.RunConfig(
      body=centipede.BodySpec(n_segments=2), task=centipede.TaskSpec(
          n_steps=20), ga=centipede.GASpec(population_size=6, parent_pool=3,
                                           n_random=1))
  # The bare stepping interleaved, its steps not counted as the engine's.
  bare = benchmark.BareStepping(config, threads=1)
  evaluated = []

  def measure(genomes):
    evaluated.append(genomes)
    bare.measure(genomes)

  timing = benchmark.time_c_engine(config, threads=2, n_timed=2,
                                   after=measure)
  assert 0 < timing.physics_s < timing.physics_s + timing.trials_python_s
  assert timing.trials_python_s > 0 and timing.rest_s > 0
  assert timing.waiting_s >= 0 and timing.turn_s >= 0
  assert sum(timing.parts().values()) == pytest.approx(timing.mean_s)
  assert timing.generation_s > 0
  expected, _ = benchmark.NativePopulation(config.body, config.task).run(
      np.asarray(timing.population))
  np.testing.assert_array_equal(timing.fitness, expected.astype(np.float32))
  # Each timed generation's own population (bred anew each time) is
  # stepped bare, with the controls its trials applied.
  assert len(evaluated) == 2 and not np.array_equal(*evaluated)
  assert evaluated[0].shape == timing.population.shape
  assert len(bare._applied) == config.task.n_steps
  fixed, same_controls = bare.rates()
  assert fixed > 0 and same_controls > 0


@pytest.mark.slow
def test_the_walking_study_runs_resumes_and_tabulates(tmp_path, monkeypatch):
  """The study on a tiny variant: it trains, skips a finished run, and writes
  one results row per run and one per control of it, with the columns the
  study promises."""
  study = load('walking/study')
  tiny = studylib.Study('walking', tmp_path, (('tiny', 1),))
  (tmp_path / 'variants').mkdir()
  # The engine c: the study's loop, caches and tables are the subject, not
  # MJX (whose replays the other tests hold to C MuJoCo).
  (tmp_path / 'variants' / 'tiny.json').write_text(json.dumps({
      'body': {'n_segments': 2, 'engine': 'c'}, 'task': {'n_steps': 20},
      'controller': {'oscillator': 'clock'},
      'ga': {'population_size': 6, 'n_generations': 2, 'parent_pool': 3,
             'n_random': 1}}))
  monkeypatch.setattr(studylib, 'TRANSFER_SEGMENTS', 3)
  from centipede import parallel, rundir
  mesh = parallel.population_mesh(1)
  run_dir = tmp_path / 'runs' / 'tiny' / 'seed0'
  assert tiny.run_dir('tiny', 0) == run_dir
  assert studylib.train_run(tiny.config('tiny', 0), run_dir, mesh, 'tiny')
  log = (run_dir / rundir.LOG).read_bytes()
  # Finished: skipped, nothing rewritten.
  assert studylib.train_run(tiny.config('tiny', 0), run_dir, mesh, 'tiny')
  assert (run_dir / rundir.LOG).read_bytes() == log
  rows = study.rows(tiny)
  row, tracking, zero = rows
  assert [r['controller'] for r in rows] == ['evolved', 'tracking law',
                                             'zero network']
  assert all(set(r) == set(study.COLUMNS) for r in rows)
  # A network of zeros commands nothing: the feet stay where they stood.
  assert abs(zero['moved_m']) < 1e-3 and zero['moved_m'] != row['moved_m']
  assert tracking['moved_m'] not in (row['moved_m'], zero['moved_m'])
  controls = json.loads((run_dir / 'controls.json').read_text())
  assert controls['tracking law']['own']['engine'] == 'C MuJoCo'
  # Figures of another version of the measures are recomputed, not reused.
  for name, keys in (('evaluation.json', ('own',)),
                     ('controls.json', ('tracking law', 'own'))):
    cached = run_dir / name
    stale = json.loads(cached.read_text())
    figures = stale
    for key in keys:
      figures = figures[key]
    figures.update(analysis_version=1, moved_toward_light_m=-99.0)
    cached.write_text(json.dumps(stale))
  assert study.rows(tiny) == rows
  assert row['generations'] == 2 and row['body'] == 'rigid (paper)'
  assert row['wave_L'] in ('retrograde', 'direct', 'none')
  study.write_results(tiny, rows)
  with open(tmp_path / 'results.csv', newline='') as file:
    assert [r['controller'] for r in csv.DictReader(file)] == [
        'evolved', 'tracking law', 'zero network']
  table = (tmp_path / 'results.md').read_text()
  assert '| tiny | zero network | 1 | ' in table
  verdict = 'yes' if not study.walks([row], None) else 'no: '
  assert (f"| tiny | 1 | {row['moved_m']:.2f} | {row['duty_factor']:.2f} | "
          f'{verdict}') in table
  # Without a paper row to compare with, the cost of transport cannot pass.
  assert "CoT below the paper's" in study.walks([row], None)
  assert (tmp_path / 'results.png').read_bytes()[:4] == b'\x89PNG'
  # The headline check: the same genome in fine C MuJoCo.
  fine_replay = load('walking/fine_replay')
  result = fine_replay.replay_fine(run_dir)
  assert json.loads((run_dir / 'fine_replay.json').read_text()) == result
  assert result['body']['substeps'] == 40
  assert result['analysis_version'] == analysis.ANALYSIS_VERSION
  assert result['body']['solver'] == 'Newton'
  assert not result['body']['collision_proxies']  # rigid legs: full shapes
  assert result['training']['moved_m'] == row['moved_m']
  assert result['training_engine'] == 'C MuJoCo'  # the run's own engine
  assert set(result['fine']) == set(result['training'])
  # The flat-floor genome on a rough variant's unseen terrain (one seed).
  (tmp_path / 'variants' / 'rough.json').write_text(json.dumps({
      'task': {'terrain_amplitude': 0.02, 'terrain_feature_size': 0.05}}))
  terrain_transfer = load('walking/terrain_transfer')
  from centipede import cli
  with pytest.raises(cli.UsageError, match='tiny'):
    terrain_transfer.transfer(run_dir, 'tiny', tiny)  # a flat-floor variant
  rough = terrain_transfer.transfer(run_dir, 'rough', tiny, (101,))
  assert rough['terrain_amplitude'] == 0.02
  assert rough['analysis_version'] == analysis.ANALYSIS_VERSION
  assert rough['terrain_seeds'] == [101]
  assert rough['engine'] == 'C MuJoCo'  # the run's own engine
  [on_terrain] = rough['per_terrain']
  assert set(on_terrain) == set(result['training'])
  assert rough['mean']['moved_m'] == on_terrain['moved_m']
  assert on_terrain['moved_m'] != row['moved_m']  # not the flat floor


def test_the_verdict_says_what_the_fitness_pays_for_and_the_controller_imposes():
  study = load('walking/study')
  headline = study.criterion_kinds(study.WALKING.config(
      'combo_coupled_compliant_buehler', 0))
  paid, imposed = headline[study.DUTY]
  assert paid == ['support', 'double support']
  assert imposed == ['a Buehler reference (its stance share)']
  assert headline[study.RETROGRADE] == ([], [
      'lag sign held (wave retrograde)'])
  assert headline[study.ANTIPHASE][1] == [
      'sides offset (sides antiphase)',
      'sides offset (leg phases half a cycle apart)']
  assert headline[study.TORSO] == (['torso contact'], [])
  assert headline[study.TRANSPORT] == (['energy'], [])
  assert headline[study.NOT_DRAGGING] == (['double support'], [])
  paper = study.criterion_kinds(study.WALKING.config('paper', 0))
  assert all(kinds == ([], []) for label, kinds in paper.items()
             if label != study.MOVED)
  row = {'duty_factor': 0.6, 'dragging': False, 'wave_L': 'retrograde',
         'wave_R': 'retrograde', 'wave_consistency_L': 0.9,
         'wave_consistency_R': 0.8, 'antiphase_fraction': 1.0,
         'torso_contact_fraction': 0.0, 'moved_m': 1.5,
         'cost_of_transport': 5.0, 'wave_L_N50': 'retrograde',
         'wave_R_N50': 'none', 'moved_m_N50': 1.0}
  walks, own, paid, imposed = study.verdict_cells(
      [row], 10.0, study.WALKING.config('combo_coupled_compliant_buehler', 0))
  assert walks == 'no: N50 retrograde both sides'
  assert own == 'N50 moved >= 0.3 m'
  assert 'torso <= 0.05 (torso contact)' in paid
  assert 'retrograde both sides (lag sign held (wave retrograde))' in imposed
  assert study.walks([{**row, 'dragging': True}], 10.0)[0] == 'not dragging'
  assert [label for label, _ in study.bar_checks([row], 10.0)] == list(
      study.BAR)
  # A control whose feet never lift has no wave to measure: it fails those
  # criteria instead of breaking the table.
  still = {**row, 'wave_consistency_L': None, 'wave_consistency_R': None,
           'antiphase_fraction': None, 'wave_L': 'none', 'dragging': True}
  assert study.walks([still], 10.0) == [
      study.NOT_DRAGGING, study.RETROGRADE, study.CONSISTENT, study.ANTIPHASE,
      study.RETROGRADE_N50]
  with pytest.raises(ValueError, match=r"control must be one of .*'nothing'"):
    study.control_trial(study.WALKING.config('clock', 0), None, 'nothing')


def test_the_fine_replay_keeps_the_sliding_foot_and_checks_the_bar():
  fine_replay = load('walking/fine_replay')
  compliant = fine_replay.fine_body(
      centipede.BodySpec(leg_spring_stiffness=400.0))
  assert compliant.collision_proxies and compliant.substeps == 40
  walking = {'duty_factor': 0.55, 'wave_L': 'retrograde',
             'wave_R': 'retrograde', 'moved_m': 1.0}
  assert fine_replay.still_walks(walking, walking) == []
  assert fine_replay.still_walks(walking, {**walking, 'moved_m': 1.4}) == [
      'distance within 25% of the training physics']
  wheeling = {**walking, 'duty_factor': 0.2, 'wave_R': 'direct'}
  assert fine_replay.still_walks(wheeling, walking) == [
      'duty factor >= 0.5', 'retrograde both sides']


@pytest.fixture(scope='module')
def tiny_c_fitness():
  """The 2-segment, 20-step fitness (engine c), and the same jitted."""
  fitness = centipede.make_fitness(TINY_C_BODY,
                                   centipede.TaskSpec(n_steps=20), threads=1)
  return fitness, jax.jit(fitness)


@pytest.mark.parametrize('name', ['Open_ES', 'SimpleGA'])
def test_evosax_drives_the_fitness_inside_one_jit_and_beats_standing_still(
    name, tiny_c_fitness):
  search_lib = load('evosax_search')
  fitness, jitted = tiny_c_fitness
  n_genes = centipede.genome_size()
  # A search std as wide as the initial genes': 32 trials close to one
  # random genome would all barely move in 20 steps.
  algorithm = search_lib.make_algorithm(name, 8, n_genes, sigma=1.0,
                                        learning_rate=0.05)
  search = jax.jit(search_lib.make_search(algorithm, fitness, n_genes,
                                          n_generations=4))
  best_genome, best, history = search(jax.random.key(0))
  history = np.asarray(history)
  assert history.shape == (4,)
  assert np.all(np.diff(history) <= 0)  # the best so far never worsens
  assert float(best) == history[-1]
  # Standing still: no torque at all (the zero genome), the creature stays
  # where it settled.
  standing_still, replayed = np.asarray(
      jitted(jnp.stack([jnp.zeros(n_genes), best_genome])))
  assert float(best) < standing_still - 0.1, (float(best), standing_still)
  # The genome returned is the one that scored best.
  assert replayed == pytest.approx(float(best), rel=1e-5)


@pytest.mark.slow
def test_the_speed_study_trains_each_target_and_tabulates(tmp_path):
  """The speed study on a tiny variant and two targets: each run trains
  with its target speed in the fitness, and the table and figure give the
  speed reached and how the legs step."""
  speed = load('speed/study')
  (tmp_path / 'variants').mkdir()
  (tmp_path / 'variants' / 'tiny.json').write_text(json.dumps({
      'body': {'n_segments': 2}, 'task': {'n_steps': 60, 'energy_cost': 0.5},
      'controller': {'oscillator': 'clock'},
      'ga': {'population_size': 6, 'n_generations': 2, 'parent_pool': 3,
             'n_random': 1}}))
  tiny = speed.study_of('tiny', (0.05, 0.2), 1, tmp_path, tmp_path / 'variants')
  from centipede import cli, parallel, rundir
  with pytest.raises(cli.UsageError, match=r"--only \['v0\.30'\]"):
    studylib.planned_runs(tiny, ['v0.30'])
  mesh = parallel.population_mesh(1)
  for name, seed in studylib.planned_runs(tiny):
    assert studylib.train_run(tiny.config(name, seed),
                              tiny.run_dir(name, seed), mesh, 'tiny')
  config = rundir.read_config(tiny.run_dir('v0.20', 0))
  assert config.task.target_speed == 0.2 and config.body.engine == 'c'
  rows = speed.rows(tiny)
  assert [row['target_speed'] for row in rows] == [0.05, 0.2]
  assert all(set(row) == set(speed.COLUMNS) for row in rows)
  for row in rows:
    assert row['speed'] == pytest.approx(row['moved_m'] / 1.0)
    assert row['speed_error'] == pytest.approx(
        row['speed'] / row['target_speed'] - 1)
  figures = speed.evaluate(tiny.run_dir('v0.05', 0))
  assert figures['stepping']['speed_m_s'] == rows[0]['speed']
  assert figures['analysis_version'] == analysis.ANALYSIS_VERSION
  speed.write_results(tiny, rows)
  with open(tmp_path / 'results.csv', newline='') as file:
    assert [float(r['target_speed']) for r in csv.DictReader(file)] == [
        0.05, 0.2]
  table = (tmp_path / 'results.md').read_text()
  assert 'runs hold their target within 15%' in table
  assert (tmp_path / 'results.png').read_bytes()[:4] == b'\x89PNG'


def test_the_speed_study_says_which_figure_carries_the_speed():
  """Stride length growing as speed^0.7 and frequency as speed^0.3 carry
  70 % and 30 % of a change of speed; a swing time 10 % off at one target
  is a 10 % spread."""
  speed = load('speed/study')
  speeds = (0.1, 0.2, 0.4)
  rows = [{'target_speed': v, 'speed': v, 'stride_length': 0.5 * v ** 0.7,
           'stride_frequency': 2 * v ** 0.3, 'swing_s': swing,
           'stance_s': 1 / v}
          for v, swing in ((0.1, 0.3), (0.2, 0.33), (0.4, 0.3))]
  assert speed.log_slope(rows, 'stride_length') == pytest.approx(0.7)
  assert speed.log_slope(rows, 'stride_frequency') == pytest.approx(0.3)
  assert speed.log_slope(rows, 'stance_s') == pytest.approx(-1.0)
  assert speed.log_slope(rows[:2], 'stance_s') is None
  assert speed.swing_spread(rows, speeds) == pytest.approx(0.1)
  assert speed.swing_spread(rows[:1], speeds) is None


def test_the_emergence_study_holds_no_gait_prior(tmp_path):
  """Every variant of the emergence study is free of the gait's priors,
  and a variant with one is refused, naming it."""
  emergence = load('emergence/study')
  study = emergence.EMERGENCE
  from centipede import cli
  plan = studylib.planned_runs(study)
  assert {name for name, _ in plan} >= {
      'crank_network', 'crank_oscillator', 'stepping_network',
      'stepping_oscillator'}
  for name, seed in plan:
    config = study.config(name, seed)
    assert emergence.priors(config) == []
    assert config.ga.strategy == 'SNES' and config.body.engine == 'c'
  assert study.config('stepping_network', 0).body.legs == 'stepping'
  (tmp_path / 'variants').mkdir()
  (tmp_path / 'variants' / 'built_in.json').write_text(json.dumps({
      'controller': {'oscillator': 'clock', 'wave': 'retrograde'},
      'task': {'support_cost': 1.0}}))
  with pytest.raises(cli.UsageError, match=r"controller.wave 'retrograde'"
                                           r".*task.support_cost 1.0"):
    dataclasses.replace(study, folder=tmp_path).config('built_in', 0)


def test_an_emergence_variant_may_change_the_studys_search(tmp_path):
  """A variant's file is laid over the paper's defaults with SETTINGS: what
  it sets of the search wins, the rest of SETTINGS holds."""
  emergence = load('emergence/study')
  (tmp_path / 'variants').mkdir()
  (tmp_path / 'variants' / 'longer.json').write_text(json.dumps({
      'ga': {'n_generations': 1200}, 'task': {'light_distance': 10.0}}))
  study = dataclasses.replace(emergence.EMERGENCE, folder=tmp_path)
  config = study.config('longer', 3)
  assert config.ga.n_generations == 1200 and config.seed == 3
  assert config.task.light_distance == 10.0
  assert config.ga.strategy == 'SNES' and config.ga.population_size == 40
  assert config.body.engine == 'c'


def test_the_emergence_table_names_what_an_oscillator_builds_in():
  """The coupled chain builds a wave (its coupling targets a lag) and
  antiphase (its reset); the per-leg oscillators and no oscillator build
  neither. The controls change only the gene they name."""
  emergence = load('emergence/study')
  config = emergence.EMERGENCE.config('stepping_weak_far_oscillator', 0)
  assert emergence.structure(config) == (
      'wave by coupling, antiphase by reset')
  assert emergence.structure(config.replace(
      'controller.oscillator', 'none')) == 'none'
  per_leg = config.replace('controller.oscillator', 'per_leg')
  assert emergence.structure(per_leg) == 'none'
  hinges = config.body.leg_hinges
  genome = np.random.default_rng(0).normal(
      size=controller.genome_size(config.controller, hinges)).astype(
          np.float32)
  lag = controller.gene_index(config.controller, 'lag', hinges)
  zeroed = emergence.control_genome(config, genome, 'lag zeroed')
  negated = emergence.control_genome(config, genome, 'lag negated')
  assert zeroed[lag] == 0 and negated[lag] == -genome[lag]
  for changed in (zeroed, negated):
    assert np.array_equal(np.delete(changed, lag), np.delete(genome, lag))
  genome = np.random.default_rng(1).normal(size=controller.genome_size(
      per_leg.controller, hinges)).astype(np.float32)
  no_feedback = emergence.control_genome(per_leg, genome, 'feedback zeroed')
  _, sigma = controller.feedback(no_feedback, per_leg.controller, hinges)
  assert sigma == 0
  silent = emergence.control_genome(per_leg, genome, 'network zeroed')
  assert not np.any(controller.unpack(silent, per_leg.controller,
                                      hinges).w1)


# A row of the emergence table that meets the bar and is a coordinated
# stepping gait, a walk.
WALKER = {
    'duty_factor': 0.55, 'wave_L': 'direct', 'wave_R': 'direct',
    'wave_consistency_L': 0.7, 'wave_consistency_R': 0.65,
    'antiphase_fraction': 0.8, 'forward_swing_contact_fraction': 0.05,
    'torso_contact_fraction': 0.01, 'dragging': False, 'moved_m': 0.7,
    'wave_L_N50': 'direct', 'wave_R_N50': 'retrograde'}


def test_the_emergence_bar_needs_every_criterion():
  emergence = load('emergence/study')
  walker = WALKER
  assert emergence.meets_bar(walker)
  for column, bad in (('duty_factor', 0.45), ('wave_R', 'retrograde'),
                      ('wave_L', 'none'), ('wave_consistency_R', 0.5),
                      ('antiphase_fraction', 0.7),
                      ('torso_contact_fraction', 0.06), ('dragging', True),
                      ('moved_m', 0.5), ('wave_L_N50', 'none')):
    assert not emergence.meets_bar({**walker, column: bad}), column
    assert len(emergence.bar_misses({**walker, column: bad})) == 1, column
  assert emergence.bar_misses(walker) == []
  assert len(emergence.BAR) == 8
  sliding = {**walker, 'duty_factor': 0.0, 'moved_m': 2.0}
  standing = {**sliding, 'moved_m': 0.1}
  assert emergence.bar_misses(standing) == ['stance >= 0.5',
                                            'moved >= 0.6 m']
  runs = [{**standing, 'seed': 0}, {**sliding, 'seed': 1},
          {**sliding, 'moved_m': 1.0, 'seed': 2}]
  assert emergence.closest_run(runs)['seed'] == 1
  assert emergence.closest_run([]) is None


def test_a_coordinated_stepping_gait_is_a_walk_or_a_run_by_its_stance():
  emergence = load('emergence/study')
  gait = {**WALKER, 'duty_factor': 0.3, 'wave_L_N50': 'none'}
  assert emergence.gait_class(gait) == 'run'
  assert emergence.gait_class({**gait, 'duty_factor': 0.5}) == 'walk'
  for column, bad in (('wave_R', 'retrograde'), ('wave_L', 'none'),
                      ('wave_consistency_L', 0.5),
                      ('antiphase_fraction', 0.7),
                      ('forward_swing_contact_fraction', 0.2),
                      ('forward_swing_contact_fraction', None),
                      ('torso_contact_fraction', 0.06), ('dragging', True),
                      ('moved_m', 0.5)):
    assert emergence.gait_class({**gait, column: bad}) == 'none', column
  # The class asks nothing of 50 segments, unlike the bar.
  assert len(emergence.COORDINATED) == 7


@pytest.mark.slow
def test_the_emergence_study_trains_and_tabulates(tmp_path):
  """The emergence study on a tiny stepping-legs variant, two generations
  of evosax's SNES in the engine c: the run trains, replays on 50
  segments, and its row has the issue's columns and the bar's verdict."""
  emergence = load('emergence/study')
  (tmp_path / 'variants').mkdir()
  (tmp_path / 'variants' / 'tiny.json').write_text(json.dumps({
      'body': {'n_segments': 2, 'legs': 'stepping'},
      'task': {'n_steps': 40, 'torso_contact_cost': 2.0},
      'controller': {'oscillator': 'coupled', 'foot_contact': True}}))
  study = dataclasses.replace(
      emergence.EMERGENCE, folder=tmp_path, plan=(('tiny', 1),),
      settings=('body.engine=c', 'ga.strategy=SNES', 'ga.population_size=6',
                'ga.n_generations=2'))
  from centipede import parallel, rundir
  mesh = parallel.population_mesh(1)
  (name, seed), = studylib.planned_runs(study)
  assert studylib.train_run(study.config(name, seed),
                            study.run_dir(name, seed), mesh, 'tiny')
  with np.load(study.run_dir(name, seed) / rundir.CHECKPOINT) as saved:
    assert any(key.startswith(rundir.STRATEGY) for key in saved.files)
  row, zeroed, negated = emergence.rows(study)
  assert [r['controller'] for r in (row, zeroed, negated)] == [
      'evolved', 'lag zeroed', 'lag negated']
  assert row['structure'] == 'wave by coupling, antiphase by reset'
  assert zeroed['moved_m'] != row['moved_m'] != negated['moved_m']
  assert zeroed['wall_s'] is None
  controls = json.loads((study.run_dir(name, seed) / 'controls.json')
                        .read_text())
  assert controls['lag zeroed']['own']['travel_share'] == (
      emergence.TRAVEL_SHARE)
  assert set(row) == set(emergence.COLUMNS)
  assert row['optimiser'] == 'SNES' and row['legs'] == 'stepping'
  assert row['light_m'] == 2.0
  assert row['forward_slide_fraction'] is None or (
      0 <= row['forward_slide_fraction'] <= 1)
  assert row['meets_bar'] is emergence.meets_bar(row)
  assert row['gait_class'] == emergence.gait_class(row)
  assert row['forward_swing_contact_fraction'] is None or (
      0 <= row['forward_swing_contact_fraction'] <= 1)
  figures = emergence.evaluate(study.run_dir(name, seed))
  assert figures['N50']['n_segments'] == 50
  assert figures['own']['travel_share'] == emergence.TRAVEL_SHARE
  assert row['slip_to_speed'] is None or row['slip_to_speed'] >= 0
  assert emergence.slip_to_speed({'contact_slip_median_m_s': 0.1,
                                  'mean_head_speed_m_s': 0.4}) == 0.25
  assert emergence.slip_to_speed({'contact_slip_median_m_s': None,
                                  'mean_head_speed_m_s': 0.4}) is None
  assert 0 < figures['own']['travel_s'] <= figures['own']['duration_s'] + 1e-9
  # The robust verdict: seven replays, five from drawn phases, which
  # start the coupled chain elsewhere than its lag's wave.
  replays = studylib.robust_replays(study.run_dir(name, seed),
                                    emergence.TRAVEL_SHARE)
  assert list(replays) == [*(f'start {k}' for k in range(5)),
                           'friction x0.9', 'friction x1.1']
  assert len({replay['moved_m'] for replay in replays.values()}) == 7
  for column in emergence.ROBUST:
    assert row[f'{column}_robust'] in (
        *gait.NEIGHBOUR_CLASSES, 'walk', 'run', studylib.UNSETTLED)
    assert row[f'{column}_agree'].endswith('/7')
  assert zeroed['gait_class_robust'] is None
  emergence.write_results(study, [row, zeroed, negated])
  table = (tmp_path / 'results.md').read_text()
  assert '| tiny | 1 |' in table and 'cost (min)' in table
  assert f"{row['gait_class_robust']} {row['gait_class_agree']}" in table
  assert '| tiny | 0 | lag negated |' in table  # the controls' table
  assert 'Closest to the bar: tiny seed 0 (`runs/tiny/seed0`)' in table


@pytest.mark.parametrize('values, verdict', [
    (['run'] * 4 + ['none'] * 3, ('run', '4/7')),
    (['alternation'] * 7, ('alternation', '7/7')),
    (['run'] * 3 + ['none'] * 2 + ['walk'] * 2, (studylib.UNSETTLED, '3/7')),
    (['none', 'run', 'run'], ('run', '2/3')),
    (['none', 'run', 'walk'], (studylib.UNSETTLED, '1/3')),
])
def test_a_class_counts_where_four_of_seven_replays_agree(values, verdict):
  assert studylib.robust_verdict(values) == verdict


def test_the_robust_replays_start_the_phases_anew_and_change_the_friction():
  config = centipede.RunConfig().replace('controller.oscillator', 'per_leg')
  conditions = studylib.robust_conditions(config)
  assert [label for label, _ in conditions] == [
      'start 0', 'start 1', 'start 2', 'start 3', 'start 4',
      'friction x0.9', 'friction x1.1']
  assert [c.controller.start_phase_seed for _, c in conditions] == [
      0, 1, 2, 3, 4, -1, -1]
  assert [c.body.friction for _, c in conditions][-2:] == [0.9, 1.1]
  assert {c.body.engine for _, c in conditions} == {studylib.ROBUST_ENGINE}
  # No phases of its own to start: the plain replay and the two frictions.
  plain = studylib.robust_conditions(centipede.RunConfig())
  assert [label for label, _ in plain] == ['plain', 'friction x0.9',
                                           'friction x1.1']
  assert studylib.robust_rows(config, np.zeros((0, 8), np.float32)) == []


def test_a_study_stops_at_a_bad_run_with_one_line(tmp_path, capsys):
  """studylib.train_all, every study's loop: a run whose config cannot be
  made ends the loop with status 2 and one line, before any later run."""
  from centipede import cli

  def bad():
    raise cli.UsageError('variant nope: no such file')

  def never():
    raise AssertionError('a run after the bad one was started')

  runs = [(bad, tmp_path / 'a', 'nope'), (never, tmp_path / 'b', 'later')]
  assert studylib.train_all(runs, None, 'study.py') == 2
  assert capsys.readouterr().err.strip() == (
      'study.py: error: variant nope: no such file')
  assert studylib.train_all([], None, 'study.py') is None


def test_the_standing_check_spreads_the_feet_and_finds_what_holds_a_body():
  standing = load('standing')
  alternating = standing.feet_down_set(4, 4)
  assert alternating == {(0, 0), (1, 1), (2, 0), (3, 1)}
  assert standing.feet_down_set(4, 2) == {(0, 0), (3, 1)}
  assert len(standing.feet_down_set(4, 6)) == 6
  assert alternating < standing.feet_down_set(4, 6)
  assert standing.feet_down_set(4, 0) == set()

  light = centipede.BodySpec(n_segments=2, legs='stepping')
  heavy = centipede.BodySpec(n_segments=2, legs='stepping', torso_mass=0.4)
  on_all, on_none = standing.stand(light, 4, 1.0), standing.stand(light, 0, 1.0)
  assert not on_all.torso_touches and on_all.clearance_m > 0.01
  assert on_none.torso_touches
  assert standing.stand(heavy, 4, 1.0).clearance_m < on_all.clearance_m

  stands = [standing.Stand(k, 0.01, touches) for k, touches in
            ((4, False), (3, False), (2, True), (1, False), (0, True))]
  assert standing.held_from(stands) == 3
  assert standing.held_from([standing.Stand(4, 0.0, True)]) is None
  with pytest.raises(ValueError, match='legs'):
    standing.stand(centipede.BodySpec(n_segments=2), 2)
  with pytest.raises(ValueError, match='feet_down=5'):
    standing.stand(light, 5)


def test_the_hip_speed_check_sorts_every_leg_step_and_reads_the_hips(
    tmp_path):
  hip_speed = load('hip_speed')
  from centipede import rundir
  body = centipede.BodySpec(n_segments=2, legs='stepping', engine='c')
  config = centipede.RunConfig(body=body,
                               task=centipede.TaskSpec(n_steps=60))
  genome = np.asarray(jax.random.normal(
      jax.random.key(3), (centipede.genome_size(config.controller,
                                                body.leg_hinges),)),
      np.float32)
  _, trajectory = replay_trial(genome, config)

  kinds = hip_speed.step_kinds(config, trajectory)
  assert list(kinds) == list(hip_speed.KINDS)
  assert (sum(k.astype(int) for k in kinds.values()) == 1).all()
  assert (kinds['in the air'] == ~trajectory.leg_contact).all()

  # Hips that turn at a known speed: every kind reads that speed.
  ramp = np.broadcast_to(1.5 * body.control_dt * np.arange(60)[:, None, None],
                         trajectory.leg_angles.shape)
  rows = hip_speed.hip_speeds(config, trajectory._replace(leg_angles=ramp))
  assert [row.kind for row in rows] == list(hip_speed.KINDS)
  assert sum(row.steps for row in rows) == ramp.size
  for row in rows:
    if row.steps:
      assert row.median_rad_s == pytest.approx(1.5)
      assert row.of_free_speed == pytest.approx(
          1.5 * body.hip_damping / body.torque_limit)
  undamped = config.replace('body.hip_damping', 0.0)
  assert all(row.of_free_speed is None
             for row in hip_speed.hip_speeds(undamped, trajectory))
  with pytest.raises(ValueError, match='1 steps'):
    hip_speed.hip_speeds(config, trajectory._replace(
        leg_angles=trajectory.leg_angles[:1]))

  # From a run directory, with a field changed for the replay.
  rundir.write_config(tmp_path, config)
  np.save(tmp_path / rundir.BEST_GENOME, genome)
  replayed, rows = hip_speed.run_hip_speeds(
      tmp_path, ['body.hip_damping=0.06'], travel_share=1.0)
  assert replayed.body.hip_damping == 0.06
  assert 0 < replayed.task.n_steps <= 60
  assert sum(row.steps for row in rows) == replayed.task.n_steps * 2 * 2


def test_every_committed_evaluation_is_of_the_current_analysis():
  """Each evaluation.json committed under experiments/ (a study's cached
  figures, and ``centipede.evaluate``'s eval/ folders) was written by the
  current version of the measures, so no table or README quotes figures
  of an older one."""
  from centipede import analysis
  root = pathlib.Path(studylib.__file__).parent
  found = sorted(root.rglob('evaluation.json'))
  assert len(found) > 50
  stale = []
  for path in found:
    figures = json.loads(path.read_text())
    written = figures.get('analysis_version',
                          figures.get('own', {}).get('analysis_version'))
    if written != analysis.ANALYSIS_VERSION:
      stale.append(f'{path.relative_to(root)}: {written}')
  assert stale == []


def test_the_gait_fidelity_check_compares_a_genome_with_the_fine_reference(
    tmp_path):
  """A run's best genome in the fine reference and at two settings: the
  settings' figures differ from the reference's, and a setting agrees when
  its stance and sliding share are both within the tolerance."""
  gait_fidelity = load('gait_fidelity')
  from run_files import build_run
  config = centipede.RunConfig(
      body=centipede.BodySpec(n_segments=2, legs='stepping', engine='c'),
      task=centipede.TaskSpec(n_steps=40),
      ga=centipede.GASpec(population_size=6, parent_pool=3, n_random=1))
  run_dir = build_run(tmp_path / 'run', config, 1)
  settings = [gait_fidelity.Setting(3, 4), gait_fidelity.Setting(12, 4)]
  fine, candidates = gait_fidelity.compare(run_dir, settings)
  assert list(candidates) == settings
  assert candidates[settings[0]]['moved_m'] != fine['moved_m']
  row = {'duty_factor': 0.30, 'slip_fraction': 0.20}
  assert gait_fidelity.agrees(row, {'duty_factor': 0.34,
                                    'slip_fraction': 0.16})
  assert not gait_fidelity.agrees(row, {'duty_factor': 0.36,
                                        'slip_fraction': 0.20})
  assert not gait_fidelity.agrees(row, {'duty_factor': 0.30,
                                        'slip_fraction': None})
  with pytest.raises(Exception, match='SUBSTEPS:ITERATIONS'):
    gait_fidelity.parse_setting('twelve')


def test_the_python_between_physics_stand_ins_replace_the_physics():
  """Each stand-in for the engine's physics returns the velocities' shape
  (P, S, nv) without stepping, so that a trial through it stands still."""
  between = load('python_between_physics')
  body = centipede.BodySpec(n_segments=2, engine='c')
  task = centipede.TaskSpec(n_steps=5)
  trials = engine_c.Trials(body, task, threads=1)
  genomes = np.ones((3, controller.genome_size()), np.float32)
  engine = trials.engine(3)
  stand_ins = between.physics_stand_ins(engine, 3)
  assert list(stand_ins) == ['none'] + [f'a {mb} MB sweep'
                                        for mb in between.SWEEPS_MB]
  for physics in stand_ins.values():
    engine._physics = physics
    trajectory = trials.run(genomes)
    np.testing.assert_array_equal(trajectory.qpos,
                                  np.broadcast_to(trajectory.qpos[:, :1],
                                                  trajectory.qpos.shape))
    assert physics(engine.batch, 4).shape == (3, 4, engine.compiled.model.nv)
