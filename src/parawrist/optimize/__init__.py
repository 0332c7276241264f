"""Design optimisation (paper §5.1): the GA on Eq. 3, NSGA-II beyond the paper, distributed evaluation.

* :func:`fitness`, :func:`fitness_array` -- Eq. 3 of designs / of rows ``(h, rb, rp[, delta])``.
* :func:`paper_ga` -- the paper's GA (pymoo ``GA``, population 3 by default), seeded.
* :func:`nsga2` -- Pareto set of pointing coverage, dexterity and size over ``(h, rb, rp, delta)``.
* :func:`delta_finding` -- what the platform twist does to the singular line and the workspace.
* :class:`Evaluator` -- serial, local-cluster or remote Dask evaluation; identical results.

pymoo and Dask (the ``optimize`` extra) are imported only when an optimiser
runs or a cluster is used; this package never imports matplotlib.
"""

from .bounds import GA_BOUNDS, NSGA2_BOUNDS, Bounds
from .distributed import Evaluator, StderrProgress, evaluate
from .fitness import (
    INVALID_FITNESS,
    PAPER_DESIRED,
    PAPER_WEIGHTS,
    Desired,
    Weights,
    designs_from_array,
    fitness,
    fitness_array,
    fitness_from_ranges,
    ranges_array,
    size_deviation,
)
from .ga import GAResult, paper_ga
from .multiobjective import (
    OBJECTIVE_COLUMNS,
    ParetoResult,
    delta_finding,
    delta_study,
    non_dominated,
    nsga2,
    objectives_array,
)

__all__ = [
    "Bounds", "GA_BOUNDS", "NSGA2_BOUNDS",
    "Evaluator", "StderrProgress", "evaluate",
    "INVALID_FITNESS", "PAPER_DESIRED", "PAPER_WEIGHTS", "Desired", "Weights", "designs_from_array", "fitness",
    "fitness_array", "fitness_from_ranges", "ranges_array", "size_deviation",
    "GAResult", "paper_ga",
    "OBJECTIVE_COLUMNS", "ParetoResult", "delta_finding", "delta_study", "non_dominated", "nsga2",
    "objectives_array",
]
