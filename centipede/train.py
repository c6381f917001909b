"""``python -m centipede.train``: the paper's evolution experiment.

The genetic algorithm lands with the evolution issue (#3). Until then this
command says so and exits with status 1; the body, the controller and the
jitted fitness it will drive are in place (see README.md).
"""

from __future__ import annotations

import sys

NOT_YET = (
    'centipede.train: the genetic algorithm lands with the evolution issue '
    '(#3).\nThe fitness it will drive is ready: centipede.make_fitness(); '
    'see README.md.'
)


def main() -> int:
  print(NOT_YET, file=sys.stderr)
  return 1


if __name__ == '__main__':
  sys.exit(main())
