"""Configs as text: field paths, ``--set`` values typed from the
dataclasses, JSON sections and the migration of stored configs.

What the fields mean and which values they take is config.py's (each spec's
docstring and its checks); this module only reads text into them. It works
on any mapping of section names to spec dataclasses (config.SECTIONS) and
imports nothing of the project, so config.py can use it.
"""

from __future__ import annotations

import dataclasses
import fractions
import typing
from typing import Any


def _is_int(value: Any) -> bool:
  return isinstance(value, int) and not isinstance(value, bool)


def _parse_bool(text: str) -> bool:
  lowered = text.strip().lower()
  if lowered not in ('true', 'false'):
    raise ValueError(f'expected true or false, got {text!r}')
  return lowered == 'true'


def _parse_int(text: str) -> int:
  try:
    return int(text)
  except ValueError:
    raise ValueError(f'expected an integer, got {text!r}') from None


def _parse_float(text: str) -> float:
  try:
    if '/' in text:  # a fraction such as 1/60
      return float(fractions.Fraction(text.strip()))
    return float(text)
  except (ValueError, ZeroDivisionError):
    raise ValueError(f'expected a number, got {text!r}') from None


_PARSERS = {bool: _parse_bool, int: _parse_int, float: _parse_float, str: str}


def parse(text: str, kind: Any) -> Any:
  """--set text as a value of a field of type ``kind``; for an optional
  field (``float | None``) 'null' or 'none' is None."""
  options = [option for option in typing.get_args(kind)
             if option is not type(None)]
  if options:  # X | None
    if text.strip().lower() in ('null', 'none'):
      return None
    kind = options[0]
  return _PARSERS[kind](text)


# Fields added after runs were stored, with the value that reproduces what
# those runs did: a stored config without one of them takes that value, so
# that the runs stay readable and resumable. Any other missing field is an
# error (a stored run must not take a default that changed).
ADDED_LATER = {
    'body.trunk': 'rigid', 'body.trunk_stiffness': 0.5,
    'body.trunk_damping': 0.01, 'body.engine': 'mjx', 'body.legs': 'crank',
    'body.swing_range_deg': 45.0, 'body.lift_up_deg': 30.0,
    'body.lift_down_deg': 15.0, 'body.lift_torque_limit': 0.8,
    'body.lift_damping': 0.1, 'body.lift_stiffness': 1.5,
    'task.terrain_amplitude': 0.0, 'task.terrain_feature_size': 0.1,
    'task.terrain_seed': 0, 'task.support_cost': 0.0,
    'task.double_support_cost': 0.0, 'task.target_speed': None,
    'task.speed_cost': 20.0, 'task.speed_window': 1.0,
    'controller.coupling_max': 10.0, 'controller.reset_max': 10.0,
    'controller.feedback_max': 20.0,
    'controller.wave': 'free', 'controller.sides': 'independent',
    'controller.phase_input': 'absolute', 'controller.law': 'network',
    'controller.tracking_gain': 3.0, 'controller.designed_kp': 4.0,
    'controller.designed_kd': 0.1, 'controller.designed_sweep_max_deg': 45.0,
    'controller.designed_lift_max_deg': 30.0,
    'controller.designed_press_max_deg': 15.0, 'controller.neighbours': True,
    'controller.start_phase_seed': -1,
    'controller.frozen_neighbours': False,
    'ga.parent_fraction': None, 'ga.random_fraction': None,
    'ga.strategy': 'paper', 'ga.strategy_std': 0.1,
    'ga.strategy_learning_rate': 0.05, 'ga.strategy_settings': '',
}


def field_types(cls: type) -> dict[str, type]:
  """The type of each field of a spec dataclass."""
  return typing.get_type_hints(cls)


def from_json(value: Any, kind: Any) -> Any:
  """A JSON value for a field of ``kind``: a float field (optional or not)
  takes an integer as a float; everything else is left to the spec's own
  check."""
  if (kind is float or float in typing.get_args(kind)) and _is_int(value):
    return float(value)
  return value


def check_names(where: str, kind: str, given: set[str], expected: set[str],
                 whole: bool, may_miss: frozenset[str] = frozenset()) -> None:
  """ValueError naming the unknown names in ``given`` and, if it must be
  ``whole``, the missing ones but those it ``may_miss``."""
  problems = []
  if given - expected:
    problems.append(f'unknown {kind} {", ".join(sorted(given - expected))}')
  missing = expected - given - may_miss
  if whole and missing:
    problems.append(f'missing {kind} {", ".join(sorted(missing))}')
  if problems:
    raise ValueError(f'{where}: {"; ".join(problems)} (expected '
                     f'{", ".join(sorted(expected))})')


def split_path(sections: dict[str, type], path: str
               ) -> tuple[str | None, str]:
  """'section.field' -> (section, field); 'seed' -> (None, 'seed');
  ValueError naming an unknown section or field of ``sections``."""
  if path == 'seed':
    return None, 'seed'
  section, _, field = path.partition('.')
  if section not in sections:
    raise ValueError(f'unknown setting {path!r}: a path is seed or '
                     f'section.field with a section of {sorted(sections)}')
  fields = [f.name for f in dataclasses.fields(sections[section])]
  if field not in fields:
    raise ValueError(f'unknown setting {path!r}: {section} has {fields}')
  return section, field


def section_from_dict(name: str, spec_cls: type, fields: Any, base: Any,
                      whole: bool) -> Any:
  """The spec ``base`` with the JSON ``fields`` of section ``name`` set; with
  ``whole``, every field must be there but the ADDED_LATER ones."""
  if not isinstance(fields, dict):
    raise ValueError(f'run config section {name!r} must be a JSON object, '
                     f'got {fields!r}')
  types = field_types(spec_cls)
  later = {path.partition('.')[2]: value for path, value in ADDED_LATER.items()
           if path.partition('.')[0] == name}
  check_names(f'run config section {name!r}', 'field', set(fields),
               set(types), whole, frozenset(later))
  if whole:
    fields = {**later, **fields}
  return dataclasses.replace(base, **{
      field: from_json(value, types[field])
      for field, value in fields.items()})
