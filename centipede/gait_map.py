"""Gait maps: the most economical gait in each cell of a grid of gait
descriptors, by quality-diversity search (CMA-ME, Fontaine et al. 2020, in
pyribs: the ``qd`` extra).

    spec = gait_map.MapSpec(evaluations=50_000)
    gait_map.run(config, spec, 'maps/per_leg')    # starts or resumes
    archive = gait_map.load('maps/per_leg').archive

Every genome is one trial of config (a RunConfig) in the engine c,
measured as the studies measure a run (``analysis.measure_while_travelling``:
while the head travels). Its descriptors (``DESCRIPTORS``; by default the
head's speed toward the light in body lengths per second and the slip-aware
stance duty factor) name its cell; its objective is its cost of transport
(the driven hinges' positive work over weight times distance), lower
better. A gait passes when it is not dragging, keeps its torsos up, moves
at least MapSpec.min_moved_m and travels for at least
MapSpec.min_travel_share of the trial (a lurch that stops is no gait of
the speed it had); one that fails ranks below every gait
that passes (``judge``), so it holds a cell only until a passing gait
lands there, and the map's figures show passing gaits alone.

A map lives in a directory: config.json (the trials' RunConfig), map.json
(the MapSpec), checkpoint.pkl (the search: the archive, the emitters and
their random states, the counts and the log, rewritten atomically after
every iteration), log.csv (one row an iteration, from the checkpoint),
elites.npz (the archive's elites) and provenance.jsonl (where and with
what each start and resume ran, ``centipede.provenance``). A killed map
resumes from its last checkpoint and ends with the archive it would have
had, bit for bit.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import os
import pathlib
import pickle
import time
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from centipede import analysis, engine_c, extras, gait, provenance, rundir
from centipede import fitness as fitness_lib
from centipede import trial as trial_lib
from centipede.config import RunConfig

CONFIG = rundir.CONFIG
SPEC = 'map.json'
CHECKPOINT = 'checkpoint.pkl'
LOG = 'log.csv'
ELITES = 'elites.npz'
# The checkpoint's layout; another is refused, never misread.
CHECKPOINT_VERSION = 1
LOG_COLUMNS = ('iteration', 'evaluations', 'cells', 'passing_cells',
               'best_cost_of_transport', 'passing_share', 'wall_s')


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
    emitters: CMA-ME's emitters (improvement ranking, separable CMA-ES).
    batch_size: genomes each emitter asks for per iteration.
    sigma0: the emitters' initial search std.
    init_range: each emitter starts at a mean uniform in
      [-init_range, init_range] per gene (the studies' initial range).
    evaluations: the budget: the map stops at the first iteration that
      reaches it.
    seed: the search's seed (the emitters' means and random states).
    threads: the engine c's threads.
  """

  descriptors: tuple[str, str] = ('speed', 'duty_factor')
  bins: tuple[int, int] = (20, 20)
  ranges: tuple[tuple[float, float], tuple[float, float]] = (
      (0.0, 0.8), (0.0, 1.0))
  min_moved_m: float = 0.15
  min_travel_share: float = 0.8
  max_torso_fraction: float = 0.05
  travel_share: float = 0.9
  emitters: int = 5
  batch_size: int = 20
  sigma0: float = 0.1
  init_range: float = 1.0
  evaluations: int = 50_000
  seed: int = 0
  threads: int = 1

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
    for field in ('min_moved_m', 'sigma0', 'init_range'):
      if not (np.isfinite(getattr(self, field)) and getattr(self, field) > 0):
        fail(field, 'must be a number > 0')
    for field in ('max_torso_fraction', 'min_travel_share'):
      if not 0 <= getattr(self, field) <= 1:
        fail(field, 'must be in [0, 1]')
    if not 0 < self.travel_share <= 1:
      fail('travel_share', 'must be in (0, 1]')
    for field in ('emitters', 'batch_size', 'evaluations', 'threads'):
      value = getattr(self, field)
      if not (isinstance(value, int) and value >= 1):
        fail(field, 'must be an integer >= 1')
    if not isinstance(self.seed, int) or self.seed < 0:
      fail('seed', 'must be an integer >= 0')

  @property
  def per_iteration(self) -> int:
    return self.emitters * self.batch_size

  def to_dict(self) -> dict[str, Any]:
    return dataclasses.asdict(self)

  @classmethod
  def from_dict(cls, data: dict[str, Any]) -> MapSpec:
    """The MapSpec of to_dict's data; ValueError naming an unknown field."""
    unknown = set(data) - {f.name for f in dataclasses.fields(cls)}
    if unknown:
      raise ValueError(f'MapSpec has no field {sorted(unknown)[0]!r}')
    return cls(**data)

  def search_fields(self) -> dict[str, Any]:
    """Every field but the budget and the threads, which a resumed map may
    change (the trials are the same at any thread count)."""
    data = self.to_dict()
    del data['evaluations'], data['threads']
    return data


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
                 record: trial_lib.Trajectory) -> list[Judgement]:
  """The Judgement of each trial of a population's record (leading axes
  (B, T), ``engine_c.Trials.run``)."""
  scores = fitness_lib.score(record, config.task, config.body.control_dt)
  trial_s = config.task.n_steps * config.body.control_dt
  judged = []
  for row, score in enumerate(scores):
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
  """A map's state: the pyribs scheduler (its archive and emitters, with
  their random states), the evaluations and iterations so far, and the log
  rows (dicts of LOG_COLUMNS)."""

  scheduler: Any
  evaluations: int
  iterations: int
  log: list[dict[str, Any]]

  @property
  def archive(self):
    return self.scheduler.archive


def new_search(n_genes: int, spec: MapSpec) -> Search:
  """A map's first state: an empty GridArchive over spec's descriptors
  (float32 genomes, with the fields passes, cost_of_transport and moved_m)
  and spec.emitters CMA-ME emitters, each from its own mean."""
  archives, emitters, schedulers = (
      extras.require(f'ribs.{module}', 'a gait map', extra='qd')
      for module in ('archives', 'emitters', 'schedulers'))
  seeds = np.random.SeedSequence(spec.seed).generate_state(spec.emitters + 2)
  means = np.random.default_rng(seeds[0]).uniform(
      -spec.init_range, spec.init_range, (spec.emitters, n_genes))
  archive = archives.GridArchive(
      solution_dim=n_genes, dims=spec.bins, ranges=spec.ranges,
      seed=int(seeds[1]), solution_dtype=np.float32,
      extra_fields={'passes': ((), np.bool_),
                    'cost_of_transport': ((), np.float64),
                    'moved_m': ((), np.float64)})
  searchers = [emitters.EvolutionStrategyEmitter(
      archive, x0=mean, sigma0=spec.sigma0, ranker='2imp', es='sep_cma_es',
      batch_size=spec.batch_size, seed=int(seed))
      for mean, seed in zip(means, seeds[2:], strict=True)]
  return Search(schedulers.Scheduler(archive, searchers), 0, 0, [])


def iterate(search: Search, trials: engine_c.Trials, config: RunConfig,
            spec: MapSpec) -> Search:
  """One iteration: the emitters' genomes f[spec.per_iteration, G] are
  tried, judged and told to the archive; returns the next Search (the
  scheduler is changed in place)."""
  start = time.perf_counter()
  genomes = search.scheduler.ask()
  record = trials.run(np.asarray(genomes, np.float32))
  judged = judge_record(config, spec, record)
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
  return Search(search.scheduler, evaluations, search.iterations + 1,
                [*search.log, row])


def log_row(archive, iteration: int, evaluations: int, passing_share: float,
            wall_s: float) -> dict[str, Any]:
  """One row of LOG_COLUMNS for the archive after an iteration."""
  passes = archive.data('passes')
  transport = archive.data('cost_of_transport')[passes]
  return {'iteration': iteration, 'evaluations': evaluations,
          'cells': len(archive), 'passing_cells': int(passes.sum()),
          'best_cost_of_transport': (float(transport.min()) if len(transport)
                                     else None),
          'passing_share': float(passing_share), 'wall_s': wall_s}


def describe(row: dict[str, Any], budget: int) -> str:
  """The progress line of one log row of a map of that budget."""
  best = row['best_cost_of_transport']
  return (f'iteration {row["iteration"]}: {row["evaluations"]}/{budget} '
          f'evaluations, {row["cells"]} cells ({row["passing_cells"]} '
          'passing), best cost of transport '
          f'{"none" if best is None else f"{best:.2f}"}, '
          f'{row["wall_s"]:.1f} s')


class MapError(ValueError):
  """A map directory that cannot be started or resumed as asked."""


def _write_atomically(path: pathlib.Path, data: bytes) -> None:
  rundir.write_atomically(path, lambda file: file.write(data))


def save(directory: pathlib.Path, search: Search) -> None:
  """Writes the checkpoint, then log.csv and elites.npz from it (each
  atomically: a kill leaves the last whole checkpoint)."""
  _write_atomically(directory / CHECKPOINT, pickle.dumps(
      {'version': CHECKPOINT_VERSION, 'search': tuple(search)}))
  text = io.StringIO()
  writer = csv.DictWriter(text, LOG_COLUMNS, lineterminator='\n')
  writer.writeheader()
  writer.writerows(search.log)
  _write_atomically(directory / LOG, text.getvalue().encode())
  buffer = io.BytesIO()
  np.savez(buffer, **elites(search.archive))
  _write_atomically(directory / ELITES, buffer.getvalue())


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


def load(directory: str | os.PathLike) -> Search:
  """The Search of a map directory's checkpoint; MapError if it has none or
  one of another layout."""
  path = pathlib.Path(directory) / CHECKPOINT
  try:
    data = pickle.loads(path.read_bytes())
  except FileNotFoundError:
    raise MapError(f'{directory}: no {CHECKPOINT}: not a gait map, or one '
                   'that has not finished an iteration') from None
  if not isinstance(data, dict) or data.get('version') != CHECKPOINT_VERSION:
    raise MapError(f'{path}: a checkpoint of another layout (version '
                   f'{data.get("version") if isinstance(data, dict) else None}'
                   f', this code reads {CHECKPOINT_VERSION})')
  return Search(*data['search'])


def write_spec(directory: pathlib.Path, spec: MapSpec) -> None:
  _write_atomically(directory / SPEC,
                    json.dumps(spec.to_dict(), indent=1).encode())


def read_spec(directory: str | os.PathLike) -> MapSpec:
  return MapSpec.from_dict(json.loads(
      (pathlib.Path(directory) / SPEC).read_text()))


def open_map(directory: pathlib.Path, config: RunConfig, spec: MapSpec,
             n_genes: int) -> Search:
  """The directory's Search to go on from (a new one written there if it
  holds no map); MapError if it holds another map: another config, or a
  MapSpec that differs in more than its budget and threads."""
  directory.mkdir(parents=True, exist_ok=True)
  rundir.claim(directory)
  if (directory / CONFIG).exists():
    theirs = rundir.read_config(directory)
    if theirs != config:
      raise MapError(f'{directory}: holds a map of another config; map '
                     'into another directory')
    stored = read_spec(directory)
    if stored.search_fields() != spec.search_fields():
      changed = sorted(k for k, v in spec.search_fields().items()
                       if stored.search_fields()[k] != v)
      raise MapError(f'{directory}: holds a map with another MapSpec.'
                     f'{changed[0]} ({getattr(stored, changed[0])!r}, asked '
                     f'{getattr(spec, changed[0])!r}); only evaluations and '
                     'threads may change on a resume')
    if (directory / CHECKPOINT).exists():
      write_spec(directory, spec)
      return load(directory)
  elif any(directory.iterdir()):
    raise MapError(f'{directory}: holds other files and no map; map into '
                   'an empty or new directory')
  rundir.write_config(directory, config)
  write_spec(directory, spec)
  return new_search(n_genes, spec)


def run(config: RunConfig, spec: MapSpec, directory: str | os.PathLike,
        on_iteration: Callable[[Search], None] | None = None,
        stop: Callable[[], bool] | None = None) -> Search:
  """Maps config's gaits into directory until spec.evaluations, starting or
  resuming it (``open_map``), checkpointing after every iteration.

  Args:
    config: the trials' RunConfig (run in the engine c whatever
      config.body.engine says; its ga section is unused).
    spec: the map.
    directory: the map's directory.
    on_iteration: called with the Search after every iteration (after its
      checkpoint).
    stop: asked before every iteration; True ends the map there (it
      resumes later from that checkpoint).

  Returns:
    The Search it ended with.
  """
  from centipede import controller
  extras.require('ribs.archives', 'a gait map', extra='qd')  # before writing
  directory = pathlib.Path(directory)
  n_genes = controller.genome_size(config.controller, config.body.leg_hinges)
  search = open_map(directory, config, spec, n_genes)
  entry = provenance.record('start' if search.iterations == 0 else 'resume',
                            config)
  entry['packages']['ribs'] = provenance.package_versions(False, ('ribs',)
                                                          )['ribs']
  provenance.append(directory, entry)
  trials = engine_c.Trials(config.body, config.task, config.controller,
                           spec.threads)
  while search.evaluations < spec.evaluations and not (stop and stop()):
    search = iterate(search, trials, config, spec)
    save(directory, search)
    if on_iteration is not None:
      on_iteration(search)
  return search
