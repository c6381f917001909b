"""The segment controller: one tanh MLP shared by every segment
(docs/spec.md §2).

The genome is one flat float32 vector, laid out as
W1 (18 x H, row-major), b1 (H), W2 (H x 2, row-major), b2 (2); with the
paper's H = 20 hidden units that is 422 genes. Segment i sees, for the segment
in front (i-1), itself (i) and the one behind (i+1), for its left then right
leg: sin(angle), cos(angle), velocity_scale * angular velocity. A missing
neighbour contributes zeros. The two outputs, in [-1, 1], are the fractions of
the torque limit applied to its left and right hip.

Every function here is pure and works for a body of any N. It computes with
``jax.numpy`` (traceable, jittable), or with NumPy when every array given is
a NumPy array: the C-MuJoCo reference and the benchmark's native loop run
the same controller without JAX.
"""

from __future__ import annotations

from typing import NamedTuple

from types import ModuleType

import jax
import jax.numpy as jnp
import numpy as np

from centipede.config import ControllerSpec

N_NEIGHBOURS = 3  # the segment in front, itself, the one behind
N_SIDES = 2
N_LEG_FEATURES = 3  # sin, cos, scaled angular velocity
N_INPUTS = N_NEIGHBOURS * N_SIDES * N_LEG_FEATURES  # 18
N_OUTPUTS = N_SIDES  # 2


def array_namespace(*arrays) -> ModuleType:
  """numpy if every array is a NumPy array (or scalar), else jax.numpy."""
  if all(isinstance(a, (np.ndarray, np.generic)) for a in arrays):
    return np
  return jnp


class MLPParams(NamedTuple):
  """The network's weights: w1 (18, H), b1 (H,), w2 (H, 2), b2 (2,)."""

  w1: jax.Array
  b1: jax.Array
  w2: jax.Array
  b2: jax.Array


def genome_size(spec: ControllerSpec = ControllerSpec()) -> int:
  """Number of genes: 422 for the paper's 18-20-2 network."""
  h = spec.n_hidden
  return N_INPUTS * h + h + h * N_OUTPUTS + N_OUTPUTS


def unpack(genome: jax.Array,
           spec: ControllerSpec = ControllerSpec()) -> MLPParams:
  """Splits a genome f32[genome_size(spec)] into the network's weights."""
  h = spec.n_hidden
  sizes = (N_INPUTS * h, h, h * N_OUTPUTS, N_OUTPUTS)
  if genome.shape != (sum(sizes),):
    raise ValueError(
        f'genome must have shape ({sum(sizes)},) for {h} hidden units, '
        f'got {genome.shape}')
  xp = array_namespace(genome)
  w1, b1, w2, b2 = xp.split(genome, [sizes[0], sum(sizes[:2]),
                                     sum(sizes[:3])])
  return MLPParams(w1.reshape(N_INPUTS, h), b1, w2.reshape(h, N_OUTPUTS), b2)


def observations(angles: jax.Array, velocities: jax.Array,
                 spec: ControllerSpec = ControllerSpec()) -> jax.Array:
  """Builds every segment's network input.

  Args:
    angles: (N, 2) hip angles of the left and right leg of each segment, rad.
    velocities: (N, 2) their angular velocities, rad/s.
    spec: the controller setting (for velocity_scale).

  Returns:
    (N, 18) inputs: row i holds segments i-1, i, i+1 (zeros where missing),
    each as [sin L, cos L, w L, sin R, cos R, w R].
  """
  xp = array_namespace(angles, velocities)
  features = xp.stack(
      [xp.sin(angles), xp.cos(angles), spec.velocity_scale * velocities],
      axis=-1,
  ).reshape(angles.shape[0], N_SIDES * N_LEG_FEATURES)
  padded = xp.pad(features, ((1, 1), (0, 0)))
  n = angles.shape[0]
  return xp.concatenate([padded[:n], padded[1:n + 1], padded[2:]], axis=-1)


def mlp(params: MLPParams, inputs: jax.Array) -> jax.Array:
  """tanh(tanh(inputs @ w1 + b1) @ w2 + b2): (..., 18) -> (..., 2)."""
  xp = array_namespace(inputs, *params)
  hidden = xp.tanh(inputs @ params.w1 + params.b1)
  return xp.tanh(hidden @ params.w2 + params.b2)


def leg_commands(genome: jax.Array, angles: jax.Array, velocities: jax.Array,
                 spec: ControllerSpec = ControllerSpec()) -> jax.Array:
  """The whole body's commands, (N, 2) in [-1, 1], from one genome.

  Args:
    genome: f32[genome_size(spec)].
    angles: (N, 2) hip angles, rad.
    velocities: (N, 2) hip angular velocities, rad/s.
    spec: the controller setting.
  """
  return mlp(unpack(genome, spec), observations(angles, velocities, spec))
