"""Does an evolved gait survive finer physics? The headline check of the study.

    python -m experiments.walking.fine_replay \
        experiments/walking/runs/<variant>/seed<k> [...]

Replays each run's best genome in C MuJoCo (float64) with the fine setting
of ``experiments.physics_fidelity`` (a 1/2400 s step, 100 Newton
iterations, 50 line-search iterations) on the run's own body, and compares
it with the study's replay at the run's own physics (``study.evaluate``,
in the run's engine, MJX or the engine c): the gait still walks if its
duty factor stays >= 0.5 with a retrograde wave on both sides, and its
distance stays within 25 % of the training physics' distance. The
reference of the fidelity check also uses the full collision shapes (torso
box, leg capsule); a compliant leg's foot is the sphere that slides on its
spring, so a body with compliant legs keeps its collision shapes and only
the step and the solver are refined. Writes ``fine_replay.json`` in each
run directory and prints one line per run. A run whose figures were
measured while its head travelled (the emergence study's ``travel_share``)
has the fine trial cut the same way, and ``fine_replay.json`` also gives
both travel times and the whole trials' distances.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import sys

import numpy as np

from experiments import studylib
from experiments.physics_fidelity import REFERENCE
from experiments.walking import study

DISTANCE_TOLERANCE = 0.25
DISTANCE_MISSED = (f'distance within {DISTANCE_TOLERANCE:.0%} of the '
                   'training physics')


def fine_body(body):
  """The run's body with the reference's step and solver; the reference's
  full collision shapes too, unless the legs are compliant."""
  fine = dataclasses.replace(
      body, substeps=REFERENCE.substeps, solver=REFERENCE.solver,
      solver_iterations=REFERENCE.solver_iterations,
      linesearch_iterations=REFERENCE.linesearch_iterations)
  if not body.compliant_legs:
    fine = dataclasses.replace(fine,
                               collision_proxies=REFERENCE.collision_proxies)
  return fine


def still_walks(fine: dict, training: dict) -> list[str]:
  """What the fine replay misses of the headline check against the
  replay at the training physics; empty if none."""
  missed = []
  if fine['duty_factor'] < studylib.DUTY_FACTOR:
    missed.append(study.DUTY)
  if not fine['wave_L'] == fine['wave_R'] == 'retrograde':
    missed.append(study.RETROGRADE)
  if distance_missed(fine['moved_m'], training['moved_m']):
    missed.append(DISTANCE_MISSED)
  return missed


def distance_missed(fine_m: float, training_m: float) -> bool:
  """Whether the fine replay's distance is more than DISTANCE_TOLERANCE
  of the training physics' distance away from it (False where either is
  NaN)."""
  return abs(fine_m - training_m) > DISTANCE_TOLERANCE * abs(training_m)


def fine_trial(config, genome):
  """One genome's trial in the fine C reference on ``fine_body`` of the
  config's body: (the fine config, its ``CReference`` trial)."""
  from centipede.engine_reference import CReference
  fine_config = dataclasses.replace(config, body=fine_body(config.body))
  trial = CReference(fine_config.body, fine_config.task,
                     fine_config.controller).run(genome)
  return fine_config, trial


def replay_fine(run_dir: pathlib.Path) -> dict:
  from centipede import analysis, engines, rundir
  config = rundir.read_config(run_dir)
  fine_config, trial = fine_trial(config,
                                  np.load(run_dir / rundir.BEST_GENOME))
  own = study.evaluate(run_dir)['own']
  share = own.get('travel_share')
  figures = analysis.measure_while_travelling(
      fine_config, trial.fitness, trial.trajectory, share)
  fine = analysis.walking_row(figures)
  training = analysis.walking_row(own)
  result = {'analysis_version': analysis.ANALYSIS_VERSION,
            'engine': 'C MuJoCo, float64',
            'training_engine': engines.label(config.body),
            'body': dataclasses.asdict(fine_config.body),
            'fine': fine, 'training': training,
            'missed': still_walks(fine, training)}
  if share is not None:
    summary = json.loads((run_dir / rundir.SUMMARY).read_text())
    result['while_travelling'] = {
        'travel_share': share, 'travel_s': own['travel_s'],
        'fine_travel_s': figures['travel_s'],
        'whole_trial_moved_m': {
            'fine': float(fine_config.task.light_distance
                          - trial.trajectory.light_distance[-1]),
            'run': summary['moved_toward_light_m']}}
  rundir.write_json(run_dir, 'fine_replay.json', result)
  return result


def main() -> int:
  parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
  parser.add_argument('run_dirs', nargs='+', type=pathlib.Path,
                      metavar='RUN_DIR')
  args = parser.parse_args()
  from centipede import cli, parallel
  parallel.request_cpu_devices(1)
  cli.use_compile_cache()
  for run_dir in args.run_dirs:
    result = replay_fine(run_dir)
    fine, training = result['fine'], result['training']
    engine = result['training_engine']
    verdict = ('still walks' if not result['missed']
               else 'misses: ' + ', '.join(result['missed']))
    print(f"{run_dir}: fine C moved {fine['moved_m']:.2f} m ({engine} "
          f"{training['moved_m']:.2f}), duty factor "
          f"{fine['duty_factor']:.2f} ({engine} "
          f"{training['duty_factor']:.2f}), waves {fine['wave_L']}/"
          f"{fine['wave_R']} ({engine} {training['wave_L']}/"
          f"{training['wave_R']}), "
          f"antiphase {fine['antiphase_fraction']:.2f}, torso "
          f"{fine['torso_contact_fraction']:.3f}: {verdict}")
  return 0


if __name__ == '__main__':
  sys.exit(main())
