"""Figures and reports: the only plotting code of parawrist.  Formats results; decides nothing.

Submodules are imported on demand (``from parawrist.report import workspace_figs``),
so importing this package costs nothing and never loads matplotlib by itself.

* :mod:`.workspace_figs` -- workspace views (paper §5 / Fig. 4): 3-D Euler-angle
  view, pointing-coverage map, side-by-side comparison of designs;
* :mod:`.pareto` -- the NSGA-II Pareto set;
* :mod:`.csv` -- the sentry study's trajectory CSVs;
* :mod:`.figures` -- the sentry study's figures (Figs. 6, 8, 9, 11 and comparisons);
* :mod:`.html` -- the sentry study's self-contained HTML report;
* :mod:`.text` -- the judged targets and findings (:mod:`parawrist.assessment`) as text.
"""

from __future__ import annotations

import importlib
from types import ModuleType

__all__ = ["workspace_figs", "pareto", "csv", "figures", "html", "text"]


def __getattr__(name: str) -> ModuleType:
    if name in __all__:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
