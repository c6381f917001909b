"""One genome's trial in any engine, for replays and their measurements.

    fitness, trajectory = replay.replay_trial(genome, config)

``config.body.engine`` chooses the physics: an MJX engine ('mjx', 'warp':
``fitness.replay``), C MuJoCo's population engine ('c': ``native.Trials``,
a population of one) or C MuJoCo one trial at a time ('reference':
``reference.CReference``).
"""

from __future__ import annotations

import numpy as np

from centipede import fitness as fitness_lib
from centipede import native
from centipede import reference
from centipede.config import RunConfig
from centipede.trial import Trajectory


def replay_trial(genome: np.ndarray, config: RunConfig
                 ) -> tuple[float, Trajectory]:
  """(fitness, Trajectory of NumPy arrays with leading axis T) of the
  genome f32[G]'s trial in config.body.engine."""
  body, task, ctrl_spec = config.body, config.task, config.controller
  if body.engine == 'reference':
    run = reference.CReference(body, task, ctrl_spec).run(genome)
    return run.fitness, run.trajectory
  if body.engine == 'c':
    trials = native.Trials(body, task, ctrl_spec, threads=1)
    record = trials.run(np.asarray(genome, np.float32)[None])
    trajectory = Trajectory(*(field[0] for field in record))
    return (float(fitness_lib.score(trajectory, task, body.control_dt)),
            trajectory)
  return fitness_lib.replay(genome, body, task, ctrl_spec)
