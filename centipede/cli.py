"""What the commands (train, evaluate, view) share: one-line usage errors.

A bad command line or run directory raises ``UsageError``; the command
prints it as ``<command>: error: <message>`` and exits with status 2,
never with a traceback.
"""

from __future__ import annotations

import argparse
import sys
from typing import Callable

USAGE_STATUS = 2


class UsageError(Exception):
  """A bad command line or run directory; the message is one line."""


class Parser(argparse.ArgumentParser):
  """An ArgumentParser that raises UsageError instead of exiting."""

  def error(self, message):
    raise UsageError(message)


def at_least(minimum: int) -> Callable[[str], int]:
  """An argparse type: an integer >= minimum, else a message saying so."""
  def parse(text: str) -> int:
    try:
      value = int(text)
    except ValueError:
      raise argparse.ArgumentTypeError(
          f'must be an integer, got {text!r}') from None
    if value < minimum:
      raise argparse.ArgumentTypeError(f'must be >= {minimum}, got {value}')
    return value
  return parse


def usage_error(command: str, error) -> int:
  """Prints ``<command>: error: <error>`` to stderr; returns the status 2."""
  print(f'{command}: error: {error}', file=sys.stderr)
  return USAGE_STATUS
