"""The progress line: cleared, cut to the terminal, numbered as log.csv,
and out of the way of messages."""

import io

import numpy as np

from centipede import ga
from centipede import progress


class Terminal(io.StringIO):
  """A stream that says it is a terminal (of DEFAULT_COLUMNS, having no
  file descriptor)."""

  def isatty(self):
    return True


def metrics(generation, best=12.5):
  return ga.Metrics(*(np.asarray(v) for v in (
      generation, best, 20.0, 30.0, 0, best)))


def shown(text: str) -> list[str]:
  """The lines a terminal shows: of each line, what its last '\r' began
  (every rewrite ends by erasing the rest of the line)."""
  lines = text.removesuffix('\n').split('\n')
  return [line.split('\r')[-1].replace(progress._CLEAR_TO_END, '')
          for line in lines]


def test_each_update_clears_the_line_and_fits_the_terminal():
  terminal = Terminal()
  bar = progress.Progress(300, terminal)
  bar.update(metrics(0, best=123456.78), 9.0)  # the longest line first
  bar.update(metrics(1), 0.5)
  text = terminal.getvalue()
  assert text.count('\n') == 0  # one line, rewritten
  [line] = shown(text)
  assert line.startswith('generation 1 (2/300)  best 12.50')
  assert '123456' not in line and 'compile' not in line  # nothing old shows
  assert 'left' in line
  for update in text.split('\r')[1:]:
    assert update.endswith(progress._CLEAR_TO_END)  # what was there goes
    assert len(update.replace(progress._CLEAR_TO_END, '')) <= (
        progress.DEFAULT_COLUMNS - 1)
  bar.update(metrics(299), 0.5)
  assert terminal.getvalue().endswith('\n')  # the last generation ends it


def test_a_narrow_terminal_drops_the_later_parts_not_the_generation():
  parts = ['generation 41 (42/300)', 'best 131.20', '[####]', '3 s left']
  assert progress.fit(parts, 80) == '  '.join(parts)
  assert progress.fit(parts, 40) == 'generation 41 (42/300)  best 131.20'
  assert progress.fit(parts, 10) == 'generation'


def test_a_message_gets_a_line_of_its_own_below_the_bar():
  terminal = Terminal()
  bar = progress.Progress(10, terminal)
  bar.update(metrics(3), 0.5)
  progress.message('centipede.train: stopping', terminal)
  progress.message('a second line', terminal)
  bar.close()  # nothing open: nothing written
  first, *messages = shown(terminal.getvalue())
  assert first.startswith('generation 3 (4/10)')
  assert messages == ['centipede.train: stopping', 'a second line']


def test_a_log_gets_a_line_per_twentieth_numbered_as_the_log():
  log = io.StringIO()
  bar = progress.Progress(40, log)
  for generation in range(40):
    bar.update(metrics(generation), 0.1)
  lines = log.getvalue().splitlines()
  assert [line.split()[1] for line in lines] == ['0', *(
      str(g) for g in range(1, 40, 2))]
  assert '\r' not in log.getvalue()
  assert lines[-1].startswith('generation 39 (40/40)')


def test_durations_read_in_minutes_and_seconds():
  assert progress.duration(42.4) == '42 s'
  assert progress.duration(187) == '3 min 07 s'


def test_messages_go_to_stderr_as_it_is_when_they_are_written():
  # A default bound at import would write to the stderr of that moment.
  import contextlib
  redirected = io.StringIO()
  with contextlib.redirect_stderr(redirected):
    progress.message('stopping')
    progress.Progress(10).stream.write('bar')
  assert redirected.getvalue() == 'stopping\nbar'
