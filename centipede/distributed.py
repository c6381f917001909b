"""One training run over several processes, on JAX's multi-process runtime.

Every process runs the same command. ``join`` starts ``jax.distributed``
(JAX's coordination service; on a CPU, Gloo for the collectives), after
which ``jax.devices()`` lists every process's devices and the population is
split over all of them by the same sharding code as on one process
(``centipede.parallel``). Process 0 is the writer: it alone opens and writes
the run directory, and hands the run's config and starting point to the
others with ``share_start``, so that the others need no access to it.

A process that dies breaks the next collective of every other process, which
then raises; ``centipede.train`` turns that into a one-line message and exit
status 1. A process that hangs without dying is noticed by the coordination
service within HEARTBEAT_TIMEOUT_S.
"""

from __future__ import annotations

import dataclasses
import io
import json
import pathlib

import jax
from jax.experimental import multihost_utils
import numpy as np

from centipede import rundir
from centipede.config import RunConfig

# Seconds without a heartbeat after which the coordination service declares
# a process lost (JAX's default is 100).
HEARTBEAT_TIMEOUT_S = 30
# Seconds every process waits for all of them to connect at the start.
JOIN_TIMEOUT_S = 300


@dataclasses.dataclass(frozen=True)
class Cluster:
  """How this process joins a multi-process run.

  Attributes:
    coordinator: 'host:port' of process 0's coordination service, or None
      to let JAX read it from the cluster launcher (SLURM, Open MPI,
      Kubernetes...).
    n_processes: how many processes take part (None: from the launcher).
    process_id: this process's index, 0 ... n_processes - 1 (None: from the
      launcher).
  """

  coordinator: str | None = None
  n_processes: int | None = None
  process_id: int | None = None

  def __post_init__(self):
    given = [value is not None for value in
             (self.coordinator, self.n_processes, self.process_id)]
    if any(given) and not all(given):
      raise ValueError('a coordinator address, a process count and a process '
                       'id go together: give all three or none (none: the '
                       'cluster launcher tells JAX)')
    if self.coordinator is not None:
      host, _, port = self.coordinator.rpartition(':')
      if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f'the coordinator must be host:port, got '
                         f'{self.coordinator!r}')
    if self.n_processes is not None and (
        not isinstance(self.n_processes, int) or self.n_processes < 1):
      raise ValueError(f'the process count must be an integer >= 1, got '
                       f'{self.n_processes!r}')
    if self.process_id is not None and (
        not isinstance(self.process_id, int)
        or not 0 <= self.process_id < self.n_processes):
      raise ValueError(f'the process id must be an integer in [0, '
                       f'{self.n_processes - 1}], got {self.process_id!r}')


class NoLauncher(RuntimeError):
  """A run that was to read its processes from a cluster launcher found
  none."""


def join(cluster: Cluster) -> None:
  """Starts JAX's multi-process runtime for this process. Call it before JAX
  touches a device; on a CPU the collectives go over Gloo (TCP). NoLauncher
  if the cluster's addresses were to come from a launcher and JAX found
  none."""
  jax.config.update('jax_cpu_collectives_implementation', 'gloo')
  try:
    jax.distributed.initialize(
        coordinator_address=cluster.coordinator,
        num_processes=cluster.n_processes, process_id=cluster.process_id,
        initialization_timeout=JOIN_TIMEOUT_S,
        heartbeat_timeout_seconds=HEARTBEAT_TIMEOUT_S)
  except ValueError as error:
    # JAX's words when no launcher filled in what was left unset:
    # 'coordinator_address should be defined.' and the like.
    if cluster.coordinator is None and 'defined' in str(error):
      raise NoLauncher('no cluster launcher found here (JAX reads SLURM, '
                       'Open MPI, Kubernetes and Cloud TPU): start the '
                       'command under one, or give --coordinator, '
                       '--processes and --process-id') from None
    raise


def is_writer() -> bool:
  """Whether this process writes the run's files (process 0)."""
  return jax.process_index() == 0


def describe() -> str:
  """'process 1 of 2', for messages."""
  return f'process {jax.process_index()} of {jax.process_count()}'


def share_from_writer(payload: bytes | None) -> bytes:
  """The writer's ``payload``, on every process; the others pass None. A
  collective: every process must call it, in the same order."""
  if jax.process_count() == 1:
    return payload
  mine = payload if is_writer() else b''
  size = multihost_utils.broadcast_one_to_all(np.int64(len(mine)))
  buffer = np.zeros(int(size), np.uint8)
  if is_writer():
    buffer[:] = np.frombuffer(mine, np.uint8)
  return multihost_utils.broadcast_one_to_all(buffer).tobytes()


def any_process(flag: bool) -> bool:
  """Whether ``flag`` is true on any process (a collective, like
  share_from_writer): so that a stop asked on one process stops all of them
  after the same generation."""
  if jax.process_count() == 1:
    return flag
  return bool(np.any(multihost_utils.process_allgather(np.bool_(flag))))


class WriterRefused(Exception):
  """The writer could not open the run; its message says why."""


def share_start(config: RunConfig | None, start: rundir.Start | None,
                refusal: str | None = None,
                ) -> tuple[RunConfig, rundir.Start]:
  """The writer's run config and start, on every process (a collective).

  The writer passes the config and start it opened (or, if it could not,
  its one-line ``refusal``); the others pass None and get them with
  ``writes`` false and no log rows.

  Raises:
    WriterRefused: on every process, with the writer's refusal.
  """
  payload = None
  if is_writer():
    arrays = {'refusal': np.array(refusal or '')}
    if refusal is None:
      arrays['config'] = np.array(json.dumps(config.to_dict()))
      arrays['run_dir'] = np.array(str(start.run_dir))
      for name, value in (start.checkpoint or {}).items():
        arrays[_CHECKPOINT_PREFIX + name] = value
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    payload = buffer.getvalue()
  with np.load(io.BytesIO(share_from_writer(payload))) as shared:
    arrays = {name: shared[name] for name in shared.files}
  if str(arrays['refusal']):
    raise WriterRefused(str(arrays['refusal']))
  if is_writer():
    return config, start
  checkpoint = {name[len(_CHECKPOINT_PREFIX):]: value
                for name, value in arrays.items()
                if name.startswith(_CHECKPOINT_PREFIX)}
  return (RunConfig.from_dict(json.loads(str(arrays['config']))),
          rundir.Start(pathlib.Path(str(arrays['run_dir'])),
                       checkpoint or None, [], writes=False))


_CHECKPOINT_PREFIX = 'checkpoint.'
