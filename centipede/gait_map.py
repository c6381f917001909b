"""Gait maps: the most economical gait in each cell of a grid of gait
descriptors, by quality-diversity search in pyribs (the ``qd`` extra):
CMA-ME (Fontaine et al. 2020), CMA-MAE (Fontaine & Nikolaidis 2023) or
MAP-Elites (Mouret & Clune 2015), with Gaussian or iso+line (Vassiliades &
Mouret 2018) variation (``MapSpec.algorithm``).

    spec = gait_map.MapSpec(evaluations=50_000)
    gait_map.run(config, spec, 'maps/per_leg')    # starts or resumes
    archive = gait_map.load('maps/per_leg').archive

Every genome is one trial of config (a RunConfig) in its engine
(``config.body.engine``, through ``engines``), measured as the studies
measure a run (``analysis.measure_while_travelling``: while the head
travels). Its descriptors (``DESCRIPTORS``; by default the head's speed
toward the light in body lengths per second and the slip-aware stance duty
factor) name its cell; its objective is its cost of transport (the driven
hinges' positive work over weight times distance), lower better. A gait
passes when it is not dragging, keeps its torsos up, moves at least
MapSpec.min_moved_m and travels for at least MapSpec.min_travel_share of
the trial (a lurch that stops is no gait of the speed it had); one that
fails ranks below every gait that passes (``judge``), so it holds a cell
only until a passing gait lands there, and the map's figures show passing
gaits alone: its QD score is the sum of 1 / (1 + cost of transport) over
the cells a passing gait holds, its coverage their share of the cells.
A genome enters the archive only if its cell and verdict hold when it is
tried again with its genes nudged at the level of the rounding
(``MapSpec.stable_replays``, ``unstable_rows``): a chaotic gait's one
trial names a cell that another CPU's rounding does not give back.

A map lives in a directory (``centipede.rundir``'s files where they are
the same): config.json (the trials' RunConfig), map.json (the MapSpec),
checkpoint.npz (the search: the archive, the emitters and their random
states as arrays and JSON, ``centipede.snapshot``, with the counts and the
log; read with allow_pickle=False), log.csv (one row an iteration, written
from the checkpoint), elites.npz (the archive's elites) and
provenance.jsonl (where and with what each start and resume ran,
``centipede.provenance``). Every file is written atomically after every
iteration, the checkpoint last: a killed map resumes from its last
checkpoint and ends with the archive it would have had, bit for bit. A
directory that cannot serve (a damaged or missing file, another config or
MapSpec, a smaller budget than done) raises ``MapError`` in one line
before any file is written.
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import io
import json
import os
import pathlib
import time
import zipfile
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from centipede import analysis, cli, engines, extras, gait, provenance
from centipede import rundir
from centipede import fitness as fitness_lib
from centipede import progress as progress_lib
from centipede import snapshot
from centipede import trial as trial_lib
from centipede.config import RunConfig

CONFIG = rundir.CONFIG
SPEC = 'map.json'
CHECKPOINT = rundir.CHECKPOINT
LOG = rundir.LOG
ELITES = 'elites.npz'
# The checkpoint of maps made before CHECKPOINT_VERSION 2: a pickle of
# pyribs objects, read only by convert_pickle_checkpoint.
PICKLE_CHECKPOINT = 'checkpoint.pkl'
MAP_FILES = (CONFIG, SPEC, CHECKPOINT, LOG, ELITES, PICKLE_CHECKPOINT)
# The checkpoint's layout; another is refused, never misread.
CHECKPOINT_VERSION = 2
# The checkpoint's entry of counts, log and scheduler tree (JSON); the
# scheduler's arrays are STATE_PREFIX + snapshot's names.
META = 'meta'
STATE_PREFIX = 'state_'
LOG_COLUMNS = ('iteration', 'evaluations', 'cells', 'passing_cells',
               'qd_score', 'coverage', 'best_cost_of_transport',
               'passing_share', 'checked', 'unstable', 'wall_s')
ALGORITHMS = ('cma_me', 'cma_mae', 'map_elites', 'map_elites_line')


class Descriptor(NamedTuple):
  """One gait descriptor: its name, its axis label, and its value in a
  trial's ``analysis.measure`` figures (None where the trial has none)."""

  name: str
  label: str
  value: Callable[[dict[str, Any]], float | None]


DESCRIPTORS = {d.name: d for d in (
    Descriptor('speed', 'speed toward the light (body lengths/s)',
               lambda f: f['body_lengths_per_s']),
    Descriptor('duty_factor', 'stance duty factor (slip-aware)',
               lambda f: f['gait']['mean_duty_factor']),
    Descriptor('stride_frequency', 'stride frequency (Hz)',
               lambda f: f['stepping']['stride_frequency_hz']),
    Descriptor('antiphase_fraction', 'pairs in antiphase (share)',
               lambda f: f['gait']['antiphase_fraction']),
    Descriptor('wave_lag', 'wave lag (cycles per segment)',
               lambda f: f['stepping']['wave_lag']),
)}


@dataclasses.dataclass(frozen=True)
class MapSpec:
  """A gait map's static settings.

  Attributes:
    descriptors: the names of the two DESCRIPTORS that span the grid.
    bins: cells along each descriptor.
    ranges: (low, high) of each descriptor; a value outside falls in the
      edge cell (pyribs clips it).
    min_moved_m: a passing gait moves at least this far toward the light
      while it travels, m,
    min_travel_share: ... is still on its way after this share of the
      trial (``analysis.while_travelling``'s travel_s; a steady walker's is
      about travel_share of the trial),
    max_torso_fraction: ... and has a torso on the floor in at most this
      share of those steps (and is not dragging: ``gait.DRAGGING_STRIDES``).
    travel_share: the gait is measured until the head has come this share
      of the way to its closest approach (``analysis.while_travelling``).
    algorithm: the search (``ALGORITHMS``): 'cma_me', CMA-ME's emitters
      (two-stage improvement ranking, separable CMA-ES, filter selection,
      restart without improvement); 'cma_mae', CMA-MAE's (improvement
      ranking, mu selection, basic restarts, an archive whose cells'
      thresholds rise at learning_rate, the elites in a second archive);
      'map_elites', MAP-Elites with Gaussian mutation of std sigma0;
      'map_elites_line', MAP-Elites with iso+line variation (iso std
      sigma0, line std line_sigma).
    emitters: the algorithm's emitters.
    batch_size: genomes each emitter asks for per iteration.
    sigma0: the emitters' initial search std (CMA-ME, CMA-MAE), or their
      mutation std (MAP-Elites).
    learning_rate: CMA-MAE's archive learning rate, in (0, 1].
    line_sigma: iso+line variation's std along the line between two
      elites.
    init_range: each emitter starts at a mean uniform in
      [-init_range, init_range] per gene (the studies' initial range);
      MAP-Elites' first batch is uniform in that range.
    evaluations: the budget: the map stops at the first iteration that
      reaches it.
    seed: the search's seed (the emitters' means and random states).
    threads: the engine c's threads.
    stable_replays: a genome that would enter the archive (a new cell, or
      better than its cell's elite) is tried this many times more, each
      time with every gene scaled by 1 +- nudge, the signs seeded
      (``nudge``), and enters only if every replay keeps its cell and its
      pass verdict (``stable``); 0 admits every genome.
    nudge: the replays' relative change of each gene.
  """

  descriptors: tuple[str, str] = ('speed', 'duty_factor')
  bins: tuple[int, int] = (20, 20)
  ranges: tuple[tuple[float, float], tuple[float, float]] = (
      (0.0, 0.8), (0.0, 1.0))
  min_moved_m: float = 0.15
  min_travel_share: float = 0.8
  max_torso_fraction: float = 0.05
  travel_share: float = 0.9
  algorithm: str = 'cma_me'
  emitters: int = 5
  batch_size: int = 20
  sigma0: float = 0.1
  learning_rate: float = 0.01
  line_sigma: float = 0.2
  init_range: float = 1.0
  evaluations: int = 50_000
  seed: int = 0
  threads: int = 1
  stable_replays: int = 2
  nudge: float = 1e-6

  def __post_init__(self):
    def fail(field, why):
      raise ValueError(f'MapSpec.{field} {why}, got '
                       f'{getattr(self, field)!r}')
    object.__setattr__(self, 'descriptors', tuple(self.descriptors))
    object.__setattr__(self, 'bins', tuple(self.bins))
    object.__setattr__(self, 'ranges',
                       tuple(tuple(pair) for pair in self.ranges))
    if (len(self.descriptors) != 2
        or any(name not in DESCRIPTORS for name in self.descriptors)):
      fail('descriptors', f'must be two of {tuple(DESCRIPTORS)}')
    if len(self.bins) != 2 or not all(
        isinstance(n, int) and n >= 1 for n in self.bins):
      fail('bins', 'must be two integers >= 1')
    if len(self.ranges) != 2 or not all(
        len(pair) == 2 and np.isfinite(pair).all() and pair[0] < pair[1]
        for pair in self.ranges):
      fail('ranges', 'must be two (low, high) pairs of numbers, low < high')
    for field in ('min_moved_m', 'sigma0', 'init_range', 'nudge'):
      if not (np.isfinite(getattr(self, field)) and getattr(self, field) > 0):
        fail(field, 'must be a number > 0')
    for field in ('max_torso_fraction', 'min_travel_share'):
      if not 0 <= getattr(self, field) <= 1:
        fail(field, 'must be in [0, 1]')
    if not 0 < self.travel_share <= 1:
      fail('travel_share', 'must be in (0, 1]')
    if self.algorithm not in ALGORITHMS:
      fail('algorithm', f'must be one of {ALGORITHMS}')
    if not 0 < self.learning_rate <= 1:
      fail('learning_rate', 'must be in (0, 1]')
    if not (np.isfinite(self.line_sigma) and self.line_sigma >= 0):
      fail('line_sigma', 'must be a number >= 0')
    for field in ('emitters', 'batch_size', 'evaluations', 'threads'):
      value = getattr(self, field)
      if not (isinstance(value, int) and value >= 1):
        fail(field, 'must be an integer >= 1')
    for field in ('seed', 'stable_replays'):
      value = getattr(self, field)
      if not (isinstance(value, int) and value >= 0):
        fail(field, 'must be an integer >= 0')

  @property
  def per_iteration(self) -> int:
    return self.emitters * self.batch_size

  @property
  def n_iterations(self) -> int:
    """The iterations the budget takes: the first whose evaluations reach
    it (so the map ends at n_iterations * per_iteration evaluations)."""
    return -(-self.evaluations // self.per_iteration)

  def to_dict(self) -> dict[str, Any]:
    return dataclasses.asdict(self)

  @classmethod
  def from_dict(cls, data: dict[str, Any]) -> MapSpec:
    """The MapSpec of to_dict's data (a field it leaves out takes its
    MAP_ADDED_LATER value, or its default: the maps made before it had one
    ran with that); ValueError naming an unknown field."""
    if not isinstance(data, dict):
      raise ValueError(f'a MapSpec is a JSON object, got '
                       f'{type(data).__name__}')
    unknown = set(data) - {f.name for f in dataclasses.fields(cls)}
    if unknown:
      raise ValueError(f'MapSpec has no field {sorted(unknown)[0]!r}')
    try:
      return cls(**{**MAP_ADDED_LATER, **data})
    except TypeError as error:  # a value of the wrong kind
      raise ValueError(f'MapSpec: {error}') from None

  def search_fields(self) -> dict[str, Any]:
    """Every field but the budget and the threads, which a resumed map may
    change (the trials are the same at any thread count)."""
    data = self.to_dict()
    del data['evaluations'], data['threads']
    return data


# MapSpec fields whose default differs from what the maps made before them
# did: a map.json or checkpoint without one takes this value.
MAP_ADDED_LATER = {'stable_replays': 0, 'nudge': 1e-6}


class Judgement(NamedTuple):
  """What the map makes of one trial: objective (higher is better for
  pyribs: 1 / (1 + cost of transport) in (0, 1] for a passing gait, at
  most 0 for one that fails), measures f[2] (its descriptors, 0 where it
  has none), passes, cost_of_transport (NaN without one) and moved_m."""

  objective: float
  measures: np.ndarray
  passes: bool
  cost_of_transport: float
  moved_m: float


def judge(figures: dict[str, Any], spec: MapSpec, trial_s: float
          ) -> Judgement:
  """The Judgement of a trial's ``analysis.measure_while_travelling``
  figures, of a trial of trial_s seconds.

  A failing gait's objective is its credit on the four tests, each in
  [0, 1] (its share of the distance it had to move, of the strides that
  end dragging, of the trial it had to travel; 1 - its torsos' share of
  the floor, or 1 if that is small enough), less 4: in [-4, 0], below
  every passing gait, and higher the nearer it comes to passing on each
  test."""
  row = analysis.walking_row(figures)
  moved = float(row['moved_m'])
  transport = row['cost_of_transport']
  values = [DESCRIPTORS[name].value(figures) for name in spec.descriptors]
  torso = row['torso_contact_fraction']
  needed_s = spec.min_travel_share * trial_s
  # The four tests, each with its partial credit when it fails.
  tests = ((moved >= spec.min_moved_m,
            max(moved, 0.0) / spec.min_moved_m),
           (row['dragging'] is False,
            min((row['strides_per_leg'] or 0.0) / gait.DRAGGING_STRIDES,
                1.0)),
           (torso <= spec.max_torso_fraction, 1.0 - torso),
           (figures['travel_s'] >= needed_s, figures['travel_s'] / needed_s
            if needed_s > 0 else 1.0))
  credits = [1.0 if passed else min(credit, 1.0) for passed, credit in tests]
  passes = (all(passed for passed, _ in tests)
            and transport is not None and np.isfinite(transport)
            and None not in values)
  if passes:
    objective = 1.0 / (1.0 + transport)
  else:
    objective = min(sum(credits) - len(credits), 0.0)
  measures = np.array([0.0 if v is None or not np.isfinite(v) else v
                       for v in values])
  return Judgement(float(objective), measures, bool(passes),
                   float('nan') if transport is None else float(transport),
                   moved)


# A trial that diverged has no gait: below every failing one.
DIVERGED_OBJECTIVE = -5.0


def judge_record(config: RunConfig, spec: MapSpec,
                 record: trial_lib.Trajectory, scores=None
                 ) -> list[Judgement]:
  """The Judgement of each trial of a population's record (leading axes
  (B, T), ``engines.Engine.population_trials``), whose fitness f[B] is
  scores (None: scored from the record)."""
  if scores is None:
    scores = fitness_lib.score(record, config.task, config.body.control_dt)
  trial_s = config.task.n_steps * config.body.control_dt
  judged = []
  for row, score in enumerate(np.asarray(scores)):
    one = trial_lib.Trajectory(*(field[row] for field in record))
    if not np.isfinite(score):
      judged.append(Judgement(DIVERGED_OBJECTIVE, np.zeros(2), False,
                              float('nan'), 0.0))
      continue
    figures = analysis.measure_while_travelling(
        config, float(score), one, spec.travel_share)
    judged.append(judge(figures, spec, trial_s))
  return judged


class Search(NamedTuple):
  """A map's state: the pyribs scheduler (its archives and emitters, with
  their random states), the evaluations and iterations so far, and the log
  rows (dicts of LOG_COLUMNS)."""

  scheduler: Any
  evaluations: int
  iterations: int
  log: list[dict[str, Any]]

  @property
  def archive(self):
    """The archive of the map's elites (CMA-MAE's result archive)."""
    return self.scheduler.result_archive

  @property
  def generation(self) -> int:
    """The iterations done (``evolution.evolve``'s count)."""
    return self.iterations


# CMA-MAE's archive starts each cell's threshold below every objective,
# a diverged trial's included.
THRESHOLD_MIN = DIVERGED_OBJECTIVE - 1.0
EXTRA_FIELDS = {'passes': ((), np.bool_),
                'cost_of_transport': ((), np.float64),
                'moved_m': ((), np.float64)}


@functools.cache
def ribs_version() -> str | None:
  """The installed pyribs release (None without one), as checkpoints and
  provenance record it."""
  return provenance.package_versions(False, ('ribs',))['ribs']


def require() -> None:
  """ImportError in one line, with the install hint, without pyribs (cheap:
  call it before anything is written)."""
  extras.require('ribs.archives', 'a gait map', extra='qd')


def new_search(n_genes: int, spec: MapSpec) -> Search:
  """A map's first state: an empty GridArchive over spec's descriptors
  (float32 genomes, with the fields passes, cost_of_transport and moved_m)
  and spec.emitters emitters of spec.algorithm, each from its own start
  and random state."""
  archives, emitters, schedulers = (
      extras.require(f'ribs.{module}', 'a gait map', extra='qd')
      for module in ('archives', 'emitters', 'schedulers'))
  seeds = np.random.SeedSequence(spec.seed).generate_state(spec.emitters + 2)
  means = np.random.default_rng(seeds[0]).uniform(
      -spec.init_range, spec.init_range, (spec.emitters, n_genes))

  def grid(**thresholds):
    return archives.GridArchive(
        solution_dim=n_genes, dims=spec.bins, ranges=spec.ranges,
        seed=int(seeds[1]), solution_dtype=np.float32,
        extra_fields=EXTRA_FIELDS, **thresholds)

  result = None
  if spec.algorithm == 'cma_mae':
    archive = grid(learning_rate=spec.learning_rate,
                   threshold_min=THRESHOLD_MIN)
    result = grid()
  else:
    archive = grid()

  def emitter(mean, seed):
    if spec.algorithm == 'cma_me':
      return emitters.EvolutionStrategyEmitter(
          archive, x0=mean, sigma0=spec.sigma0, ranker='2imp',
          es='sep_cma_es', batch_size=spec.batch_size, seed=seed)
    if spec.algorithm == 'cma_mae':
      return emitters.EvolutionStrategyEmitter(
          archive, x0=mean, sigma0=spec.sigma0, ranker='imp',
          es='sep_cma_es', selection_rule='mu', restart_rule='basic',
          batch_size=spec.batch_size, seed=seed)
    first = np.random.default_rng(seed).uniform(
        -spec.init_range, spec.init_range, (spec.batch_size, n_genes))
    if spec.algorithm == 'map_elites':
      return emitters.GaussianEmitter(
          archive, sigma=spec.sigma0, initial_solutions=first,
          batch_size=spec.batch_size, seed=seed)
    return emitters.IsoLineEmitter(
        archive, iso_sigma=spec.sigma0, line_sigma=spec.line_sigma,
        initial_solutions=first, batch_size=spec.batch_size, seed=seed)

  searchers = [emitter(mean, int(seed))
               for mean, seed in zip(means, seeds[2:], strict=True)]
  if spec.stable_replays:
    from centipede import admission
    scheduler = admission.AdmittingScheduler
  else:
    scheduler = schedulers.Scheduler
  return Search(scheduler(archive, searchers, result_archive=result), 0, 0,
                [])


PopulationTrials = Callable[[np.ndarray], tuple[np.ndarray,
                                                trial_lib.Trajectory]]
Evaluate = Callable[[np.ndarray], list[Judgement]]


def judging(trials: PopulationTrials, config: RunConfig, spec: MapSpec
            ) -> Evaluate:
  """genomes f32[B, G] -> their B Judgements, from trials
  (``engines.Engine.population_trials``) of config."""
  def evaluate(genomes: np.ndarray) -> list[Judgement]:
    scores, record = trials(np.asarray(genomes, np.float32))
    return judge_record(config, spec, record, scores)
  return evaluate


def nudge(rng: np.random.Generator, genomes: np.ndarray, relative: float
          ) -> np.ndarray:
  """genomes f32[..., G] with every gene g made g (1 +- relative), each
  sign drawn from rng (1e-6 is about 8 float32 steps: a change at the level
  of the rounding, which only a gait that amplifies it notices)."""
  genomes = np.asarray(genomes, np.float64)
  signs = np.where(rng.random(genomes.shape) < 0.5, -1.0, 1.0)
  return (genomes * (1 + relative * signs)).astype(np.float32)


def entering(scheduler, objective: np.ndarray, measures: np.ndarray
             ) -> np.ndarray:
  """bool[B]: whether each of B genomes of objective f[B] at measures
  f[B, 2] would enter the scheduler's archive or its result archive (a
  cell it holds with a lower threshold, or an empty one)."""
  enters = np.zeros(len(objective), bool)
  for archive in {id(a): a for a in (scheduler.archive,
                                     scheduler.result_archive)}.values():
    occupied, data = archive.retrieve(measures)
    threshold = np.where(occupied, data['threshold'], archive.threshold_min)
    enters |= objective > threshold
  return enters


def stable(first: Judgement, again: Judgement, archive) -> bool:
  """Whether a replay keeps a genome's cell and its pass verdict."""
  return (first.passes == again.passes
          and archive.index_of_single(first.measures)
          == archive.index_of_single(again.measures))


def unstable_rows(search: Search, evaluate: Evaluate, spec: MapSpec,
                  genomes: np.ndarray, judged: list[Judgement]
                  ) -> tuple[np.ndarray, np.ndarray]:
  """(rows checked, rows unstable) of an iteration's genomes f32[B, G]:
  those that would enter the archive are tried spec.stable_replays times
  more, ``nudge``d by a generator of (spec.seed, the iteration), and any
  replay that leaves the cell or changes the verdict makes one unstable."""
  none = np.zeros(0, int)
  if not spec.stable_replays:
    return none, none
  objective = np.array([j.objective for j in judged])
  measures = np.stack([j.measures for j in judged])
  rows = np.flatnonzero(entering(search.scheduler, objective, measures))
  if not len(rows):
    return rows, none
  rng = np.random.default_rng([spec.seed, search.iterations])
  replays = evaluate(np.concatenate(
      [nudge(rng, genomes[rows], spec.nudge)
       for _ in range(spec.stable_replays)]))
  archive = search.scheduler.archive
  keeps = np.array([[stable(judged[row], replays[k * len(rows) + i],
                            archive) for i, row in enumerate(rows)]
                    for k in range(spec.stable_replays)]).all(axis=0)
  return rows, rows[~keeps]


def iterate(search: Search, evaluate: Evaluate, spec: MapSpec) -> Search:
  """One iteration: the emitters' genomes f32[spec.per_iteration, G] are
  judged (evaluate: ``judging``), checked for stability
  (``unstable_rows``) and told to the scheduler, which admits none that is
  unstable to the archive (``admission.AdmittingScheduler``); returns the
  next Search (the scheduler is changed in place)."""
  start = time.perf_counter()
  genomes = np.asarray(search.scheduler.ask(), np.float32)
  judged = evaluate(genomes)
  checked, unstable = unstable_rows(search, evaluate, spec, genomes, judged)
  if spec.stable_replays:
    admit = np.ones(len(genomes), bool)
    admit[unstable] = False
    search.scheduler.admit = admit
  search.scheduler.tell(
      np.array([j.objective for j in judged]),
      np.stack([j.measures for j in judged]),
      passes=np.array([j.passes for j in judged]),
      cost_of_transport=np.array([j.cost_of_transport for j in judged]),
      moved_m=np.array([j.moved_m for j in judged]))
  evaluations = search.evaluations + len(genomes)
  row = log_row(search.archive, search.iterations, evaluations,
                np.mean([j.passes for j in judged]),
                time.perf_counter() - start)
  if spec.stable_replays:
    row.update(checked=len(checked), unstable=len(unstable))
  return Search(search.scheduler, evaluations, search.iterations + 1,
                [*search.log, row])


def archive_figures(archive) -> dict[str, Any]:
  """What the map's figures say of an archive: cells (held by any elite),
  passing_cells, qd_score (the sum of 1 / (1 + cost of transport) over
  the passing elites, each in (0, 1]), coverage (the share of all cells a
  passing elite holds) and best_cost_of_transport (None without a passing
  elite)."""
  passes = archive.data('passes')
  transport = archive.data('cost_of_transport')[passes]
  return {'cells': len(archive), 'passing_cells': int(passes.sum()),
          'qd_score': float(np.sum(1.0 / (1.0 + transport))),
          'coverage': float(passes.sum() / archive.cells),
          'best_cost_of_transport': (float(transport.min()) if len(transport)
                                     else None)}


def log_row(archive, iteration: int, evaluations: int, passing_share: float,
            wall_s: float) -> dict[str, Any]:
  """One row of LOG_COLUMNS for the archive after an iteration."""
  return {'iteration': iteration, 'evaluations': evaluations,
          **archive_figures(archive),
          'passing_share': float(passing_share), 'wall_s': wall_s}


def progress_figures(row: dict[str, Any]) -> tuple[int, list[str], list[str]]:
  """A log row's place and figures for ``progress.Progress``."""
  best = row['best_cost_of_transport']
  qd_score, coverage = row.get('qd_score'), row.get('coverage')
  return (row['iteration'],
          [f'{row["passing_cells"]} passing cells',
           'QD score ' + ('-' if qd_score is None else f'{qd_score:.2f}')],
          ['coverage ' + ('-' if coverage is None else f'{coverage:.1%}'),
           f'{row["evaluations"]} evaluations',
           'best cost of transport '
           + ('none' if best is None else f'{best:.2f}')])


def progress_bar(config: RunConfig, spec: MapSpec, stream=None
                 ) -> progress_lib.Progress:
  """The progress line of a map (an ``on_iteration`` callback of
  ``run``): its iterations, passing cells, QD score, coverage and the
  time left."""
  return progress_lib.Progress(
      spec.n_iterations, stream, unit='iteration', figures=progress_figures,
      first_includes_compile=not engines.runs_on_host(config.body))


class MapError(ValueError):
  """A map directory that cannot be started or resumed as asked; the
  message is one line."""


def _write_atomically(path: pathlib.Path, data: bytes) -> None:
  rundir.write_atomically(path, lambda file: file.write(data))


def write_log(directory: pathlib.Path, rows: list[dict[str, Any]]) -> None:
  """log.csv of these rows (a figure a row lacks, or None, left empty)."""
  text = io.StringIO()
  writer = csv.DictWriter(text, LOG_COLUMNS, restval='',
                          lineterminator='\n')
  writer.writeheader()
  writer.writerows({key: '' if value is None else value
                    for key, value in row.items()} for row in rows)
  _write_atomically(directory / LOG, text.getvalue().encode())


def save(directory: pathlib.Path, search: Search, config: RunConfig,
         spec: MapSpec) -> None:
  """Writes log.csv and elites.npz, then the checkpoint, each atomically:
  a kill leaves the last whole checkpoint, and the files beside it are
  written anew from it on resume."""
  write_log(directory, search.log)
  buffer = io.BytesIO()
  np.savez(buffer, **elites(search.archive))
  _write_atomically(directory / ELITES, buffer.getvalue())
  tree, arrays = snapshot.capture(search.scheduler,
                                  ('ribs', 'centipede.admission'))
  meta = {'version': CHECKPOINT_VERSION,
          'ribs': ribs_version(),
          'config': config.to_dict(), 'spec': spec.search_fields(),
          'evaluations': search.evaluations, 'iterations': search.iterations,
          'log': search.log, 'scheduler': tree}
  buffer = io.BytesIO()
  np.savez(buffer, **{META: np.array(json.dumps(meta))},
           **{STATE_PREFIX + name: array for name, array in arrays.items()})
  _write_atomically(directory / CHECKPOINT, buffer.getvalue())


def elites(archive) -> dict[str, np.ndarray]:
  """The archive's elites as arrays (E elites): genome f32[E, G],
  objective f[E], measures f[E, 2], index i[E, 2] (each one's cell),
  passes bool[E], cost_of_transport f[E], moved_m f[E]."""
  data = archive.data()
  return {'genome': data['solution'], 'objective': data['objective'],
          'measures': data['measures'],
          'index': archive.int_to_grid_index(data['index']),
          'passes': data['passes'],
          'cost_of_transport': data['cost_of_transport'],
          'moved_m': data['moved_m']}


def cost_grid(archive, spec: MapSpec) -> np.ndarray:
  """f[bins[0], bins[1]]: each cell's passing elite's cost of transport,
  NaN in cells without one."""
  found = elites(archive)
  grid = np.full(spec.bins, np.nan)
  grid[tuple(found['index'][found['passes']].T)] = found[
      'cost_of_transport'][found['passes']]
  return grid


HEATMAP_LABEL = 'cost of transport'


def heatmap(ax, grid: np.ndarray, spec: MapSpec, norm=None,
            cmap: str = 'viridis'):
  """Draws a map's ``cost_grid`` on the matplotlib axes ax over its
  descriptors' ranges (blank where no passing gait is), the axes named
  after the descriptors; returns the image (for a colour bar, labelled
  HEATMAP_LABEL). norm: a matplotlib colour norm (LogNorm suits costs)."""
  (x0, x1), (y0, y1) = spec.ranges
  image = ax.imshow(grid.T, origin='lower', extent=(x0, x1, y0, y1),
                    aspect='auto', cmap=cmap, norm=norm)
  ax.set_xlabel(DESCRIPTORS[spec.descriptors[0]].label)
  ax.set_ylabel(DESCRIPTORS[spec.descriptors[1]].label)
  return image


def _read_meta(path: pathlib.Path) -> tuple[dict[str, Any],
                                            dict[str, np.ndarray]]:
  """(meta, scheduler arrays) of a checkpoint; MapError if it cannot be
  read whole (missing, truncated, not an npz, no meta, not JSON)."""
  if not path.exists():
    raise MapError(f'{path}: missing')
  if not zipfile.is_zipfile(path):
    raise MapError(f'{path}: unreadable (not an npz archive, '
                   f'{path.stat().st_size} bytes)')
  try:
    with np.load(path, allow_pickle=False) as saved:
      arrays = {name: saved[name] for name in saved.files}  # reads, CRC-checks
  except (OSError, ValueError, EOFError, KeyError,
          zipfile.BadZipFile) as error:
    raise MapError(f'{path}: unreadable ({cli.first_line(error)})') from None
  if META not in arrays:
    raise MapError(f'{path}: not a gait map checkpoint (no {META})')
  try:
    meta = json.loads(str(arrays.pop(META)))
  except ValueError as error:
    raise MapError(f'{path}: its {META} is not JSON ({error})') from None
  if not isinstance(meta, dict) or meta.get('version') != CHECKPOINT_VERSION:
    version = meta.get('version') if isinstance(meta, dict) else None
    raise MapError(f'{path}: a checkpoint of another layout (version '
                   f'{version}, this code reads {CHECKPOINT_VERSION})')
  state = {name[len(STATE_PREFIX):]: array for name, array in arrays.items()
           if name.startswith(STATE_PREFIX)}
  return meta, state


def read_checkpoint(directory: pathlib.Path, config: RunConfig,
                    spec: MapSpec) -> Search:
  """The Search of the directory's checkpoint, checked to be whole and to
  be a map of config and spec (any budget); MapError naming what is
  wrong."""
  path = directory / CHECKPOINT
  meta, state = _read_meta(path)
  try:
    made_with = RunConfig.from_dict(meta['config'])
  except (KeyError, ValueError, TypeError) as error:
    raise MapError(f'{path}: holds a bad config ({error})') from None
  if made_with != config:
    raise MapError(f'{path}: made for another config than {CONFIG} holds')
  saved_spec = meta.get('spec')
  if isinstance(saved_spec, dict):
    saved_spec = {**MAP_ADDED_LATER, **saved_spec}
  if saved_spec != json.loads(json.dumps(spec.search_fields())):
    raise MapError(f'{path}: made for another MapSpec than {SPEC} holds')
  iterations, evaluations, log = (meta.get(key) for key in (
      'iterations', 'evaluations', 'log'))
  if not (isinstance(iterations, int) and isinstance(evaluations, int)
          and isinstance(log, list) and iterations >= 0
          and len(log) == iterations
          and evaluations == iterations * spec.per_iteration):
    raise MapError(f'{path}: its counts do not agree ({iterations!r} '
                   f'iterations, {evaluations!r} evaluations, '
                   f'{len(log) if isinstance(log, list) else None} log rows)')
  from centipede import controller
  search = new_search(controller.genome_size(config.controller,
                                             config.body.leg_hinges), spec)
  try:
    snapshot.restore(meta.get('scheduler'), state, search.scheduler)
  except snapshot.SnapshotError as error:
    raise MapError(f'{path}: its search state (pyribs {meta.get("ribs")}) '
                   f'does not fit pyribs {ribs_version()}\'s: {error}'
                   ) from None
  return Search(search.scheduler, evaluations, iterations, log)


def saved_evaluations(directory: str | os.PathLike) -> int | None:
  """The evaluations of the directory's checkpoint (None without a whole
  one)."""
  try:
    return int(_read_meta(pathlib.Path(directory) / CHECKPOINT)[0]
               ['evaluations'])
  except (MapError, KeyError, TypeError, ValueError):
    return None


def write_spec(directory: pathlib.Path, spec: MapSpec) -> None:
  rundir.write_json(directory, SPEC, spec.to_dict())


def read_spec(directory: str | os.PathLike) -> MapSpec:
  """The directory's MapSpec; MapError if map.json is missing or bad."""
  path = pathlib.Path(directory) / SPEC
  try:
    return MapSpec.from_dict(json.loads(path.read_text()))
  except FileNotFoundError:
    raise MapError(f'{path}: missing (a map directory holds {CONFIG} and '
                   f'{SPEC})') from None
  except (OSError, UnicodeDecodeError) as error:
    raise MapError(f'{path}: unreadable ({cli.first_line(error)})') from None
  except ValueError as error:
    raise MapError(f'{path}: {cli.first_line(error)}') from None


def read_config(directory: str | os.PathLike) -> RunConfig:
  """The directory's RunConfig; MapError if config.json is missing or
  bad."""
  try:
    return rundir.read_config(pathlib.Path(directory))
  except rundir.RunDirError as error:
    raise MapError(f'{directory}: {error}') from None


def load(directory: str | os.PathLike) -> Search:
  """The Search of a map directory, checked against its config.json and
  map.json; MapError naming what is wrong."""
  directory = pathlib.Path(directory)
  return read_checkpoint(directory, read_config(directory),
                         read_spec(directory))


def check_map(directory: str | os.PathLike, config: RunConfig,
              spec: MapSpec) -> tuple[Search | None, bool]:
  """(the Search to go on from, None for a new one; whether it resumes a
  map) of mapping config by spec into directory, checked without writing
  a file.

  Raises:
    MapError: naming what is wrong: the directory holds files of no map;
      a map's file is missing, damaged or of another layout; it holds a
      map of another config, or of a MapSpec that differs in more than
      its budget and threads; the budget is below the evaluations done.
    rundir.RunInUse: another process is writing the map.
  """
  directory = pathlib.Path(directory)
  if directory.exists() and not directory.is_dir():
    raise MapError(f'{directory}: not a directory')
  present = ({path.name for path in directory.iterdir()}
             if directory.exists() else set())
  if CONFIG not in present:
    ours = set(MAP_FILES) | {provenance.FILE}
    if present & ours:
      raise MapError(f'{directory}: holds {sorted(present & ours)[0]} but no '
                     f'{CONFIG}: a damaged map; restore it or map into '
                     'another directory')
    others = sorted(name for name in present if not (
        name.startswith('.') and name.endswith('.tmp')))
    if others:
      raise MapError(f'{directory}: holds other files ({others[0]}, ...) and '
                     'no map; map into an empty or new directory')
    return None, False
  rundir.claim(directory)
  if read_config(directory) != config:
    raise MapError(f'{directory}: holds a map of another config; map into '
                   'another directory')
  stored = read_spec(directory)
  if stored.search_fields() != spec.search_fields():
    changed = sorted(k for k, v in spec.search_fields().items()
                     if stored.search_fields()[k] != v)
    raise MapError(f'{directory}: holds a map with another MapSpec.'
                   f'{changed[0]} ({getattr(stored, changed[0])!r}, asked '
                   f'{getattr(spec, changed[0])!r}); only evaluations and '
                   'threads may change on a resume')
  if CHECKPOINT in present:
    search = read_checkpoint(directory, config, spec)
    if search.evaluations > spec.evaluations:
      raise MapError(f'{directory}: the map has done {search.evaluations} '
                     f'evaluations, more than the {spec.evaluations} asked '
                     'for')
    return search, True
  if PICKLE_CHECKPOINT in present:
    raise MapError(f'{directory}: its {PICKLE_CHECKPOINT} is a pickle of the '
                   'layout before version 2; convert it once with python -m '
                   f'centipede.map_gaits {directory} --convert-pickle (it '
                   'unpickles the file: only a map you trust)')
  if present & {LOG, ELITES}:
    what = ELITES
    if LOG in present:
      try:
        rows = len((directory / LOG).read_text().splitlines()) - 1
      except (OSError, UnicodeDecodeError):
        rows = '?'
      what = f'{LOG} with {rows} iterations'
    raise MapError(f'{directory}: holds {what} but no {CHECKPOINT}: the '
                   "map's work is not whole; restore the checkpoint or map "
                   'into another directory')
  return None, provenance.FILE in present  # stopped before an iteration


def open_map(directory: str | os.PathLike, config: RunConfig, spec: MapSpec,
             n_genes: int) -> tuple[Search, bool]:
  """(the directory's Search to go on from, whether it resumes a map):
  ``check_map``, then writes config.json and map.json (a new map) or
  map.json (a resumed one, whose budget may have changed). MapError, with
  no file changed, where check_map finds one."""
  directory = pathlib.Path(directory)
  search, resumed = check_map(directory, config, spec)
  try:
    directory.mkdir(parents=True, exist_ok=True)
    rundir.claim(directory)
    if not (directory / CONFIG).exists():
      rundir.write_config(directory, config)
    write_spec(directory, spec)
  except OSError as error:
    raise MapError(f'{directory}: cannot write there '
                   f'({error.strerror or error})') from None
  return (new_search(n_genes, spec) if search is None else search), resumed


def convert_pickle_checkpoint(directory: str | os.PathLike) -> Search:
  """Rewrites a map's checkpoint.pkl (the layout before version 2, a
  pickle of pyribs objects) as checkpoint.npz and removes it. It unpickles
  the file, which can run any code: convert only a map you trust. MapError
  if there is none to convert or it is not a map's."""
  import pickle
  directory = pathlib.Path(directory)
  path = directory / PICKLE_CHECKPOINT
  if (directory / CHECKPOINT).exists():
    raise MapError(f'{directory}: holds {CHECKPOINT} already')
  config, spec = read_config(directory), read_spec(directory)
  try:
    data = pickle.loads(path.read_bytes())
    scheduler, evaluations, iterations, log = data['search']
  except FileNotFoundError:
    raise MapError(f'{path}: missing') from None
  except Exception as error:  # anything unpickling can raise
    raise MapError(f'{path}: not a map checkpoint ({cli.first_line(error)})'
                   ) from None
  if data.get('version') != 1:
    raise MapError(f'{path}: version {data.get("version")!r}, not 1')
  search = Search(scheduler, int(evaluations), int(iterations), list(log))
  rundir.claim(directory)
  save(directory, search, config, spec)
  read_checkpoint(directory, config, spec)  # it reads back
  path.unlink()
  return search


def run(config: RunConfig, spec: MapSpec, directory: str | os.PathLike,
        on_iteration: Callable[[Search, dict[str, Any], float], None]
        | None = None,
        stop: Callable[[], bool] | None = None,
        record: Callable[[Search, dict[str, Any], float], None]
        | None = None, actors: int = 0, address: str | None = None
        ) -> Search:
  """Maps config's gaits into directory until spec.evaluations (the first
  iteration that reaches it), starting or resuming it (``open_map``),
  checkpointing after every iteration, on ``evolution.evolve``'s loop.

  Args:
    config: the trials' RunConfig, run in config.body.engine (its ga
      section is unused).
    spec: the map.
    directory: the map's directory.
    on_iteration: called with (the Search, its log row, the iteration's
      wall seconds) after every iteration's checkpoint
      (``progress_bar`` is one).
    stop: asked after every iteration; True ends the map there (it
      resumes later from that checkpoint).
    record: called as on_iteration, before the iteration's checkpoint: a
      record of every iteration that a kill must not lose
      (``tensorboard.TensorBoardLog.write``); an iteration recorded but
      not checkpointed is run, and recorded, again on resume.
    actors: 0 runs the trials in this process (config.body.engine, on
      spec.threads); N > 0 on N Ray actors (the engine c,
      ``ray_trials``), judged there: the same map, bit for bit.
    address: the Ray to join (``ray_trials.connect``).

  Returns:
    The Search it ended with.

  Raises:
    MapError, rundir.RunInUse: the directory cannot serve (nothing is
      written then); ImportError: pyribs or the engine's library is
      missing (before anything is written); ValueError: an engine that
      cannot run on this machine.
  """
  from centipede import controller, evolution
  require()
  engine = engines.get(config.body.engine)
  engine.check_installed()
  directory = pathlib.Path(directory)
  n_genes = controller.genome_size(config.controller, config.body.leg_hinges)
  if actors:
    from centipede import ray_trials
    ray_trials.check(config, actors, address)
  search, resumed = open_map(directory, config, spec, n_genes)
  entry = provenance.record('resume' if resumed else 'start', config)
  entry['packages']['ribs'] = ribs_version()
  provenance.append(directory, entry)
  remote = None
  if actors:
    remote = ray_trials.RayTrials(config, actors, address)
    evaluate = functools.partial(
        remote.apply, reduce=functools.partial(judge_record, config, spec))
  else:
    evaluate = judging(engine.population_trials(
        config.body, config.task, config.controller, spec.threads),
        config, spec)

  def step(search: Search) -> tuple[Search, dict[str, Any]]:
    search = iterate(search, evaluate, spec)
    return search, search.log[-1]

  def write_files(search: Search, row: dict[str, Any], seconds: float):
    if record is not None:
      record(search, row, seconds)
    save(directory, search, config, spec)
    if on_iteration is not None:
      on_iteration(search, row, seconds)

  try:
    return evolution.evolve(step, search, spec.n_iterations, write_files,
                            stop)
  finally:
    if remote is not None:
      remote.close()
