"""Running the real command, building run directories without it, and
comparing run directories.

Two rules, one for each kind of comparison (docs/performance.md,
*Determinism*): on one machine a run is the same run bit for bit
(``without_wall_time`` rows equal, ``assert_same_checkpoint``); against a
run committed from another machine only ``assert_follows_reference`` holds,
since XLA compiles for the CPU it runs on and float32 rounding, and with it
a GA's whole course, differs between CPUs.
"""

import itertools
import math
import pathlib
import sys
import time

import jax.numpy as jnp
import numpy as np

from centipede import evolution
from centipede import rundir
from centipede.config import BodySpec, GASpec, RunConfig, TaskSpec

# The tiny run the commands' tests train: its flags and the config they
# make, to GENERATIONS.
TINY = ['--segments', '2', '--population', '6', '--steps', '30']
GENERATIONS = 24
TINY_CONFIG = RunConfig(body=BodySpec(n_segments=2), task=TaskSpec(n_steps=30),
                        ga=GASpec(population_size=6,
                                  n_generations=GENERATIONS))


def without_wall_time(rows):
  """log.csv rows without the wall-clock column, which no two runs share."""
  return [{k: v for k, v in row.items() if k != 'wall_s'} for row in rows]


def assert_same_checkpoint(first: pathlib.Path, second: pathlib.Path):
  """Both run directories' checkpoints hold the same arrays, bit for bit."""
  with np.load(first / rundir.CHECKPOINT) as a, \
       np.load(second / rundir.CHECKPOINT) as b:
    assert sorted(a.files) == sorted(b.files)
    for name in a.files:
      np.testing.assert_array_equal(a[name], b[name], err_msg=name)


# How far generation 0's best and mean fitness may lie from a committed
# log's made on another CPU: the same initial population, its trials rounded
# differently. Measured for the paper's baseline (docs/performance.md,
# *Determinism*): at most 0.7 % over four x86 instruction sets, so 2 % leaves
# room for CPUs not tried. Later generations breed from different parents
# and are not compared.
REFERENCE_TOLERANCE = 0.02


def assert_follows_reference(rows, reference_rows):
  """``rows`` (log.csv rows) are a run of the committed ``reference_rows``'
  config, made on any machine: as many generations as asked (the first
  len(rows) of the reference), every figure finite, the best never worse
  than the generation before, and generation 0's best and mean within
  REFERENCE_TOLERANCE of the reference's."""
  assert [row['generation'] for row in rows] == [
      row['generation'] for row in reference_rows[:len(rows)]]
  for row in rows:
    for field in ('best', 'mean', 'worst'):
      assert math.isfinite(float(row[field])), (row['generation'], field)
  bests = [float(row['best']) for row in rows]
  assert all(later <= earlier for earlier, later in itertools.pairwise(bests))
  for field in ('best', 'mean'):
    got, reference = float(rows[0][field]), float(reference_rows[0][field])
    assert abs(got - reference) <= REFERENCE_TOLERANCE * abs(reference), (
        field, got, reference)


def assert_resumed_bit_identical(straight: pathlib.Path, killed: pathlib.Path,
                                 killed_at: int, resumed) -> None:
  assert resumed.returncode == 0, resumed.stderr
  assert 3 <= killed_at < GENERATIONS  # it died mid-run
  assert f'resuming at generation {killed_at}' in resumed.stderr
  assert_same_checkpoint(straight, killed)
  with np.load(straight / rundir.CHECKPOINT) as saved:
    assert int(saved['generation']) == GENERATIONS
  np.testing.assert_array_equal(np.load(straight / rundir.BEST_GENOME),
                                np.load(killed / rundir.BEST_GENOME))
  straight_log = rundir.read_log(straight)
  assert [row['generation'] for row in straight_log] == [
      str(g) for g in range(GENERATIONS)]
  assert without_wall_time(straight_log) == without_wall_time(
      rundir.read_log(killed))
  assert rundir.read_config(straight) == rundir.read_config(killed)
  assert not list(killed.glob('.*.tmp'))  # a kill mid-write leaves none


def command(*args):
  return [sys.executable, '-m', 'centipede.train', *args]


def holds_strategy(run_dir: pathlib.Path) -> bool:
  """Whether the run's checkpoint holds an evosax algorithm's arrays."""
  with np.load(run_dir / rundir.CHECKPOINT) as saved:
    return any(name.startswith(rundir.STRATEGY) for name in saved.files)


def signal_at_generation(targets, generation, timeout=900):
  """Sends each (process, run_dir, signal) its signal as soon as run_dir's
  checkpoint has ``generation`` generations, polling all of them together
  (a generation of the tiny run takes a few hundredths of a second). The
  timeouts here and in ``runs`` only stop a hung run: on a loaded machine
  the three concurrent compiles alone can take minutes."""
  pending = list(targets)
  deadline = time.monotonic() + timeout
  while pending and time.monotonic() < deadline:
    for target in list(pending):
      process, run_dir, signum = target
      assert process.poll() is None, process.communicate()
      done = rundir.checkpoint_generation(run_dir)
      if done is not None and done >= generation:
        process.send_signal(signum)
        pending.remove(target)
    time.sleep(0.002)
  if pending:
    raise TimeoutError(f'{[t[1] for t in pending]} never reached generation '
                       f'{generation}')


def build_run(run_dir: pathlib.Path, config: RunConfig, generations: int,
              n_devices: int | None = None) -> pathlib.Path:
  """A run directory as ``train`` leaves it after ``generations``
  generations, built without training: config.json, a log of made-up rows,
  the seed's initial state as the checkpoint (its generation count set),
  its first individual as the best genome and, if the run has finished,
  summary.json. For the tests that only read a run directory or refuse
  one; the directory is not locked, so a command may resume it."""
  state = evolution.initial_state(config, rundir.Start(run_dir, None, []))
  state = state.replace(generation=jnp.asarray(generations,
                                               state.generation.dtype))
  run_dir.mkdir(parents=True, exist_ok=True)
  rundir.write_config(run_dir, config)
  rundir.write_log(run_dir, [
      {'generation': str(g), 'best': str(100.0 - g), 'mean': str(110.0 - g),
       'worst': '120', 'unstable': '0', 'wall_s': f'{0.1 * g:.3f}'}
      for g in range(generations)])
  rundir.save_best_genome(run_dir, state.population[0])
  rundir.save_checkpoint(run_dir, state, config, n_devices)
  if generations == config.ga.n_generations:
    rundir.write_json(run_dir, rundir.SUMMARY, {
        'best_fitness': 100.0 - generations + 1, 'generations': generations})
  return run_dir


def tensorboard_scalars(run_dir: pathlib.Path) -> list[tuple[str, int, float]]:
  """(tag, step, value) of every scalar in run_dir's TensorBoard event
  files, oldest file first: TFRecords (length, its CRC, an Event, its CRC)
  read with tensorboardX's protobuf classes."""
  from tensorboardX.proto import event_pb2
  scalars = []
  from centipede import tensorboard
  for path in sorted((run_dir / tensorboard.FOLDER).iterdir()):
    data = path.read_bytes()
    offset = 0
    while offset < len(data):
      length = int.from_bytes(data[offset:offset + 8], 'little')
      event = event_pb2.Event.FromString(
          data[offset + 12:offset + 12 + length])
      offset += 12 + length + 4
      scalars += [(value.tag, event.step, value.simple_value)
                  for value in event.summary.value]
  return scalars
