"""The speed study: does the swing time stay the same as the creature goes
faster?

    python -m experiments.speed                # run what is missing
    python -m experiments.speed --only v0.10 --seeds 0
    python -m experiments.speed --report       # tables only

One variant, VARIANT (the walking study's closest to walking), trained to
hold each of TARGETS (m/s toward the light: ``TaskSpec.target_speed``, with
the variant's energy term on) with each seed, in the engine c. Each target
is the plan's variant ``v<target>`` (``v0.10``): its runs live in
``runs/v<target>/seed<k>/`` and run, resume and skip as
``experiments.studylib`` says.

Each finished run's best genome is replayed in its own engine and measured
(``analysis.measure``, cached in ``evaluation.json`` and recomputed when
the measures' version changes); ``results.csv`` and ``results.md`` get one
row per run and ``results.png`` the stance and swing times, duty factor and
phase lag against the speed reached (each seed a point, the medians
joined), in the manner of the paper's Figure 1.
"""

from __future__ import annotations

import functools
import pathlib
import statistics
from collections.abc import Sequence
from typing import Any

from experiments import studylib
from experiments.walking import study as walking

HERE = pathlib.Path(__file__).resolve().parent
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


def target_name(target: float) -> str:
  """The plan's name of a target speed: 'v0.10'."""
  return f'v{target:.2f}'


def target_of(name: str) -> float:
  """The target speed of a plan's name, m/s."""
  return float(name.removeprefix('v'))


def targets(study: studylib.Study) -> list[float]:
  return [target_of(name) for name in study.names()]


def run_config(variant: str, study: studylib.Study, name: str, seed: int,
               assignments: tuple[str, ...] = ()):
  """The variant's config for a seed with the target speed of name, in the
  study's settings."""
  return studylib.variant_config(
      study, variant, seed,
      (f'task.target_speed={target_of(name)}', *assignments))


def study_of(variant: str = VARIANT, speeds=TARGETS, seeds: int = N_SEEDS,
             folder: pathlib.Path = HERE,
             variants: pathlib.Path = walking.WALKING.variants
             ) -> studylib.Study:
  """The speed study of variant (a file in variants) at those target
  speeds (m/s) with that many seeds, its results in folder."""
  return studylib.Study(
      'speed', folder, tuple((target_name(t), seeds) for t in speeds),
      SETTINGS, config_of=functools.partial(run_config, variant),
      variants_from=variants)


SPEED = study_of()


def rows(study: studylib.Study) -> list[dict[str, Any]]:
  """Every finished run's ``result_row``, seed by seed."""
  return [result_row(name, seed, directory) for name, seed, directory
          in studylib.finished_runs(study, by_seed=True)]


def evaluate(directory: pathlib.Path) -> dict[str, Any]:
  """``analysis.measure`` of the run's best genome replayed in its engine,
  cached in evaluation.json (recomputed for another version of the
  measures)."""
  def compute():
    import numpy as np

    from centipede import analysis, rundir
    from centipede.replay import replay_trial
    config = rundir.read_config(directory)
    genome = np.load(directory / rundir.BEST_GENOME)
    score, trajectory = replay_trial(genome, config)
    return analysis.measure(config, score, trajectory)
  return studylib.cached_json(directory, 'evaluation.json', compute)


def result_row(name: str, seed: int, directory: pathlib.Path
               ) -> dict[str, Any]:
  """A finished run's row of COLUMNS."""
  from centipede import rundir
  config = rundir.read_config(directory)
  summary = studylib.summary(directory)
  figures = evaluate(directory)
  steps, g = figures['stepping'], figures['gait']
  speed, target = steps['speed_m_s'], target_of(name)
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


def write_results(study: studylib.Study, rows: list[dict[str, Any]]
                  ) -> None:
  """results.csv, results.md (every run, then the medians per target) and
  results.png, in study.folder."""
  speeds = targets(study)
  studylib.write_csv(study.folder / 'results.csv', COLUMNS, rows)
  shown = ('seed', 'target_speed', 'speed', 'stride_frequency',
           'stride_length', 'stance_s', 'swing_s', 'duty_factor', 'wave_lag',
           'wave_L', 'wave_R', 'cost_of_transport', 'wall_s')
  lines = studylib.table_lines(
      (*shown, 'holds target'),
      ([*(studylib.cell(row[c]) for c in shown),
        'yes' if holds_target(row) else 'no'] for row in rows))
  held = sum(map(holds_target, rows))
  lines += ['', f'{held} of {len(rows)} runs hold their target within '
            f'{SPEED_TOLERANCE:.0%}.', '', *trend_lines(rows, speeds), '',
            '| target | runs | ' + ' | '.join(
                f'median {c}' for c in MEDIANS) + ' |',
            '| --- | --- | ' + ' | '.join('---' for _ in MEDIANS) + ' |']
  for target in speeds:
    mine = [row for row in rows if row['target_speed'] == target]
    if mine:
      lines.append(f'| {target} | {len(mine)} | ' + ' | '.join(
          studylib.cell(studylib.median_of(mine, c)) for c in MEDIANS)
          + ' |')
  (study.folder / 'results.md').write_text('\n'.join(lines) + '\n')
  write_figure(study, rows)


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


def swing_spread(rows: list[dict[str, Any]], speeds: Sequence[float]
                 ) -> float | None:
  """The largest departure of a target's median swing time from the median
  over the targets' medians, as a fraction of the latter (the ±20 %
  question); None with fewer than 2 targets measured."""
  medians = [median for target in speeds
             if (median := studylib.median_of([row for row in rows
                                      if row['target_speed'] == target],
                                     'swing_s')) is not None]
  if len(medians) < 2:
    return None
  centre = statistics.median(medians)
  return max(abs(value / centre - 1) for value in medians)


def trend_lines(rows: list[dict[str, Any]], speeds: Sequence[float]
                ) -> list[str]:
  """results.md's answer in numbers: each stepping figure's log-log slope
  against speed, and the spread of the swing time over the targets."""
  slopes = {column: log_slope(rows, column) for column in (
      'stride_length', 'stride_frequency', 'stance_s', 'swing_s')}
  spread = swing_spread(rows, speeds)
  lines = ['| against speed (every run) | slope of ln(figure) on ln(speed) |',
           '| --- | --- |']
  lines += [f'| {column} | {studylib.cell(slope)} |'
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


def write_figure(study: studylib.Study, rows: list[dict[str, Any]]) -> None:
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
          (studylib.median_of(mine, 'speed'),
           studylib.median_of(mine, column))
          for target in targets(study)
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
  plots.save(figure, study.folder / 'results.png')


def main(argv=None) -> int:
  return studylib.main(SPEED, rows, write_results,
                       __doc__.split('\n\n')[0], argv)
