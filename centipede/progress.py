"""The training's progress line, and messages that do not tangle with it.

    bar = progress.Progress(n_generations)    # an on_generation callback
    progress.message('stopping ...')          # on a line of its own

On a terminal the bar is one line, rewritten in place after each
generation: cleared before each rewrite and cut to the terminal's width,
so that no old text shows through and it never wraps. Elsewhere (a log
file, a pipe) it prints a line for about every 5 % of the run. Steps
(generations, a gait map's iterations) are named as log.csv names them,
from 0; the bar also counts how many of the run's are done:

    generation 41 (42/300) [##--------] best 131.20  mean 180.44 ...
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from typing import Any, TextIO

# The streams with a bar line open (written without its newline yet).
_OPEN: set[int] = set()
BAR_WIDTH = 20
DEFAULT_COLUMNS = 80
_CLEAR_TO_END = '\x1b[K'


def duration(seconds: float) -> str:
  """'3 min 07 s' or '42 s'."""
  minutes, seconds = divmod(round(seconds), 60)
  return f'{minutes} min {seconds:02d} s' if minutes else f'{seconds} s'


def columns(stream: TextIO) -> int:
  """The width of the terminal stream writes to (DEFAULT_COLUMNS if it
  says none)."""
  try:
    return os.get_terminal_size(stream.fileno()).columns or DEFAULT_COLUMNS
  except (AttributeError, OSError, ValueError):
    return DEFAULT_COLUMNS


def end_line(stream: TextIO | None = None) -> None:
  """Ends the bar's line on stream (sys.stderr as it is now when None) if
  one is open, so that what follows starts a line of its own."""
  stream = sys.stderr if stream is None else stream
  if id(stream) in _OPEN:
    _OPEN.discard(id(stream))
    stream.write('\n')
    stream.flush()


def message(text: str, stream: TextIO | None = None) -> None:
  """Prints text on a line of its own, below an open bar, on stream
  (sys.stderr as it is now when None, so a redirected stderr gets it)."""
  stream = sys.stderr if stream is None else stream
  end_line(stream)
  print(text, file=stream, flush=True)


def fit(parts: list[str], width: int) -> str:
  """The parts joined by two spaces, the later ones dropped until the line
  fits in width characters (the first cut to width if it alone does
  not)."""
  for count in range(len(parts), 0, -1):
    line = '  '.join(parts[:count])
    if len(line) <= width:
      return line
  return parts[0][:width]


def generation_figures(metrics) -> tuple[int, list[str], list[str]]:
  """A training generation's place and figures for the bar (its
  ``ga.Metrics``): (index from 0, the figures before the bar, those
  after)."""
  return (int(metrics.generation), [f'best {float(metrics.best):.2f}'],
          [f'mean {float(metrics.mean):.2f}',
           f'unstable {int(metrics.n_unstable)}'])


class Progress:
  """The progress line of a run of n_total steps (generations by default;
  an ``on_generation`` callback of ``evolution.run``), on stream.

  Attributes:
    unit: what a step is called ('generation', 'iteration').
    figures: figures(metrics) -> (the step's index from 0, the figures
      shown before the bar, those after it), most important first.
    first_includes_compile: whether the first step's time includes a
      compile, and so says nothing of the time left.
  """

  def __init__(self, n_total: int, stream: TextIO | None = None,
               unit: str = 'generation',
               figures: Callable[[Any], tuple[int, list[str], list[str]]]
               = generation_figures, first_includes_compile: bool = True):
    self.n_total = n_total
    self.stream = sys.stderr if stream is None else stream
    self.is_tty = self.stream.isatty()
    self.unit, self.figures = unit, figures
    self.first_includes_compile = first_includes_compile
    self.times: list[float] = []

  def __call__(self, state, metrics, seconds: float) -> None:
    self.update(metrics, seconds)

  def parts(self, metrics, seconds: float) -> list[str]:
    """The line's pieces, most important first."""
    index, before, after = self.figures(metrics)
    done = index + 1
    recent = self.times[1:] if self.first_includes_compile else self.times
    if recent:
      left = (self.n_total - done) * sum(recent) / len(recent)
      eta = f'{duration(left)} left'
    else:
      eta = '(includes the compile)'
    filled = BAR_WIDTH * min(done, self.n_total) // self.n_total
    short = {'generation': 'gen', 'iteration': 'it'}.get(self.unit, self.unit)
    return [f'{self.unit} {index} ({done}/{self.n_total})', *before,
            f'[{"#" * filled}{"-" * (BAR_WIDTH - filled)}]', eta, *after,
            f'{seconds:.2f} s/{short}']

  def update(self, metrics, seconds: float) -> None:
    """Shows the step just done (its metrics and wall seconds)."""
    self.times.append(seconds)
    parts = self.parts(metrics, seconds)
    done = self.figures(metrics)[0] + 1
    if self.is_tty:
      # One column short of the width: a terminal that wraps at the last
      # column would put the cursor on the next line.
      line = fit(parts, columns(self.stream) - 1)
      self.stream.write(f'\r{line}{_CLEAR_TO_END}')
      self.stream.flush()
      _OPEN.add(id(self.stream))
      if done == self.n_total:
        end_line(self.stream)
    elif (done % max(1, self.n_total // 20) == 0
          or done in (1, self.n_total)):
      print('  '.join(parts), file=self.stream, flush=True)

  def close(self) -> None:
    """Ends the line if it is open (after a stop)."""
    end_line(self.stream)
