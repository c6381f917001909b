"""The speed study: does the swing time stay the same as the creature goes
faster?

    python experiments/speed/study.py                # run what is missing
    python experiments/speed/study.py --targets 0.1 --seeds 0
    python experiments/speed/study.py --report       # table only

One variant, VARIANT (the walking study's closest to walking), trained to
hold each of TARGETS (m/s toward the light: ``TaskSpec.target_speed``, with
the variant's energy term on) with each seed, in the engine c. Each run
lives in ``runs/v<target>/seed<k>/`` (the run files of ``centipede.rundir``):
a finished run is skipped, an interrupted one resumed from its checkpoint.
Runs go seed by seed, every target's seed 0 first. Ctrl-C stops after the
generation in progress.

Each finished run's best genome is replayed in its own engine and measured
(``analysis.measure``, cached in ``evaluation.json`` and recomputed when
the measures' version changes); ``results.csv`` and ``results.md`` get one
row per run and ``results.png`` the stance and swing times, duty factor and
phase lag against the speed reached (each seed a point, the medians
joined), in the manner of the paper's Figure 1.
"""

from __future__ import annotations

import argparse
import csv
import functools
import importlib.util
import json
import pathlib
import statistics
import sys
from typing import Any

HERE = pathlib.Path(__file__).resolve().parent


def _load_walking_study():
  """The walking study beside this one (its variants, training and
  caching), as the module walking_study."""
  if 'walking_study' not in sys.modules:
    spec = importlib.util.spec_from_file_location(
        'walking_study', HERE.parent / 'walking' / 'study.py')
    module = importlib.util.module_from_spec(spec)
    sys.modules['walking_study'] = module
    spec.loader.exec_module(module)
  return sys.modules['walking_study']


walking = _load_walking_study()
median_of = walking.median_of

RUNS = HERE / 'runs'
VARIANT = 'combo_coupled_compliant_buehler'
# Speeds toward the light, m/s: a factor of 3 within what the variant
# reaches (its walking runs average 0.17-0.21 m/s over the trial).
TARGETS = (0.06, 0.10, 0.14, 0.18)
N_SEEDS = 3
SETTINGS = ('body.engine=c',)
# An achieved speed within this fraction of its target holds the target.
SPEED_TOLERANCE = 0.15
COLUMNS = (
    'variant', 'seed', 'target_speed', 'speed', 'speed_error',
    'stride_frequency', 'stride_length', 'stance_s', 'swing_s',
    'duty_factor', 'contact_duty_factor', 'wave_lag', 'wave_speed',
    'wave_L', 'wave_R', 'cost_of_transport', 'moved_m', 'best_fitness',
    'generations', 'population', 'wall_s',
)


def parse_args() -> argparse.Namespace:
  parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
  parser.add_argument('--targets', nargs='+', type=float, metavar='M_S',
                      help='these target speeds only (default: TARGETS)')
  parser.add_argument('--seeds', nargs='+', type=int, metavar='K',
                      help=f'these seeds only (default: 0..{N_SEEDS - 1})')
  parser.add_argument('--report', action='store_true',
                      help='evaluate finished runs and write the table; '
                           'train nothing')
  return parser.parse_args()


def planned_runs(targets=None, seeds=None) -> list[tuple[float, int]]:
  """(target, seed) pairs in the order they run: seed by seed. Unknown
  targets are a cli.UsageError."""
  from centipede import cli
  unknown = sorted(set(targets or ()) - set(TARGETS))
  if unknown:
    raise cli.UsageError(f'--targets {unknown}: the study\'s targets are '
                         f'{list(TARGETS)} m/s')
  return [(target, seed) for seed in range(N_SEEDS) for target in TARGETS
          if (targets is None or target in targets)
          and (seeds is None or seed in seeds)]


def run_dir(target: float, seed: int) -> pathlib.Path:
  return RUNS / f'v{target:.2f}' / f'seed{seed}'


def run_config(target: float, seed: int):
  """VARIANT's config for a seed with the target speed, in SETTINGS."""
  return walking.variant_config(
      VARIANT, seed, (*SETTINGS, f'task.target_speed={target}'))


def evaluate(directory: pathlib.Path) -> dict[str, Any]:
  """``analysis.measure`` of the run's best genome replayed in its engine,
  cached in evaluation.json (recomputed for another version of the
  measures)."""
  import numpy as np

  from centipede import analysis, rundir
  from centipede.replay import replay_trial
  cached = walking.cached_figures(directory / 'evaluation.json')
  if cached is not None:
    return cached
  config = rundir.read_config(directory)
  genome = np.load(directory / rundir.BEST_GENOME)
  score, trajectory = replay_trial(genome, config)
  figures = analysis.measure(config, score, trajectory)
  rundir.write_json(directory, 'evaluation.json', figures)
  return figures


def result_row(target: float, seed: int) -> dict[str, Any] | None:
  """The run's row of COLUMNS; None if it has not finished."""
  from centipede import rundir
  directory = run_dir(target, seed)
  if not (directory / rundir.SUMMARY).exists():
    return None
  config = rundir.read_config(directory)
  summary = json.loads((directory / rundir.SUMMARY).read_text())
  figures = evaluate(directory)
  steps, g = figures['stepping'], figures['gait']
  speed = steps['speed_m_s']
  return {
      'variant': VARIANT, 'seed': seed, 'target_speed': target,
      'speed': speed, 'speed_error': speed / target - 1,
      'stride_frequency': steps['stride_frequency_hz'],
      'stride_length': steps['stride_length_m'],
      'stance_s': steps['stance_s'], 'swing_s': steps['swing_s'],
      'duty_factor': steps['duty_factor'],
      'contact_duty_factor': g['mean_contact_duty_factor'],
      'wave_lag': steps['wave_lag'], 'wave_speed': steps['wave_speed_m_s'],
      'wave_L': g['L']['wave']['direction'],
      'wave_R': g['R']['wave']['direction'],
      'cost_of_transport': figures['cost_of_transport'],
      'moved_m': figures['moved_toward_light_m'],
      'best_fitness': summary['best_fitness'],
      'generations': config.ga.n_generations,
      'population': config.ga.population_size, 'wall_s': summary['wall_s'],
  }


def holds_target(row: dict[str, Any]) -> bool:
  return abs(row['speed_error']) <= SPEED_TOLERANCE


def write_results(rows: list[dict[str, Any]]) -> None:
  """results.csv, results.md (every run, then the medians per target) and
  results.png."""
  with open(HERE / 'results.csv', 'w', newline='') as file:
    writer = csv.DictWriter(file, COLUMNS, lineterminator='\n')
    writer.writeheader()
    writer.writerows(rows)
  shown = ('seed', 'target_speed', 'speed', 'stride_frequency',
           'stride_length', 'stance_s', 'swing_s', 'duty_factor', 'wave_lag',
           'wave_L', 'wave_R', 'cost_of_transport', 'wall_s')
  lines = ['| ' + ' | '.join(shown) + ' | holds target |',
           '| ' + ' | '.join('---' for _ in shown) + ' | --- |']
  lines += ['| ' + ' | '.join(walking.cell(row[c]) for c in shown)
            + f' | {"yes" if holds_target(row) else "no"} |' for row in rows]
  held = sum(map(holds_target, rows))
  lines += ['', f'{held} of {len(rows)} runs hold their target within '
            f'{SPEED_TOLERANCE:.0%}.', '', *trend_lines(rows), '',
            '| target | runs | ' + ' | '.join(
                f'median {c}' for c in MEDIANS) + ' |',
            '| --- | --- | ' + ' | '.join('---' for _ in MEDIANS) + ' |']
  for target in TARGETS:
    mine = [row for row in rows if row['target_speed'] == target]
    if mine:
      lines.append(f'| {target} | {len(mine)} | ' + ' | '.join(
          walking.cell(median_of(mine, c)) for c in MEDIANS) + ' |')
  (HERE / 'results.md').write_text('\n'.join(lines) + '\n')
  write_figure(rows)


def log_slope(rows: list[dict[str, Any]], column: str) -> float | None:
  """The least-squares slope of ln(column) against ln(speed) over the rows
  where both are positive (None with fewer than 3): how much of a change
  of speed, in relative terms, the column carries (stride length and
  stride frequency carry shares that add up to 1)."""
  import numpy as np
  pairs = np.array([(row['speed'], row[column]) for row in rows
                    if row['speed'] and row['speed'] > 0
                    and row[column] is not None and row[column] > 0])
  if len(pairs) < 3:
    return None
  logs = np.log(pairs)
  return float(np.polyfit(logs[:, 0], logs[:, 1], 1)[0])


def swing_spread(rows: list[dict[str, Any]]) -> float | None:
  """The largest departure of a target's median swing time from the median
  over the targets' medians, as a fraction of the latter (the ±20 %
  question); None with fewer than 2 targets measured."""
  medians = [median for target in TARGETS
             if (median := median_of([row for row in rows
                                      if row['target_speed'] == target],
                                     'swing_s')) is not None]
  if len(medians) < 2:
    return None
  centre = statistics.median(medians)
  return max(abs(value / centre - 1) for value in medians)


def trend_lines(rows: list[dict[str, Any]]) -> list[str]:
  """results.md's answer in numbers: each stepping figure's log-log slope
  against speed, and the spread of the swing time over the targets."""
  slopes = {column: log_slope(rows, column) for column in (
      'stride_length', 'stride_frequency', 'stance_s', 'swing_s')}
  spread = swing_spread(rows)
  lines = ['| against speed (every run) | slope of ln(figure) on ln(speed) |',
           '| --- | --- |']
  lines += [f'| {column} | {walking.cell(slope)} |'
            for column, slope in slopes.items()]
  lines.append('')
  lines.append('Swing time: the targets\' medians lie within '
               + ('(too few targets)' if spread is None
                  else f'{spread:.0%}') + ' of their median.')
  return lines


MEDIANS = ('speed', 'stride_frequency', 'stride_length', 'stance_s',
           'swing_s', 'duty_factor', 'wave_lag', 'cost_of_transport')
# The panels of results.png: (column, axis label).
FIGURE_PANELS = (
    (('stance_s', 'swing_s'), 'stance and swing time (s)'),
    (('duty_factor',), 'stance duty factor'),
    (('wave_lag',), 'phase lag per segment (cycles)'),
)


def write_figure(rows: list[dict[str, Any]]) -> None:
  """results.png: each panel of FIGURE_PANELS against the speed reached,
  each run a point and the medians per target joined."""
  import numpy as np

  from centipede import plots
  plt = plots.pyplot()
  figure, axes = plt.subplots(1, len(FIGURE_PANELS), constrained_layout=True,
                              figsize=(4 * len(FIGURE_PANELS), 3.6))
  colours = ('tab:blue', 'tab:orange')
  for ax, (columns, label) in zip(axes, FIGURE_PANELS, strict=True):
    for column, colour in zip(columns, colours[:len(columns)], strict=True):
      points = np.array([(row['speed'], row[column]) for row in rows
                         if row[column] is not None]).reshape(-1, 2)
      ax.plot(points[:, 0], points[:, 1], 'o', color=colour, alpha=0.6,
              label=column.removesuffix('_s'))
      medians = np.array([
          (median_of(mine, 'speed'), median_of(mine, column))
          for target in TARGETS
          if (mine := [row for row in rows if row['target_speed'] == target
                       and row[column] is not None])]).reshape(-1, 2)
      ax.plot(medians[:, 0], medians[:, 1], '-', color=colour, lw=2)
    ax.set_xlabel('speed toward the light (m/s)')
    ax.set_ylabel(label)
    low, high = ax.get_ylim()
    ax.set_ylim(min(low, 0.0), high)  # from 0: changes at their true size
    ax.grid(alpha=0.3)
    if len(columns) > 1:
      ax.legend(fontsize=8)
  figure.suptitle(f'{VARIANT}: each run a point, the medians per target '
                  'joined', fontsize=10)
  figure.savefig(HERE / 'results.png', dpi=100)
  plt.close(figure)


def main() -> int:
  args = parse_args()
  from centipede import cli, parallel
  try:
    plan = planned_runs(args.targets, args.seeds)
  except cli.UsageError as error:
    return cli.usage_error('speed/study.py', error)
  parallel.request_cpu_devices(1)
  cli.use_compile_cache()
  if not args.report:
    runs = [(functools.partial(run_config, target, seed),
             run_dir(target, seed), f'target {target} m/s seed {seed}')
            for target, seed in plan]
    status = walking.train_all(runs, parallel.population_mesh(1),
                               'speed/study.py')
    if status is not None:
      return status
  rows = [row for seed in range(N_SEEDS) for target in TARGETS
          if (row := result_row(target, seed)) is not None]
  write_results(rows)
  print(f'speed study: {len(rows)} finished runs in {HERE / "results.md"}')
  return 0


if __name__ == '__main__':
  sys.exit(main())
