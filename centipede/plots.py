"""Pictures of a run: the gait diagram (the paper's Fig. 1) and the fitness
curve, as PNG files. Needs matplotlib (the ``viz`` extra,
``centipede.extras``)."""

from __future__ import annotations

import pathlib

import numpy as np

from centipede import extras
from centipede import gait


def pyplot():
  """matplotlib.pyplot on the file-only Agg backend (no screen needed);
  ImportError with the install hint without matplotlib."""
  matplotlib = extras.require('matplotlib', 'drawing the pictures')
  matplotlib.use('Agg')
  import matplotlib.pyplot as plt
  return plt


def save(figure, path: pathlib.Path) -> None:
  """Writes a matplotlib figure to a PNG at path, its lower right corner
  naming the machine and the date it was drawn on (the figures of a
  replay are that machine's), and closes it."""
  import datetime

  from centipede import provenance
  figure.text(0.995, 0.003, f'{provenance.cpu_model()}, '
              f'{datetime.date.today().isoformat()}', ha='right',
              va='bottom', fontsize=6, color='grey')
  figure.savefig(path, dpi=100)
  pyplot().close(figure)


def stance_intervals(contact: np.ndarray) -> list[tuple[int, int]]:
  """(first step, number of steps) of each stance bout of bool[T]."""
  return [(begin, end - begin)
          for begin, end, stance in gait.bouts(contact) if stance]


def gait_diagram(leg_contact: np.ndarray, dt: float, path: pathlib.Path,
                 title: str = '', stance: np.ndarray | None = None) -> None:
  """Writes the gait diagram of bool[T, N, 2] leg contact to a PNG: one row
  per leg, L1 ... LN then R1 ... RN from the top, time in s on the x axis,
  a bar where the leg's tip touches the floor; with stance bool[T, N, 2]
  (``analysis.stance``), the standing steps dark and the sliding contact
  pale."""
  plt = pyplot()
  n_steps, n_segments, _ = leg_contact.shape
  legs = [(i, side) for side in (0, 1) for i in range(n_segments)]
  names = [f'{"LR"[side]}{i + 1}' for i, side in legs]
  figure, axes = plt.subplots(
      figsize=(10, 1.0 + 0.22 * len(legs)), constrained_layout=True)
  layers = ([(leg_contact, 1.0)] if stance is None
            else [(leg_contact, 0.3), (stance, 1.0)])
  for row, (i, side) in enumerate(legs):
    color = 'tab:blue' if side == 0 else 'tab:orange'
    for steps, alpha in layers:
      bars = [(begin * dt, length * dt)
              for begin, length in stance_intervals(steps[:, i, side])]
      axes.broken_barh(bars, (row - 0.4, 0.8), color=color, alpha=alpha)
  step = max(1, len(legs) // 40)  # keep labels legible on 50 segments
  axes.set_yticks(range(0, len(legs), step), names[::step])
  axes.set_ylim(len(legs) - 0.5, -0.5)
  axes.set_xlim(0, n_steps * dt)
  axes.set_xlabel('time (s)')
  axes.set_ylabel('leg (bar: tip on the floor)' if stance is None else
                  'leg (dark: stance, pale: sliding contact)')
  axes.set_title(title or 'gait diagram')
  save(figure, path)


def fitness_curve(log_rows: list[dict[str, str]], path: pathlib.Path,
                  title: str = '') -> None:
  """Writes best and mean fitness per generation, from log.csv's rows, to a
  PNG (lower is better; generations with no finite mean are left out)."""
  plt = pyplot()
  generation = np.array([int(row['generation']) for row in log_rows])
  best = np.array([float(row['best']) for row in log_rows])
  mean = np.array([float(row['mean']) for row in log_rows])
  figure, axes = plt.subplots(figsize=(7, 4), constrained_layout=True)
  finite = np.isfinite(mean)
  axes.plot(generation[finite], mean[finite], label='mean', color='tab:gray')
  finite = np.isfinite(best)
  axes.plot(generation[finite], best[finite], label='best', color='tab:blue')
  axes.set_xlabel('generation')
  axes.set_ylabel('fitness: summed distance to the light (lower is better)')
  axes.set_title(title or 'fitness')
  axes.legend()
  save(figure, path)
