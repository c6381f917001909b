"""The optional libraries, imported on demand with one install hint that
points at the checkout, since the package is installed from it, not from the
package index: the ``viz`` extra (pictures and video) and the ``warp`` extra
(MJX's Warp implementation, the engine 'warp')."""

from __future__ import annotations

import importlib
import types


def install_hint(extra: str) -> str:
  """The command that installs an extra of this checkout."""
  return f"pip install -e '.[{extra}]'"


def require(module: str, what: str, extra: str = 'viz') -> types.ModuleType:
  """Imports ``module`` (a dotted name); ImportError naming ``what`` needs it
  and the extra that installs it when it is missing."""
  try:
    return importlib.import_module(module)
  except ImportError:
    top = module.split('.')[0]
    raise ImportError(f'{what} needs {top}: {install_hint(extra)} (in the '
                      'centipede checkout)') from None
