"""The studies' library: a plan of runs, run or resumed, then measured and
tabulated.

A study is a ``Study`` (its folder, its plan of variants and seeds, the
settings laid over every variant) and three functions of its own: its rows
(``rows(study) -> list[dict]``, built with ``finished_runs`` and
``cached_json``), its writer (``write(study, rows)``, built with
``write_csv``, ``table_lines`` and ``cell``) and, optionally, its configs
(``Study.config_of``, by default ``variant_config``: the variant's file
over the paper's defaults). ``main(study, rows, write)`` is then its
command, with the flags every study has:

    python -m experiments.walking --only paper --seeds 0
    python -m experiments.walking --report      # the tables, no training

A run lives in ``<folder>/runs/<variant>/seed<k>/`` (the run files of
``centipede.rundir``): a finished run (summary.json) is skipped, an
interrupted one resumed from its checkpoint, so a killed study continues
where it stopped. Runs go seed by seed (every variant's seed 0 first).
Ctrl-C stops after the generation in progress.

The bars' thresholds (docs/spec.md §6) are here, once, for every study.
"""

from __future__ import annotations

import argparse
import collections
import csv
import dataclasses
import json
import math
import pathlib
import statistics
import sys
from collections.abc import Callable, Iterable, Sequence
from typing import Any

from centipede import gait

# The walking bar's thresholds (docs/spec.md §6), shared by every study's
# criteria and labels.
DUTY_FACTOR = 0.5          # slip-aware stance duty factor, at least
WAVE_CONSISTENCY = gait.NEIGHBOUR_CONSISTENCY  # each side's, at least
ANTIPHASE = 0.75           # share of pairs in antiphase, at least
TORSO_DOWN = 0.05          # share of steps with a torso on the floor, at most
MOVED_M = 0.6              # metres toward the light, at least
MOVED_M_N50 = 0.3          # the same on 50 segments, at least
# A coordinated stepping gait's feet swing forward in the air: on the floor
# in at most this share of their forward-swing steps.
FORWARD_SWING_CONTACT = 0.1
# A passive trunk of 50 segments is replayed on this many segments.
TRANSFER_SEGMENTS = 50
# A class that survives the start (``robust_replays``, ``robust_verdict``):
# the best genome replayed from random initial phases, each from one of
# these seeds (controller.start_phase_seed), and at these multiples of the
# floor's friction; a class counts where at least ROBUST_AGREE of these
# ROBUST_REPLAYS replays have it. A controller with no phases of its own to
# start has its plain replay in place of the start replays, and needs the
# same share of its three.
START_PHASE_SEEDS = (0, 1, 2, 3, 4)
FRICTION_FACTORS = (0.9, 1.1)
ROBUST_REPLAYS = len(START_PHASE_SEEDS) + len(FRICTION_FACTORS)
ROBUST_AGREE = 4
ROBUST_ENGINE = 'c'
UNSETTLED = 'unsettled'


def variant_config(study: Study, name: str, seed: int,
                   assignments: tuple[str, ...] = ()):
  """The RunConfig of the variant ``name`` for a seed: the paper's defaults
  with each of study.settings, then ``<study.variants>/<name>.json`` over
  them, then each 'section.field=value' of assignments; cli.UsageError
  naming the variant for a missing file or a bad value."""
  from centipede import cli
  from centipede.config import RunConfig
  try:
    base = RunConfig()
    for assignment in study.settings:
      base = base.with_assignment(assignment)
    data = json.loads((study.variants / f'{name}.json').read_text())
    config = RunConfig.from_dict(data, base=base).replace('seed', seed)
    for assignment in assignments:
      config = config.with_assignment(assignment)
    return config
  except (OSError, ValueError) as error:
    raise cli.UsageError(f'variant {name}: {error}') from None


@dataclasses.dataclass(frozen=True)
class Study:
  """A study's static settings.

  Attributes:
    name: its name, as ``python -m experiments.<name>`` runs it.
    folder: where its results.* are written; runs/ and variants/ are in it.
    plan: (variant, seeds) pairs, in the order of the tables.
    settings: 'section.field=value' laid over the paper's defaults under
      every variant's file.
    devices: the CPU devices a population is split over (the engine c runs
      on one, over threads).
    config_of: (study, variant, seed, assignments) -> RunConfig.
    variants_from: the folder of the variants' files, if not
      folder/variants (another study's).
  """

  name: str
  folder: pathlib.Path
  plan: tuple[tuple[str, int], ...]
  settings: tuple[str, ...] = ()
  devices: int = 1
  config_of: Callable[..., Any] = variant_config
  variants_from: pathlib.Path | None = None

  @property
  def runs(self) -> pathlib.Path:
    return self.folder / 'runs'

  @property
  def variants(self) -> pathlib.Path:
    return self.variants_from or self.folder / 'variants'

  @property
  def prog(self) -> str:
    return f'experiments.{self.name}'

  def run_dir(self, name: str, seed: int) -> pathlib.Path:
    return self.runs / name / f'seed{seed}'

  def config(self, name: str, seed: int, assignments: tuple[str, ...] = ()):
    return self.config_of(self, name, seed, assignments)

  def names(self) -> list[str]:
    return [name for name, _ in self.plan]


def planned_runs(study: Study, only: Sequence[str] | None = None,
                 seeds: Sequence[int] | None = None) -> list[tuple[str, int]]:
  """(variant, seed) pairs in the order they run: seed by seed, every
  variant's seed 0 first; only and seeds narrow it. An unknown variant is a
  cli.UsageError naming it."""
  from centipede import cli
  unknown = sorted(set(only or ()) - set(study.names()))
  if unknown:
    raise cli.UsageError(f'--only {unknown}: the study\'s variants are '
                         f'{study.names()}')
  chosen = [(name, n) for name, n in study.plan
            if only is None or name in only]
  most = max(n for _, n in chosen)
  return [(name, seed) for seed in range(most) for name, n in chosen
          if seed < n and (seeds is None or seed in seeds)]


def finished_runs(study: Study, by_seed: bool = False
                  ) -> list[tuple[str, int, pathlib.Path]]:
  """(variant, seed, run directory) of every finished run of the plan,
  variant by variant (by_seed: seed by seed)."""
  from centipede import rundir
  pairs = (planned_runs(study) if by_seed else
           [(name, seed) for name, n in study.plan for seed in range(n)])
  return [(name, seed, study.run_dir(name, seed)) for name, seed in pairs
          if (study.run_dir(name, seed) / rundir.SUMMARY).exists()]


def summary(run_dir: pathlib.Path) -> dict[str, Any]:
  """A finished run's summary.json."""
  from centipede import rundir
  return json.loads((run_dir / rundir.SUMMARY).read_text())


def train_run(config, run_dir: pathlib.Path, mesh, label: str,
              actors: int = 0, address: str | None = None) -> bool:
  """Runs config in run_dir, or resumes it there, or skips it if it has
  finished (summary.json), on mesh (one device in an engine that runs on
  the host's threads; with actors > 0 the engine c's trials on that many
  Ray actors at address); True if it finished, False if stopped (Ctrl-C).
  A mismatching resume, or actors for another engine than c, is a
  cli.UsageError naming run_dir."""
  from centipede import cli, engines, evolution, parallel, progress, rundir
  if engines.runs_on_host(config.body):
    mesh = parallel.population_mesh(1)
  if (run_dir / rundir.SUMMARY).exists():
    return True
  try:
    if actors:
      from centipede import ray_trials
      ray_trials.check(config, actors, address)
    if (run_dir / rundir.CONFIG).exists():
      start = rundir.resume(run_dir, config)
    else:
      start = rundir.create(run_dir, config)
  except (rundir.RunDirError, ValueError, ImportError) as error:
    raise cli.UsageError(f'{run_dir}: {error}') from None
  print(f'study: {label} -> {run_dir}', file=sys.stderr, flush=True)
  with evolution.StopRequest('study') as stop:
    result = evolution.run(config, start, mesh,
                           progress.Progress(config.ga.n_generations), stop,
                           actors=actors, address=address)
  progress.end_line()
  return result is not None


def train_all(runs: Iterable[tuple[Callable[[], Any], pathlib.Path, str]],
              mesh, prog: str, actors: int = 0,
              address: str | None = None) -> int | None:
  """Trains each (config_of, run_dir, label) of runs in order with
  ``train_run(config_of(), run_dir, mesh, label, actors, address)``; None
  when every run has finished, else the command's exit status: 2 for a
  cli.UsageError (printed as prog's one line) or 130 when a run was stopped
  (Ctrl-C)."""
  from centipede import cli
  for config_of, run_dir, label in runs:
    try:
      finished = train_run(config_of(), run_dir, mesh, label, actors,
                           address)
    except cli.UsageError as error:
      return cli.usage_error(prog, error)
    if not finished:
      print('study: stopped; run it again to continue', file=sys.stderr)
      return 130
  return None


def cached_figures(path: pathlib.Path, *keys: str) -> dict[str, Any] | None:
  """The figures in path if they exist and were written by this version of
  the measures (analysis.ANALYSIS_VERSION, read at figures[keys...]), else
  None: figures of another version are recomputed, never reused."""
  from centipede import analysis
  if not path.exists():
    return None
  figures = json.loads(path.read_text())
  written = figures
  for key in keys:
    written = written.get(key, {})
  return (figures if written.get('analysis_version')
          == analysis.ANALYSIS_VERSION else None)


def cached_json(run_dir: pathlib.Path, name: str,
                compute: Callable[[], dict[str, Any]], *keys: str,
                fresh: Callable[[dict[str, Any]], bool] = lambda _: True
                ) -> dict[str, Any]:
  """run_dir/name's figures if ``cached_figures(path, *keys)`` keeps them
  and fresh(them) holds; else compute(), written there and returned."""
  from centipede import rundir
  cached = cached_figures(run_dir / name, *keys)
  if cached is not None and fresh(cached):
    return cached
  figures = compute()
  rundir.write_json(run_dir, name, figures)
  return figures


def evaluate_controls(run_dir: pathlib.Path,
                      controls_of: Callable[[Any], Sequence[str]],
                      control_run: Callable[[Any, Any, str], tuple[Any, Any]],
                      engine: str = 'c', travel_share: float | None = None,
                      fresh: Callable[[dict[str, Any]], bool] = lambda _: True
                      ) -> dict[str, dict[str, Any]]:
  """{control: ``replay_figures`` of it} for each of the run's controls,
  controls_of(its config) (names; {} if none): control_run(config, genome,
  control) -> (config, genome) of a control, made from the run's config
  (its engine replaced by ``engine``) and best genome f32[G]. Cached in
  controls.json as evaluation.json is, and recomputed when a control is
  missing or fresh(its figures) fails."""
  from centipede import rundir
  config = rundir.read_config(run_dir)
  controls = controls_of(config)
  if not controls:
    return {}
  config = config.replace('body.engine', engine)

  def compute():
    import numpy as np
    genome = np.load(run_dir / rundir.BEST_GENOME)
    return {control: replay_figures(*control_run(config, genome, control),
                                    travel_share=travel_share)
            for control in controls}

  def complete(figures):
    return all(control in figures and fresh(figures[control])
               for control in controls)
  return cached_json(run_dir, 'controls.json', compute, controls[0], 'own',
                     fresh=complete)


def replay_figures(config, genome, travel_share: float | None = None
                   ) -> dict[str, dict[str, Any]]:
  """{'own': ..., 'N50': ...}: ``analysis.measure`` of the genome f32[G]
  replayed in config's engine on its own body and on TRANSFER_SEGMENTS
  segments; with travel_share, of the part of each trial in which the head
  travels (``analysis.while_travelling``; the figures then record
  travel_share and travel_s, the seconds measured). A passive trunk of 50
  segments is a kinematic tree 52 deep, a large MJX program to compile
  level by level; that replay runs in C MuJoCo (engine 'reference')
  instead, with the same controller, start and fitness, and the figures
  say which engine ran."""
  from centipede import analysis, engines
  from centipede.replay import replay_trial
  figures = {}
  for label, n_segments in (('own', config.body.n_segments),
                            ('N50', TRANSFER_SEGMENTS)):
    trial = config.replace('body.n_segments', n_segments)
    if trial.body.passive_trunk and n_segments > config.body.n_segments:
      trial = trial.replace('body.engine', 'reference')
    score, trajectory = replay_trial(genome, trial)
    figures[label] = analysis.measure_while_travelling(
        trial, score, trajectory, travel_share)
    figures[label]['engine'] = engines.label(trial.body)
  return figures


def robust_conditions(config) -> list[tuple[str, Any]]:
  """(label, config) of each robust replay of a run's config, in
  ROBUST_ENGINE: 'start k' for each of START_PHASE_SEEDS (only where the
  oscillator has phases of its own, else one 'plain' replay), then
  'friction xF' for each of FRICTION_FACTORS."""
  from centipede.config import PHASED_OSCILLATORS
  config = config.replace('body.engine', ROBUST_ENGINE)
  if config.controller.oscillator in PHASED_OSCILLATORS:
    starts = [(f'start {seed}',
               config.replace('controller.start_phase_seed', seed))
              for seed in START_PHASE_SEEDS]
  else:
    starts = [('plain', config)]
  return starts + [(f'friction x{factor:g}', config.replace(
      'body.friction', factor * config.body.friction))
      for factor in FRICTION_FACTORS]


def class_row(figures: dict[str, Any]) -> dict[str, Any]:
  """What the classes read of a replay's ``analysis.measure`` figures:
  ``analysis.walking_row`` and forward_swing_contact_fraction."""
  from centipede import analysis
  return {**analysis.walking_row(figures),
          'forward_swing_contact_fraction': figures[
              'forward_swing_contact_fraction']}


def population_figures(config, genomes, travel_share: float | None = None
                       ) -> list[dict[str, Any]]:
  """``analysis.measure_while_travelling`` of each genome of genomes
  f32[E, G]: their trials of config run as one population in its engine,
  on one thread ([] without genomes)."""
  import numpy as np

  from centipede import analysis, engines
  from centipede import trial as trial_lib
  genomes = np.asarray(genomes, np.float32)
  if not len(genomes):
    return []
  scores, record = engines.get(config.body.engine).population_trials(
      config.body, config.task, config.controller, 1)(genomes)
  return [analysis.measure_while_travelling(
      config, float(score), trial_lib.Trajectory(*(f[i] for f in record)),
      travel_share) for i, score in enumerate(scores)]


def robust_rows(config, genomes, travel_share: float | None = None
                ) -> list[dict[str, dict[str, Any]]]:
  """For each genome of genomes f32[E, G]: {label: ``class_row`` of its
  trial under that condition of ``robust_conditions``(config)}, measured
  while the head travels (travel_share), each with its analysis_version
  and travel_share (``population_figures`` of each condition)."""
  found: list[dict[str, dict[str, Any]]] = [{} for _ in genomes]
  for label, trial in robust_conditions(config):
    for replays, figures in zip(found, population_figures(
        trial, genomes, travel_share), strict=True):
      replays[label] = {**class_row(figures), 'travel_share': travel_share,
                        'analysis_version': figures['analysis_version']}
  return found


def robust_replays(run_dir: pathlib.Path, travel_share: float | None = None
                   ) -> dict[str, dict[str, Any]]:
  """``robust_rows`` of the run's best genome on its own body, cached in
  robustness.json as evaluation.json is."""
  from centipede import rundir
  config = rundir.read_config(run_dir)
  labels = [label for label, _ in robust_conditions(config)]

  def compute():
    import numpy as np
    genome = np.load(run_dir / rundir.BEST_GENOME)
    return robust_rows(config, genome[None], travel_share)[0]

  def complete(replays):
    return all(label in replays
               and replays[label]['travel_share'] == travel_share
               for label in labels)
  return cached_json(run_dir, 'robustness.json', compute, labels[0],
                     fresh=complete)


def robust_verdict(values: Sequence[str]) -> tuple[str, str]:
  """(the class that holds, its agreement 'n/m') from the classes of a
  run's robust replays: the commonest where it has at least ROBUST_AGREE of
  ROBUST_REPLAYS' share of them, else UNSETTLED with the commonest's
  count."""
  counts = collections.Counter(values)
  found, count = max(counts.items(), key=lambda item: (item[1], item[0]))
  needed = math.ceil(ROBUST_AGREE * len(values) / ROBUST_REPLAYS)
  return (found if count >= needed else UNSETTLED,
          f'{count}/{len(values)}')


def median_of(rows: Sequence[dict[str, Any]], column: str) -> float | None:
  """The median of a column over rows, its Nones left out; None if all
  are."""
  values = [row[column] for row in rows if row[column] is not None]
  return statistics.median(values) if values else None


def cell(value) -> str:
  """A table cell: floats to 3 significant digits, None empty."""
  if isinstance(value, float):
    return f'{value:.3g}'
  return '' if value is None else str(value)


def write_csv(path: pathlib.Path, columns: Sequence[str],
              rows: Sequence[dict[str, Any]]) -> None:
  with open(path, 'w', newline='') as file:
    writer = csv.DictWriter(file, columns, lineterminator='\n')
    writer.writeheader()
    writer.writerows(rows)


def table_lines(header: Sequence[str], rows: Iterable[Sequence[str]]
                ) -> list[str]:
  """A markdown table: its header line, the rule and one line per row of
  cells (strings)."""
  return ['| ' + ' | '.join(header) + ' |',
          '| ' + ' | '.join('---' for _ in header) + ' |',
          *('| ' + ' | '.join(row) + ' |' for row in rows)]


def parse_args(study: Study, description: str,
               argv: Sequence[str] | None = None) -> argparse.Namespace:
  """The flags every study has."""
  parser = argparse.ArgumentParser(prog=f'python -m {study.prog}',
                                   description=description)
  parser.add_argument('--only', nargs='+', metavar='VARIANT',
                      help='these variants only (default: the whole study)')
  parser.add_argument('--seeds', nargs='+', type=int, metavar='K',
                      help="these seeds only (default: each variant's)")
  parser.add_argument('--report', action='store_true',
                      help='evaluate finished runs and write the tables; '
                           'train nothing')
  parser.add_argument('--devices', type=int, default=study.devices,
                      help='CPU devices to split a population over (default '
                           f'{study.devices}: the split the committed runs '
                           'used; the engine c runs on one, over threads)')
  parser.add_argument('--set', action='append', default=[],
                      metavar='SECTION.FIELD=VALUE',
                      help='set a config field of every run it starts (a '
                           'run made without it resumes only without it); '
                           'repeatable')
  from centipede import cli
  cli.add_ray_flags(parser)
  return parser.parse_args(argv)


def main(study: Study, rows: Callable[[Study], list[dict[str, Any]]],
         write: Callable[[Study, list[dict[str, Any]]], None],
         description: str, argv: Sequence[str] | None = None) -> int:
  """The study's command: trains what its plan (narrowed by the flags)
  has not finished, unless --report, then writes the tables of every
  finished run; the exit status."""
  args = parse_args(study, description, argv)
  from centipede import cli, parallel
  try:
    plan = planned_runs(study, args.only, args.seeds)
  except cli.UsageError as error:
    return cli.usage_error(study.prog, error)
  parallel.request_cpu_devices(args.devices)
  cli.use_compile_cache()
  if not args.report:
    assignments = tuple(args.set)
    status = train_all(
        [(lambda name=name, seed=seed: study.config(name, seed, assignments),
          study.run_dir(name, seed), f'{name} seed {seed}')
         for name, seed in plan],
        parallel.population_mesh(args.devices), study.prog,
        args.actors or 0, args.ray_address)
    if status is not None:
      return status
  table = rows(study)
  write(study, table)
  print(f'{study.name} study: {len(table)} rows in '
        f'{study.folder / "results.md"}')
  return 0
