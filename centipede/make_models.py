"""Writes the committed MJCF files: ``python -m centipede.make_models``.

``models/centipede_8.xml`` (the paper's training body) and
``models/centipede_50.xml`` (its transfer body) are ``centipede_mjcf`` of the
default spec; tests/test_body.py fails if they drift from the generator.
"""

from __future__ import annotations

import argparse
import pathlib
from typing import Sequence

from centipede.body import centipede_mjcf
from centipede.config import BodySpec

MODEL_FILES = (
    ('centipede_8.xml', BodySpec(n_segments=8)),
    ('centipede_50.xml', BodySpec(n_segments=50)),
)
# The repository's models/ folder (this package is installed editable).
MODELS_DIR = pathlib.Path(__file__).resolve().parent.parent / 'models'


def write_models(out_dir: pathlib.Path = MODELS_DIR) -> list[pathlib.Path]:
  """Writes every entry of MODEL_FILES into ``out_dir``; returns the paths."""
  out_dir.mkdir(parents=True, exist_ok=True)
  paths = []
  for name, spec in MODEL_FILES:
    path = out_dir / name
    path.write_text(centipede_mjcf(spec))
    paths.append(path)
  return paths


def main(argv: Sequence[str] | None = None) -> None:
  parser = argparse.ArgumentParser(
      prog='python -m centipede.make_models',
      description='Regenerate the committed MJCF models from the defaults.')
  parser.add_argument('--out', type=pathlib.Path, default=MODELS_DIR,
                      help='directory to write into (default: %(default)s)')
  args = parser.parse_args(argv)
  for path in write_models(args.out):
    print(f'wrote {path}')


if __name__ == '__main__':
  main()
