"""The optional libraries (the ``viz`` extra: pictures and video), imported
on demand with one install hint that points at the checkout, since the
package is installed from it, not from the package index."""

from __future__ import annotations

import importlib
import types

VIZ_INSTALL = "pip install -e '.[viz]'"


def require(module: str, what: str) -> types.ModuleType:
  """Imports ``module`` (a dotted name); ImportError naming ``what`` needs it
  and how to install it when it is missing."""
  try:
    return importlib.import_module(module)
  except ImportError:
    top = module.split('.')[0]
    raise ImportError(f'{what} need {top}: {VIZ_INSTALL} (in the centipede '
                      'checkout)') from None
