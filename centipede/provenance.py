"""What software and machine a run was made on: provenance.jsonl.

Bit-for-bit reproduction holds only on the same CPU kind with the same
software, so each start and each resume of a run appends one record to its
directory's provenance.jsonl (JSON Lines, oldest first):

    {"event": "start", "time": "2026-12-20T19:30:02+00:00",
     "centipede": "0.1.0", "git_commit": "92d9abd...", "python": "3.11.7",
     "packages": {"mujoco": "4.0.1", "mujoco-mjx": "3.17.0", ...},
     "cpu": "AMD EPYC 7B12", "cpu_kind": {"family": "23", "model": "49",
     "simd": ["AVX", "AVX2", "FMA3", ...]}, "kernel_env": {},
     "machine": "x86_64", "system": "Linux",
     "jax_backend": "cpu", "devices": ["TFRT_CPU_0", "TFRT_CPU_1"],
     "xla_flags": null}

``python -m centipede.evaluate`` prints them. Nothing here decides a
result: the records are never read back by training.
"""

from __future__ import annotations

import datetime
import importlib.metadata
import json
import os
import pathlib
import platform
import subprocess
from typing import Any

FILE = 'provenance.jsonl'
DISTRIBUTION = 'centipede-evo'
# The libraries whose versions decide a run's numbers; evosax only when a
# run uses it.
PACKAGES = ('mujoco', 'mujoco-mjx', 'jax', 'jaxlib', 'numpy')
EVOSAX = 'evosax'


def version() -> str:
  """The installed package's version ('unknown' outside an install)."""
  try:
    return importlib.metadata.version(DISTRIBUTION)
  except importlib.metadata.PackageNotFoundError:
    return 'unknown'


def git_commit() -> str | None:
  """The checkout's commit the package runs from, with '+changes' when
  its tracked files differ from it; None outside a git checkout."""
  root = pathlib.Path(__file__).resolve().parent.parent
  if not (root / '.git').exists():
    return None
  try:
    commit = subprocess.run(['git', '-C', str(root), 'rev-parse', 'HEAD'],
                            capture_output=True, text=True, timeout=10,
                            check=True).stdout.strip()
    changed = subprocess.run(
        ['git', '-C', str(root), 'status', '--porcelain',
         '--untracked-files=no'], capture_output=True, text=True, timeout=10,
        check=True).stdout.strip()
  except (OSError, subprocess.SubprocessError):
    return None
  return commit + ('+changes' if changed else '')


def _cpuinfo() -> dict[str, str]:
  """The first CPU's fields in /proc/cpuinfo ({} where there is none)."""
  fields: dict[str, str] = {}
  try:
    for line in pathlib.Path('/proc/cpuinfo').read_text().splitlines():
      key, _, value = line.partition(':')
      fields.setdefault(key.strip(), value.strip())
  except OSError:
    pass
  return fields


def cpu_model() -> str:
  """The CPU's model name (/proc/cpuinfo on Linux), else the platform's
  processor string."""
  return (_cpuinfo().get('model name') or platform.processor()
          or platform.machine())


def cpu_kind() -> dict[str, Any]:
  """What tells CPUs of one model name apart: {'family', 'model'} from
  /proc/cpuinfo where it has them, and 'simd', the vector extensions NumPy
  found (its kernels, and OpenBLAS's, are chosen by them)."""
  info = _cpuinfo()
  kind: dict[str, Any] = {name: info[key] for name, key in
                          (('family', 'cpu family'), ('model', 'model'))
                          if key in info}
  try:  # NumPy's own table of what it dispatches on (no public API)
    from numpy._core._multiarray_umath import __cpu_features__ as features
  except ImportError:
    features = {}
  kind['simd'] = sorted(name for name, found in features.items()
                        if found and name.startswith(('AVX', 'FMA')))
  return kind


# Settings that change which kernels NumPy, OpenBLAS and glibc use.
KERNEL_ENV = ('OPENBLAS_CORETYPE', 'NPY_DISABLE_CPU_FEATURES',
              'GLIBC_TUNABLES')


def package_versions(with_evosax: bool, names: tuple[str, ...] = PACKAGES
                     ) -> dict[str, str | None]:
  """{distribution: version or None if it is not installed} of names, and
  evosax if with_evosax."""
  names = (*names, EVOSAX) if with_evosax else names
  versions = {}
  for name in names:
    try:
      versions[name] = importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
      versions[name] = None
  return versions


def record(event: str, config) -> dict[str, Any]:
  """The provenance of a run of config (a RunConfig) starting now on this
  process: event is 'start' or 'resume'. Asks JAX for its backend and
  devices, so it belongs after the devices are set up."""
  import jax
  return {
      'event': event,
      'time': datetime.datetime.now(datetime.UTC).isoformat(
          timespec='seconds'),
      'centipede': version(),
      'git_commit': git_commit(),
      'python': platform.python_version(),
      'packages': package_versions(config.ga.strategy != 'paper'),
      'cpu': cpu_model(),
      'cpu_kind': cpu_kind(),
      'kernel_env': {name: os.environ[name] for name in KERNEL_ENV
                     if name in os.environ},
      'machine': platform.machine(),
      'system': platform.system(),
      'jax_backend': jax.default_backend(),
      'devices': [str(device) for device in jax.devices()],
      'processes': jax.process_count(),
      'xla_flags': os.environ.get('XLA_FLAGS'),
  }


def append(run_dir: pathlib.Path, entry: dict[str, Any]) -> None:
  """Adds one record to run_dir's provenance.jsonl."""
  with open(run_dir / FILE, 'a') as file:
    file.write(json.dumps(entry, sort_keys=True) + '\n')


def read(run_dir: pathlib.Path) -> list[dict[str, Any]]:
  """run_dir's records, oldest first ([] for a run made before them)."""
  path = run_dir / FILE
  if not path.exists():
    return []
  return [json.loads(line) for line in path.read_text().splitlines()
          if line.strip()]


def describe(entry: dict[str, Any]) -> str:
  """One line for people."""
  packages = ', '.join(f'{name} {value}' for name, value
                       in entry['packages'].items() if value is not None)
  commit = f" ({entry['git_commit'][:12]})" if entry.get('git_commit') else ''
  kind = entry.get('cpu_kind') or {}
  cpu = entry['cpu'] + (f" (family {kind['family']}, model {kind['model']})"
                        if 'family' in kind and 'model' in kind else '')
  kernels = ''.join(f', {name}={value}' for name, value
                    in (entry.get('kernel_env') or {}).items())
  return (f"{entry['event']} {entry['time']}: centipede "
          f"{entry['centipede']}{commit}, Python {entry['python']}, "
          f"{packages}; {cpu}, {entry['jax_backend']} with "
          f"{len(entry['devices'])} device(s){kernels}")
