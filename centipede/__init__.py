"""centipede: evolve the walking of many-legged creatures with MuJoCo MJX.

The public building blocks:

    body = centipede.BodySpec(n_segments=8)       # the creature and physics
    fitness = centipede.make_fitness(body)        # f32[P, 422] -> f32[P]
    trial = centipede.make_trial(body)            # ... -> (f32[P], Trajectory)
    step = centipede.ga.make_step(fitness, centipede.GASpec())  # a generation

the library behind the commands (``centipede.evolution.run``: a training
run with callbacks; ``centipede.analysis``: what a trial shows), and the
commands ``python -m centipede.train`` (the paper's evolution),
``python -m centipede.evaluate`` (gait metrics, pictures, video, transfer to
other bodies) and ``python -m centipede.view`` (the interactive viewer).
"""

import os

from centipede.screen import has_screen

# Without a screen MuJoCo's default (GLFW) cannot render; offscreen EGL can.
# MuJoCo reads this when it is imported, so it goes first.
if not has_screen():
  os.environ.setdefault('MUJOCO_GL', 'egl')


from centipede import ga
from centipede.body import centipede_mjcf
from centipede.body import compile_body
from centipede.config import BodySpec
from centipede.config import ControllerSpec
from centipede.config import GASpec
from centipede.config import RunConfig
from centipede.config import TaskSpec
from centipede.controller import genome_size
from centipede.fitness import make_fitness
from centipede.fitness import make_trial
from centipede.provenance import version as _version
from centipede.trial import Trajectory

__version__ = _version()

__all__ = [
    'BodySpec',
    'ControllerSpec',
    'GASpec',
    'RunConfig',
    'TaskSpec',
    'Trajectory',
    'centipede_mjcf',
    'compile_body',
    'ga',
    'genome_size',
    'make_fitness',
    'make_trial',
]
