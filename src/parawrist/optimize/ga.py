"""The paper's genetic algorithm (§5.1): maximise Eq. 3 over h, r_b, r_p.

The paper's listing, step by step, and what stands for each step here
(pymoo's single-objective ``GA``):

1. population size n (paper: n = 3; option ``pop_size``), bounds on
   r_b, r_p, h (option ``bounds``);
2. initial population: uniform random in the box (``FloatRandomSampling``);
3. while the finishing condition is not met -- a fixed number of
   generations (option ``generations``; the paper gives none);
4. fitness of each chromosome: Eq. 3 (:func:`parawrist.optimize.fitness_array`;
   an invalid design scores ``INVALID_FITNESS``);
5. selection of parents: binary tournament (``TournamentSelection``);
6. recombination: simulated binary crossover (``SBX``, pymoo defaults
   p = 0.9, eta = 15);
7. mutation: polynomial (``PM``, pymoo defaults p = 1 / n_var, eta = 20);
8. replacement: parents and offspring compete, the best n survive
   (pymoo's ``FitnessSurvival``: elitist).

Randomness comes only from pymoo's generator seeded by ``seed``, and every
evaluation from the deterministic :class:`~parawrist.optimize.distributed.Evaluator`,
so one seed gives one result however the evaluations were distributed.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .._validate import callable_or_none, instance_of, integer, readonly, real_number, seed_value
from ..design import Design, as_design
from ..tolerances import MAX_GENERATIONS, MAX_POPULATION
from ..workspace.maps import check_walks, walk_options
from .bounds import Bounds
from .distributed import Evaluator
from .fitness import (
    DEFAULT_REFINE_TOL,
    DEFAULT_STEP,
    INVALID_FITNESS,
    PAPER_DESIRED,
    PAPER_WEIGHTS,
    Desired,
    Weights,
    default_base,
    fitness,
    fitness_array,
    ranges_array,
)

__all__ = ["GAResult", "paper_ga", "DEFAULT_GENERATIONS", "DEFAULT_POP_SIZE"]

#: Paper §5.1, step 1: n = 3.
DEFAULT_POP_SIZE = 3
#: Generations of a default run: 200 x 3 evaluations (~0.2 ms each) take well under a second and
#: reach within ~1 % of the best of 40 000 random designs with the default box.
DEFAULT_GENERATIONS = 200


@dataclass(frozen=True, eq=False)
class GAResult:
    """Result of :func:`paper_ga`.

    Attributes
    ----------
    design : Design
        The fittest design found.
    x : ndarray (4,)
        Its ``(h, rb, rp, delta)``, m / rad.
    fitness : float
        Its Eq. 3 fitness.
    ranges : ndarray (3, 2), rad
        Lower / upper limits of roll, pitch, yaw (the D ranges of Eq. 3).
    history : ndarray (generations,)
        Best fitness after each generation (non-decreasing: replacement is elitist).
    n_evals, generations, pop_size, seed : int
    paper_fitness, initial_fitness : float
        Eq. 3 of ``paper-optimized`` and ``paper-initial`` under the same evaluation.
    bounds : Bounds
    elapsed : float, s (not compared)
    """

    design: Design
    x: np.ndarray
    fitness: float
    ranges: np.ndarray
    history: np.ndarray
    n_evals: int
    generations: int
    pop_size: int
    seed: int
    paper_fitness: float
    initial_fitness: float
    bounds: Bounds
    elapsed: float = field(default=0.0, compare=False)

    @property
    def D(self) -> np.ndarray:
        """``D_roll, D_pitch, D_yaw``, rad."""
        return self.ranges[:, 1] - self.ranges[:, 0]

    def summary(self) -> dict:
        """JSON-friendly dict (SI units; D ranges also in degrees, labelled ``_deg``)."""
        Dd = np.degrees(self.D)
        return {
            "method": "ga",
            "best": {
                "h": float(self.x[0]), "rb": float(self.x[1]), "rp": float(self.x[2]), "delta": float(self.x[3]),
                "range_deg": {k: float(v) for k, v in zip(("roll", "pitch", "yaw"), Dd)},
                "limits_deg": {k: [float(a), float(b)] for k, (a, b) in
                               zip(("roll", "pitch", "yaw"), np.degrees(self.ranges))},
            },
            "fitness": float(self.fitness),
            "paper_fitness": float(self.paper_fitness),
            "initial_fitness": float(self.initial_fitness),
            "history": [float(v) for v in self.history],
            "n_evals": int(self.n_evals),
            "generations": int(self.generations),
            "pop_size": int(self.pop_size),
            "seed": int(self.seed),
            "bounds": {"h": list(self.bounds.h), "rb": list(self.bounds.rb), "rp": list(self.bounds.rp)},
            "elapsed_s": float(self.elapsed),
        }


def _make_problem(lo, hi, delta, evaluator: Evaluator, fit_kwargs: dict):
    from pymoo.core.problem import Problem

    class _Eq3Problem(Problem):
        """Minimise -Eq. 3 over (h, rb, rp); delta fixed."""

        def __init__(self):
            super().__init__(n_var=3, n_obj=1, xl=lo, xu=hi)

        def _evaluate(self, X, out, *args, **kwargs):
            rows = np.column_stack([X, np.full(len(X), delta)])
            out["F"] = -evaluator.map(fitness_array, rows, **fit_kwargs)[:, None]

    return _Eq3Problem()


def paper_ga(*, seed: int = 0, pop_size: int = DEFAULT_POP_SIZE, generations: int = DEFAULT_GENERATIONS,
             bounds: Bounds | dict | None = None, delta: float = 0.0, weights=PAPER_WEIGHTS,
             desired=PAPER_DESIRED, step: float = DEFAULT_STEP, refine_tol: float = DEFAULT_REFINE_TOL,
             base: Design | None = None, workers: int | None = None, scheduler: str | None = None,
             evaluator: Evaluator | None = None, progress=None) -> GAResult:
    """Run the GA of paper §5.1 on Eq. 3.

    Parameters
    ----------
    seed : int
        Seeds pymoo's generator (``minimize(..., seed=seed)``); one seed, one result.
    pop_size : int >= 2
        Population size n (paper: 3).
    generations : int >= 1
        Generations, the first being the random initial population.  ``pop_size * generations``
        evaluations (each a D-range walk, ~1000 poses at the 1 deg default) may take at most
        ``MAX_POSE_CHECKS`` (5e8) poses: 5e5 evaluations at the defaults.
    bounds : Bounds or mapping, optional
        Box of h, rb, rp (m); default :data:`~parawrist.optimize.bounds.GA_BOUNDS`.
    delta : float, rad
        Platform twist of every candidate (paper: 0).
    weights, desired, step, refine_tol
        Of Eq. 3 (:func:`parawrist.optimize.fitness`).
    base : Design, optional
        Supplies stroke, bodies and limits (default: the project's defaults).
    workers, scheduler, evaluator
        Distributed evaluation (:class:`~parawrist.optimize.distributed.Evaluator`);
        pass ``evaluator`` to reuse a running cluster.  Default serial.
    progress : callable(generation, generations, best_fitness), optional
        Called after each generation.

    Returns
    -------
    GAResult

    Raises
    ------
    ValueError
        Bad options (pop size < 2, generations < 1, bad bounds, unreachable scheduler...).
    """
    seed = seed_value(seed)
    pop_size = integer("pop_size", pop_size, 2, MAX_POPULATION)
    generations = integer("generations", generations, 1, MAX_GENERATIONS)
    bounds = Bounds.coerce(bounds)
    delta = real_number("delta", delta)
    if not -math.pi <= delta <= math.pi:
        raise ValueError(f"delta: must lie in [-pi, pi] rad, got {delta}")
    weights = Weights.coerce(weights)
    desired = Desired.coerce(desired)
    step, refine_tol = walk_options(step, refine_tol)
    # pymoo's GA evaluates pop_size designs a generation (the first the initial population), then
    # the best and the two presets once more
    check_walks(pop_size * generations + 3, step, refine_tol, name="pop_size, generations",
                what=f"{pop_size} x {generations} evaluations at step {step:.3g} rad")
    base = default_base() if base is None else as_design(base, "base")
    if evaluator is not None:
        instance_of("evaluator", evaluator, Evaluator)
    callable_or_none("progress", progress)
    bounds.check_has_valid(base, delta=delta)
    if evaluator is not None and (workers is not None or scheduler is not None):
        raise ValueError("evaluator: give an evaluator or workers / scheduler, not both")

    from pymoo.algorithms.soo.nonconvex.ga import (
        GA,
        FitnessSurvival,
        comp_by_cv_and_fitness,
    )
    from pymoo.core.callback import Callback
    from pymoo.operators.crossover.sbx import SBX
    from pymoo.operators.mutation.pm import PM
    from pymoo.operators.sampling.rnd import FloatRandomSampling
    from pymoo.operators.selection.tournament import TournamentSelection
    from pymoo.optimize import minimize

    fit_kwargs = dict(base=base, weights=weights, desired=desired, step=step, refine_tol=refine_tol)
    own = evaluator is None
    ev = Evaluator(workers, scheduler) if evaluator is None else evaluator
    t0 = time.perf_counter()
    history: list[float] = []

    class _History(Callback):
        def notify(self, algorithm):
            best = -float(np.min(algorithm.opt.get("F")))
            history.append(best)
            if progress is not None:
                progress(algorithm.n_gen, generations, best)

    try:
        lo, hi = bounds.array(("h", "rb", "rp"))
        problem = _make_problem(lo, hi, delta, ev, fit_kwargs)
        algorithm = GA(
            pop_size=pop_size,
            sampling=FloatRandomSampling(),
            selection=TournamentSelection(func_comp=comp_by_cv_and_fitness, pressure=2),
            crossover=SBX(),
            mutation=PM(),
            survival=FitnessSurvival(),
            eliminate_duplicates=True,
        )
        res = minimize(problem, algorithm, termination=("n_gen", generations), seed=seed, verbose=False,
                       callback=_History())
        x = np.append(np.asarray(res.X, dtype=np.float64).reshape(3), delta)
        n_evals = int(res.algorithm.evaluator.n_eval)
    finally:
        if own:
            ev.close()

    lim, valid = ranges_array(x[None], base=base, step=step, refine_tol=refine_tol)
    best_fit = float(fitness_array(x[None], **fit_kwargs)[0])
    if not valid[0] or best_fit <= INVALID_FITNESS:  # pragma: no cover - needs a box of invalid designs
        raise ValueError("paper_ga: no valid design found; widen the bounds or run more generations")
    design = base.replace(h=float(x[0]), rb=float(x[1]), rp=float(x[2]), delta=delta, name="ga-best")
    presets = [Design.preset(n, **_non_geometry(base)) for n in ("paper-optimized", "paper-initial")]
    pf, inf = fitness(presets, weights=weights, desired=desired, step=step, refine_tol=refine_tol)
    return GAResult(
        design=design, x=readonly(x), fitness=best_fit, ranges=readonly(lim[0]), history=readonly(history),
        n_evals=n_evals, generations=generations, pop_size=pop_size, seed=seed, paper_fitness=float(pf),
        initial_fitness=float(inf), bounds=bounds, elapsed=time.perf_counter() - t0,
    )


def _non_geometry(base: Design) -> dict:
    """The fields of ``base`` other than the geometry and the name (to score presets alike)."""
    s = base.summary()
    for k in ("h", "rb", "rp", "delta", "name"):
        s.pop(k, None)
    return s
