"""The walking study: does a variant of the paper's setting walk by the bar?

    python -m experiments.walking                  # run what is missing
    python -m experiments.walking --only combo_compliant --seeds 0
    python -m experiments.walking --report         # tables only, no training
    python -m experiments.walking --set body.engine=c   # new runs in C

Each variant is a partial RunConfig in ``variants/<name>.json`` over the
paper's defaults; its runs live in ``runs/<name>/seed<k>/`` and run,
resume and skip as ``experiments.studylib`` says.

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

import pathlib
import statistics
from typing import Any

from experiments import studylib

HERE = pathlib.Path(__file__).resolve().parent
# (variant, seeds): 3 seeds for the paper and the headline candidate.
PLAN = (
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
COLUMNS = (
    'variant', 'body', 'seed', 'controller', 'generations', 'population',
    'best_fitness',
    'moved_m', 'body_lengths_per_s', 'body_lengths_per_stride',
    'duty_factor', 'contact_duty_factor', 'slip_fraction', 'strides_per_leg',
    'dragging', 'wave_L', 'wave_R',
    'wave_consistency_L', 'wave_consistency_R', 'neighbours_L',
    'neighbours_R', 'antiphase_fraction',
    'antiphase_fraction_motion', 'torso_contact_fraction', 'hip_work_J',
    'cost_of_transport',
    'moved_m_N50', 'wave_L_N50', 'wave_R_N50', 'duty_factor_N50',
    'moved_m_unseen_terrain', 'duty_factor_unseen_terrain',
)


WALKING = studylib.Study('walking', HERE, PLAN, devices=2)


def evaluate(run_dir: pathlib.Path) -> dict[str, Any]:
  """The run's best genome on its body, on 50 segments and, if it trained on
  rough terrain, on the unseen terrains (cached in evaluation.json, and
  recomputed when analysis.ANALYSIS_VERSION has changed since)."""
  def compute():
    import numpy as np

    from centipede import rundir
    config = rundir.read_config(run_dir)
    genome = np.load(run_dir / rundir.BEST_GENOME)
    figures = studylib.replay_figures(config, genome)
    if config.task.terrain_amplitude > 0:
      figures['unseen_terrain'] = unseen_terrain_figures(config, genome)
    return figures
  return studylib.cached_json(run_dir, 'evaluation.json', compute, 'own')


def evaluate_controls(run_dir: pathlib.Path) -> dict[str, dict[str, Any]]:
  """{control: replay_figures of it} for each of CONTROLS, in CONTROL_ENGINE
  (cached in controls.json like evaluation.json); {} if the run's
  controller has no oscillator."""
  return studylib.evaluate_controls(
      run_dir, lambda config: (
          CONTROLS if config.controller.oscillator != 'none' else ()),
      control_trial, CONTROL_ENGINE)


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


def unseen_terrain_figures(config, genome,
                           terrain_seeds: tuple[int, ...] = UNSEEN_TERRAINS
                           ) -> list[dict[str, Any]]:
  """The genome (f32[G]) replayed in config's engine on each of
  terrain_seeds with config's body, controller and terrain amplitude and
  feature size: one ``analysis.measure`` dict per terrain seed."""
  from centipede import analysis
  from centipede.replay import replay_trial
  figures = []
  for terrain_seed in terrain_seeds:
    trial = config.replace('task.terrain_seed', terrain_seed)
    score, trajectory = replay_trial(genome, trial)
    figures.append(analysis.measure(trial, score, trajectory))
  return figures


def body_label(config) -> str:
  body = config.body
  parts = (['compliant legs'] if body.compliant_legs else []) + (
      ['passive trunk'] if body.passive_trunk else [])
  return ' + '.join(parts) or 'rigid (paper)'


def rows(study: studylib.Study) -> list[dict[str, Any]]:
  """Every finished run's rows, variant by variant: ``result_rows``."""
  return [row for name, seed, run_dir in studylib.finished_runs(study)
          for row in result_rows(name, seed, run_dir)]


def result_rows(name: str, seed: int, run_dir: pathlib.Path
                ) -> list[dict[str, Any]]:
  """A finished run's row and its controls' rows."""
  from centipede import rundir
  config = rundir.read_config(run_dir)
  rows = [figure_row(name, seed, config, EVOLVED,
                     studylib.summary(run_dir)['best_fitness'],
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
DUTY = f'duty factor >= {studylib.DUTY_FACTOR}'
NOT_DRAGGING = 'not dragging'
RETROGRADE = 'retrograde both sides'
CONSISTENT = f'wave consistency >= {studylib.WAVE_CONSISTENCY}'
ANTIPHASE = f'antiphase >= {studylib.ANTIPHASE}'
TORSO = f'torso <= {studylib.TORSO_DOWN}'
MOVED = f'moved >= {studylib.MOVED_M} m'
TRANSPORT = "CoT below the paper's"
RETROGRADE_N50 = 'N50 retrograde both sides'
MOVED_N50 = f'N50 moved >= {studylib.MOVED_M_N50} m'


BAR = (DUTY, NOT_DRAGGING, RETROGRADE, CONSISTENT, ANTIPHASE, TORSO, MOVED,
       TRANSPORT, RETROGRADE_N50, MOVED_N50)


def bar_checks(rows: list[dict[str, Any]], paper_transport: float | None
               ) -> list[tuple[str, bool]]:
  """(criterion, whether the median over rows meets it) for each criterion
  of the walking bar (docs/spec.md §6), in order; the duty factor is the
  slip-aware stance's."""
  def median(column):
    return studylib.median_of(rows, column)

  def most(test):
    return sum(bool(test(row)) for row in rows) > len(rows) / 2

  return [
      (DUTY, (median('duty_factor') or 0) >= studylib.DUTY_FACTOR),
      (NOT_DRAGGING, most(lambda row: row['dragging'] is False)),
      (RETROGRADE, most(lambda row: row['wave_L'] == 'retrograde')
       and most(lambda row: row['wave_R'] == 'retrograde')),
      (CONSISTENT, all(value is not None
                       and value >= studylib.WAVE_CONSISTENCY for value in (
          median('wave_consistency_L'), median('wave_consistency_R')))),
      (ANTIPHASE, (median('antiphase_fraction') or 0) >= studylib.ANTIPHASE),
      (TORSO, (median('torso_contact_fraction') or 0) <= studylib.TORSO_DOWN),
      (MOVED, median('moved_m') >= studylib.MOVED_M),
      (TRANSPORT, paper_transport is not None
       and median('cost_of_transport') is not None
       and median('cost_of_transport') < paper_transport),
      (RETROGRADE_N50, most(lambda row: row['wave_L_N50'] == 'retrograde')
       and most(lambda row: row['wave_R_N50'] == 'retrograde')),
      (MOVED_N50, median('moved_m_N50') >= studylib.MOVED_M_N50),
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


def write_results(study: studylib.Study, rows: list[dict[str, Any]]
                  ) -> None:
  """results.csv (every row), results.md (the rows, the verdict per variant
  over its evolved runs, and what its controls reach) and results.png, in
  study.folder."""
  studylib.write_csv(study.folder / 'results.csv', COLUMNS, rows)
  shown = ('variant', 'body', 'seed', 'controller', 'best_fitness',
           'moved_m', 'duty_factor', 'slip_fraction', 'dragging', 'wave_L',
           'wave_R', 'antiphase_fraction', 'torso_contact_fraction',
           'cost_of_transport', 'moved_m_N50', 'wave_L_N50', 'wave_R_N50')
  lines = studylib.table_lines(
      shown, ([studylib.cell(row[c]) for c in shown] for row in rows))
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
  for name in study.names():
    mine = [row for row in evolved if row['variant'] == name]
    if not mine:
      continue
    cells = verdict_cells(mine, paper_transport, study.config(name, 0))
    if cells[0] == 'yes':
      walking.add(name)
    lines.append(
        f'| {name} | {len(mine)} | '
        f'{statistics.median(r["moved_m"] for r in mine):.2f} | '
        f'{statistics.median(r["duty_factor"] for r in mine):.2f} | '
        + ' | '.join(cells) + ' |')
  lines += ['', *control_lines(study, rows, paper_transport)]
  (study.folder / 'results.md').write_text('\n'.join(lines) + '\n')
  write_figure(study, rows, walking)


def control_lines(study: studylib.Study, rows: list[dict[str, Any]],
                  paper_transport: float | None) -> list[str]:
  """results.md's table of the controls: per oscillator variant and
  controller (evolved, then CONTROLS), the medians over its seeds and how
  many of the bar's criteria they meet; on the evolved row, the criteria
  that the evolved network meets and its tracking law does not (what
  evolving the network added), and the other way round."""
  lines = ['| variant | controller | seeds | median moved (m) | median duty '
           'factor | median antiphase | criteria met | met by the evolved '
           'network only | met by the tracking law only |',
           '| --- | --- | --- | --- | --- | --- | --- | --- | --- |']
  for name in study.names():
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
          studylib.median_of(mine, column) for column in (
              'moved_m', 'duty_factor', 'antiphase_fraction'))]
      lines.append(
          f'| {name} | {controller} | {len(mine)} | ' + ' | '.join(medians)
          + f' | {len(labels)} of {len(BAR)} | '
          + (' | '.join(only) if controller == EVOLVED else ' | ') + ' |')
  return lines


# The panels of results.png: (column, axis label, the bar's threshold).
FIGURE_PANELS = (
    ('duty_factor', 'stance duty factor', studylib.DUTY_FACTOR),
    ('antiphase_fraction', 'pairs in antiphase', studylib.ANTIPHASE),
    ('moved_m', 'moved toward the light (m)', studylib.MOVED_M),
)


# How results.png draws each controller's seeds: (marker, colour).
MARKERS = {EVOLVED: ('o', 'tab:blue'), TRACKING_LAW: ('x', 'tab:orange'),
           ZERO_NETWORK: ('+', 'tab:gray')}


def write_figure(study: studylib.Study, rows: list[dict[str, Any]],
                 walking: set[str]) -> None:
  """results.png: one row per variant (the plan's order, the ones that walk by
  the bar in bold), one panel per FIGURE_PANELS column, each seed a point
  (its controls marked apart) and the median of the evolved runs a bar, the
  threshold a dashed line."""
  from centipede import plots
  plt = plots.pyplot()
  names = [name for name in study.names()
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
  plots.save(figure, study.folder / 'results.png')


def main(argv=None) -> int:
  return studylib.main(WALKING, rows, write_results,
                       __doc__.split('\n\n')[0], argv)
