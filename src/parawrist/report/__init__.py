"""Figures and reports: the only plotting code of parawrist.

Submodules are imported on demand (``from parawrist.report import workspace_figs``),
so importing this package costs nothing and never loads matplotlib by itself.

* :mod:`.workspace_figs` -- workspace views (paper §5 / Fig. 4): 3-D Euler-angle
  view, pointing-coverage map, side-by-side comparison of designs.
"""

from __future__ import annotations

import importlib

__all__ = ["workspace_figs"]


def __getattr__(name: str):
    if name in {"workspace_figs", "pareto"}:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
