"""An object's state as arrays and JSON, restored into a fresh object of the
same make: how a gait map's pyribs scheduler (its archive, emitters and
their random states) is checkpointed without pickle.

    tree, arrays = snapshot.capture(scheduler)     # JSON-able, {name: array}
    snapshot.restore(tree, arrays, fresh_scheduler) # fresh_scheduler now is
                                                    # scheduler, bit for bit

``capture`` walks the attributes of every object whose class comes from
one of the ``owners`` packages and records the plain data it finds: NumPy
arrays and scalars (in ``arrays``, exact), numbers, strings, lists, tuples,
dicts, NumPy random generators (their bit generator's state), dtypes and
modules (by name). ``restore`` writes that data back into an object built
the same way (the same classes at the same places), never constructing an
object from the file: nothing in a snapshot can run code. A snapshot whose
layout does not fit the fresh object raises ``SnapshotError`` naming the
first place where they part.
"""

from __future__ import annotations

import types
from typing import Any

import numpy as np


class SnapshotError(ValueError):
  """A snapshot that does not fit the object it is restored into."""


def _owned(value: Any, owners: tuple[str, ...]) -> bool:
  module = type(value).__module__ or ''
  return (hasattr(value, '__dict__')
          and any(module == owner or module.startswith(f'{owner}.')
                  for owner in owners))


def capture(root: Any, owners: tuple[str, ...] = ('ribs',)
            ) -> tuple[Any, dict[str, np.ndarray]]:
  """(tree, arrays): root's state as a JSON-able tree and the arrays it
  names ('a0', 'a1', ...). An object reached twice is recorded once and
  then as a reference to its first place. TypeError naming the place of a
  value of a kind it cannot record."""
  arrays: dict[str, np.ndarray] = {}
  places: dict[int, str] = {}
  keep_alive = []  # ids stay unique only while their objects live

  def array_node(value, scalar: bool):
    name = f'a{len(arrays)}'
    arrays[name] = np.asarray(value)
    return {'t': 'scalar' if scalar else 'array', 'v': name}

  def walk(value: Any, path: str):
    if value is None or isinstance(value, (bool, str)):
      return value
    if isinstance(value, (int, float)) and not isinstance(value, np.generic):
      return {'t': type(value).__name__, 'v': value}
    if isinstance(value, np.generic):
      return array_node(value, scalar=True)
    if isinstance(value, np.dtype):
      return {'t': 'dtype', 'v': value.str}
    if isinstance(value, type) and issubclass(value, np.generic):
      return {'t': 'scalar_type', 'v': np.dtype(value).str}
    if isinstance(value, types.ModuleType):
      return {'t': 'module', 'v': value.__name__}
    if id(value) in places:
      return {'t': 'ref', 'v': places[id(value)]}
    places[id(value)] = path
    keep_alive.append(value)
    if isinstance(value, np.ndarray):
      if value.dtype.hasobject:
        raise TypeError(f'{path}: an array of Python objects')
      return array_node(value, scalar=False)
    if isinstance(value, np.random.Generator):
      return {'t': 'rng', 'v': value.bit_generator.state}
    if isinstance(value, (list, tuple)):
      return {'t': type(value).__name__,
              'v': [walk(item, f'{path}/{i}') for i, item in enumerate(value)]}
    if isinstance(value, dict):
      if not all(isinstance(key, str) for key in value):
        raise TypeError(f'{path}: a dict with keys other than strings')
      return {'t': 'dict', 'v': {key: walk(item, f'{path}/{key}')
                                 for key, item in value.items()}}
    if _owned(value, owners):
      kind = type(value)
      return {'t': 'object', 'class': f'{kind.__module__}.{kind.__qualname__}',
              'v': {name: walk(item, f'{path}/{name}')
                    for name, item in vars(value).items()}}
    raise TypeError(f'{path}: cannot record a {type(value).__name__}')

  return walk(root, ''), arrays


def restore(tree: Any, arrays: dict[str, np.ndarray], root: Any) -> Any:
  """Writes capture's (tree, arrays) into root, an object built as the
  captured one was (the same classes at the same places); returns root.
  SnapshotError naming the first place that does not fit (another class,
  another attribute set, an array that is missing or of another kind)."""
  restored: dict[str, Any] = {}

  def fail(path: str, why: str):
    raise SnapshotError(f'{path or "/"}: {why}')

  def array(name: str, path: str) -> np.ndarray:
    if not isinstance(name, str) or name not in arrays:
      fail(path, f'names an array that is not there ({name!r})')
    return np.array(arrays[name])  # a writable copy of its own

  def walk(node: Any, fresh: Any, path: str):
    if node is None or isinstance(node, (bool, str)):
      return node
    if not isinstance(node, dict) or 't' not in node or 'v' not in node:
      fail(path, f'not a snapshot node: {str(node)[:40]!r}')
    kind, value = node['t'], node['v']
    if kind in ('int', 'float'):
      if isinstance(value, bool) or not isinstance(value, (int, float)):
        fail(path, f'a {kind} that is no number')
      return int(value) if kind == 'int' else float(value)
    if kind == 'scalar':
      found = array(value, path)
      if found.shape != ():
        fail(path, f'a scalar of shape {found.shape}')
      return found[()]
    if kind == 'dtype':
      return np.dtype(value)
    if kind == 'scalar_type':
      return np.dtype(value).type
    if kind == 'module':
      if not isinstance(fresh, types.ModuleType) or fresh.__name__ != value:
        fail(path, f'the module {value} where the fresh object has '
                   f'{getattr(fresh, "__name__", type(fresh).__name__)}')
      return fresh
    if kind == 'ref':
      if value not in restored:
        fail(path, f'refers to {value}, which comes later or not at all')
      return restored[value]
    if kind == 'array':
      result = array(value, path)
    elif kind == 'rng':
      if not isinstance(fresh, np.random.Generator):
        fail(path, 'a random generator where the fresh object has none')
      try:
        fresh.bit_generator.state = value
      except (TypeError, ValueError, KeyError) as error:
        fail(path, f'a random state that does not fit: {error}')
      result = fresh
    elif kind in ('list', 'tuple'):
      if not isinstance(value, list):
        fail(path, f'a {kind} that is no list')
      items = (fresh if isinstance(fresh, (list, tuple))
               and len(fresh) == len(value) else [None] * len(value))
      result = [None] * len(value)
      restored[path] = result  # a reference inside refers to the list
      result[:] = [walk(item, old, f'{path}/{i}')
                   for i, (item, old) in enumerate(zip(value, items,
                                                       strict=True))]
      if kind == 'tuple':
        result = tuple(result)
    elif kind == 'dict':
      if not isinstance(value, dict):
        fail(path, 'a dict that is no mapping')
      olds = fresh if isinstance(fresh, dict) else {}
      result = {key: walk(item, olds.get(key), f'{path}/{key}')
                for key, item in value.items()}
    elif kind == 'object':
      made = type(fresh)
      name = f'{made.__module__}.{made.__qualname__}'
      if node.get('class') != name:
        fail(path, f'a {node.get("class")} where the fresh object has a '
                   f'{name}')
      if not isinstance(value, dict) or set(value) != set(vars(fresh)):
        extra = sorted(set(value) ^ set(vars(fresh)))
        fail(path, f'another set of attributes ({", ".join(extra[:3])})')
      restored[path] = fresh
      for attribute, item in value.items():
        setattr(fresh, attribute, walk(item, getattr(fresh, attribute),
                                       f'{path}/{attribute}'))
      return fresh
    else:
      fail(path, f'an unknown kind of node {kind!r}')
    restored[path] = result
    return result

  return walk(tree, root, '')
