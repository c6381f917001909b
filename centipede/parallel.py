"""Spreading a population's evaluation over devices.

Individuals are independent, so a fitness function is split over devices by
sharding its batch axis: ``shard_population`` wraps any ``f32[P, G] ->
f32[P]`` function so that, inside ``jit``, XLA runs each device's share of
the population on that device. On a CPU, XLA can present each core as a
device (``request_cpu_devices``), which is how a multi-core machine gets all
its cores used; on a GPU machine the same code uses the GPUs.
"""

from __future__ import annotations

import os
from typing import Callable

import jax
import jax.numpy as jnp
from jax.sharding import Mesh, NamedSharding, PartitionSpec
import numpy as np

AXIS = 'population'
_CPU_DEVICES_FLAG = '--xla_force_host_platform_device_count'


def request_cpu_devices(n_devices: int) -> None:
  """Asks XLA to present the CPU as ``n_devices`` devices.

  Takes effect only if it runs before JAX first touches a device (any array
  operation does); a count the user already set in XLA_FLAGS wins.
  """
  if not isinstance(n_devices, int) or n_devices < 1:
    raise ValueError(f'n_devices must be an integer >= 1, got {n_devices!r}')
  flags = os.environ.get('XLA_FLAGS', '')
  if _CPU_DEVICES_FLAG not in flags:
    os.environ['XLA_FLAGS'] = f'{flags} {_CPU_DEVICES_FLAG}={n_devices}'.strip()


def population_mesh(n_devices: int | None = None) -> Mesh:
  """A 1-D mesh over the first n_devices of JAX's default backend (all of
  them if None), with the axis named 'population'."""
  devices = jax.devices()
  if n_devices is None:
    n_devices = len(devices)
  if not isinstance(n_devices, int) or not 1 <= n_devices <= len(devices):
    raise ValueError(
        f'devices must be an integer in [1, {len(devices)}] (the '
        f'{jax.default_backend()} devices JAX has), got {n_devices!r}')
  return Mesh(np.array(devices[:n_devices]), (AXIS,))


def replicated(mesh: Mesh) -> NamedSharding:
  """Every device holds the whole array (the GA's state)."""
  return NamedSharding(mesh, PartitionSpec())


def shard_population(fitness_fn: Callable[[jax.Array], jax.Array],
                     mesh: Mesh) -> Callable[[jax.Array], jax.Array]:
  """Wraps ``fitness_fn(f32[P, G]) -> f32[P]`` to split P over the mesh.

  A population that does not divide evenly is padded with copies of its last
  individual, whose scores are dropped. Meant to be called inside ``jit``.
  """
  # Each device runs fitness_fn on its own share (shard_map), so that the
  # fitness may split its batch into chunks (rollout.run_population) without
  # the chunking crossing devices.
  local = jax.shard_map(fitness_fn, mesh=mesh, in_specs=PartitionSpec(AXIS),
                        out_specs=PartitionSpec(AXIS), check_vma=False)

  def sharded(genomes: jax.Array) -> jax.Array:
    size = genomes.shape[0]
    padding = -size % mesh.size
    padded = jnp.concatenate([genomes, jnp.repeat(genomes[-1:], padding, 0)])
    return local(padded)[:size]

  return sharded

