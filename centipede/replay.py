"""One genome's trial in any engine, for replays and their measurements.

    fitness, trajectory = replay.replay_trial(genome, config)

``config.body.engine`` chooses the physics (``centipede.engines``): an MJX
engine ('mjx', 'warp': compiled once per setting), C MuJoCo's population
engine ('c', a population of one) or C MuJoCo one trial at a time
('reference').
"""

from __future__ import annotations

import numpy as np

from centipede import engines
from centipede.config import RunConfig
from centipede.trial import Trajectory


def replay_trial(genome: np.ndarray, config: RunConfig
                 ) -> tuple[float, Trajectory]:
  """(fitness, Trajectory of NumPy arrays with leading axis T) of the
  genome f32[G]'s trial in config.body.engine."""
  return engines.get(config.body.engine).replay(genome, config)
