"""The paper's fitness as a pure, jittable function of a population.

    fitness = centipede.make_fitness(BodySpec(), TaskSpec())
    scores = jax.jit(fitness)(genomes)        # f32[P, 422] -> f32[P]

The fitness of an individual is the sum over the trial's control steps of the
distance from its head segment's centre of mass to the light (docs/spec.md
§3), plus the optional walking terms of ``TaskSpec`` (torso contact, hip
work, vertical head travel, feet down per pair; all off by default);
lower is better. A trial whose physics diverges scores +inf, never NaN.
``fitness`` closes over constant model arrays only, so it may be called inside
another ``jit``, ``vmap`` or ``lax.scan``.

With BodySpec.engine 'c' the trials run in C MuJoCo on the CPU's threads
(centipede.engine_c) behind ``jax.pure_callback``: the same contract (inside
``jit``; under ``vmap`` the batch of populations runs as one population of
their rows), no derivatives, and the CPU backend only.
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp

from centipede import controller
from centipede import engines
from centipede import trial as trial_lib
from centipede.config import BodySpec, ControllerSpec, TaskSpec, check_legs

# fitness(genomes f32[P, G]) -> f32[P], lower is better: what make_fitness
# builds and what the GA (and any other optimiser) calls.
FitnessFn = Callable[[jax.Array], jax.Array]
TrialFn = Callable[[jax.Array], tuple[jax.Array, trial_lib.Trajectory]]


def score(trajectory: trial_lib.Trajectory, task: TaskSpec = TaskSpec(),
          control_dt: float | None = None) -> jax.Array:
  """Fitness from a trajectory (time on axis -1 of light_distance, the axis
  after any batch axes elsewhere): the summed light distance, plus
  task.torso_contact_cost per step with a torso on the floor, plus
  task.energy_cost per joule of hip work, plus task.bobbing_cost per metre
  of the head's vertical travel, plus task.support_cost per step times the
  share of segments with neither foot down and task.double_support_cost per
  step times the share with both feet down, plus task.speed_cost per step
  times the head's miss of task.target_speed (``speed_misses``; it needs
  control_dt, the seconds per step); +inf if the trial diverged. A term
  whose weight is 0 (or target None) is not computed at all, so the
  paper's fitness is exactly the summed distance. JAX or NumPy arrays."""
  xp = controller.array_namespace(trajectory.light_distance)
  total = trajectory.light_distance.sum(axis=-1)
  if task.torso_contact_cost:
    torso_steps = trajectory.torso_contact.any(axis=-1).sum(axis=-1)
    total = total + task.torso_contact_cost * torso_steps
  if task.energy_cost:
    total = total + task.energy_cost * trajectory.hip_work.sum(axis=-1)
  if task.bobbing_cost:
    height = trajectory.head_position[..., 2]
    travel = xp.abs(xp.diff(height, axis=-1)).sum(axis=-1)
    total = total + task.bobbing_cost * travel
  if task.support_cost:
    unsupported = (~trajectory.leg_contact.any(axis=-1)).mean(axis=-1)
    total = total + task.support_cost * unsupported.sum(axis=-1)
  if task.double_support_cost:
    doubled = trajectory.leg_contact.all(axis=-1).mean(axis=-1)
    total = total + task.double_support_cost * doubled.sum(axis=-1)
  if task.target_speed is not None:
    misses = speed_misses(trajectory.light_distance, task, control_dt)
    total = total + task.speed_cost * misses.sum(axis=-1)
  return xp.where(trajectory.unstable[..., -1], xp.inf, total)


def window_speeds(light_distance, task: TaskSpec, control_dt: float | None):
  """(..., T) the head's speed toward the light at each step, m/s, over the
  last task.speed_window seconds: (d[t - w] - d[t]) / (w * control_dt) for
  light distances d (..., T) and a window of w steps, with d[0] standing
  for the distances before the trial (a full window's divisor from the
  start). ValueError without control_dt."""
  if control_dt is None or not control_dt > 0:
    raise ValueError('the speed term (TaskSpec.target_speed) needs '
                     f'control_dt, the seconds per step, got {control_dt!r}')
  xp = controller.array_namespace(light_distance)
  steps = light_distance.shape[-1]
  window = min(steps, max(1, round(task.speed_window / control_dt)))
  first = xp.repeat(light_distance[..., :1], window, axis=-1)
  earlier = xp.concatenate([first, light_distance[..., :steps - window]],
                           axis=-1)
  return (earlier - light_distance) / (window * control_dt)


def speed_misses(light_distance, task: TaskSpec, control_dt: float | None):
  """(..., T) |window_speeds - task.target_speed|, m/s."""
  xp = controller.array_namespace(light_distance)
  return xp.abs(window_speeds(light_distance, task, control_dt)
                - task.target_speed)


def checked_genomes(genomes: jax.Array, n_genes: int) -> jax.Array:
  """genomes as f32[P, n_genes], or ValueError naming what is wrong."""
  genomes = jnp.asarray(genomes)
  if genomes.ndim != 2 or genomes.shape[1] != n_genes:
    raise ValueError(f'genomes must have shape (population, {n_genes}), '
                     f'got {genomes.shape}')
  if not jnp.issubdtype(genomes.dtype, jnp.floating):
    raise ValueError(f'genomes must be floating point, got {genomes.dtype}')
  return genomes.astype(jnp.float32)


def make_trial(body: BodySpec = BodySpec(), task: TaskSpec = TaskSpec(),
               ctrl_spec: ControllerSpec = ControllerSpec(),
               threads: int | None = None) -> TrialFn:
  """Builds ``trial(genomes f32[P, G]) -> (fitness f32[P], Trajectory)``.

  The Trajectory's fields have leading axes (P, task.n_steps); see
  ``trial.Trajectory``. The physics is ``body.engine``'s
  (``centipede.engines``): 'mjx', 'warp' or 'c' (threads: the engine
  'c''s threads, None for one per core); the engine 'reference' runs
  outside JAX (``engine_reference.CReference``). Building compiles the
  MuJoCo model (milliseconds); JAX compiles on the first call.
  ValueError for a controller the body's legs cannot run
  (``config.check_legs``).
  """
  check_legs(body, ctrl_spec)
  return engines.get(body.engine).make_trial(body, task, ctrl_spec, threads)


def make_fitness(body: BodySpec = BodySpec(), task: TaskSpec = TaskSpec(),
                 ctrl_spec: ControllerSpec = ControllerSpec(),
                 threads: int | None = None) -> FitnessFn:
  """Builds ``fitness(genomes f32[P, G]) -> f32[P]`` (lower is better).

  Args:
    body: the creature and physics setting (its engine: 'mjx', 'warp' or
      'c').
    task: trial length and light position.
    ctrl_spec: the shared segment controller (G = genome_size(ctrl_spec)).
    threads: the engine 'c''s threads (None: one per core); the others
      ignore it.

  Returns:
    A pure function; unstable trials score +inf. Jit it with
    ``compiler_options=trial.compiler_options(body)``: for a passive
    trunk XLA's defaults make a program exponentially slow in N.
  """
  trial = make_trial(body, task, ctrl_spec, threads)
  return lambda genomes: trial(genomes)[0]
