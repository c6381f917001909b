"""Writes the committed MJCF files: ``python -m centipede.make_models [DIR]``.

``centipede_8.xml`` (the paper's training body) and ``centipede_50.xml`` (its
transfer body) are ``centipede_mjcf`` of the default spec. Without DIR they
go to ``models/`` of the repository, which must then be the current
directory; from any other place (an installed package) give DIR.
tests/test_body.py fails if the committed files drift from the generator.
"""

from __future__ import annotations

import pathlib
import sys
import tomllib
from collections.abc import Sequence

from centipede import cli
from centipede.body import centipede_mjcf
from centipede.config import BodySpec

MODEL_FILES = (
    ('centipede_8.xml', BodySpec(n_segments=8)),
    ('centipede_50.xml', BodySpec(n_segments=50)),
)
PROG = 'centipede.make_models'
# The project's name in pyproject.toml (the distribution; the import name is
# centipede), by which the repository is recognised.
DISTRIBUTION = 'centipede-evo'


def write_models(out_dir: pathlib.Path) -> list[pathlib.Path]:
  """Writes every entry of MODEL_FILES into ``out_dir`` (made if needed);
  returns the paths."""
  out_dir.mkdir(parents=True, exist_ok=True)
  paths = []
  for name, spec in MODEL_FILES:
    path = out_dir / name
    path.write_text(centipede_mjcf(spec))
    paths.append(path)
  return paths


def repository_models(cwd: pathlib.Path) -> pathlib.Path | None:
  """cwd/models if cwd is this project's repository (its pyproject.toml
  names the DISTRIBUTION), else None."""
  try:
    project = tomllib.loads((cwd / 'pyproject.toml').read_text())['project']
  except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, KeyError):
    return None
  if not isinstance(project, dict) or project.get('name') != DISTRIBUTION:
    return None
  return cwd / 'models'


def main(argv: Sequence[str] | None = None) -> int:
  parser = cli.Parser(
      prog='python -m centipede.make_models',
      description='Write the MJCF models of the default body (8 and 50 '
                  'segments).')
  parser.add_argument(
      'out_dir', nargs='?', type=pathlib.Path, metavar='DIR',
      help="directory to write into (default: the repository's models/, "
           'when run from the repository)')
  try:
    args = parser.parse_args(argv)
    out_dir = args.out_dir or repository_models(pathlib.Path.cwd())
    if out_dir is None:
      raise cli.UsageError('not run from the centipede repository: give the '
                           'directory to write into')
    paths = write_models(out_dir)
  except cli.UsageError as error:
    return cli.usage_error(PROG, error)
  except OSError as error:
    return cli.usage_error(PROG, f'{out_dir}: cannot write there: '
                           f'{error.strerror or error}')
  for path in paths:
    print(f'wrote {path}')
  return 0


if __name__ == '__main__':
  sys.exit(main())
