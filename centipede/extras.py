"""The optional libraries, imported on demand with one install hint: the
``viz`` extra (pictures and video), the ``warp`` extra (MJX's Warp
implementation, the engine 'warp'), the ``evosax`` extra (evosax's
algorithms) and the ``qd`` extra (pyribs, for gait maps). The hint names
the extra both ways the package is installed: from a checkout, and as the
distribution ``centipede-evo`` built from it (a wheel: ``python -m build``;
it is not on the package index, whose ``centipede`` is another project)."""

from __future__ import annotations

import importlib
import types


DISTRIBUTION = 'centipede-evo'


def install_hint(extra: str) -> str:
  """The commands that install an extra, from a checkout or a wheel built
  from it."""
  return (f"pip install -e '.[{extra}]' in the centipede checkout (or, from "
          f"a wheel built there, pip install '<the {DISTRIBUTION} wheel>"
          f"[{extra}]')")


def require(module: str, what: str, extra: str = 'viz') -> types.ModuleType:
  """Imports ``module`` (a dotted name); ImportError naming ``what`` needs it
  and the extra that installs it when it is missing."""
  try:
    return importlib.import_module(module)
  except ImportError:
    top = module.split('.')[0]
    raise ImportError(f'{what} needs {top}: {install_hint(extra)}'
                      ) from None
