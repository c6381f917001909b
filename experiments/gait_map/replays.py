"""Do a gait map's passing elites replay? Each is tried again as archived,
at another place in its batch, and with its genes nudged at the level of
the rounding (``centipede.gait_map.nudge``), and the cell and verdict each
trial gives are compared with the archive's.

    python -m experiments.gait_map.replays per_leg        # -> replays.md
    NPY_DISABLE_CPU_FEATURES=X86_V3 python -m experiments.gait_map.replays \\
        per_leg --label "NumPy's baseline kernels"

A run appends its table to ``replays.md`` under a heading naming the map,
the machine, NumPy's SIMD kernels and the date (``--label`` adds to it).
"""

from __future__ import annotations

import argparse
import datetime
import pathlib
from collections.abc import Sequence
from typing import Any

from experiments import studylib
from experiments.gait_map import study as gait_study

NUDGES = 6
OUT = gait_study.HERE / 'replays.md'


def replay_elites(directory: pathlib.Path, nudges: int = NUDGES,
                  relative: float = 1e-6, seed: int = 0
                  ) -> list[dict[str, Any]]:
  """Per passing elite of the map in directory: its row in elites.npz,
  archived and replayed descriptors, whether the replay keeps its cell
  and verdict, whether the batch in reverse order gives the same
  descriptors bit for bit, and how many of ``nudges`` nudged replays keep
  its cell and verdict (judged against the archive's)."""
  import numpy as np

  from centipede import engines, gait_map
  config, spec = gait_map.read_config(directory), gait_map.read_spec(directory)
  archive = gait_map.load(directory).archive
  found = gait_map.elites(archive)
  rows = np.flatnonzero(found['passes'])
  genomes = found['genome'][rows]
  evaluate = gait_map.judging(engines.get(config.body.engine)
                              .population_trials(config.body, config.task,
                                                 config.controller, 1),
                              config, spec)
  again = evaluate(genomes)
  reversed_order = evaluate(genomes[::-1])[::-1]
  rng = np.random.default_rng(seed)
  nudged = evaluate(np.concatenate([gait_map.nudge(rng, genomes, relative)
                                    for _ in range(nudges)]))
  archived = [gait_map.Judgement(float(found['objective'][r]),
                                 found['measures'][r], True,
                                 float(found['cost_of_transport'][r]),
                                 float(found['moved_m'][r])) for r in rows]
  return [{'row': int(r), 'archived': found['measures'][r].tolist(),
           'replayed': again[i].measures.tolist(),
           'holds': gait_map.stable(archived[i], again[i], archive),
           'passes': again[i].passes,
           'batch_order_same': bool(np.array_equal(
               again[i].measures, reversed_order[i].measures)),
           'nudged_hold': sum(gait_map.stable(archived[i],
                                              nudged[k * len(rows) + i],
                                              archive)
                              for k in range(nudges))}
          for i, r in enumerate(rows)]


def numpy_kernels() -> str:
  """NumPy's SIMD kernels in use (its highest found feature group)."""
  from numpy._core._multiarray_umath import __cpu_features__ as features
  for level in ('X86_V4', 'X86_V3', 'X86_V2'):
    if features.get(level):
      return level
  return 'baseline'


def table(rows: list[dict[str, Any]], nudges: int = NUDGES) -> list[str]:
  def pair(values):
    return f'{values[0]:.3f}, {values[1]:.2f}'
  body = [(str(r['row']), pair(r['archived']), pair(r['replayed']),
           'yes' if r['holds'] else 'no', 'yes' if r['passes'] else 'no',
           'yes' if r['batch_order_same'] else 'no',
           f'{r["nudged_hold"]}/{nudges}')
          for r in rows]
  held = sum(r['holds'] for r in rows)
  steady = sum(r['holds'] and r['nudged_hold'] == nudges for r in rows)
  return [f'{held} of {len(rows)} replay to their cell and verdict; '
          f'{steady} of them also under all {nudges} nudges; batch order '
          f'changed {sum(not r["batch_order_same"] for r in rows)}.', '',
          *studylib.table_lines(
              ('row', 'archived speed, stance', 'replayed', 'holds',
               'passes', 'same in another batch order',
               'nudged replays that hold'), body), '']


def main(argv: Sequence[str] | None = None) -> int:
  parser = argparse.ArgumentParser(prog='python -m experiments.gait_map.'
                                        'replays', description=__doc__
                                   .split('\n\n')[0])
  parser.add_argument('map', choices=gait_study.GAIT_MAP.names())
  parser.add_argument('--label', default='', help='added to the heading')
  args = parser.parse_args(argv)
  from centipede import provenance
  rows = replay_elites(gait_study.GAIT_MAP.map_dir(args.map))
  kind = provenance.cpu_kind()
  heading = (f'## {args.map}: {provenance.cpu_model()} (family '
             f'{kind.get("family")}, model {kind.get("model")}), NumPy '
             f'kernels {numpy_kernels()}'
             f'{", " + args.label if args.label else ""}, '
             f'{datetime.date.today().isoformat()}')
  lines = [heading, '', *table(rows)]
  text = OUT.read_text() if OUT.exists() else (
      '# Gait-map study: do the elites replay?\n\n'
      '`python -m experiments.gait_map.replays MAP` (see its docstring).\n\n')
  OUT.write_text(text + '\n'.join(lines) + '\n')
  print('\n'.join(lines))
  return 0


if __name__ == '__main__':
  raise SystemExit(main())
