"""The emergence study: does walking evolve when nothing builds it in?

    python -m experiments.emergence              # run what is missing
    python -m experiments.emergence --only stepping_network --seeds 0
    python -m experiments.emergence --report     # tables only

Every variant (``variants/<name>.json`` over the paper's defaults with
SETTINGS, the study's search) holds none of the gait's priors (``priors``
names them; a variant with one is refused): the oscillators' lag and its
sign evolve freely, each leg has its own output, the network sees no
reference trajectory, and the fitness pays for no support, double support,
phase or duty factor. Allowed are the paper's remedies (the torso cost,
the energy cost, the foot-contact input, free oscillators), any body
option (the stepping legs, BodySpec.legs), any task option (the light's
distance) and any optimiser and budget. Runs live in
``runs/<name>/seed<k>/`` and run, resume and skip as
``experiments.studylib`` says.

Each finished run's best genome is replayed on its 8-segment body and on
50 segments (``evaluation.json``), and so are its controls (``CONTROLS``,
``controls.json``); ``results.csv`` gets one row per run and per control,
and ``results.md`` the runs with what their oscillator builds in
(``structure``) and what each cost, what each misses of the bar of issue
28 (``meets_bar``), per variant how many seeds meet it, and the controls.
"""

from __future__ import annotations

import pathlib
from typing import Any

from centipede import gait
from experiments import studylib

HERE = pathlib.Path(__file__).resolve().parent

# The trunk study's trunks, as variant-name suffixes: the rigid one, then
# the passive ones by their slowest yaw mode.
TRUNKS = ('', '_trunk1hz', '_trunk1p5hz', '_trunk2hz')
# (variant, seeds), in the order they were tried: each starts with two
# seeds (or one), the promising go to five. Why each variant, and what each
# found: README.md, *What was tried, in order* and *Why each variant*.
PLAN = (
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
    ('stepping_weak_hip_lift_far_per_leg', 5),
    ('stepping_weak_heavy_far_per_leg', 1),
    # The body as the coupling (the trunk study): the per-leg oscillators
    # with a passive trunk whose slowest yaw mode is at 1, 1.5 and 2 Hz
    # (trunk_modes.py), each with the network as it is and strictly local
    # (controller.neighbours false), and the rigid trunk strictly local.
    *((f'stepping_weak_hip_lift_far_per_leg{trunk}{local}', 2)
      for trunk in TRUNKS for local in ('_local', '') if trunk or local),
)
# The search, for every variant whose file does not change it: evosax's
# separable natural evolution strategy on twice the paper's population, 400
# generations (16,000 trials against the paper's 6,000), in the engine c.
SETTINGS = ('body.engine=c', 'ga.strategy=SNES', 'ga.population_size=40',
            'ga.n_generations=400', 'ga.strategy_std=0.1',
            'ga.strategy_learning_rate=0.05')
# The classes whose robust verdict (``studylib.robust_verdict``) each run's
# row gives: the gait's class and each side's neighbours' class.
ROBUST = ('gait_class', 'neighbours_L', 'neighbours_R')
COLUMNS = (
    'variant', 'seed', 'controller', 'structure', 'optimiser', 'population',
    'generations', 'legs',
    'oscillator', 'light_m', 'best_fitness', 'duty_factor',
    'contact_duty_factor', 'slip_fraction', 'strides_per_leg', 'dragging',
    'wave_L', 'wave_R', 'wave_consistency_L', 'wave_consistency_R',
    'neighbours_L', 'neighbours_R',
    'antiphase_fraction', 'antiphase_fraction_motion', 'torso_contact_fraction',
    'moved_m', 'travel_s', 'cost_of_transport', 'moved_m_N50', 'travel_s_N50',
    'wave_L_N50', 'wave_R_N50', 'slip_to_speed', 'forward_slide_fraction',
    'forward_swing_contact_fraction', 'wall_s', 'meets_bar', 'gait_class',
    *(f'{name}_{part}' for name in ROBUST for part in ('robust', 'agree')),
)
# The gait is measured while the head travels: until it has come this share
# of the way to its closest approach to the light. A creature that gets near
# the light early and stands would otherwise count its standing as stance
# (stepping_grip_network seed 0 stood from 3.8 s of 8.3 on).
TRAVEL_SHARE = 0.9
# Issue 28's bar, per seed; a variant passes with BAR_SEEDS of >= 5 seeds.
BAR_SEEDS, BAR_OF = 4, 5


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


# What an oscillator builds into the gait by its structure (docs/spec.md
# §6), which ``priors`` (its fields) does not see: the clock and the
# coupled chain make a travelling wave (the chain's coupling targets a
# lag), and the chain's contact reset pulls the two sides toward antiphase.
STRUCTURE = {
    'none': (),
    'clock': ('wave by clock',),
    'coupled': ('wave by coupling', 'antiphase by reset'),
    'per_leg': (),
}


def structure(config) -> str:
  """What config's oscillator builds in by its structure: 'none', or its
  parts of STRUCTURE joined by ', '."""
  return ', '.join(STRUCTURE[config.controller.oscillator]) or 'none'


# The controls of a run (docs/spec.md §6), by its oscillator: a chain
# run's genome with its lag gene zeroed (no wave to target) and negated
# (the wave reversed); a per-leg run's with its feedback gain sigma zeroed,
# with its network zeroed and, where its network reads its neighbours, with
# what it reads of them frozen at rest (controller.frozen_neighbours).
# Replayed like the run, in CONTROL_ENGINE.
EVOLVED = 'evolved'
CONTROLS = {
    'coupled': ('lag zeroed', 'lag negated'),
    'per_leg': ('feedback zeroed', 'network zeroed', 'neighbours frozen'),
}
FROZEN = 'neighbours frozen'


def controls(config) -> tuple[str, ...]:
  """The CONTROLS of a run's config (none for an oscillator without),
  less FROZEN where its network sees no neighbour."""
  return tuple(control for control in CONTROLS.get(
      config.controller.oscillator, ())
      if control != FROZEN or config.controller.neighbours)


def control_run(config, genome, control: str):
  """(config, genome f32[G]) of one control of a run's config and best
  genome."""
  if control == FROZEN:
    return config.replace('controller.frozen_neighbours', True), genome
  return config, control_genome(config, genome, control)
CONTROL_ENGINE = 'c'
# tanh(-20) is -1 in float32 and float64: sigma = feedback_max (1 - 1) / 2.
_NO_FEEDBACK = -20.0


def control_genome(config, genome, control: str):
  """The genome f32[G] of one control of a run's config and best genome."""
  from centipede import controller
  spec, hinges = config.controller, config.body.leg_hinges
  if control == 'network zeroed':
    return controller.zero_network(genome, spec, hinges)
  gene, value = {
      'lag zeroed': ('lag', lambda g: 0.0),
      'lag negated': ('lag', lambda g: -g),
      'feedback zeroed': ('feedback', lambda g: _NO_FEEDBACK),
  }[control]
  changed = genome.copy()
  index = controller.gene_index(spec, gene, hinges)
  changed[index] = value(genome[index])
  return changed


def variant_config(study: studylib.Study, name: str, seed: int,
                   assignments: tuple[str, ...] = ()):
  """The variant's RunConfig for a seed (``studylib.variant_config``: its
  file over the paper's defaults with SETTINGS); cli.UsageError if it holds
  a prior."""
  from centipede import cli
  config = studylib.variant_config(study, name, seed, assignments)
  found = priors(config)
  if found:
    raise cli.UsageError(f'variant {name} holds gait priors: {found}')
  return config


EMERGENCE = studylib.Study('emergence', HERE, PLAN, SETTINGS,
                           config_of=variant_config)


def evaluate(directory: pathlib.Path) -> dict[str, Any]:
  """``studylib.replay_figures`` of the run's best genome (its body and 50
  segments) while the head travels (TRAVEL_SHARE), cached in
  evaluation.json (recomputed for another version of the measures or
  another TRAVEL_SHARE)."""
  def compute():
    import numpy as np

    from centipede import rundir
    return studylib.replay_figures(
        rundir.read_config(directory),
        np.load(directory / rundir.BEST_GENOME), travel_share=TRAVEL_SHARE)

  return studylib.cached_json(directory, 'evaluation.json', compute, 'own',
                              fresh=_measured_while_travelling)


def _measured_while_travelling(figures) -> bool:
  # One written before the forward slides were measured is redone too.
  own = figures['own']
  return (own.get('travel_share') == TRAVEL_SHARE
          and 'forward_slide_fraction' in own
          and 'forward_swing_contact_fraction' in own)


def evaluate_controls(directory: pathlib.Path) -> dict[str, dict[str, Any]]:
  """{control: ``studylib.replay_figures`` of it} for the run's CONTROLS
  (none for an oscillator without), measured as ``evaluate`` measures the
  run, in CONTROL_ENGINE; cached in controls.json like evaluation.json."""
  return studylib.evaluate_controls(
      directory, controls, control_run, CONTROL_ENGINE,
      travel_share=TRAVEL_SHARE, fresh=_measured_while_travelling)


# The criteria of the bar and of the classes below: (name, test of a row).
STANCE = (f'stance >= {studylib.DUTY_FACTOR}',
          lambda row: (row['duty_factor'] or 0) >= studylib.DUTY_FACTOR)
WAVE = ('wave both sides, same direction',
        lambda row: row['wave_L'] != 'none' and row['wave_L'] == row['wave_R'])
CONSISTENT = (f'consistency >= {studylib.WAVE_CONSISTENCY}',
              lambda row: all((row[f'wave_consistency_{side}'] or 0)
                              >= studylib.WAVE_CONSISTENCY
                              for side in 'LR'))
IN_ANTIPHASE = (f'antiphase >= {studylib.ANTIPHASE}',
                lambda row: (row['antiphase_fraction'] or 0)
                >= studylib.ANTIPHASE)
FEET_UP_IN_SWING = (
    f'forward swing on the floor <= {studylib.FORWARD_SWING_CONTACT}',
    lambda row: row['forward_swing_contact_fraction'] is not None
    and row['forward_swing_contact_fraction']
    <= studylib.FORWARD_SWING_CONTACT)
TORSO_UP = (f'torso <= {studylib.TORSO_DOWN}',
            lambda row: (row['torso_contact_fraction'] or 0)
            <= studylib.TORSO_DOWN)
NOT_DRAGGING = ('not dragging', lambda row: row['dragging'] is False)
MOVED = (f'moved >= {studylib.MOVED_M} m',
         lambda row: row['moved_m'] >= studylib.MOVED_M)
WAVES_N50 = ('N50 waves both sides',
             lambda row: 'none' not in (row['wave_L_N50'], row['wave_R_N50']))

# Issue 28's bar for one seed, in the order the table names what a run
# misses.
BAR = (STANCE, WAVE, CONSISTENT, IN_ANTIPHASE, TORSO_UP, NOT_DRAGGING, MOVED,
       WAVES_N50)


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


# Issue 44's classes, apart from the bar: a coordinated stepping gait, and
# of those a walk or a run by the stance (Hildebrand 1976: a walk's feet
# stand at least half the cycle).
COORDINATED = (WAVE, CONSISTENT, IN_ANTIPHASE, FEET_UP_IN_SWING, TORSO_UP,
               NOT_DRAGGING, MOVED)


def gait_class(row: dict[str, Any]) -> str:
  """'walk' (a coordinated stepping gait whose stance duty factor is at
  least studylib.DUTY_FACTOR), 'run' (one below it) or 'none' (not a
  coordinated stepping gait: it misses one of COORDINATED)."""
  if not all(met(row) for _, met in COORDINATED):
    return 'none'
  _, stands = STANCE
  return 'walk' if stands(row) else 'run'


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


def rows(study: studylib.Study) -> list[dict[str, Any]]:
  """Every finished run's rows, variant by variant: its ``result_row``,
  then one for each of its controls."""
  found = []
  for name, seed, directory in studylib.finished_runs(study):
    found.append(result_row(name, seed, directory))
    for control, figures in evaluate_controls(directory).items():
      found.append(result_row(name, seed, directory, control, figures))
  return found


def result_row(name: str, seed: int, directory: pathlib.Path,
               controller: str = EVOLVED,
               figures: dict[str, Any] | None = None) -> dict[str, Any]:
  """A finished run's row of COLUMNS, or with a control's figures that
  control's (its best_fitness the control's replay, no wall time)."""
  from centipede import analysis, rundir
  config = rundir.read_config(directory)
  summary = studylib.summary(directory)
  if figures is None:
    figures = evaluate(directory)
  else:
    summary = {'best_fitness': figures['own']['fitness'], 'wall_s': None}
  own = analysis.walking_row(figures['own'])
  far = analysis.walking_row(figures['N50'])
  row = {
      'variant': name, 'seed': seed, 'controller': controller,
      'structure': structure(config), 'optimiser': config.ga.strategy,
      'population': config.ga.population_size,
      'generations': config.ga.n_generations, 'legs': config.body.legs,
      'oscillator': config.controller.oscillator,
      'light_m': config.task.light_distance,
      'best_fitness': summary['best_fitness'],
      **{column: own[column] for column in (
          'duty_factor', 'contact_duty_factor', 'slip_fraction',
          'strides_per_leg', 'dragging', 'wave_L', 'wave_R',
          'wave_consistency_L', 'wave_consistency_R', 'neighbours_L',
          'neighbours_R', 'antiphase_fraction',
          'antiphase_fraction_motion', 'torso_contact_fraction', 'moved_m',
          'cost_of_transport')},
      'travel_s': figures['own']['travel_s'],
      'moved_m_N50': far['moved_m'],
      'travel_s_N50': figures['N50']['travel_s'],
      'wave_L_N50': far['wave_L'], 'wave_R_N50': far['wave_R'],
      'slip_to_speed': slip_to_speed(figures['own']),
      'forward_slide_fraction': figures['own']['forward_slide_fraction'],
      'forward_swing_contact_fraction': figures['own'][
          'forward_swing_contact_fraction'],
      'wall_s': summary['wall_s'],
  }
  row['meets_bar'] = meets_bar(row)
  row['gait_class'] = gait_class(row)
  row.update(robust_classes(directory) if controller == EVOLVED
             else {column: None for column in COLUMNS[-2 * len(ROBUST):]})
  return row


def robust_classes(directory: pathlib.Path) -> dict[str, str]:
  """Each class of ROBUST as '<name>_robust' (the class that holds over
  the run's ``studylib.robust_replays``, or studylib.UNSETTLED) and
  '<name>_agree' (how many of them have it)."""
  replays = studylib.robust_replays(directory, TRAVEL_SHARE).values()
  found = {}
  for name in ROBUST:
    values = [gait_class(replay) if name == 'gait_class' else replay[name]
              for replay in replays]
    found[f'{name}_robust'], found[f'{name}_agree'] = (
        studylib.robust_verdict(values))
  return found


def robust_cell(row: dict[str, Any], name: str) -> str:
  """A table cell of a robust class: the class, then its agreement."""
  return f'{row[f"{name}_robust"]} {row[f"{name}_agree"]}'


def write_results(study: studylib.Study, rows: list[dict[str, Any]]
                  ) -> None:
  """results.csv (every row) and results.md (every run with its structure
  and cost, what it misses of the bar, per variant the seeds that meet it,
  then the controls beside their runs), in study.folder."""
  studylib.write_csv(study.folder / 'results.csv', COLUMNS, rows)
  evolved = [row for row in rows if row['controller'] == EVOLVED]
  shown = ('variant', 'seed', 'structure', 'generations', 'light_m',
           'duty_factor', 'slip_fraction', 'dragging', 'wave_L', 'wave_R',
           'wave_consistency_L', 'wave_consistency_R', 'neighbours_L',
           'neighbours_R', 'antiphase_fraction',
           'torso_contact_fraction', 'moved_m', 'travel_s',
           'slip_to_speed', 'forward_slide_fraction', 'cost_of_transport',
           'moved_m_N50', 'travel_s_N50', 'wave_L_N50', 'wave_R_N50',
           'forward_swing_contact_fraction', 'meets_bar', 'gait_class')
  lines = ['# Emergence study: runs', '',
           f'Every run: {", ".join(study.settings)} unless its variant changes '
           'it (generations); cost is its wall time. The '
           'gait is measured while the head travels: for travel_s seconds, '
           f'until it has come {TRAVEL_SHARE:.0%} of the way to its closest '
           'approach to the light (moved_m: up to then); light_m is how '
           'far ahead the light stood; forward_slide_fraction the share of '
           'sliding contact steps in which the foot slides forward, dragged '
           'by the body (its friction brakes); '
           'forward_swing_contact_fraction the share of forward-swing steps '
           'a foot ends on the floor; gait_class walk or run for a '
           'coordinated stepping gait (`study.COORDINATED`), else none; '
           'structure what the '
           "run's oscillator builds in (docs/spec.md §6).", '',
           *studylib.table_lines(
               (*shown, *(f'{name} robust' for name in ROBUST),
                'cost (min)'),
               ([*(studylib.cell(row[c]) for c in shown),
                 *(robust_cell(row, name) for name in ROBUST),
                 f'{row["wall_s"] / 60:.1f}'] for row in evolved)),
           '', '*neighbours*: each side\'s class ('
           f'{", ".join(gait.NEIGHBOUR_CLASSES)}, `gait.neighbour_class`); '
           '*robust*: the class that holds over the best genome\'s '
           f'{studylib.ROBUST_REPLAYS} replays (from random initial phases, '
           f'seeds {", ".join(map(str, studylib.START_PHASE_SEEDS))}, and at '
           f'friction x{" and x".join(map(str, studylib.FRICTION_FACTORS))}; '
           'a controller without phases of its own: its plain replay and the '
           f'two frictions) where at least {studylib.ROBUST_AGREE} of '
           f'{studylib.ROBUST_REPLAYS} agree (the same share of 3), else '
           f'{studylib.UNSETTLED}, with how many have it.']
  lines += ['', '## What each run misses of the bar', '',
            '| variant | seed | criteria met | misses |',
            '| --- | --- | --- | --- |']
  lines += [f'| {row["variant"]} | {row["seed"]} | '
            f'{len(BAR) - len(bar_misses(row))} of {len(BAR)} | '
            f'{", ".join(bar_misses(row)) or "nothing"} |' for row in evolved]
  best = closest_run(evolved)
  if best is not None:
    where = study.run_dir(best['variant'], best['seed']).relative_to(
        study.folder)
    lines += ['', f'Closest to the bar: {best["variant"]} seed '
              f'{best["seed"]} (`{where}`).']
  lines += ['', f'## The bar ({BAR_SEEDS} of at least {BAR_OF} seeds)', '',
            '| variant | finished seeds | seeds meeting the bar | passes |',
            '| --- | --- | --- | --- |']
  for name in study.names():
    mine = [row for row in evolved if row['variant'] == name]
    met = sum(row['meets_bar'] for row in mine)
    passes = len(mine) >= BAR_OF and met >= BAR_SEEDS
    lines.append(f'| {name} | {len(mine)} | {met} | '
                 f'{"yes" if passes else "no"} |')
  lines += ['', *trunk_lines(study, evolved), '', *control_lines(rows)]
  (study.folder / 'results.md').write_text('\n'.join(lines) + '\n')


# The trunk study's variants: the per-leg oscillators on this body, each
# trunk of TRUNKS with the network seeing its neighbours and strictly local.
TRUNK_BASE = 'stepping_weak_hip_lift_far_per_leg'


def trunk_lines(study: studylib.Study, evolved: list[dict[str, Any]]
                ) -> list[str]:
  """results.md's trunk study: each finished run of TRUNK_BASE's variants
  with its trunk (the passive one's slowest yaw mode,
  ``trunk_modes.slowest``), what its network sees, how far it goes and its
  classes with their robust verdicts."""
  from centipede import rundir
  from experiments.emergence import trunk_modes
  names = {f'{TRUNK_BASE}{trunk}{local}' for trunk in TRUNKS
           for local in ('', '_local')}
  table = []
  for row in evolved:
    if row['variant'] not in names:
      continue
    config = rundir.read_config(study.run_dir(row['variant'], row['seed']))
    body = config.body
    trunk = ('rigid' if not body.passive_trunk else
             f'{trunk_modes.slowest(trunk_modes.trunk_modes(body)):.2g} Hz '
             f'({body.trunk_stiffness:g} N·m/rad)')
    sees = ('its neighbours' if config.controller.neighbours
            else 'its own segment')
    table.append([row['variant'], str(row['seed']), trunk, sees,
                  studylib.cell(row['moved_m']),
                  studylib.cell(row['duty_factor']),
                  *(robust_cell(row, name) for name in ROBUST),
                  f'{len(BAR) - len(bar_misses(row))} of {len(BAR)}'])
  return ['## The trunk study', '',
          f'The per-leg oscillators on the body of {TRUNK_BASE}: the rigid '
          'trunk or a passive one (its slowest yaw mode and stiffness, '
          'trunk_modes.py), the network seeing its neighbours or its own '
          'segment alone.' + ('' if table else ' No run has finished yet.'),
          '', *studylib.table_lines(
              ('variant', 'seed', 'trunk', 'network sees', 'moved_m',
               'duty_factor', *(f'{name} robust' for name in ROBUST),
               'criteria met'), table)]


def control_lines(rows: list[dict[str, Any]]) -> list[str]:
  """results.md's controls: each run that has them, evolved then each
  control, with what it moves and how it steps."""
  shown = ('variant', 'seed', 'controller', 'moved_m', 'duty_factor',
           'wave_L', 'wave_R', 'wave_consistency_L', 'wave_consistency_R',
           'antiphase_fraction', 'torso_contact_fraction', 'wave_L_N50',
           'wave_R_N50')
  with_controls = {(row['variant'], row['seed']) for row in rows
                   if row['controller'] != EVOLVED}
  table = [row for row in rows
           if (row['variant'], row['seed']) in with_controls]
  return ['## Controls', '',
          f'Each run with an oscillator that has them: its best genome as '
          f'evolved and under its controls ({", ".join(CONTROLS["coupled"])}'
          f' for the coupled chain; {", ".join(CONTROLS["per_leg"])} for '
          f'the per-leg oscillators), measured as the run (while the head '
          f'travels, on 8 and 50 segments), in the engine '
          f'{CONTROL_ENGINE}.', '',
          *studylib.table_lines(
              (*shown, 'criteria met'),
              ([*(studylib.cell(row[c]) for c in shown),
                f'{len(BAR) - len(bar_misses(row))} of {len(BAR)}']
               for row in table))]


def main(argv=None) -> int:
  return studylib.main(EMERGENCE, rows, write_results,
                       __doc__.split('\n\n')[0], argv)
