"""Until the evolution issue lands, the main command says so plainly."""

import subprocess
import sys


def test_train_says_it_is_not_there_yet():
  done = subprocess.run([sys.executable, '-m', 'centipede.train'],
                        capture_output=True, text=True, timeout=120)
  assert done.returncode == 1
  assert 'lands with the evolution issue' in done.stderr
  assert 'Traceback' not in done.stderr
