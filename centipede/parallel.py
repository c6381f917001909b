"""Spreading a population's evaluation over devices.

Individuals are independent, so a fitness function is split over devices by
sharding its batch axis: ``shard_population`` wraps any ``f32[P, G] ->
f32[P]`` function so that, inside ``jit``, XLA runs each device's share of
the population on that device. On a CPU, XLA can present each core as a
device (``request_cpu_devices``), which is how a multi-core machine gets all
its cores used; on a GPU machine the same code uses the GPUs. Within a
device, ``batch_size`` says how many trials to vmap at once.
"""

from __future__ import annotations

import os
from collections.abc import Callable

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


def put_replicated(tree, mesh: Mesh):
  """A pytree of host (or local) arrays, PRNG keys included, placed whole on
  every device of the mesh, which may span several processes (each process
  must pass the same values; ``jax.device_put`` refuses devices that other
  processes own)."""
  sharding = replicated(mesh)

  def put(leaf):
    if jax.dtypes.issubdtype(leaf.dtype, jax.dtypes.prng_key):
      impl = jax.random.key_impl(leaf)
      return jax.random.wrap_key_data(put(jax.random.key_data(leaf)),
                                      impl=impl)
    value = np.asarray(leaf)
    return jax.make_array_from_callback(value.shape, sharding,
                                        lambda index: value[index])

  return jax.tree.map(put, tree)


def shard_population(fitness_fn: Callable[[jax.Array], jax.Array],
                     mesh: Mesh) -> Callable[[jax.Array], jax.Array]:
  """Wraps ``fitness_fn(f32[P, G]) -> f32[P]`` to split P over the mesh.

  A population that does not divide evenly is padded with copies of its last
  individual, whose scores are dropped. Meant to be called inside ``jit``.
  """
  # Each device runs fitness_fn on its own share (shard_map), so that the
  # fitness may split its batch into chunks (engine_mjx.run_population) without
  # the chunking crossing devices.
  local = jax.shard_map(fitness_fn, mesh=mesh, in_specs=PartitionSpec(AXIS),
                        out_specs=PartitionSpec(AXIS), check_vma=False)

  def sharded(genomes: jax.Array) -> jax.Array:
    size = genomes.shape[0]
    padding = -size % mesh.size
    padded = jnp.concatenate([genomes, jnp.repeat(genomes[-1:], padding, 0)])
    return local(padded)[:size]

  return sharded


# On a CPU each device runs its share of the population in chunks, one after
# another, for two reasons: XLA's CPU runtime deadlocks (every thread
# waiting, no error) when one vmapped trial batch's constraint Jacobians
# pass about half a MiB, and a batch of about 10 trials is the fastest per
# trial there (docs/performance.md has the measurements). Other backends
# vmap the whole batch.
CPU_BATCH_LIMIT_BYTES = 384 * 1024
CPU_BATCH_TRIALS = 10


def batch_size(jacobian_bytes: int, n_trials: int) -> int | None:
  """How many of n_trials to vmap together, for trials whose constraint
  Jacobian (MJX's efc_J) takes jacobian_bytes each: on a CPU at most
  CPU_BATCH_TRIALS and under CPU_BATCH_LIMIT_BYTES of Jacobian, in chunks of
  nearly equal size (10 trials under a limit of 8 run as 2 x 5, not 8 + 2);
  None (all at once) on other backends."""
  if jax.default_backend() != 'cpu':
    return None
  by_bytes = CPU_BATCH_LIMIT_BYTES // jacobian_bytes
  limit = max(1, min(CPU_BATCH_TRIALS, by_bytes))
  chunks = max(1, -(-n_trials // limit))
  return -(-n_trials // chunks)
