"""Imports that a dependency makes at its import time but uses only on request.

toppra's ``parametrizer`` imports ``matplotlib.pyplot`` for its plotting helper
``plot_parametrization``; pyplot, its figures and backends cost 0.3-0.5 s in every
process that imports ``dele_wbc``, every spawned rollout worker included, and
nothing here plots with it. :func:`defer_pyplot` puts a stand-in module under
``matplotlib.pyplot`` in ``sys.modules`` that imports the real pyplot on its
first attribute access and forwards to it; from then on ``sys.modules`` holds
the real module, so a user who plots gets real pyplot either way.

Not ``importlib.util.LazyLoader``: the import system reads the lazy module's
``__spec__`` when the name is imported again, which loads it at once.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
import types

__all__ = ["defer_pyplot"]

PYPLOT = "matplotlib.pyplot"


class _DeferredModule(types.ModuleType):
    """A module whose missing attributes come from the real module, imported on first use."""

    def __getattr__(self, attr: str):
        if attr.startswith("__"):  # the import system's probes (__path__, __file__...): not a use
            raise AttributeError(attr)
        if sys.modules.get(self.__name__) is self:
            del sys.modules[self.__name__]
        real = importlib.import_module(self.__name__)
        return getattr(real, attr)


def defer_pyplot() -> None:
    """Make ``import matplotlib.pyplot`` cheap until pyplot is used (no-op if imported or absent)."""
    if PYPLOT in sys.modules or importlib.util.find_spec("matplotlib") is None:
        return
    sys.modules[PYPLOT] = _DeferredModule(PYPLOT)
