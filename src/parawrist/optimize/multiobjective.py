"""Beyond the paper: a multi-objective design search with NSGA-II, and the effect of the twist delta.

Eq. 3 folds workspace and size into one number with hand-set weights and
keeps the paper's layout (delta = 0), whose Jacobian is singular on the
pitch line ``roll = yaw = 0`` (§6) -- through the home pose a sentry rests
in.  :func:`nsga2` searches ``(h, r_b, r_p, delta)`` instead and returns the
Pareto set of three objectives that matter for a sentry:

1. **pointing coverage** (maximise): solid angle of the barrel directions
   the workspace reaches (sr, 4 pi = all), from a coarse
   :func:`~parawrist.workspace.workspace_map` on a full Euler grid of step
   ``grid_step`` (default 8 deg: 45 x 23 x 45 nodes, ~20 ms a design; the
   coverage is quantised to about one node's 0.02 sr);
2. **dexterity** (maximise): the mean inverse condition number
   ``sigma_min / sigma_max`` of the Jacobian (Eq. 5) over the workspace
   nodes, weighted by the Haar measure (``cos pitch``) so that it is a mean
   over orientations, not over Euler-grid cells;
3. **size deviation** (minimise): ``|h - h_d| + |r_b - r_bd| + |r_p - r_pd|``, m.

Constraints (``g <= 0``): the home legs within the stroke (m), the home pose
free of collisions and within the joint-angle limits (m of clearance), and a
yaw range ``D_yaw >= min_yaw_range`` (default 150 deg: the Tab. 2 path spans
yaw -34 to +74 deg, so +-75 deg about home).

:func:`delta_finding` measures what delta does to the singular line and to
the workspace and writes the finding with its numbers.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .._validate import callable_or_none, instance_of, integer, readonly, real_array, real_number, seed_value
from ..aiming import TAB2_POINTS, aim_angles
from ..design import Design, as_design
from ..errors import UnreachableError
from ..kinematics import inverse_condition
from ..tolerances import DESIGN_LENGTH, MAX_ANGLE, MAX_GENERATIONS, MAX_POPULATION, MAX_SCAN_POINTS
from ..workspace import feasible
from ..workspace.maps import EulerGrid, check_walks, map_step, ranges_many, walk_options, workspace_map
from .bounds import Bounds
from .distributed import Evaluator
from .fitness import (
    DEFAULT_REFINE_TOL,
    DEFAULT_STEP,
    PAPER_DESIRED,
    PAPER_WEIGHTS,
    Desired,
    _as_rows,
    default_base,
    fitness_from_ranges,
)

__all__ = [
    "OBJECTIVE_COLUMNS", "DEFAULT_GRID_STEP", "DEFAULT_MIN_YAW_RANGE", "ParetoResult", "objectives_array",
    "nsga2", "non_dominated", "delta_study", "delta_finding",
]

#: Coarse workspace grid of the objectives, rad (8 deg; see the module docstring).
DEFAULT_GRID_STEP = math.radians(8.0)
#: Smallest yaw range, rad: +-75 deg about home covers the yaw of the Tab. 2 path (-34 to +74 deg).
DEFAULT_MIN_YAW_RANGE = math.radians(150.0)
#: NSGA-II defaults: 24 x 25 = 600 designs, ~15 s serial.
DEFAULT_NSGA2_POP_SIZE = 24
DEFAULT_NSGA2_GENERATIONS = 25

#: Columns of :func:`objectives_array`.
OBJECTIVE_COLUMNS = (
    "coverage_sr", "dexterity", "size_deviation_m",           # objectives
    "g_stroke_m", "g_home_m", "g_yaw_rad",                    # constraints, <= 0 is feasible
    "D_roll_rad", "D_pitch_rad", "D_yaw_rad", "home_inverse_condition",
)


def _map_poses(grid: EulerGrid) -> float:
    """Poses one design's objectives cost beyond its D-range walks: the map and the dexterity of
    its reachable nodes (at most the map again), two home checks."""
    return 2.0 * grid.roll.size * grid.pitch.size * grid.yaw.size + 2.0


def objectives_array(X, *, base: Design | None = None, grid_step: float = DEFAULT_GRID_STEP,
                     desired=PAPER_DESIRED, min_yaw_range: float = DEFAULT_MIN_YAW_RANGE,
                     step: float = DEFAULT_STEP, refine_tol: float = DEFAULT_REFINE_TOL) -> np.ndarray:
    """Objectives, constraints and extras of rows ``(h, rb, rp, delta)`` (m / rad).

    The unit of work of :func:`nsga2` (row-wise, so chunking does not change
    the numbers).  An invalid design (home legs outside the stroke) gets zero
    coverage and dexterity and a positive ``g_stroke_m``; never NaN.

    Returns
    -------
    ndarray, shape (n, 10)
        Columns :data:`OBJECTIVE_COLUMNS`.
    """
    X = _as_rows(X)
    if np.any(np.abs(X[:, :3]) > DESIGN_LENGTH[1]):  # keeps the home leg length of every row finite
        raise ValueError(f"X: h, rb, rp must lie in [-{DESIGN_LENGTH[1]:g}, {DESIGN_LENGTH[1]:g}] m")
    base = default_base() if base is None else as_design(base, "base")
    des = Desired.coerce(desired)
    min_yaw_range = real_number("min_yaw_range", min_yaw_range)
    step, refine_tol = walk_options(step, refine_tol)
    grid = EulerGrid.make(map_step(grid_step, "grid_step"))
    check_walks(len(X), step, refine_tol, name="X, grid_step", extra=_map_poses(grid),
                what=f"{len(X)} designs (a {grid_step:.3g} rad map and D-range walks each)")
    w_pitch = np.cos(grid.pitch)
    out = np.zeros((len(X), len(OBJECTIVE_COLUMNS)))
    h, rb, rp, de = X.T
    d0 = np.sqrt(rb**2 + rp**2 - 2 * rb * rp * np.cos(de) + h**2)
    lo, hi = base.stroke
    out[:, 2] = np.abs(h - des.h) + np.abs(rb - des.rb) + np.abs(rp - des.rp)
    out[:, 3] = np.maximum(lo - d0, d0 - hi)
    out[:, 4] = 1.0
    out[:, 5] = min_yaw_range
    designs, rows = [], []
    for k, x in enumerate(X):
        try:
            d = base.replace(h=float(x[0]), rb=float(x[1]), rp=float(x[2]), delta=float(x[3]), name="candidate")
        except ValueError:
            continue
        designs.append(d)
        rows.append(k)
        home = feasible(d, np.zeros(3))
        gap = float(home.clearance)
        out[k, 4] = -gap if bool(home.joint_angle) else 1.0 + max(0.0, -gap)
        out[k, 9] = float(inverse_condition(d, np.zeros(3)))
        if not bool(home.ok):
            continue
        try:
            m = workspace_map(d, grid=grid, workers=1)
        except UnreachableError:  # pragma: no cover - home checked above
            continue
        out[k, 0] = m.pointing_coverage
        idx = np.argwhere(m.reachable)
        pts = grid.points(m.reachable)
        wt = w_pitch[idx[:, 1]]
        out[k, 1] = float(np.sum(inverse_condition(d, pts) * wt) / np.sum(wt))
    if designs:
        lim = ranges_many(designs, step=step, refine_tol=refine_tol)
        D = lim[..., 1] - lim[..., 0]
        out[rows, 6:9] = D
        out[rows, 5] = min_yaw_range - D[:, 2]
    return out


def non_dominated(F) -> np.ndarray:
    """Mask of the rows of ``F`` (n, m) that no other row dominates (all objectives minimised)."""
    F = real_array("F", F)
    if F.ndim != 2:
        raise ValueError(f"F: expected an (n, m) array of objective rows, got shape {F.shape}")
    if not np.all(np.isfinite(F)):
        raise ValueError("F: contains a non-finite value")
    le = np.all(F[:, None, :] <= F[None, :, :], axis=-1)
    lt = np.any(F[:, None, :] < F[None, :, :], axis=-1)
    dominated = np.any(le & lt, axis=0)  # [i, j]: i dominates j
    return ~dominated


@dataclass(frozen=True, eq=False)
class ParetoResult:
    """Result of :func:`nsga2`: the feasible non-dominated designs, best coverage first.

    Attributes
    ----------
    x : ndarray (k, 4)
        ``(h, rb, rp, delta)``, m / rad.
    designs : tuple of Design
    coverage : ndarray (k,), sr
    dexterity : ndarray (k,)
        Haar-weighted mean inverse condition number over the workspace.
    size_deviation : ndarray (k,), m
    D : ndarray (k, 3), rad
        ``D_roll, D_pitch, D_yaw`` (Eq. 3 ranges).
    home_inverse_condition : ndarray (k,)
    eq3_fitness : ndarray (k,)
        Eq. 3 of each member (paper weights and desired sizes).
    seed, pop_size, generations, n_evals : int
    grid_step, min_yaw_range : float, rad
    bounds : Bounds
    history : ndarray (generations,)
        Number of feasible non-dominated designs after each generation.
    elapsed : float, s (not compared)
    """

    x: np.ndarray
    designs: tuple
    coverage: np.ndarray
    dexterity: np.ndarray
    size_deviation: np.ndarray
    D: np.ndarray
    home_inverse_condition: np.ndarray
    eq3_fitness: np.ndarray
    seed: int
    pop_size: int
    generations: int
    n_evals: int
    grid_step: float
    min_yaw_range: float
    bounds: Bounds
    history: np.ndarray
    elapsed: float = field(default=0.0, compare=False)

    def __len__(self) -> int:
        return len(self.x)

    @property
    def objectives(self) -> np.ndarray:
        """``(k, 3)``: coverage (sr, max), dexterity (max), size deviation (m, min)."""
        return np.column_stack([self.coverage, self.dexterity, self.size_deviation])

    @property
    def minimised(self) -> np.ndarray:
        """``(k, 3)`` objectives as NSGA-II minimised them: ``(-coverage, -dexterity, size)``."""
        return np.column_stack([-self.coverage, -self.dexterity, self.size_deviation])

    def rows(self) -> list[dict]:
        """One dict per member (CSV rows; lengths m, angles deg, labelled)."""
        out = []
        for i in range(len(self)):
            Dd = np.degrees(self.D[i])
            out.append({
                "h_m": float(self.x[i, 0]), "rb_m": float(self.x[i, 1]), "rp_m": float(self.x[i, 2]),
                "delta_deg": float(np.degrees(self.x[i, 3])),
                "coverage_sr": float(self.coverage[i]), "dexterity": float(self.dexterity[i]),
                "size_deviation_m": float(self.size_deviation[i]),
                "D_roll_deg": float(Dd[0]), "D_pitch_deg": float(Dd[1]), "D_yaw_deg": float(Dd[2]),
                "home_inverse_condition": float(self.home_inverse_condition[i]),
                "eq3_fitness": float(self.eq3_fitness[i]),
            })
        return out

    def summary(self) -> dict:
        """JSON-friendly dict."""
        return {
            "method": "nsga2", "seed": self.seed, "pop_size": self.pop_size, "generations": self.generations,
            "n_evals": self.n_evals, "grid_step_deg": math.degrees(self.grid_step),
            "min_yaw_range_deg": math.degrees(self.min_yaw_range),
            "bounds": {"h": list(self.bounds.h), "rb": list(self.bounds.rb), "rp": list(self.bounds.rp),
                       "delta_deg": [math.degrees(v) for v in self.bounds.delta]},
            "pareto": self.rows(), "history": [int(v) for v in self.history], "elapsed_s": float(self.elapsed),
        }


def _make_problem(lo, hi, evaluator: Evaluator, obj_kwargs: dict):
    from pymoo.core.problem import Problem

    class _SentryProblem(Problem):
        """Minimise (-coverage, -dexterity, size deviation) subject to three constraints."""

        def __init__(self):
            super().__init__(n_var=4, n_obj=3, n_ieq_constr=3, xl=lo, xu=hi)

        def _evaluate(self, X, out, *args, **kwargs):
            v = evaluator.map(objectives_array, X, min_chunk=1, **obj_kwargs)
            out["F"] = np.column_stack([-v[:, 0], -v[:, 1], v[:, 2]])
            out["G"] = v[:, 3:6]

    return _SentryProblem()


def nsga2(*, seed: int = 0, pop_size: int = DEFAULT_NSGA2_POP_SIZE, generations: int = DEFAULT_NSGA2_GENERATIONS,
          bounds: Bounds | dict | None = None, grid_step: float = DEFAULT_GRID_STEP,
          min_yaw_range: float = DEFAULT_MIN_YAW_RANGE, desired=PAPER_DESIRED, step: float = DEFAULT_STEP,
          refine_tol: float = DEFAULT_REFINE_TOL, base: Design | None = None, workers: int | None = None,
          scheduler: str | None = None, evaluator: Evaluator | None = None, progress=None) -> ParetoResult:
    """NSGA-II over ``(h, r_b, r_p, delta)``: Pareto set of coverage, dexterity and size (module docstring).

    Parameters
    ----------
    seed : int
        Seeds pymoo's generator; one seed, one Pareto set.
    pop_size : int >= 2 ; generations : int >= 1
        ``pop_size * generations`` evaluations (each a ``grid_step`` map and D-range walks; ~5e4
        poses at the defaults) may take at most ``MAX_POSE_CHECKS`` (5e8) poses.
    bounds : Bounds or mapping, optional
        Default :data:`~parawrist.optimize.bounds.NSGA2_BOUNDS` (delta in [-60, 60] deg).
    grid_step : float, rad
        Of the coarse workspace map (default 8 deg; at most 30 deg).
    min_yaw_range : float, rad
        Constraint ``D_yaw >= min_yaw_range`` (default 150 deg).
    desired : Desired or (h, rb, rp), m
    base, workers, scheduler, evaluator
        As for :func:`~parawrist.optimize.paper_ga`.
    progress : callable(generation, generations, n_nondominated), optional

    Returns
    -------
    ParetoResult
        Empty (k = 0) when no feasible design was found.
    """
    seed = seed_value(seed)
    pop_size = integer("pop_size", pop_size, 2, MAX_POPULATION)
    generations = integer("generations", generations, 1, MAX_GENERATIONS)
    bounds = Bounds.coerce(bounds)
    grid_step = map_step(grid_step, "grid_step")
    min_yaw_range = real_number("min_yaw_range", min_yaw_range)
    if not 0 <= min_yaw_range <= 2 * math.pi:
        raise ValueError(f"min_yaw_range: must lie in [0, 2 pi] rad, got {min_yaw_range!r}")
    desired = Desired.coerce(desired)
    step, refine_tol = walk_options(step, refine_tol)
    # pop_size designs a generation, then the final front (at most pop_size) once more
    check_walks(pop_size * (generations + 1), step, refine_tol, name="pop_size, generations",
                extra=_map_poses(EulerGrid.make(grid_step)),
                what=f"{pop_size} x {generations} evaluations (a {grid_step:.3g} rad map and D-range walks each)")
    base = default_base() if base is None else as_design(base, "base")
    if evaluator is not None:
        instance_of("evaluator", evaluator, Evaluator)
    callable_or_none("progress", progress)
    bounds.check_has_valid(base)
    if evaluator is not None and (workers is not None or scheduler is not None):
        raise ValueError("evaluator: give an evaluator or workers / scheduler, not both")

    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.callback import Callback
    from pymoo.operators.crossover.sbx import SBX
    from pymoo.operators.mutation.pm import PM
    from pymoo.operators.sampling.rnd import FloatRandomSampling
    from pymoo.optimize import minimize

    obj_kwargs = dict(base=base, grid_step=float(grid_step), desired=desired, min_yaw_range=float(min_yaw_range),
                      step=step, refine_tol=refine_tol)
    own = evaluator is None
    ev = Evaluator(workers, scheduler) if evaluator is None else evaluator
    t0 = time.perf_counter()
    history: list[int] = []

    class _Track(Callback):
        def notify(self, algorithm):
            opt = algorithm.opt
            n = int(np.sum(opt.get("CV")[:, 0] <= 0.0)) if len(opt) else 0
            history.append(n)
            if progress is not None:
                progress(algorithm.n_gen, generations, n)

    try:
        lo, hi = bounds.array()
        problem = _make_problem(lo, hi, ev, obj_kwargs)
        algorithm = NSGA2(pop_size=pop_size, sampling=FloatRandomSampling(), crossover=SBX(), mutation=PM(),
                          eliminate_duplicates=True)
        res = minimize(problem, algorithm, termination=("n_gen", generations), seed=seed, verbose=False,
                       callback=_Track())
        n_evals = int(res.algorithm.evaluator.n_eval)
        opt = res.algorithm.opt
        X = np.asarray(opt.get("X"), dtype=np.float64).reshape(-1, 4)
        CV = np.asarray(opt.get("CV"), dtype=np.float64).reshape(-1)
        X = X[CV <= 0.0]
        V = ev.map(objectives_array, X, min_chunk=1, **obj_kwargs) if len(X) else np.zeros((0, 10))
    finally:
        if own:
            ev.close()

    if len(X):
        Fmin = np.column_stack([-V[:, 0], -V[:, 1], V[:, 2]])
        keep = non_dominated(Fmin)
        X, V = X[keep], V[keep]
        order = np.lexsort((V[:, 2], -V[:, 1], -V[:, 0]))  # coverage desc, then dexterity desc, size asc
        X, V = X[order], V[order]
    designs = tuple(base.replace(h=float(x[0]), rb=float(x[1]), rp=float(x[2]), delta=float(x[3]),
                                 name=f"nsga2-{i}") for i, x in enumerate(X))
    eq3 = fitness_from_ranges(V[:, 6:9], X[:, :3], weights=PAPER_WEIGHTS, desired=desired) if len(X) \
        else np.zeros(0)
    return ParetoResult(
        x=readonly(X), designs=designs, coverage=readonly(V[:, 0]), dexterity=readonly(V[:, 1]),
        size_deviation=readonly(V[:, 2]), D=readonly(V[:, 6:9]), home_inverse_condition=readonly(V[:, 9]),
        eq3_fitness=readonly(eq3), seed=seed, pop_size=pop_size, generations=generations, n_evals=n_evals,
        grid_step=float(grid_step), min_yaw_range=float(min_yaw_range), bounds=bounds,
        history=np.array(history, dtype=int), elapsed=time.perf_counter() - t0,
    )


# ---------------------------------------------------------------------------- the twist delta
#: Twists of the default sweep, deg.
DELTA_SWEEP_DEG = (-60.0, -50.0, -40.0, -30.0, -20.0, -10.0, -5.0, 0.0, 5.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0)
#: Below this inverse condition number a pose counts as near-singular in the study (a 20:1 ratio of
#: the Jacobian's largest to smallest singular value: leg speeds / forces 20x the average).
NEAR_SINGULAR = 0.05


def _path_angles(n_per_segment: int = 40) -> np.ndarray:
    """Aim angles along the Tab. 2 path (straight segments between the points, roll 0.01 rad)."""
    P = TAB2_POINTS[:, :2]
    t = np.linspace(0.0, 1.0, n_per_segment, endpoint=False)
    pts = np.concatenate([P[i] + t[:, None] * (P[i + 1] - P[i]) for i in range(len(P) - 1)] + [P[-1:]])
    return aim_angles(pts[:, 0], pts[:, 1], roll=0.01)


def delta_study(design: Design | None = None, deltas=None, *, grid_step: float = DEFAULT_GRID_STEP,
                line_samples: int = 721) -> dict:
    """Measure what the twist delta does to a design's singular set and workspace.

    For each delta (the other fields of ``design``, default ``paper-optimized``):

    * ``home_inverse_condition``: at home (0 for delta = 0: the singular line of §6);
    * ``pitch_line_min_inverse_condition``: minimum over the old singular line
      ``roll = yaw = 0``, pitch over its D range (``line_samples`` samples);
    * ``untwist_inverse_condition``: at ``(0, 0, -delta)``, where yaw undoes the twist;
    * ``D_deg`` (roll, pitch, yaw), ``pointing_coverage_sr``, ``haar_fraction``
      (workspace volume / SO(3)), ``mean_inverse_condition`` (Haar-weighted over
      the workspace), ``near_singular_fraction`` (workspace nodes with inverse
      condition < :data:`NEAR_SINGULAR`), all on the ``grid_step`` map;
    * ``sentry_path_min_inverse_condition`` and ``sentry_path_feasible``: along
      the Tab. 2 intruder path (roll 0.01 rad).

    Returns
    -------
    dict of lists (one entry per delta; None where the twisted design is invalid)
    """
    design = Design.preset("paper-optimized") if design is None else as_design(design)
    if deltas is None:
        deltas = np.radians(DELTA_SWEEP_DEG)
    else:
        deltas = real_array("deltas", deltas)
        if deltas.ndim > 1:
            raise ValueError(f"deltas: expected a sequence of twists in rad, got shape {deltas.shape}")
        deltas = deltas.ravel()
        if not np.all(np.isfinite(deltas)) or np.any(np.abs(deltas) > MAX_ANGLE):
            raise ValueError(f"deltas: twists must be finite, within [-{MAX_ANGLE:g}, {MAX_ANGLE:g}] rad")
    grid_step = map_step(grid_step, "grid_step")
    line_samples = integer("line_samples", line_samples, 2, MAX_SCAN_POINTS)
    grid = EulerGrid.make(grid_step)
    # per twist: the D-range walks (1 deg, 1e-6 rad), the map and its dexterity, the line, the Tab. 2 path
    check_walks(deltas.size, DEFAULT_STEP, DEFAULT_REFINE_TOL, name="deltas, grid_step, line_samples",
                extra=_map_poses(grid) + line_samples + 2 * 441 + 2,
                what=f"{deltas.size} twists (a {grid_step:.3g} rad map, {line_samples} line samples and walks each)")
    qpath = _path_angles()
    keys = ("home_inverse_condition", "pitch_line_min_inverse_condition", "untwist_inverse_condition", "D_deg",
            "pointing_coverage_sr", "haar_fraction", "mean_inverse_condition", "near_singular_fraction",
            "sentry_path_min_inverse_condition", "sentry_path_feasible")
    out: dict = {"design": design.name, "h": design.h, "rb": design.rb, "rp": design.rp,
                 "grid_step_deg": math.degrees(grid_step), "near_singular": NEAR_SINGULAR,
                 "delta_deg": [float(v) for v in np.degrees(deltas)]}
    for k in keys:
        out[k] = []
    for dl in deltas:
        try:
            d = design.replace(delta=float(dl))
        except ValueError:
            for k in keys:
                out[k].append(None)
            continue
        lim = ranges_many([d])[0]
        p = np.linspace(lim[1, 0], lim[1, 1], line_samples)
        line = np.column_stack([np.zeros_like(p), p, np.zeros_like(p)])
        out["home_inverse_condition"].append(float(inverse_condition(d, np.zeros(3))))
        out["pitch_line_min_inverse_condition"].append(float(inverse_condition(d, line).min()))
        out["untwist_inverse_condition"].append(float(inverse_condition(d, np.array([0.0, 0.0, -dl]))))
        out["D_deg"].append([float(v) for v in np.degrees(lim[:, 1] - lim[:, 0])])
        m = workspace_map(d, grid=grid, workers=1)
        pts = grid.points(m.reachable)
        wt = np.cos(pts[:, 1])
        ic = inverse_condition(d, pts)
        out["pointing_coverage_sr"].append(m.pointing_coverage)
        out["haar_fraction"].append(m.haar_fraction)
        out["mean_inverse_condition"].append(float(np.sum(ic * wt) / np.sum(wt)))
        out["near_singular_fraction"].append(float(np.mean(ic < NEAR_SINGULAR)))
        out["sentry_path_min_inverse_condition"].append(float(inverse_condition(d, qpath).min()))
        out["sentry_path_feasible"].append(bool(feasible(d, qpath).ok.all()))
    return out


def delta_finding(study: dict | None = None, **kwargs) -> dict:
    """The finding on the twist delta, measured (:func:`delta_study`) and written up.

    Returns the study's numbers with one more key, ``text``: a short paragraph quoting them.
    """
    if study is None:
        return _delta_finding(delta_study(**kwargs))
    if not isinstance(study, Mapping):
        raise TypeError(f"study: expected the dict of delta_study, got {type(study).__name__}")
    try:
        return _delta_finding(study)
    except (KeyError, TypeError, IndexError, AttributeError) as exc:
        raise ValueError(f"study: not a delta_study result ({type(exc).__name__}: {exc})") from None


def _delta_finding(s: Mapping) -> dict:
    dd = np.array(s["delta_deg"])
    ok = [i for i, v in enumerate(s["home_inverse_condition"]) if v is not None]
    i0 = int(np.argmin(np.abs(dd)))
    if i0 not in ok:
        raise ValueError("study: the sweep needs delta = 0 with a valid design")
    pos = [i for i in ok if dd[i] > 0]
    cov = np.array([s["pointing_coverage_sr"][i] for i in ok])
    ib = ok[int(np.argmax(cov))]
    symmetric = all(
        j in ok and abs(s["pointing_coverage_sr"][i] - s["pointing_coverage_sr"][j]) < 1e-9
        for i in pos for j in [int(np.argmin(np.abs(dd + dd[i])))]
    )
    f = lambda k, i, spec=".3f": format(s[k][i], spec)  # noqa: E731
    D0, Db = s["D_deg"][i0], s["D_deg"][ib]
    lines = [
        f"Twist delta, measured on {s['design']} (h {s['h']:.4f} m, r_b {s['rb']:.4f} m, r_p {s['rp']:.4f} m; "
        f"{s['grid_step_deg']:g} deg workspace grid).",
        f"With delta = 0 the Jacobian is singular at home (inverse condition {f('home_inverse_condition', i0, '.2g')}) "
        f"and all along the pitch line roll = yaw = 0 (minimum {f('pitch_line_min_inverse_condition', i0, '.2g')}).",
    ]
    if pos:
        lines.append(
            "A twist lifts that line: home inverse condition "
            + ", ".join(f"{f('home_inverse_condition', i)} at {dd[i]:g} deg" for i in pos)
            + "; minimum over the pitch line "
            + ", ".join(f"{f('pitch_line_min_inverse_condition', i)} at {dd[i]:g} deg" for i in pos) + "."
        )
        lines.append(
            "It does not remove the singularity but moves it: at (0, 0, -delta), where yaw undoes the twist, the "
            "inverse condition is " + ", ".join(f"{f('untwist_inverse_condition', i, '.2g')}" for i in pos)
            + f" for the same twists, and the share of near-singular workspace nodes (inverse condition < "
            f"{s['near_singular']:g}) stays {min(s['near_singular_fraction'][i] for i in ok):.3f}-"
            f"{max(s['near_singular_fraction'][i] for i in ok):.3f} for every delta."
        )
    lines.append(
        f"The workspace volume hardly changes (Haar fraction {min(s['haar_fraction'][i] for i in ok):.4f}-"
        f"{max(s['haar_fraction'][i] for i in ok):.4f}); pointing coverage goes from "
        f"{f('pointing_coverage_sr', i0)} sr at delta = 0 to {f('pointing_coverage_sr', ib)} sr at "
        f"{dd[ib]:g} deg (best of the sweep), while the D ranges (roll, pitch, yaw) go from "
        f"({D0[0]:.1f}, {D0[1]:.1f}, {D0[2]:.1f}) deg to ({Db[0]:.1f}, {Db[1]:.1f}, {Db[2]:.1f}) deg."
    )
    feas = [i for i in ok if s["sentry_path_feasible"][i]]
    best_ic = lambda idx: max(idx, key=lambda i: (s["sentry_path_min_inverse_condition"][i], -abs(dd[i])))  # noqa: E731
    txt = ("On the Tab. 2 intruder path (roll 0.01 rad, yaw -34 to +74 deg) the smallest inverse condition is "
           f"{f('sentry_path_min_inverse_condition', i0, '.2g')} at delta = 0")
    if feas:
        ip = best_ic(feas)
        txt += (f", and at best {f('sentry_path_min_inverse_condition', ip, '.2g')} (delta = {dd[ip]:g} deg) "
                "among the twists whose path stays feasible")
    ia = best_ic(ok)
    if not s["sentry_path_feasible"][ia]:
        txt += (f"; the twist that keeps the path farthest from the singular set ({dd[ia]:g} deg, "
                f"{f('sentry_path_min_inverse_condition', ia)}) makes the path need legs outside the stroke with "
                "this h, r_b, r_p, so delta has to be chosen together with them (NSGA-II)")
    lines.append(txt + ".")
    if symmetric:
        lines.append("Coverage is symmetric in the sign of delta.")
    return {**s, "text": " ".join(lines)}
