"""The per-generation figures for TensorBoard, beside log.csv (the
``tensorboard`` extra: tensorboardX).

    python -m centipede.train --tensorboard --out runs/a
    python -m centipede.train --tensorboard --out runs/b --seed 1
    tensorboard --logdir runs          # both runs, side by side

Each run writes event files under ``<run_dir>/tensorboard/``: the best,
mean and worst fitness, the best so far, the unstable count and the
seconds per generation, at the step of the generation's number (log.csv's,
from 0); a gait map (``centipede.map_gaits --tensorboard``) its log.csv
row's figures at the step of its iteration. The ``tensorboard`` extra
installs the viewer (the ``tensorboard`` command) with the writer.
Each generation's event is written and flushed to the file before its
checkpoint (``evolution.run``'s ``record``), so a run killed at any
moment loses none: a generation written but not yet checkpointed is run
again on resume and appears twice at its step, with the same fitness. A
resume appends another event file there; TensorBoard reads them as one
run.
"""

from __future__ import annotations

import os
import pathlib
import time

from centipede import extras

FOLDER = 'tensorboard'


def require():
  """tensorboardX; ImportError in one line, with the install hint, if it is
  missing (cheap: call it before anything is written)."""
  return extras.require('tensorboardX', '--tensorboard', extra='tensorboard')


class TensorBoardLog:
  """A generation callback (``evolution.run``'s ``record``) writing each
  generation's figures to a new event file in run_dir/tensorboard, at
  once: tensorboardX's own writer queues events for a thread, which a kill
  would lose."""

  def __init__(self, run_dir: pathlib.Path):
    require()
    from tensorboardX.event_file_writer import EventsWriter
    folder = run_dir / FOLDER
    folder.mkdir(exist_ok=True)
    # The process id keeps two files of one second apart.
    self.events = EventsWriter(str(folder / 'events'), f'.{os.getpid()}')

  def __call__(self, state, metrics, seconds: float) -> None:
    self.write(int(metrics.generation), {
        'fitness/best': metrics.best,
        'fitness/best_so_far': metrics.best_so_far,
        'fitness/mean': metrics.mean, 'fitness/worst': metrics.worst,
        'unstable': metrics.n_unstable, 'seconds_per_generation': seconds})

  def iteration(self, search, row, seconds: float) -> None:
    """A gait map's ``record`` callback (``gait_map.run``): its log row's
    figures at the step of its iteration."""
    self.write(int(row['iteration']), {
        **{f'map/{name}': row[name] for name in (
            'qd_score', 'coverage', 'cells', 'passing_cells',
            'best_cost_of_transport', 'passing_share')},
        'seconds_per_iteration': seconds})

  def write(self, step: int, values: dict[str, float | None]) -> None:
    """One event of these scalars (tag -> value; a None is left out) at
    step, written and flushed at once."""
    from tensorboardX.proto import event_pb2, summary_pb2
    scalars = [summary_pb2.Summary.Value(tag=tag, simple_value=float(value))
               for tag, value in values.items() if value is not None]
    self.events.write_event(event_pb2.Event(
        wall_time=time.time(), step=step,
        summary=summary_pb2.Summary(value=scalars)))
    self.events.flush()

  def close(self) -> None:
    self.events.close()
