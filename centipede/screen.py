"""Whether this process can open a window: one check for the whole package.

Without an X or Wayland display MuJoCo's default (GLFW) can neither open the
viewer nor render offscreen; ``centipede/__init__.py`` then picks EGL for
offscreen rendering, and ``centipede.view`` refuses with a hint.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping


def has_screen(environ: Mapping[str, str] = os.environ,
               platform: str | None = None) -> bool:
  """A display on Linux (DISPLAY or WAYLAND_DISPLAY set); assumed
  elsewhere. ``platform`` defaults to sys.platform at the call."""
  if not (platform or sys.platform).startswith('linux'):
    return True
  return bool(environ.get('DISPLAY') or environ.get('WAYLAND_DISPLAY'))
