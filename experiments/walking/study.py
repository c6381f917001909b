"""The walking study: every variant x seed, resumable, then one table.

    python experiments/walking/study.py               # run what is missing
    python experiments/walking/study.py --only combo_compliant --seeds 0
    python experiments/walking/study.py --report      # table only, no training
    python experiments/walking/study.py --set body.engine=c   # new runs in C

Each variant is a partial RunConfig in ``variants/<name>.json`` over the
paper's defaults. Its runs live in ``runs/<name>/seed<k>/`` (the run files
of ``centipede.rundir``): a finished run (summary.json) is skipped, an
interrupted one resumed from its checkpoint, so a killed study continues
where it stopped. Runs go seed by seed (every variant's seed 0 first).
Ctrl-C stops after the generation in progress.

Each finished run's best genome is then replayed on its own 8-segment body
and on 50 segments, and a rough-terrain run's also on 3 terrain seeds it
never trained on (``runs/<name>/seed<k>/evaluation.json`` keeps them all,
so a report does not replay again). A run whose controller has an
oscillator is also replayed under its two controls (``CONTROLS``: the
tracking law in place of the evolved network, and a zero network; cached
in ``controls.json``), which say what evolving the network added. Then
``results.csv`` and ``results.md`` are written beside this file: one row per
variant x seed x controller (a control's best_fitness is its replay's),
per variant the median over its evolved seeds against the walking bar of
docs/spec.md §6, and per oscillator variant its controls beside it; and
``results.png``, the study at a glance: stance duty factor, antiphase and
distance per variant, each seed a point, the bar's thresholds drawn.
"""

from __future__ import annotations

import argparse
import csv
import functools
import json
import pathlib
import statistics
import sys
from typing import Any

HERE = pathlib.Path(__file__).resolve().parent
VARIANTS = HERE / 'variants'
RUNS = HERE / 'runs'
# (variant, seeds): 3 seeds for the paper and the headline candidate.
STUDY = (
    ('paper', 3), ('combo_coupled_compliant_buehler', 3),
    ('combo_coupled_compliant_tracking', 2),
    ('combo_coupled_compliant_antiphase', 3),
    ('combo_coupled_compliant_alternating', 3),
    ('combo_coupled_compliant_support_retrograde', 2),
    ('combo_coupled_compliant_support', 2),
    ('combo_compliant', 3), ('combo', 3),
    ('paper_compliant', 2), ('clock', 2), ('legs_only', 2), ('energy', 2),
    ('combo_coupled', 2), ('combo_coupled_compliant', 2),
    ('combo_coupled_support', 2),
    ('combo_passive', 2),
    # Last: rough terrain costs about ten times the flat floor per
    # generation (docs/performance.md), hours per run on 2 cores.
    ('combo_coupled_compliant_buehler_rough', 2),
)
# Terrain seeds no run trains on, for the rough-terrain variants.
UNSEEN_TERRAINS = (101, 102, 103)
TRANSFER_SEGMENTS = 50
# Stance-dominated stepping (docs/spec.md §6): the bar's duty factor, also
# the fine replay's.
WALKING_DUTY_FACTOR = 0.5
COLUMNS = (
    'variant', 'body', 'seed', 'controller', 'generations', 'population',
    'best_fitness',
    'moved_m', 'body_lengths_per_s', 'body_lengths_per_stride',
    'duty_factor', 'contact_duty_factor', 'slip_fraction', 'strides_per_leg',
    'dragging', 'wave_L', 'wave_R',
    'wave_consistency_L', 'wave_consistency_R', 'antiphase_fraction',
    'antiphase_fraction_motion', 'torso_floor_fraction', 'hip_work_J',
    'cost_of_transport',
    'moved_m_N50', 'wave_L_N50', 'wave_R_N50', 'duty_factor_N50',
    'moved_m_unseen_terrain', 'duty_factor_unseen_terrain',
)


def parse_args() -> argparse.Namespace:
  parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
  parser.add_argument('--only', nargs='+', metavar='VARIANT',
                      help='these variants only (default: the whole study)')
  parser.add_argument('--seeds', nargs='+', type=int, metavar='K',
                      help='these seeds only (default: each variant\'s)')
  parser.add_argument('--report', action='store_true',
                      help='evaluate finished runs and write the table; '
                           'train nothing')
  parser.add_argument('--devices', type=int, default=2,
                      help='CPU devices to split a population over (default '
                           '2: the split the committed runs used)')
  parser.add_argument('--set', action='append', default=[],
                      metavar='SECTION.FIELD=VALUE',
                      help='set a config field of every run it starts, e.g. '
                           'body.engine=c (a run made without it resumes '
                           'only without it); repeatable')
  return parser.parse_args()


def planned_runs(args: argparse.Namespace) -> list[tuple[str, int]]:
  """(variant, seed) pairs in the order they run: seed by seed."""
  study = [(name, seeds) for name, seeds in STUDY
           if args.only is None or name in args.only]
  unknown = set(args.only or ()) - {name for name, _ in STUDY}
  if unknown:
    sys.exit(f'study.py: unknown variants {sorted(unknown)}')
  most = max(seeds for _, seeds in study)
  return [(name, seed) for seed in range(most) for name, seeds in study
          if seed < seeds and (args.seeds is None or seed in args.seeds)]


def variant_config(name: str, seed: int, assignments: tuple[str, ...] = (),
                   variants: pathlib.Path | None = None,
                   base_assignments: tuple[str, ...] = ()):
  """The variant's RunConfig for a seed, from ``<variants>/<name>.json``
  (default VARIANTS) over the paper's defaults with each
  'section.field=value' of base_assignments, then each of assignments over
  it."""
  from centipede import cli
  from centipede.config import RunConfig
  try:
    base = RunConfig()
    for assignment in base_assignments:
      base = base.with_assignment(assignment)
    data = json.loads(((variants or VARIANTS) / f'{name}.json').read_text())
    config = RunConfig.from_dict(data, base=base).replace('seed', seed)
    for assignment in assignments:
      config = config.with_assignment(assignment)
    return config
  except (OSError, ValueError) as error:
    raise cli.UsageError(f'variant {name}: {error}') from None


def train(name: str, seed: int, mesh, assignments: tuple[str, ...] = ()
          ) -> bool:
  """Runs or resumes the variant's run of a seed; True if it finished."""
  return train_run(variant_config(name, seed, assignments),
                   RUNS / name / f'seed{seed}', mesh, f'{name} seed {seed}')


def train_run(config, run_dir: pathlib.Path, mesh, label: str) -> bool:
  """Runs config in run_dir, or resumes it there, or skips it if it has
  finished (summary.json), on mesh (one device in the engine c, which runs
  over threads); True if it finished, False if stopped (Ctrl-C). A
  mismatching resume is a cli.UsageError naming run_dir."""
  from centipede import cli, evolution, fitness, parallel, rundir
  if fitness.on_host(config.body):
    mesh = parallel.population_mesh(1)
  if (run_dir / rundir.SUMMARY).exists():
    return True
  try:
    if (run_dir / rundir.CONFIG).exists():
      start = rundir.resume(run_dir, config)
    else:
      start = rundir.create(run_dir, config)
  except rundir.RunDirError as error:
    raise cli.UsageError(f'{run_dir}: {error}') from None
  print(f'study: {label} -> {run_dir}', file=sys.stderr, flush=True)
  with evolution.StopRequest('study') as stop:
    summary = evolution.run(config, start, mesh,
                            evolution.Progress(config.ga.n_generations),
                            stop)
  return summary is not None


def train_all(runs, mesh, prog: str) -> int | None:
  """Trains each (config_of, run_dir, label) of runs in order with
  ``train_run(config_of(), run_dir, mesh, label)``; None when every run has
  finished, else the command's exit status: 2 for a cli.UsageError (printed
  as prog's one line) or 130 when a run was stopped (Ctrl-C)."""
  from centipede import cli
  for config_of, run_dir, label in runs:
    try:
      finished = train_run(config_of(), run_dir, mesh, label)
    except cli.UsageError as error:
      return cli.usage_error(prog, error)
    if not finished:
      print('study: stopped; run it again to continue', file=sys.stderr)
      return 130
  return None


def evaluate(run_dir: pathlib.Path) -> dict[str, Any]:
  """The run's best genome on its body, on 50 segments and, if it trained on
  rough terrain, on the unseen terrains (cached in evaluation.json, and
  recomputed when analysis.ANALYSIS_VERSION has changed since)."""
  import numpy as np

  from centipede import rundir
  cached = cached_figures(run_dir / 'evaluation.json', 'own')
  if cached is not None:
    return cached
  config = rundir.read_config(run_dir)
  genome = np.load(run_dir / rundir.BEST_GENOME)
  figures = replay_figures(config, genome)
  if config.task.terrain_amplitude > 0:
    figures['unseen_terrain'] = unseen_terrain_figures(config, genome)
  rundir.write_json(run_dir, 'evaluation.json', figures)
  return figures


def evaluate_controls(run_dir: pathlib.Path) -> dict[str, dict[str, Any]]:
  """{control: replay_figures of it} for each of CONTROLS, in CONTROL_ENGINE
  (cached in controls.json like evaluation.json); {} if the run's
  controller has no oscillator."""
  import numpy as np

  from centipede import rundir
  config = rundir.read_config(run_dir)
  if config.controller.oscillator == 'none':
    return {}
  cached = cached_figures(run_dir / 'controls.json', TRACKING_LAW, 'own')
  if cached is not None:
    return cached
  genome = np.load(run_dir / rundir.BEST_GENOME)
  config = config.replace('body.engine', CONTROL_ENGINE)
  figures = {control: replay_figures(*control_trial(config, genome, control))
             for control in CONTROLS}
  rundir.write_json(run_dir, 'controls.json', figures)
  return figures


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


# The controls of a run whose controller has an oscillator (docs/spec.md
# §6): its evolved genome with the fixed tracking law in place of the
# network, and with the network's weights 0 (the oscillator kept).
EVOLVED, TRACKING_LAW, ZERO_NETWORK = 'evolved', 'tracking law', 'zero network'
CONTROLS = (TRACKING_LAW, ZERO_NETWORK)
# The controls replay in C MuJoCo's batch, 40 times faster than an MJX
# replay here; a fixed law's trial barely differs between the two
# (experiments/walking/README.md gives the headline's figures in both).
CONTROL_ENGINE = 'c'


def control_trial(config, genome, control: str):
  """(config, genome f32[G]) of one of CONTROLS for a run's config and best
  genome."""
  from centipede import controller
  if control == TRACKING_LAW:
    return config.replace('controller.law', 'tracking'), genome
  if control == ZERO_NETWORK:
    return config, controller.zero_network(genome, config.controller)
  raise ValueError(f'control must be one of {CONTROLS}, got {control!r}')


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
  from centipede import analysis
  from centipede.replay import replay_trial
  figures = {}
  for label, n_segments in (('own', config.body.n_segments),
                            ('N50', TRANSFER_SEGMENTS)):
    trial = config.replace('body.n_segments', n_segments)
    if trial.body.passive_trunk and n_segments > config.body.n_segments:
      trial = trial.replace('body.engine', 'reference')
    score, trajectory = replay_trial(genome, trial)
    measured, trajectory = (
        (trial, trajectory) if travel_share is None else
        analysis.while_travelling(trial, trajectory, travel_share))
    figures[label] = analysis.measure(measured, score, trajectory)
    if travel_share is not None:
      figures[label].update(
          travel_share=travel_share,
          travel_s=measured.task.n_steps * trial.body.control_dt)
    figures[label]['engine'] = engine_label(trial.body)
  return figures


def unseen_terrain_figures(config, genome) -> list[dict[str, Any]]:
  """The genome (f32[G]) replayed in config's engine on each of
  UNSEEN_TERRAINS with config's body, controller and terrain amplitude and
  feature size: one ``analysis.measure`` dict per terrain seed."""
  from centipede import analysis
  from centipede.replay import replay_trial
  figures = []
  for terrain_seed in UNSEEN_TERRAINS:
    trial = config.replace('task.terrain_seed', terrain_seed)
    score, trajectory = replay_trial(genome, trial)
    figures.append(analysis.measure(trial, score, trajectory))
  return figures


def engine_label(body) -> str:
  """How the figures name the physics that replayed them."""
  return 'C MuJoCo' if body.engine in ('c', 'reference') else 'MJX'


def body_label(config) -> str:
  body = config.body
  parts = (['compliant legs'] if body.compliant_legs else []) + (
      ['passive trunk'] if body.passive_trunk else [])
  return ' + '.join(parts) or 'rigid (paper)'


def result_rows(name: str, seed: int) -> list[dict[str, Any]]:
  """The run's row and its controls' rows (none if it has not finished)."""
  from centipede import rundir
  run_dir = RUNS / name / f'seed{seed}'
  if not (run_dir / rundir.SUMMARY).exists():
    return []
  config = rundir.read_config(run_dir)
  summary = json.loads((run_dir / rundir.SUMMARY).read_text())
  rows = [figure_row(name, seed, config, EVOLVED, summary['best_fitness'],
                     evaluate(run_dir))]
  for control, figures in evaluate_controls(run_dir).items():
    rows.append(figure_row(name, seed, config, control,
                           figures['own']['fitness'], figures))
  return rows


def figure_row(name: str, seed: int, config, controller: str,
               best_fitness: float, figures: dict[str, Any]
               ) -> dict[str, Any]:
  """One row of COLUMNS from a run's config and ``replay_figures``."""
  from centipede import analysis
  own, far = analysis.walking_row(figures['own']), analysis.walking_row(
      figures['N50'])
  unseen = [analysis.walking_row(f) for f in figures.get('unseen_terrain', [])]
  return {
      'moved_m_unseen_terrain': statistics.mean(
          row['moved_m'] for row in unseen) if unseen else None,
      'duty_factor_unseen_terrain': statistics.mean(
          row['duty_factor'] for row in unseen) if unseen else None,
      'variant': name, 'body': body_label(config), 'seed': seed,
      'controller': controller,
      'generations': config.ga.n_generations,
      'population': config.ga.population_size,
      'best_fitness': best_fitness, **own,
      'moved_m_N50': far['moved_m'], 'wave_L_N50': far['wave_L'],
      'wave_R_N50': far['wave_R'], 'duty_factor_N50': far['duty_factor'],
  }


# The walking bar's criteria (docs/spec.md §6), as bar_checks names them.
DUTY = f'duty factor >= {WALKING_DUTY_FACTOR}'
NOT_DRAGGING = 'not dragging'
RETROGRADE = 'retrograde both sides'
CONSISTENT = 'wave consistency >= 0.6'
ANTIPHASE = 'antiphase >= 0.75'
TORSO = 'torso <= 0.05'
MOVED = 'moved >= 0.6 m'
TRANSPORT = "CoT below the paper's"
RETROGRADE_N50 = 'N50 retrograde both sides'
MOVED_N50 = 'N50 moved >= 0.3 m'


BAR = (DUTY, NOT_DRAGGING, RETROGRADE, CONSISTENT, ANTIPHASE, TORSO, MOVED,
       TRANSPORT, RETROGRADE_N50, MOVED_N50)


def bar_checks(rows: list[dict[str, Any]], paper_transport: float | None
               ) -> list[tuple[str, bool]]:
  """(criterion, whether the median over rows meets it) for each criterion
  of the walking bar (docs/spec.md §6), in order; the duty factor is the
  slip-aware stance's."""
  def median(column):
    return median_of(rows, column)

  def most(test):
    return sum(bool(test(row)) for row in rows) > len(rows) / 2

  return [
      (DUTY, (median('duty_factor') or 0) >= WALKING_DUTY_FACTOR),
      (NOT_DRAGGING, most(lambda row: row['dragging'] is False)),
      (RETROGRADE, most(lambda row: row['wave_L'] == 'retrograde')
       and most(lambda row: row['wave_R'] == 'retrograde')),
      (CONSISTENT, all(value is not None and value >= 0.6 for value in (
          median('wave_consistency_L'), median('wave_consistency_R')))),
      (ANTIPHASE, (median('antiphase_fraction') or 0) >= 0.75),
      (TORSO, (median('torso_floor_fraction') or 0) <= 0.05),
      (MOVED, median('moved_m') >= 0.6),
      (TRANSPORT, paper_transport is not None
       and median('cost_of_transport') is not None
       and median('cost_of_transport') < paper_transport),
      (RETROGRADE_N50, most(lambda row: row['wave_L_N50'] == 'retrograde')
       and most(lambda row: row['wave_R_N50'] == 'retrograde')),
      (MOVED_N50, median('moved_m_N50') >= 0.3),
  ]


def walks(rows: list[dict[str, Any]], paper_transport: float | None
          ) -> list[str]:
  """The criteria of the walking bar that the median over rows misses;
  empty if it walks."""
  return [label for label, ok in bar_checks(rows, paper_transport) if not ok]


def criterion_kinds(config) -> dict[str, tuple[list[str], list[str]]]:
  """For each criterion of the bar, (the fitness terms of config that pay
  for it directly, what config's controller imposes on it by structure);
  a criterion with neither is the variant's own result."""
  task, ctrl = config.task, config.controller
  support = [name for name, weight in (
      ('support', task.support_cost),
      ('double support', task.double_support_cost)) if weight]
  one_lag = (['one lag for every pair (the oscillator)']
             if ctrl.oscillator != 'none' else [])
  lag_sign = (['lag sign held (wave retrograde)']
              if ctrl.oscillator != 'none' and ctrl.wave == 'retrograde'
              else [])
  sides = ([f'sides offset ({reason})' for reason, on in (
      ('sides antiphase', ctrl.sides == 'antiphase'),
      ('leg phases half a cycle apart',
       ctrl.oscillator != 'none' and ctrl.phase_input != 'absolute'))
      if on])
  buehler = (['a Buehler reference (its stance share)']
             if ctrl.oscillator != 'none' and ctrl.phase_input == 'buehler'
             else [])
  distance = ['the summed distance (the paper)']
  return {
      DUTY: (support, buehler),
      NOT_DRAGGING: (['double support'] if task.double_support_cost else [],
                     []),
      RETROGRADE: ([], lag_sign),
      CONSISTENT: ([], one_lag),
      ANTIPHASE: (support, sides),
      TORSO: (['torso contact'] if task.torso_contact_cost else [], []),
      MOVED: (distance, []),
      TRANSPORT: (['energy'] if task.energy_cost else [], []),
      RETROGRADE_N50: ([], lag_sign),
      MOVED_N50: ([], []),
  }


def verdict_cells(rows: list[dict[str, Any]], paper_transport: float | None,
                  config) -> tuple[str, str, str, str]:
  """The verdict of one variant, as table cells: walks? (what the median
  misses), the criteria met with neither pay nor structure, those met that
  its fitness pays for (with the terms), and those met that its controller
  imposes (with how)."""
  checks = bar_checks(rows, paper_transport)
  kinds = criterion_kinds(config)
  missed = [label for label, ok in checks if not ok]
  met = [label for label, ok in checks if ok]
  own = [label for label in met if kinds[label] == ([], [])]
  paid = [f'{label} ({", ".join(kinds[label][0])})' for label in met
          if kinds[label][0]]
  imposed = [f'{label} ({", ".join(kinds[label][1])})' for label in met
             if kinds[label][1]]
  return ('yes' if not missed else 'no: ' + ', '.join(missed),
          '; '.join(own) or '-', '; '.join(paid) or '-',
          '; '.join(imposed) or '-')


def median_of(rows: list[dict[str, Any]], column: str) -> float | None:
  values = [row[column] for row in rows if row[column] is not None]
  return statistics.median(values) if values else None


def cell(value) -> str:
  if isinstance(value, float):
    return f'{value:.3g}'
  return '' if value is None else str(value)


def write_results(rows: list[dict[str, Any]]) -> None:
  """results.csv (every row), results.md (the rows, the verdict per variant
  over its evolved runs, and what its controls reach) and results.png."""
  with open(HERE / 'results.csv', 'w', newline='') as file:
    writer = csv.DictWriter(file, COLUMNS, lineterminator='\n')
    writer.writeheader()
    writer.writerows(rows)
  shown = ('variant', 'body', 'seed', 'controller', 'best_fitness',
           'moved_m', 'duty_factor', 'slip_fraction', 'dragging', 'wave_L',
           'wave_R', 'antiphase_fraction', 'torso_floor_fraction',
           'cost_of_transport', 'moved_m_N50', 'wave_L_N50', 'wave_R_N50')
  lines = ['| ' + ' | '.join(shown) + ' |',
           '| ' + ' | '.join('---' for _ in shown) + ' |']
  lines += ['| ' + ' | '.join(cell(row[c]) for c in shown) + ' |'
            for row in rows]
  evolved = [row for row in rows if row['controller'] == EVOLVED]
  paper = [row for row in evolved if row['variant'] == 'paper']
  transports = [row['cost_of_transport'] for row in paper
                if row['cost_of_transport'] is not None]
  paper_transport = statistics.median(transports) if transports else None
  lines += ['', '| variant | seeds | median moved (m) | median duty factor | '
            'walks? (what the median misses) | met, neither paid for nor '
            'imposed | met, paid for by its fitness | met, imposed by its '
            'controller |', '| --- | --- | --- | --- | --- | --- | --- | --- |']
  walking = set()
  for name, _ in STUDY:
    mine = [row for row in evolved if row['variant'] == name]
    if not mine:
      continue
    cells = verdict_cells(mine, paper_transport, variant_config(name, 0))
    if cells[0] == 'yes':
      walking.add(name)
    lines.append(
        f'| {name} | {len(mine)} | '
        f'{statistics.median(r["moved_m"] for r in mine):.2f} | '
        f'{statistics.median(r["duty_factor"] for r in mine):.2f} | '
        + ' | '.join(cells) + ' |')
  lines += ['', *control_lines(rows, paper_transport)]
  (HERE / 'results.md').write_text('\n'.join(lines) + '\n')
  write_figure(rows, walking)


def control_lines(rows: list[dict[str, Any]], paper_transport: float | None
                  ) -> list[str]:
  """results.md's table of the controls: per oscillator variant and
  controller (evolved, then CONTROLS), the medians over its seeds and how
  many of the bar's criteria they meet; on the evolved row, the criteria
  that the evolved network meets and its tracking law does not (what
  evolving the network added), and the other way round."""
  lines = ['| variant | controller | seeds | median moved (m) | median duty '
           'factor | median antiphase | criteria met | met by the evolved '
           'network only | met by the tracking law only |',
           '| --- | --- | --- | --- | --- | --- | --- | --- | --- |']
  for name, _ in STUDY:
    met = {}
    for controller in (EVOLVED, *CONTROLS):
      mine = [row for row in rows if row['variant'] == name
              and row['controller'] == controller]
      if mine:
        met[controller] = (mine, [label for label, ok in bar_checks(
            mine, paper_transport) if ok])
    if set(met) != {EVOLVED, *CONTROLS}:
      continue
    network, law = met[EVOLVED][1], met[TRACKING_LAW][1]
    only = (', '.join(label for label in network if label not in law) or '-',
            ', '.join(label for label in law if label not in network) or '-')
    for controller, (mine, labels) in met.items():
      medians = ['' if value is None else f'{value:.2f}' for value in (
          median_of(mine, column) for column in (
              'moved_m', 'duty_factor', 'antiphase_fraction'))]
      lines.append(
          f'| {name} | {controller} | {len(mine)} | ' + ' | '.join(medians)
          + f' | {len(labels)} of {len(BAR)} | '
          + (' | '.join(only) if controller == EVOLVED else ' | ') + ' |')
  return lines


# The panels of results.png: (column, axis label, the bar's threshold).
FIGURE_PANELS = (
    ('duty_factor', 'stance duty factor', WALKING_DUTY_FACTOR),
    ('antiphase_fraction', 'pairs in antiphase', 0.75),
    ('moved_m', 'moved toward the light (m)', 0.6),
)


# How results.png draws each controller's seeds: (marker, colour).
MARKERS = {EVOLVED: ('o', 'tab:blue'), TRACKING_LAW: ('x', 'tab:orange'),
           ZERO_NETWORK: ('+', 'tab:gray')}


def write_figure(rows: list[dict[str, Any]], walking: set[str]) -> None:
  """results.png: one row per variant (STUDY's order, the ones that walk by
  the bar in bold), one panel per FIGURE_PANELS column, each seed a point
  (its controls marked apart) and the median of the evolved runs a bar, the
  threshold a dashed line."""
  from centipede import plots
  plt = plots.pyplot()
  names = [name for name, _ in STUDY
           if any(row['variant'] == name for row in rows)]
  figure, axes = plt.subplots(
      1, len(FIGURE_PANELS), sharey=True, constrained_layout=True,
      figsize=(4 + 2.6 * len(FIGURE_PANELS), 1.6 + 0.32 * len(names)))
  for ax, (column, label, threshold) in zip(axes, FIGURE_PANELS, strict=True):
    for y, name in enumerate(names):
      for controller, (marker, colour) in MARKERS.items():
        values = [row[column] for row in rows if row['variant'] == name
                  and row['controller'] == controller
                  and row[column] is not None]
        ax.plot(values, [y] * len(values), marker, color=colour, alpha=0.7,
                markersize=5, label=controller if y == 0 else None)
        if values and controller == EVOLVED:
          median = statistics.median(values)
          ax.plot([median] * 2, [y - 0.3, y + 0.3], color='black', lw=2)
    ax.axvline(threshold, color='tab:red', ls='--', lw=1)
    ax.set_xlabel(label)
    ax.grid(axis='x', alpha=0.3)
  axes[0].set_yticks(range(len(names)), names, fontsize=8)
  for tick, name in zip(axes[0].get_yticklabels(), names, strict=True):
    tick.set_fontweight('bold' if name in walking else 'normal')
  axes[0].set_ylim(len(names) - 0.5, -0.5)
  figure.legend(*axes[0].get_legend_handles_labels(), loc='lower center',
                ncol=len(MARKERS), fontsize=8, frameon=False)
  figure.get_layout_engine().set(rect=(0, 0.05, 1, 0.95))
  figure.suptitle('Walking study: each seed a point, the evolved runs\' '
                  'median a bar, the bar\'s threshold dashed (bold: walks by '
                  'the bar)', fontsize=10)
  figure.savefig(HERE / 'results.png', dpi=100)
  plt.close(figure)


def main() -> int:
  args = parse_args()
  plan = planned_runs(args)
  from centipede import cli, parallel
  parallel.request_cpu_devices(args.devices)
  cli.use_compile_cache()
  if not args.report:
    status = train_all(
        [(functools.partial(variant_config, name, seed, tuple(args.set)),
          RUNS / name / f'seed{seed}', f'{name} seed {seed}')
         for name, seed in plan],
        parallel.population_mesh(args.devices), 'study.py')
    if status is not None:
      return status
  rows = [row for name, seeds in STUDY for seed in range(seeds)
          for row in result_rows(name, seed)]
  write_results(rows)
  print(f'study: {len(rows)} finished runs in {HERE / "results.md"}')
  return 0


if __name__ == '__main__':
  sys.exit(main())
