"""The gait-map study: which gaits can this creature use at each speed, and
which costs least?

    python -m experiments.gait_map               # map what is missing
    python -m experiments.gait_map --only chain
    python -m experiments.gait_map --report      # figures and tables only

Each map (``GAIT_MAP.maps``) is a ``centipede.gait_map`` search over the
speed and the stance duty factor of the emergence study's weak-hip,
weak-lift stepping body (``stepping_weak_hip_lift_far_per_leg``: 12
substeps, the light 10 m ahead), its cost of transport the objective: with
the structure-free per-leg oscillators, and with the coupled chain beside
it. Maps live in ``maps/<name>/``, checkpointed every iteration: a killed
or stopped map resumes where it stopped, and one at its budget is skipped.

The report replays elites on the paper's whole trial, measured as the
emergence study measures its runs (while the head travels): per speed
column the cheapest passing elite (``speed_bins``), the cheapest walk and
the fastest gait, each of those two also written as a run directory
(``maps/<name>/<role>/``: config.json, best_genome.npy) for
``centipede.evaluate`` and the fine reference (fine_replay.json). Cached in
``maps/<name>/report.json`` until the archive or the measures change.
"""

from __future__ import annotations

import argparse
import dataclasses
import pathlib
import shutil
import statistics
import sys
from collections.abc import Sequence
from typing import Any

from experiments import studylib

HERE = pathlib.Path(__file__).resolve().parent
# The swing time's spread over speed bins that Wilson's rule allows: the
# ±20 % question of issue 45.
SWING_SPREAD = 0.2
# Walk candidates: passing elites whose duty factor on the map is at least
# this (the whole trial may move it across 0.5), cheapest first.
WALK_CANDIDATE_DUTY = 0.4
TRAVEL_SHARE = 0.9   # as the emergence study measures its runs
REPORT = 'report.json'
ROLES = ('walk', 'fastest')
COLUMNS = ('map', 'role', 'speed_bin', 'map_speed', 'map_duty_factor',
           'map_cost_of_transport', 'speed', 'duty_factor',
           'cost_of_transport', 'cell_shift', 'moved_m', 'stride_frequency',
           'stride_length', 'stance_s', 'swing_s', 'wave_lag', 'wave_L',
           'wave_R', 'neighbours_L', 'neighbours_R', 'antiphase_fraction',
           'torso_contact_fraction', 'gait_class', 'gait_class_robust',
           'gait_class_agree', 'walk_robust', 'walk_agree')


@dataclasses.dataclass(frozen=True)
class MapStudy:
  """A gait-map study's static settings.

  Attributes:
    folder: where results.*, map.png, speed_bins.png and maps/ go.
    variant: the body's variant file (in variants), over the paper's
      defaults.
    variants: the folder of variant files.
    maps: (name, assignments over the variant, MapSpec fields over spec)
      of each map.
    settings: assignments under every map's (the engine, the trial).
    full_steps: the whole trial the report replays elites on.
    spec: the maps' MapSpec (``centipede.gait_map``).
    reported: the maps the report replays and draws.
    compared: the maps ``write_comparison`` tables side by side.
  """

  folder: pathlib.Path
  variant: str
  variants: pathlib.Path
  maps: tuple[tuple[str, tuple[str, ...], dict[str, Any]], ...]
  settings: tuple[str, ...]
  full_steps: int
  spec: Any
  reported: tuple[str, ...]
  compared: tuple[str, ...] = ()

  def names(self) -> list[str]:
    return [name for name, _, _ in self.maps]

  def config(self, name: str):
    """The RunConfig of map ``name``'s trials."""
    study = studylib.Study('gait_map', self.folder, (), self.settings,
                           variants_from=self.variants)
    assignments = {n: a for n, a, _ in self.maps}[name]
    return studylib.variant_config(study, self.variant, 0, assignments)

  def map_spec(self, name: str, **changes):
    """Map name's MapSpec: spec, its own fields, then changes."""
    from centipede import gait_map
    own = {n: fields for n, _, fields in self.maps}[name]
    return gait_map.MapSpec(**{**self.spec.to_dict(), **own, **changes})

  def full_config(self, name: str):
    """Map name's trials on the whole trial."""
    return self.config(name).replace('task.n_steps', self.full_steps)

  def map_dir(self, name: str) -> pathlib.Path:
    return self.folder / 'maps' / name


def study_spec(**changes):
  """The study's MapSpec: speed 0-0.8 body lengths/s (the emergence study's
  runs reach 0.64) by stance 0-1, 20 x 20; a passing gait moves 0.15 m,
  keeps its torsos down at most studylib.TORSO_DOWN of the time, does not
  drag, and is still on its way at 0.8 of the trial (a head that keeps a
  steady speed comes 90 % of its way at 0.9 of the trial; one that lurches
  forward and stops, as the first passing gaits of a map at 0.5 did, at
  a third of it); 50,000 evaluations."""
  from centipede import gait_map
  return gait_map.MapSpec(**{
      'ranges': ((0.0, 0.8), (0.0, 1.0)), 'min_moved_m': 0.15,
      'min_travel_share': 0.8, 'max_torso_fraction': studylib.TORSO_DOWN,
      **changes})


# The controllers mapped: the evolved ones and the designed baseline.
CONTROLLERS = {
    'per_leg': (),
    'chain': ('controller.oscillator=coupled',),
    'designed': ('controller.foot_contact=false', 'controller.oscillator=clock',
                 'controller.law=designed'),
}
# The searches compared at equal budget on each controller.
SEARCHES = ('cma_me', 'cma_mae', 'map_elites_line')
COMPARISON_EVALUATIONS = 15_000
# Budgets of their own: the searches chosen for each evolved controller go
# on to the long maps, and the designed baseline runs past where its
# coverage stopped growing (3,000 evaluations).
BUDGETS = {'chain_cma_me': 100_000, 'per_leg_map_elites_line': 100_000,
           'designed_cma_me': 5_800}


def _gait_map_study() -> MapStudy:
  # A trial of 250 control steps (4.2 s, half the paper's 8.3 s): the
  # report checks that the descriptors hold on the whole trial. The maps
  # 'per_leg' and 'chain' admit every genome (they predate the stability
  # check); each '<controller>_<search>' map admits only stable ones.
  first = {'stable_replays': 0}
  compared = tuple(
      (f'{controller}_{search}', assignments,
       {'algorithm': search, 'evaluations': BUDGETS.get(
           f'{controller}_{search}', COMPARISON_EVALUATIONS)})
      for controller, assignments in CONTROLLERS.items()
      for search in SEARCHES)
  return MapStudy(
      HERE, 'stepping_weak_hip_lift_far_per_leg',
      HERE.parent / 'emergence' / 'variants',
      (('per_leg', CONTROLLERS['per_leg'], first),
       ('chain', CONTROLLERS['chain'], first), *compared),
      ('body.engine=c', 'task.n_steps=250'), 500, study_spec(),
      ('per_leg', 'chain', 'designed_cma_me'),
      tuple(name for name, _, _ in compared))


GAIT_MAP = _gait_map_study()


def run_map(study: MapStudy, name: str, spec, actors: int = 0,
            address: str | None = None) -> bool:
  """Runs map ``name`` to spec's budget, or resumes it, with its progress
  bar (its trials on actors Ray actors at address, if actors > 0); True if
  it reached the budget, False if stopped (Ctrl-C, once or twice)."""
  from centipede import evolution, gait_map, progress
  config = study.config(name)
  progress.message(f'gait map {name}: {spec.algorithm} to '
                   f'{spec.n_iterations * spec.per_iteration:,} evaluations '
                   f'-> {study.map_dir(name)}')
  try:
    with evolution.StopRequest(f'gait map {name}', 'iteration') as stop:
      search = gait_map.run(config, spec, study.map_dir(name),
                            gait_map.progress_bar(config, spec), stop,
                            actors=actors, address=address)
  except KeyboardInterrupt:
    progress.end_line()
    return False
  progress.end_line()
  return search.evaluations >= spec.evaluations


def replay_rows(config, genomes) -> list[dict[str, Any]]:
  """``gait_row`` of each genome of genomes f32[E, G]: its trial of config
  in its engine, measured while the head travels
  (``studylib.population_figures``)."""
  return [gait_row(figures) for figures in
          studylib.population_figures(config, genomes, TRAVEL_SHARE)]


def add_robust_classes(config, genomes, rows: list[dict[str, Any]]
                       ) -> None:
  """Adds gait_class_robust and gait_class_agree (``studylib.
  robust_verdict`` of the gait's class over ``studylib.robust_rows``), and
  walk_robust (the same of ``is_walk``: 'walk' or 'no') and walk_agree
  (how many of the replays are walks), to
  each row, the replay of each genome of genomes f32[E, G]."""
  from experiments.emergence import study as emergence
  for row, replays in zip(rows, studylib.robust_rows(config, genomes,
                                                     TRAVEL_SHARE),
                          strict=True):
    row['gait_class_robust'], row['gait_class_agree'] = (
        studylib.robust_verdict([emergence.gait_class(replay)
                                 for replay in replays.values()]))
    walks = ['walk' if is_walk(replay) else 'no'
             for replay in replays.values()]
    row['walk_robust'] = studylib.robust_verdict(walks)[0]
    row['walk_agree'] = f'{walks.count("walk")}/{len(walks)}'


def gait_row(figures: dict[str, Any]) -> dict[str, Any]:
  """What the report shows of a replay's ``analysis.measure`` figures: its
  speed (body lengths/s), stance, cost, stepping and wave, and its class
  (the emergence study's ``gait_class``)."""
  from experiments.emergence import study as emergence
  row = studylib.class_row(figures)
  steps = figures['stepping']
  return {
      **row, 'speed': row['body_lengths_per_s'],
      'stride_frequency': steps['stride_frequency_hz'],
      'stride_length': steps['stride_length_m'],
      'stance_s': steps['stance_s'], 'swing_s': steps['swing_s'],
      'wave_lag': steps['wave_lag'], 'gait_class': emergence.gait_class(row)}


def is_walk(row: dict[str, Any]) -> bool:
  """Issue 45's walk: stance >= studylib.DUTY_FACTOR with a wave on both
  sides in the same direction (the emergence study's STANCE and WAVE)."""
  from experiments.emergence import study as emergence
  return all(met(row) for _, met in (emergence.STANCE, emergence.WAVE))


def report(study: MapStudy, name: str) -> dict[str, Any]:
  """Map name's report (see the module docstring), cached in report.json
  until the map has more evaluations or the measures another version."""
  import numpy as np

  from centipede import gait_map
  directory = study.map_dir(name)
  search = gait_map.load(directory)
  spec = gait_map.read_spec(directory)
  archive = search.archive
  passing = passing_elites(archive)

  def compute():
    from centipede import analysis
    config = study.full_config(name)
    (low, high), bins = spec.ranges[0], spec.bins[0]
    width = (high - low) / bins

    def rows_of(picks, role, robust=True):
      rows = replay_rows(config, passing['genome'][picks])
      if robust:
        add_robust_classes(config, passing['genome'][picks], rows)
      for pick, row in zip(picks, rows, strict=True):
        cell = passing['index'][pick]
        replayed = archive.int_to_grid_index([archive.index_of_single(
            [row['speed'] or 0.0, row['duty_factor'] or 0.0])])[0]
        row.update(
            map=name, role=role, elite=int(pick),
            speed_bin=f'{low + cell[0] * width:.2f}-'
                      f'{low + (cell[0] + 1) * width:.2f}',
            map_speed=float(passing['measures'][pick][0]),
            map_duty_factor=float(passing['measures'][pick][1]),
            map_cost_of_transport=float(passing['cost_of_transport'][pick]),
            cell_shift=int(np.abs(replayed - cell).max()))
      return rows

    columns = passing['index'][:, 0]
    cheapest = [int(np.flatnonzero(columns == column)[np.argmin(
        passing['cost_of_transport'][columns == column])])
        for column in np.unique(columns)]
    standing = passing['measures'][:, 1] >= studylib.DUTY_FACTOR
    cheapest_walks = [int(np.flatnonzero((columns == column) & standing)[
        np.argmin(passing['cost_of_transport'][(columns == column)
                                               & standing])])
        for column in np.unique(columns[standing])]
    candidates = [int(i) for i in np.argsort(passing['cost_of_transport'],
                                             kind='stable')
                  if passing['measures'][i][1] >= WALK_CANDIDATE_DUTY]
    walks = [row for row in rows_of(candidates, 'walk', robust=False)
             if is_walk(row)]
    walk = min(walks, key=lambda row: row['cost_of_transport'], default=None)
    if walk is not None:
      add_robust_classes(config, passing['genome'][[walk['elite']]], [walk])
    fastest = rows_of([int(np.argmax(passing['measures'][:, 0]))]
                      if len(columns) else [], 'fastest')
    return {'analysis_version': analysis.ANALYSIS_VERSION,
            'evaluations': search.evaluations,
            'iterations': search.iterations,
            'wall_s': sum(row['wall_s'] for row in search.log),
            'cells': len(archive), 'passing_cells': len(columns),
            'speed_bins': rows_of(cheapest, 'cheapest at its speed'),
            'walk_bins': rows_of(cheapest_walks,
                                 'cheapest walk at its speed'),
            'walk_candidates': len(candidates),
            'walk': walk,
            'fastest': fastest[0] if fastest else None}

  found = studylib.cached_json(
      directory, REPORT, compute,
      fresh=lambda cached: (cached.get('evaluations') == search.evaluations
                            and 'walk_bins' in cached))
  figures = gait_map.archive_figures(archive)
  found = {**found, 'qd_score': figures['qd_score'],
           'coverage': figures['coverage']}
  for role in ROLES:
    if found[role] is not None:
      write_elite_dir(study, name, role,
                      passing['genome'][found[role]['elite']])
  return found


def passing_elites(archive) -> dict[str, Any]:
  """``gait_map.elites`` of the archive's passing gaits only."""
  from centipede import gait_map
  found = gait_map.elites(archive)
  return {key: value[found['passes']] for key, value in found.items()}


def write_elite_dir(study: MapStudy, name: str, role: str, genome) -> None:
  """maps/<name>/<role>/ as a run directory of one genome on the whole
  trial (config.json, best_genome.npy), for ``centipede.evaluate`` and the
  fine replay; rewritten only when the genome changes."""
  import numpy as np

  from centipede import rundir
  directory = study.map_dir(name) / role
  path = directory / rundir.BEST_GENOME
  if path.exists() and np.array_equal(np.load(path), genome):
    return
  directory.mkdir(parents=True, exist_ok=True)
  # What was made of another genome: its fine replay and its figures.
  (directory / 'fine_replay.json').unlink(missing_ok=True)
  shutil.rmtree(directory / 'eval', ignore_errors=True)
  rundir.write_config(directory, study.full_config(name))
  np.save(path, np.asarray(genome, np.float32))


def fine_replay(elite_dir: pathlib.Path, training: dict[str, Any]
                ) -> dict[str, Any]:
  """The elite's whole trial in the fine C reference
  (``experiments.walking.fine_replay.fine_body``), measured as the report
  measures it, against its training physics' row; cached in
  fine_replay.json. 'missed': the distance off by more than
  fine_replay.DISTANCE_TOLERANCE, or the class changed."""
  import numpy as np

  from centipede import analysis, rundir
  from experiments.walking import fine_replay as fine_lib

  def compute():
    fine, trial = fine_lib.fine_trial(
        rundir.read_config(elite_dir),
        np.load(elite_dir / rundir.BEST_GENOME))
    row = gait_row(analysis.measure_while_travelling(
        fine, trial.fitness, trial.trajectory, TRAVEL_SHARE))
    missed = []
    if fine_lib.distance_missed(row['moved_m'], training['moved_m']):
      missed.append(fine_lib.DISTANCE_MISSED)
    if row['gait_class'] != training['gait_class']:
      missed.append(f'class {training["gait_class"]}')
    return {'analysis_version': analysis.ANALYSIS_VERSION,
            'engine': 'C MuJoCo, float64',
            'body': dataclasses.asdict(fine.body),
            'fine': row, 'training': training, 'missed': missed}

  return studylib.cached_json(elite_dir, 'fine_replay.json', compute,
                              'fine')


def swing_spread(rows: Sequence[dict[str, Any]]) -> float | None:
  """The largest departure of a speed bin's swing time from their median,
  as a share of it; None with fewer than 2 bins."""
  swings = [row['swing_s'] for row in rows if row['swing_s'] is not None]
  if len(swings) < 2:
    return None
  centre = statistics.median(swings)
  return max(abs(value / centre - 1) for value in swings)


def other_studies() -> list[dict[str, Any]]:
  """The emergence and speed studies' finished runs as points of the map's
  axes: {'study', 'variant', 'oscillator', 'legs', 'speed' (body lengths/s),
  'duty_factor'}, each on its own body and trial (the emergence study's
  measured while the head travels, the speed study's over the whole
  trial)."""
  from centipede import rundir
  from experiments.emergence import study as emergence
  from experiments.speed import study as speed
  points = []
  for row in emergence.rows(emergence.EMERGENCE):
    if row['controller'] != emergence.EVOLVED or not row['travel_s']:
      continue
    body = rundir.read_config(emergence.EMERGENCE.run_dir(
        row['variant'], row['seed'])).body
    points.append({'study': 'emergence', 'variant': row['variant'],
                   'oscillator': row['oscillator'],
                   'legs': row['legs'],
                   'speed': row['moved_m'] / row['travel_s']
                   / (body.n_segments * body.segment_spacing),
                   'duty_factor': row['duty_factor']})
  for row in speed.rows(speed.SPEED):
    body = rundir.read_config(speed.SPEED.run_dir(
        speed.target_name(row['target_speed']), row['seed'])).body
    points.append({'study': 'speed', 'variant': row['variant'],
                   'oscillator': None, 'legs': body.legs,
                   'speed': row['speed']
                   / (body.n_segments * body.segment_spacing),
                   'duty_factor': row['duty_factor']})
  return points


def cost_grid(directory: pathlib.Path):
  """(``gait_map.cost_grid`` of the map in directory, its MapSpec)."""
  from centipede import gait_map
  spec = gait_map.read_spec(directory)
  return gait_map.cost_grid(gait_map.load(directory).archive, spec), spec


# Markers of the other studies' runs on the map: study -> (marker, colour).
OTHER_MARKERS = {'emergence': ('x', 'tab:red'), 'speed': ('+', 'black')}


def write_map_figure(study: MapStudy, reports: dict[str, dict[str, Any]],
                     points: Sequence[dict[str, Any]], caption: str) -> None:
  """map.png: each map's cost of transport over speed x stance duty factor
  (empty cells blank, one colour scale), its cheapest walk and fastest
  gait marked, the other studies' runs on the same axes."""
  import numpy as np
  from matplotlib.colors import LogNorm

  from centipede import gait_map, plots
  plt = plots.pyplot()
  figure, axes = plt.subplots(1, len(reports), squeeze=False,
                              figsize=(5.6 * len(reports), 5.0),
                              constrained_layout=True)
  grids = {name: cost_grid(study.map_dir(name)) for name in reports}
  costs = np.concatenate([grid[np.isfinite(grid)].ravel()
                          for grid, _ in grids.values()])
  norm = LogNorm(*(np.percentile(costs, [1, 99]) if len(costs) else (1, 10)))
  image = None
  for ax, (name, found) in zip(axes[0], reports.items(), strict=True):
    grid, spec = grids[name]
    (x0, x1), (y0, y1) = spec.ranges
    image = gait_map.heatmap(ax, grid, spec, norm=norm)
    for other, (marker, colour) in OTHER_MARKERS.items():
      mine = [p for p in points if p['study'] == other
              and p['variant'] != study.variant]
      ax.plot([p['speed'] for p in mine], [p['duty_factor'] for p in mine],
              marker, color=colour, ms=6, ls='none',
              label=f'{other} study runs')
    mine = [p for p in points if p['variant'] == study.variant]
    ax.plot([p['speed'] for p in mine], [p['duty_factor'] for p in mine],
            'o', mfc='none', mec='tab:red', ms=8, ls='none',
            label=f'{study.variant} (8.3 s)')
    for role, marker in zip(ROLES, ('*', 'D'), strict=True):
      if found[role] is not None:
        ax.plot(found[role]['map_speed'], found[role]['map_duty_factor'],
                marker, color='white', mec='black', ms=11, ls='none',
                label={'walk': 'cheapest walk', 'fastest': 'fastest'}[role])
    ax.axhline(studylib.DUTY_FACTOR, color='grey', lw=0.8, ls='--')
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    cells = int(np.isfinite(grid).sum())
    share = cells / grid.size
    ax.set_title(f'{name}: {cells} of {grid.size} cells ({share:.0%}), '
                 f'{found["evaluations"]:,} evaluations', fontsize=10)
    ax.legend(fontsize=7, loc='upper right')
  figure.colorbar(image, ax=axes[0].tolist(), label=gait_map.HEATMAP_LABEL)
  figure.suptitle(caption, fontsize=9)
  plots.save(figure, study.folder / 'map.png')


# The panels of speed_bins.png: (columns, axis label).
BIN_PANELS = ((('stance_s', 'swing_s'), 'stance and swing time (s)'),
              (('duty_factor',), 'stance duty factor'),
              (('stride_frequency',), 'stride frequency (Hz)'),
              (('cost_of_transport',), 'cost of transport'))


def write_bins_figure(study: MapStudy, reports: dict[str, dict[str, Any]]
                      ) -> None:
  """speed_bins.png: per speed bin the cheapest elite's stance and swing
  time, duty factor, stride frequency and cost against its whole trial's
  speed, each map a colour."""
  from centipede import plots
  plt = plots.pyplot()
  figure, axes = plt.subplots(1, len(BIN_PANELS), constrained_layout=True,
                              figsize=(4 * len(BIN_PANELS), 3.6))
  for ax, (columns, label) in zip(axes, BIN_PANELS, strict=True):
    for (name, found), colour in zip(reports.items(),
                                     ('tab:blue', 'tab:orange', 'tab:green'),
                                     strict=False):
      for column, style in zip(columns, ('o-', 's--'), strict=False):
        rows = sorted((row for row in found['speed_bins']
                       if row[column] is not None and row['speed'] is not None),
                      key=lambda row: row['speed'])
        ax.plot([row['speed'] for row in rows], [row[column] for row in rows],
                style, color=colour, ms=4,
                label=f'{name} {column.removesuffix("_s")}')
    if columns == ('duty_factor',):
      ax.axhline(studylib.DUTY_FACTOR, color='grey', lw=0.8, ls='--')
    ax.set_xlabel('speed (body lengths/s), whole trial')
    ax.set_ylabel(label)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
  plots.save(figure, study.folder / 'speed_bins.png')


def answer_lines(found: dict[str, Any]) -> list[str]:
  """results.md's answers for one map: the swing time's spread over the
  speed bins, how many bins' cheapest gaits stand less than half the
  cycle, the cheapest walk and the fastest gait."""
  bins = found['speed_bins']
  spread = swing_spread(bins)
  running = [row for row in bins
             if (row['duty_factor'] or 0) < studylib.DUTY_FACTOR]
  held = [row for row in bins if row['cell_shift'] == 0]
  near = [row for row in bins if row['cell_shift'] <= 1]
  speed_shift = [abs(row['speed'] - row['map_speed']) for row in bins]
  duty_shift = [abs((row['duty_factor'] or 0) - row['map_duty_factor'])
                for row in bins]
  lines = [f'The whole trial keeps {len(held)} of {len(bins)} of these '
           f'elites in their cell and {len(near)} within one cell of it; '
           'their speed moves by a median of '
           + (f'{statistics.median(speed_shift):.3f} body lengths/s and '
              f'their stance by {statistics.median(duty_shift):.3f}.'
              if bins else '(none).'), '',
           'Swing time over the speed bins: within '
           + ('(too few bins)' if spread is None else f'{spread:.0%}')
           + f" of its median (Wilson's rule: {SWING_SPREAD:.0%}); "
           f"{len(running)} of {len(bins)} bins' cheapest gaits stand on a "
           'foot less than half the cycle.', '']
  lines += [transition_line(found), '']
  for role in ROLES:
    row = found[role]
    what = ({'walk': 'The cheapest walk (stance >= 0.5, a travelling wave '
                     'on both '
                     f'sides; of {found["walk_candidates"]} candidates)',
             'fastest': 'The fastest passing gait'}[role])
    lines.append(f'{what}: ' + ('none.' if row is None else
                 f'speed {row["speed"]:.3g} body lengths/s, stance '
                 f'{row["duty_factor"]:.3g}, cost of transport '
                 f'{row["cost_of_transport"]:.3g}, waves {row["wave_L"]}/'
                 f'{row["wave_R"]}, class {row["gait_class"]}; over its '
                 'robust replays (random starts, friction x0.9 and x1.1) '
                 f'class {row["gait_class_robust"]} '
                 f'({row["gait_class_agree"]}), a walk in '
                 f'{row["walk_agree"]} of them.'))
  return lines


def transition_line(found: dict[str, Any]) -> str:
  """Per speed bin where both exist on the whole trial, whether the
  cheapest walk (stance >= studylib.DUTY_FACTOR there) or the cheapest
  gait of the bin costs less: the walk-run question."""
  walks = {row['speed_bin']: row for row in found['walk_bins']
           if (row['duty_factor'] or 0) >= studylib.DUTY_FACTOR}
  parts = []
  for row in found['speed_bins']:
    walk = walks.get(row['speed_bin'])
    if walk is None or None in (walk['cost_of_transport'],
                                row['cost_of_transport']):
      continue
    cheaper = ('walk' if walk['cost_of_transport'] <= row['cost_of_transport']
               else 'run')
    parts.append(f'{row["speed_bin"]}: walk {walk["cost_of_transport"]:.3g}'
                 f', cheapest {row["cost_of_transport"]:.3g} (stance '
                 f'{row["duty_factor"]:.2f}) -> {cheaper}')
  return ('A walk by its duty factor (stance >= '
          f'{studylib.DUTY_FACTOR}) against the cheapest gait per speed bin, '
          'whole trial: '
          + ('; '.join(parts) if parts else 'no bin holds a walk') + '.')


def write_results(study: MapStudy, reports: dict[str, dict[str, Any]]
                  ) -> None:
  """results.csv (every replayed elite's row of COLUMNS) and results.md
  (per map its counts, its speed bins and its answers)."""
  rows = [row for found in reports.values()
          for row in (*found['speed_bins'], *found['walk_bins'],
                      *(found[role] for role in ROLES))
          if row is not None]
  studylib.write_csv(study.folder / 'results.csv', COLUMNS,
                     [{column: row.get(column) for column in COLUMNS}
                      for row in rows])
  shown = COLUMNS[2:]
  lines = ['# Gait-map study: results', '']
  for name, found in reports.items():
    lines += [f'## {name}', '',
              f'{found["evaluations"]:,} evaluations in '
              f'{found["iterations"]} iterations '
              f'({found["wall_s"] / 3600:.1f} h of search); '
              f'{found["cells"]} cells held, {found["passing_cells"]} by a '
              f'passing gait (coverage {found["coverage"]:.1%}, QD score '
              f'{found["qd_score"]:.2f}: the sum of 1 / (1 + cost of '
              'transport) over them). Each row is the cheapest passing '
              'elite of its speed column on the whole '
              f"{study.full_steps}-step trial (map_*: on the map's trial; "
              'cell_shift: how many cells '
              "away the whole trial's descriptors fall, along the axis "
              'that moves more).', '',
              *studylib.table_lines(shown, (
                  [studylib.cell(row.get(column)) for column in shown]
                  for row in found['speed_bins'])), '',
              'Per speed column, the cheapest elite of stance >= '
              f"{studylib.DUTY_FACTOR} on the map's trial, on the whole "
              'trial:', '',
              *studylib.table_lines(shown, (
                  [studylib.cell(row.get(column)) for column in shown]
                  for row in found['walk_bins'])), '',
              *answer_lines(found), '']
  (study.folder / 'results.md').write_text('\n'.join(lines))


def search_figures(directory: pathlib.Path) -> dict[str, Any]:
  """What the search comparison shows of a map, from its archive and log
  (on the map's trial): evaluations, the stability replays' trials and the
  share of checked genomes found stable, QD score, passing cells, walk
  cells (a passing elite of stance >= studylib.DUTY_FACTOR), the fastest
  passing speed, and the cheapest passing and walking cost per speed
  column {column: cost}."""
  import numpy as np

  from centipede import gait_map
  search = gait_map.load(directory)
  spec = gait_map.read_spec(directory)
  found = passing_elites(search.archive)
  checked = sum(row.get('checked') or 0 for row in search.log)
  unstable = sum(row.get('unstable') or 0 for row in search.log)
  walks = found['measures'][:, 1] >= studylib.DUTY_FACTOR

  def cheapest(mask):
    costs: dict[int, float] = {}
    for column, cost in zip(found['index'][mask, 0],
                            found['cost_of_transport'][mask], strict=True):
      costs[int(column)] = min(costs.get(int(column), np.inf), float(cost))
    return costs

  return {'algorithm': spec.algorithm, 'evaluations': search.evaluations,
          'stable_replays': spec.stable_replays, 'log': search.log,
          'replays': checked * spec.stable_replays,
          'stable_share': None if not checked else 1 - unstable / checked,
          **gait_map.archive_figures(search.archive),
          'walk_cells': int(walks.sum()),
          'top_speed': (float(found['measures'][:, 0].max())
                        if len(walks) else None),
          'cheapest': cheapest(np.ones(len(walks), bool)),
          'cheapest_walk': cheapest(walks)}


def write_comparison(study: MapStudy) -> dict[str, dict[str, Any]]:
  """comparison.md: the figures of ``search_figures`` for every map of
  study.compared with a checkpoint, the same at each controller's common
  budget, and per speed column each one's cheapest passing gait and
  cheapest walk; {name: figures}."""
  from centipede import gait_map
  figures = {name: search_figures(study.map_dir(name))
             for name in study.compared
             if (study.map_dir(name) / gait_map.CHECKPOINT).exists()}
  if not figures:
    return figures
  spec = study.spec
  (low, high), bins = spec.ranges[0], spec.bins[0]
  width = (high - low) / bins
  columns = sorted({c for f in figures.values() for c in f['cheapest']})
  head = ('map', 'search', 'evaluations', 'stability replays',
          'stable share', 'QD score', 'passing cells', 'walk cells',
          'fastest (bl/s)', 'cheapest cost')
  rows = [(name.rsplit('_' + f['algorithm'], 1)[0], f['algorithm'],
           f'{f["evaluations"]:,}', f'{f["replays"]:,}',
           studylib.cell(f['stable_share']), f'{f["qd_score"]:.2f}',
           str(f['passing_cells']), str(f['walk_cells']),
           studylib.cell(f['top_speed']),
           studylib.cell(f['best_cost_of_transport']))
          for name, f in figures.items()]
  def costs(f, column):
    if column not in f['cheapest']:
      return ''
    return (f'{f["cheapest"][column]:.2f} / '
            + studylib.cell(f['cheapest_walk'].get(column)))

  per_bin = [(f'{low + c * width:.2f}–{low + (c + 1) * width:.2f}',
              *(costs(f, c) for f in figures.values())) for c in columns]
  common = []
  for controller in sorted({name.rsplit('_' + f['algorithm'], 1)[0]
                            for name, f in figures.items()}):
    mine = {name: f for name, f in figures.items()
            if name.rsplit('_' + f['algorithm'], 1)[0] == controller}
    budget = min(f['evaluations'] for f in mine.values())
    for f in mine.values():
      rows_so_far = [row for row in f['log'] if row['evaluations'] <= budget]
      last = rows_so_far[-1]
      trials = budget + f['stable_replays'] * sum(
          row.get('checked') or 0 for row in rows_so_far)
      common.append((controller, f['algorithm'], f'{budget:,}',
                     f'{trials:,}', f'{last["qd_score"]:.2f}',
                     str(last['passing_cells']),
                     f'{last["coverage"]:.1%}'))
  lines = ['# Gait-map study: the searches compared', '',
           'Each map on its own 4.2 s trial, every genome admitted only if '
           'its cell and verdict hold under rounding-level replays. Stable '
           'share: of the genomes that would have entered the archive, '
           'those that held; walk cells: passing cells of stance >= '
           f'{studylib.DUTY_FACTOR}.', '',
           *studylib.table_lines(head, rows), '',
           '## At equal budget', '',
           'Each controller\'s searches at the evaluations the shortest of '
           'them reached (from log.csv; trials: with the stability '
           'replays).', '',
           *studylib.table_lines(('map', 'search', 'evaluations', 'trials',
                                  'QD score', 'passing cells', 'coverage'),
                                 common), '',
           '## Cheapest passing gait / cheapest walk per speed column', '',
           *studylib.table_lines(('speed (bl/s)', *figures), per_bin), '']
  (study.folder / 'comparison.md').write_text('\n'.join(lines))
  return figures


def write_report(study: MapStudy) -> dict[str, dict[str, Any]]:
  """Every map's report (of the maps with a checkpoint) with its tables and
  figures; {name: report}."""
  from centipede import gait_map, provenance
  reports = {name: report(study, name) for name in study.reported
             if (study.map_dir(name) / gait_map.CHECKPOINT).exists()}
  if not reports:
    return reports
  for name, found in reports.items():
    for role in ROLES:
      if found[role] is not None:
        fine_replay(study.map_dir(name) / role, found[role])
  searched = sorted({f'{entry["cpu"]}, {entry["time"][:10]}'
                     for name in reports
                     for entry in provenance.read(study.map_dir(name))})
  caption = (f'Searched on {"; ".join(searched) or "(no record)"}. Each '
             "cell: its passing elite's cost of transport on the map's "
             'trial; blank: no passing gait')
  write_comparison(study)
  write_results(study, reports)
  write_map_figure(study, reports, other_studies(), caption)
  write_bins_figure(study, reports)
  return reports


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
  parser = argparse.ArgumentParser(prog='python -m experiments.gait_map',
                                   description=__doc__.split('\n\n')[0])
  parser.add_argument('--only', nargs='+', choices=GAIT_MAP.names(),
                      help='these maps only (default: all)')
  parser.add_argument('--report', action='store_true',
                      help='figures and tables of the maps as they stand; '
                           'map nothing')
  parser.add_argument('--evaluations', type=int, metavar='N',
                      help="the budget (default: each map's)")
  parser.add_argument('--threads', type=int, default=1,
                      help="the engine c's threads (1: one map per core)")
  from centipede import cli
  cli.add_ray_flags(parser)
  return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None,
         study: MapStudy = GAIT_MAP) -> int:
  args = parse_args(argv)
  from centipede import cli, gait_map, rundir
  prog = 'experiments.gait_map'
  changes = {'threads': args.threads,
             **({} if args.evaluations is None
                else {'evaluations': args.evaluations})}
  try:
    specs = {name: study.map_spec(name, **changes)
             for name in args.only or study.names()}
  except ValueError as error:
    return cli.usage_error(prog, error)
  if not args.report:
    for name, spec in specs.items():
      try:
        if not run_map(study, name, spec, args.actors or 0,
                       args.ray_address):
          print('gait map: stopped; run it again to continue',
                file=sys.stderr)
          return 130
      except (gait_map.MapError, rundir.RunDirError, cli.UsageError,
              ValueError, ImportError) as error:
        return cli.usage_error(prog, error)
  for name, found in write_report(study).items():
    print(f'{name}: {found["evaluations"]:,} evaluations, '
          f'{found["passing_cells"]} passing cells, walk '
          f'{"none" if found["walk"] is None else "found"}')
  return 0
