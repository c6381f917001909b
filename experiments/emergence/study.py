"""The emergence study: does walking evolve when nothing builds it in?

    python experiments/emergence/study.py             # run what is missing
    python experiments/emergence/study.py --only stepping_network --seeds 0
    python experiments/emergence/study.py --report    # table only

Every variant (``variants/<name>.json`` over the paper's defaults with
SETTINGS, the study's search) holds none of the gait's priors (``priors``
names them; a variant with one is refused): the oscillators' lag and its
sign evolve freely, each leg has its own output, the network sees no
reference trajectory, and the fitness pays for no support, double support,
phase or duty factor. Allowed are the paper's remedies (the torso cost,
the energy cost, the foot-contact input, free oscillators), any body
option (the stepping legs, BodySpec.legs), any task option (the light's
distance) and any optimiser and budget. Runs live in
``runs/<name>/seed<k>/`` and resume like the walking study's (whose
training, replay and caching code this study loads); runs go seed by seed.

Each finished run's best genome is replayed on its 8-segment body and on
50 segments (``evaluation.json``); ``results.csv`` gets one row per run and
``results.md`` the runs, what each cost, and per variant how many seeds
meet the bar of issue 28 (``meets_bar``).
"""

from __future__ import annotations

import argparse
import csv
import functools
import importlib.util
import json
import pathlib
import sys
from typing import Any

HERE = pathlib.Path(__file__).resolve().parent
VARIANTS = HERE / 'variants'
RUNS = HERE / 'runs'


def _load_walking_study():
  """The walking study (its training, replay and caching), as the module
  walking_study."""
  if 'walking_study' not in sys.modules:
    spec = importlib.util.spec_from_file_location(
        'walking_study', HERE.parent / 'walking' / 'study.py')
    module = importlib.util.module_from_spec(spec)
    sys.modules['walking_study'] = module
    spec.loader.exec_module(module)
  return sys.modules['walking_study']


walking = _load_walking_study()

# (variant, seeds): each starts with two seeds; the promising go to five.
# The crank variants stop at two: their feet stand 0.06-0.15 (README).
# Tried after stepping_network's feet slid (README), one change each, and
# each stopped after a seed whose feet still slid: stepping_grip_network (a
# grippier floor), stepping_frugal_network (four times the energy cost),
# stepping_gentle_network (the search from small weights).
# Tried after every run reached the light 2 m ahead within 3-6 s of the
# 8.3 s trial and stood by it: the light 10 m ahead, out of reach, so that
# the fitness pays for speed over the whole trial (crank_far_network, the
# closest run's variant; stepping_far_oscillator, the stepping variant
# whose feet stood the most). Then on the far light, where the fitness
# keeps paying for speed, three times the search: 1,200 generations
# (stepping_far_long_oscillator, crank_far_long_network).
# Tried after the stepping legs' feet slid because their hips could push a
# loaded foot with twice the friction that holds it: weak hips (a third of
# the torque, below the friction of a loaded foot) on the far light
# (stepping_weak_far_oscillator), whose seed 0 met 6 of the bar's 8
# criteria: taken to five seeds and stopped after four, none of which met
# the bar; and with weak lift motors too, which had carried the body on a
# third of its feet (stepping_weak_hip_lift_far_oscillator): taken to five
# seeds and stopped after three, once two had missed the bar (4 of 5 are
# needed). Then, since no run's feet stood half the time, a body too heavy
# to carry on fewer than 10 of its 16 feet (experiments/standing.py): the
# weak hips and lifts with twice the torso mass
# (stepping_weak_heavy_far_oscillator), whose seed 0 met 7 of 8, its feet
# sliding in 45 % of their contact steps in the training step and 14 % in
# the fine reference; so the same body at 6 substeps
# (stepping_weak_heavy_substeps6_far_oscillator), and on a grippier floor
# (stepping_weak_heavy_grip_far_oscillator). Both stuck near standing, as
# the heavy body's seed 1 did, so the heavy body with a search distribution
# three times as wide (stepping_weak_heavy_wide_far_oscillator). Then,
# since the weak hips swing at their free speed and stand at about as fast
# a sweep (experiments/hip_speed.py), which holds a foot down for about half
# of its stride at most, the heavy body on quicker hips: less hip damping,
# a free speed of 5 rad/s instead of 3.3
# (stepping_weak_heavy_quick_far_oscillator).
STUDY = (
    ('crank_network', 2), ('crank_oscillator', 2),
    ('stepping_network', 2), ('stepping_oscillator', 2),
    ('stepping_grip_network', 1), ('stepping_frugal_network', 1),
    ('stepping_gentle_network', 1),
    ('crank_far_network', 1), ('stepping_far_oscillator', 1),
    ('stepping_far_long_oscillator', 1), ('crank_far_long_network', 1),
    ('stepping_weak_far_oscillator', 4),
    ('stepping_weak_hip_lift_far_oscillator', 3),
    ('stepping_weak_heavy_far_oscillator', 2),
    ('stepping_weak_heavy_substeps6_far_oscillator', 2),
    ('stepping_weak_heavy_grip_far_oscillator', 2),
    ('stepping_weak_heavy_wide_far_oscillator', 2),
    ('stepping_weak_heavy_quick_far_oscillator', 2),
)
# The search, for every variant whose file does not change it: evosax's
# separable natural evolution strategy on twice the paper's population, 400
# generations (16,000 trials against the paper's 6,000), in the engine c.
SETTINGS = ('body.engine=c', 'ga.strategy=SNES', 'ga.population_size=40',
            'ga.n_generations=400', 'ga.strategy_std=0.1',
            'ga.strategy_learning_rate=0.05')
COLUMNS = (
    'variant', 'seed', 'optimiser', 'population', 'generations', 'legs',
    'oscillator', 'light_m', 'best_fitness', 'stance_duty_factor',
    'contact_duty_factor', 'slip_fraction', 'strides_per_leg', 'dragging',
    'wave_L', 'wave_R', 'wave_consistency_L', 'wave_consistency_R',
    'antiphase_fraction', 'antiphase_fraction_motion', 'torso_floor_fraction',
    'moved_m', 'travel_s', 'cost_of_transport', 'moved_m_N50', 'travel_s_N50',
    'wave_L_N50', 'wave_R_N50', 'slip_to_speed', 'forward_slide_fraction',
    'wall_s', 'meets_bar',
)
# The gait is measured while the head travels: until it has come this share
# of the way to its closest approach to the light. A creature that gets near
# the light early and stands would otherwise count its standing as stance
# (stepping_grip_network seed 0 stood from 3.8 s of 8.3 on).
TRAVEL_SHARE = 0.9
# Issue 28's bar, per seed; a variant passes with BAR_SEEDS of >= 5 seeds.
BAR_SEEDS, BAR_OF = 4, 5


def parse_args() -> argparse.Namespace:
  parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
  parser.add_argument('--only', nargs='+', metavar='VARIANT',
                      help='these variants only (default: the whole study)')
  parser.add_argument('--seeds', nargs='+', type=int, metavar='K',
                      help="these seeds only (default: each variant's)")
  parser.add_argument('--report', action='store_true',
                      help='evaluate finished runs and write the table; '
                           'train nothing')
  return parser.parse_args()


def priors(config) -> list[str]:
  """The gait priors config holds (issue 28): each as 'field value'."""
  ctrl, task = config.controller, config.task
  found = [f'controller.{field} {getattr(ctrl, field)!r}'
           for field, free in (('wave', 'free'), ('sides', 'independent'),
                               ('phase_input', 'absolute'),
                               ('law', 'network'))
           if getattr(ctrl, field) != free]
  found += [f'task.{field} {getattr(task, field)}'
            for field in ('support_cost', 'double_support_cost')
            if getattr(task, field) > 0]
  return found


def variant_config(name: str, seed: int):
  """The variant's RunConfig for a seed: its file over the paper's defaults
  with SETTINGS; cli.UsageError if it holds a prior."""
  from centipede import cli
  config = walking.variant_config(name, seed, variants=VARIANTS,
                                  base_assignments=SETTINGS)
  found = priors(config)
  if found:
    raise cli.UsageError(f'variant {name} holds gait priors: {found}')
  return config


def planned_runs(only=None, seeds=None) -> list[tuple[str, int]]:
  """(variant, seed) pairs in the order they run: seed by seed."""
  from centipede import cli
  unknown = sorted(set(only or ()) - {name for name, _ in STUDY})
  if unknown:
    raise cli.UsageError(f'--only {unknown}: the study\'s variants are '
                         f'{[name for name, _ in STUDY]}')
  study = [(name, n) for name, n in STUDY if only is None or name in only]
  most = max(n for _, n in study)
  return [(name, seed) for seed in range(most) for name, n in study
          if seed < n and (seeds is None or seed in seeds)]


def run_dir(name: str, seed: int) -> pathlib.Path:
  return RUNS / name / f'seed{seed}'


def evaluate(directory: pathlib.Path) -> dict[str, Any]:
  """``walking.replay_figures`` of the run's best genome (its body and 50
  segments) while the head travels (TRAVEL_SHARE), cached in
  evaluation.json (recomputed for another version of the measures or
  another TRAVEL_SHARE)."""
  import numpy as np

  from centipede import rundir
  cached = walking.cached_figures(directory / 'evaluation.json', 'own')
  own = cached['own'] if cached is not None else {}
  # One written before the forward slides were measured is redone too.
  if (own.get('travel_share') == TRAVEL_SHARE
      and 'forward_slide_fraction' in own):
    return cached
  config = rundir.read_config(directory)
  figures = walking.replay_figures(
      config, np.load(directory / rundir.BEST_GENOME),
      travel_share=TRAVEL_SHARE)
  rundir.write_json(directory, 'evaluation.json', figures)
  return figures


# Issue 28's bar for one seed: (criterion, test of a row), in the order the
# table names what a run misses.
BAR = (
    ('stance >= 0.5', lambda row: (row['stance_duty_factor'] or 0) >= 0.5),
    ('wave both sides, same direction',
     lambda row: row['wave_L'] != 'none' and row['wave_L'] == row['wave_R']),
    ('consistency >= 0.6',
     lambda row: all((row[f'wave_consistency_{side}'] or 0) >= 0.6
                     for side in 'LR')),
    ('antiphase >= 0.75', lambda row: (row['antiphase_fraction'] or 0) >= 0.75),
    ('torso <= 0.05', lambda row: (row['torso_floor_fraction'] or 0) <= 0.05),
    ('not dragging', lambda row: row['dragging'] is False),
    ('moved >= 0.6 m', lambda row: row['moved_m'] >= 0.6),
    ('N50 waves both sides',
     lambda row: 'none' not in (row['wave_L_N50'], row['wave_R_N50'])),
)


def bar_misses(row: dict[str, Any]) -> list[str]:
  """The criteria of BAR that one run's row misses, by name; empty if it
  meets the bar."""
  return [name for name, met in BAR if not met(row)]


def meets_bar(row: dict[str, Any]) -> bool:
  """Issue 28's bar for one seed: stance duty factor >= 0.5, a wave on both
  sides in the same direction with consistency >= 0.6, >= 75 % of pairs in
  antiphase, torsos down <= 5 % of the steps, not dragging, >= 0.6 m, and
  on 50 segments a wave on both sides."""
  return not bar_misses(row)


def closest_run(rows: list[dict[str, Any]]) -> dict[str, Any] | None:
  """The row that misses the fewest criteria of the bar (the farthest moved
  among those): the study's best seed; None without rows."""
  return min(rows, key=lambda row: (len(bar_misses(row)), -row['moved_m']),
             default=None)


def slip_to_speed(figures: dict[str, Any]) -> float | None:
  """How fast a touching foot slides against how fast the head moves: the
  median contact slip over the mean head speed of ``analysis.measure``'s
  figures (a standing foot's is near 0, a dragged one's near 1); None
  without contact or motion."""
  slip, speed = (figures.get('contact_slip_median_m_s'),
                 figures['mean_head_speed_m_s'])
  return slip / speed if slip is not None and speed > 0 else None


def result_row(name: str, seed: int) -> dict[str, Any] | None:
  """The run's row of COLUMNS; None if it has not finished."""
  from centipede import analysis, rundir
  directory = run_dir(name, seed)
  if not (directory / rundir.SUMMARY).exists():
    return None
  config = rundir.read_config(directory)
  summary = json.loads((directory / rundir.SUMMARY).read_text())
  figures = evaluate(directory)
  own = analysis.walking_row(figures['own'])
  far = analysis.walking_row(figures['N50'])
  row = {
      'variant': name, 'seed': seed, 'optimiser': config.ga.strategy,
      'population': config.ga.population_size,
      'generations': config.ga.n_generations, 'legs': config.body.legs,
      'oscillator': config.controller.oscillator,
      'light_m': config.task.light_distance,
      'best_fitness': summary['best_fitness'],
      'stance_duty_factor': own['duty_factor'],
      **{column: own[column] for column in (
          'contact_duty_factor', 'slip_fraction', 'strides_per_leg',
          'dragging', 'wave_L', 'wave_R', 'wave_consistency_L',
          'wave_consistency_R', 'antiphase_fraction',
          'antiphase_fraction_motion', 'torso_floor_fraction', 'moved_m',
          'cost_of_transport')},
      'travel_s': figures['own']['travel_s'],
      'moved_m_N50': far['moved_m'],
      'travel_s_N50': figures['N50']['travel_s'],
      'wave_L_N50': far['wave_L'], 'wave_R_N50': far['wave_R'],
      'slip_to_speed': slip_to_speed(figures['own']),
      'forward_slide_fraction': figures['own']['forward_slide_fraction'],
      'wall_s': summary['wall_s'],
  }
  row['meets_bar'] = meets_bar(row)
  return row


def write_results(rows: list[dict[str, Any]]) -> None:
  """results.csv (every run) and results.md (every run with its cost, then
  per variant the seeds that meet the bar)."""
  with open(HERE / 'results.csv', 'w', newline='') as file:
    writer = csv.DictWriter(file, COLUMNS, lineterminator='\n')
    writer.writeheader()
    writer.writerows(rows)
  shown = ('variant', 'seed', 'generations', 'light_m', 'stance_duty_factor',
           'slip_fraction', 'dragging', 'wave_L', 'wave_R',
           'wave_consistency_L', 'wave_consistency_R', 'antiphase_fraction',
           'torso_floor_fraction', 'moved_m', 'travel_s',
           'slip_to_speed', 'forward_slide_fraction', 'cost_of_transport',
           'moved_m_N50', 'travel_s_N50', 'wave_L_N50', 'wave_R_N50',
           'meets_bar')
  lines = ['# Emergence study: runs', '',
           f'Every run: {", ".join(SETTINGS)} unless its variant changes '
           'it (generations); cost is its wall time. The '
           'gait is measured while the head travels: for travel_s seconds, '
           f'until it has come {TRAVEL_SHARE:.0%} of the way to its closest '
           'approach to the light (moved_m: up to then); light_m is how '
           'far ahead the light stood; forward_slide_fraction the share of '
           'sliding contact steps in which the foot slides forward, dragged '
           'by the body (its friction brakes).', '',
           '| ' + ' | '.join((*shown, 'cost (min)')) + ' |',
           '| ' + ' | '.join('---' for _ in (*shown, 0)) + ' |']
  lines += ['| ' + ' | '.join(walking.cell(row[c]) for c in shown)
            + f' | {row["wall_s"] / 60:.1f} |' for row in rows]
  lines += ['', '## What each run misses of the bar', '',
            '| variant | seed | criteria met | misses |',
            '| --- | --- | --- | --- |']
  lines += [f'| {row["variant"]} | {row["seed"]} | '
            f'{len(BAR) - len(bar_misses(row))} of {len(BAR)} | '
            f'{", ".join(bar_misses(row)) or "nothing"} |' for row in rows]
  best = closest_run(rows)
  if best is not None:
    where = run_dir(best['variant'], best['seed']).relative_to(HERE)
    lines += ['', f'Closest to the bar: {best["variant"]} seed '
              f'{best["seed"]} (`{where}`).']
  lines += ['', f'## The bar ({BAR_SEEDS} of at least {BAR_OF} seeds)', '',
            '| variant | finished seeds | seeds meeting the bar | passes |',
            '| --- | --- | --- | --- |']
  for name, _ in STUDY:
    mine = [row for row in rows if row['variant'] == name]
    met = sum(row['meets_bar'] for row in mine)
    passes = len(mine) >= BAR_OF and met >= BAR_SEEDS
    lines.append(f'| {name} | {len(mine)} | {met} | '
                 f'{"yes" if passes else "no"} |')
  (HERE / 'results.md').write_text('\n'.join(lines) + '\n')


def main() -> int:
  args = parse_args()
  from centipede import cli, parallel
  try:
    plan = planned_runs(args.only, args.seeds)
  except cli.UsageError as error:
    return cli.usage_error('emergence/study.py', error)
  parallel.request_cpu_devices(1)
  cli.use_compile_cache()
  if not args.report:
    runs = [(functools.partial(variant_config, name, seed),
             run_dir(name, seed), f'{name} seed {seed}')
            for name, seed in plan]
    status = walking.train_all(runs, parallel.population_mesh(1),
                               'emergence/study.py')
    if status is not None:
      return status
  rows = [row for name, seeds in STUDY for seed in range(seeds)
          if (row := result_row(name, seed)) is not None]
  write_results(rows)
  print(f'emergence study: {len(rows)} finished runs in '
        f'{HERE / "results.md"}')
  return 0


if __name__ == '__main__':
  sys.exit(main())
