"""The documents' Python: every fenced ```python block of the README, docs/
and the studies' READMEs parses, its imports import, and each name it
takes from the package (``centipede.make_fitness``, ``ga.make_step``)
exists there, so that a module or function that moves fails here.
Nothing is run beyond the imports: the blocks train and compile."""

import ast
import importlib
import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
DOCUMENTS = sorted([ROOT / 'README.md', *(ROOT / 'docs').glob('*.md'),
                    *(ROOT / 'experiments').glob('*/README.md')])
FENCE = re.compile(r'^```python\n(.*?)^```', re.DOTALL | re.MULTILINE)


def blocks():
  for path in DOCUMENTS:
    text = path.read_text()
    for match in FENCE.finditer(text):
      line = text.count('\n', 0, match.start()) + 1
      yield pytest.param(match.group(1),
                         id=f'{path.relative_to(ROOT)}:{line}')


def test_the_documents_hold_python_blocks():
  assert len(list(blocks())) >= 4


def imported_names(tree: ast.AST) -> dict[str, object]:
  """name -> the object each import of the block binds, imported now."""
  names = {}
  for node in ast.walk(tree):
    if isinstance(node, ast.Import):
      for alias in node.names:
        module = importlib.import_module(alias.name)
        if alias.asname:
          names[alias.asname] = module
        else:
          top = alias.name.split('.')[0]
          names[top] = importlib.import_module(top)
    elif isinstance(node, ast.ImportFrom):
      module = importlib.import_module(node.module)
      for alias in node.names:
        if hasattr(module, alias.name):
          value = getattr(module, alias.name)
        else:  # a submodule
          value = importlib.import_module(f'{node.module}.{alias.name}')
        names[alias.asname or alias.name] = value
  return names


def chain(node: ast.AST) -> list[str] | None:
  """['a', 'b', 'c'] of the expression a.b.c (None for any other)."""
  parts = []
  while isinstance(node, ast.Attribute):
    parts.append(node.attr)
    node = node.value
  if isinstance(node, ast.Name):
    return [node.id, *reversed(parts)]
  return None


@pytest.mark.parametrize('source', list(blocks()))
def test_a_documents_block_imports_and_names_what_exists(source):
  tree = ast.parse(source)
  names = imported_names(tree)
  for node in ast.walk(tree):
    parts = chain(node) if isinstance(node, ast.Attribute) else None
    if not parts or parts[0] not in names:
      continue
    value = names[parts[0]]
    if not getattr(value, '__name__', '').startswith('centipede'):
      continue  # another library's names are its own business
    for depth, attribute in enumerate(parts[1:], 1):
      if not hasattr(value, attribute):
        value = importlib.import_module(
            f'{value.__name__}.{attribute}') if isinstance(
            value, type(importlib)) and importlib.util.find_spec(
            f'{value.__name__}.{attribute}') else None
      else:
        value = getattr(value, attribute)
      assert value is not None, f'{".".join(parts[:depth + 1])} is gone'
      if not isinstance(value, type(importlib)):
        break  # an attribute of an object, not of a module
