"""Sharding the population over devices changes nothing but the speed.

XLA's CPU device count is fixed when JAX starts, so the check runs in a
subprocess with two forced CPU devices.
"""

import os
import subprocess
import sys

import numpy as np
import pytest

from centipede import parallel
from conftest import jacobian_bytes

SCRIPT = r'''
import sys
import jax
import numpy as np
import centipede
from centipede import parallel
from centipede.config import BodySpec, TaskSpec

assert len(jax.devices()) == 2, jax.devices()
fitness = centipede.make_fitness(BodySpec(n_segments=2), TaskSpec(n_steps=40))
genomes = jax.random.uniform(jax.random.key(0), (5, centipede.genome_size()),
                             minval=-1, maxval=1)
genomes = genomes.at[3].set(np.nan)  # an unstable individual among them
values, spread = [], []
for n_devices in (1, 2):
  sharded = jax.jit(parallel.shard_population(
      fitness, parallel.population_mesh(n_devices)))
  result = sharded(genomes)
  spread.append(len(result.sharding.device_set))  # devices holding the result
  values.append(np.asarray(result))
np.savez(sys.argv[1], values=np.stack(values), spread=spread)
'''


@pytest.mark.slow
def test_two_devices_give_the_same_fitness_as_one(tmp_path):
  env = {**os.environ,
         'XLA_FLAGS': '--xla_force_host_platform_device_count=2'}
  out = tmp_path / 'fitness.npz'
  done = subprocess.run([sys.executable, '-c', SCRIPT, str(out)],
                        capture_output=True, text=True, timeout=300, env=env)
  assert done.returncode == 0, done.stderr
  saved = np.load(out)
  assert saved['spread'].tolist() == [1, 2]  # the second run did use both
  one, two = saved['values']
  assert one.shape == (5,) and one[3] == np.inf
  assert np.isfinite(np.delete(one, 3)).all()
  np.testing.assert_array_equal(one, two)  # bit for bit


def test_cpu_batches_stay_small_and_even():
  from centipede.config import BodySpec
  paper = jacobian_bytes(BodySpec())
  assert paper == 4 * 128 * 22  # 32 contacts x 4 pyramid rows x 22 dofs
  assert parallel.batch_size(paper, 10) == 10  # the paper's 10 per device
  assert parallel.batch_size(paper, 11) == 6  # 2 x 6 rather than 10 + 1
  assert parallel.batch_size(paper, 32) == 8
  assert parallel.batch_size(paper, 1) == 1
  # Under the deadlock limit: 1 trial at 50 segments, 17 with full shapes.
  assert parallel.batch_size(jacobian_bytes(BodySpec(n_segments=50)), 10) == 1
  full = jacobian_bytes(BodySpec(collision_proxies=False))
  assert parallel.CPU_BATCH_LIMIT_BYTES // full == 17


def test_terrain_contacts_count_in_the_batch_size():
  """A heightfield gives each foot several potential contacts; the batch
  is sized by the model's real Jacobian, not by the flat floor's."""
  from centipede.config import BodySpec, TaskSpec
  body = BodySpec(n_segments=16)
  flat = jacobian_bytes(body)
  rough = jacobian_bytes(body, TaskSpec(terrain_amplitude=0.02))
  assert rough > flat
  assert parallel.batch_size(rough, 10) < parallel.batch_size(flat, 10)
