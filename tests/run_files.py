"""Comparing run directories, for the tests that run the real command."""

import pathlib

import numpy as np

from centipede import rundir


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
