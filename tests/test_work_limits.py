"""Work limits (issue 17, "runaways"): every entry point whose work the caller sets estimates it and
refuses, at once, what it cannot finish, saying what and how much.

Each case below would run for hours or exhaust the memory; it must raise a ``ValueError`` within
:data:`IMMEDIATE` seconds whose message names the argument, the estimated amount and the cap.  The
caps and their reasons are in :mod:`parawrist.tolerances` (``MAX_MAP_NODES``, ``MAX_POSE_CHECKS``,
``ANN_MAX_WORK``, ``ANN_MAX_ACTIVATIONS``, ``MAX_SIM_STEPS``).  The second half checks that the
estimates are right and that the paper-sized runs stay well inside the caps.
"""

from __future__ import annotations

import math
import re
import time

import numpy as np
import pytest

import parawrist as pw
from parawrist import tolerances as tol
from parawrist.optimize.fitness import DEFAULT_REFINE_TOL, DEFAULT_STEP
from parawrist.workspace.maps import EulerGrid, check_walks, grid_nodes, map_step, walk_poses

#: A refusal is an estimate and a comparison: far below a second (the calls that would run take hours).
IMMEDIATE = 1.0

D = pw.Design.preset("paper-optimized")
LEGS = pw.ik(D, [0.1, -0.05, 0.2])
BIG_GRID = EulerGrid(1e-3, np.zeros(2000), np.zeros(2000), np.zeros(2000))  # built by hand, not by make()

# (id, call, names the message must name, the cap it must quote)
RUNAWAYS = [
    ("workspace_map-step-0.005", lambda: pw.workspace_map(D, 0.005), ("step",), tol.MAX_MAP_NODES),
    ("workspace_map-grid-by-hand", lambda: pw.workspace_map(D, grid=BIG_GRID), ("grid",), tol.MAX_MAP_NODES),
    ("EulerGrid.make-small-box", lambda: EulerGrid.make(1e-3, roll_max=0.5), ("step",), tol.MAX_MAP_NODES),
    ("ranges_many-1000-designs-1e-6", lambda: pw.workspace.ranges_many([D] * 1000, step=1e-6), ("designs", "step"),
     tol.MAX_POSE_CHECKS),
    ("fitness-2000-designs", lambda: pw.optimize.fitness([D] * 2000, step=1e-5), ("designs", "step"),
     tol.MAX_POSE_CHECKS),
    ("fitness_array-1e5-rows", lambda: pw.optimize.fitness_array(np.tile([0.25, 0.11, 0.135], (100_000, 1)), step=1e-5),
     ("X", "step"), tol.MAX_POSE_CHECKS),
    ("ranges_array-1e5-rows", lambda: pw.optimize.ranges_array(np.tile([0.25, 0.11, 0.135], (100_000, 1)), step=1e-5),
     ("X", "step"), tol.MAX_POSE_CHECKS),
    ("paper_ga-max-pop-gen", lambda: pw.optimize.paper_ga(pop_size=10_000, generations=100_000),
     ("pop_size", "generations"), tol.MAX_POSE_CHECKS),
    ("nsga2-1000x1000", lambda: pw.optimize.nsga2(pop_size=1000, generations=1000), ("pop_size", "generations"),
     tol.MAX_POSE_CHECKS),
    ("objectives_array-1e4-rows", lambda: pw.optimize.objectives_array(np.tile([0.25, 0.11, 0.135, 0.0], (10_000, 1))),
     ("X", "grid_step"), tol.MAX_POSE_CHECKS),
    ("delta_study-1e4-twists", lambda: pw.optimize.delta_study(D, np.linspace(-0.5, 0.5, 10_000)), ("deltas",),
     tol.MAX_POSE_CHECKS),
    ("compare_designs-50-at-1deg", lambda: pw.workspace.compare_designs({str(i): D for i in range(50)}, math.radians(1)),
     ("designs", "step"), tol.MAX_POSE_CHECKS),
    ("stroke_sensitivity-20x20", lambda: pw.workspace.stroke_sensitivity(
        step=math.radians(2), stroke_min=np.linspace(0.16, 0.2, 20), stroke_max=np.linspace(0.3, 0.4, 20)),
     ("stroke_min", "stroke_max"), tol.MAX_POSE_CHECKS),
    ("train_ann-200-per-axis", lambda: pw.train_ann(D, n_per_axis=200), ("n_per_axis",), tol.ANN_MAX_WORK),
    ("train_ann-wide-layers", lambda: pw.train_ann(D, n_per_axis=100, hidden=(10_000, 10_000), max_iter=1),
     ("n_per_axis",), tol.ANN_MAX_WORK),
    ("train_ann-activations", lambda: pw.train_ann(D, n_per_axis=200, hidden=(20,), max_iter=1), ("hidden",),
     tol.ANN_MAX_ACTIVATIONS),
    ("find_singularities-max_grid_points", lambda: pw.find_singularities(D, step=1e-4, max_grid_points=10**12),
     ("max_grid_points",), tol.MAX_MAP_NODES),
    ("singular_curve-1000-pitches", lambda: pw.singular_curve(D, np.linspace(-1, 1, 1000), n_directions=1000,
                                                              n_radii=1000), ("pitch",), tol.MAX_POSE_CHECKS),
    ("fk_track-2e8-steps", lambda: pw.fk_track(D, np.broadcast_to(LEGS, (200_000_001, 3)), [0.1, -0.05, 0.2]),
     ("legs",), tol.MAX_SIM_STEPS),
    ("reach_track-2e8-samples", lambda: pw.workspace.reach.reach_track(D, np.broadcast_to([1.0, 0.0, 0.3],
                                                                                          (200_000_001, 3))),
     ("los",), tol.MAX_SIM_STEPS),
]


@pytest.mark.parametrize(("fn", "names", "cap"), [pytest.param(f, n, c, id=i) for i, f, n, c in RUNAWAYS])
def test_runaway_is_refused_at_once(fn, names, cap):
    t0 = time.perf_counter()
    with pytest.raises(ValueError) as info:
        fn()
    elapsed = time.perf_counter() - t0
    msg = str(info.value)
    assert elapsed < IMMEDIATE, f"refused only after {elapsed:.2f} s: {msg}"
    head = msg.split(":", 1)[0]
    assert any(re.search(rf"\b{re.escape(n)}\b", head) for n in names), f"does not name {names}: {msg}"
    assert f"at most {cap:.3g}" in msg, f"does not quote the cap {cap:.3g}: {msg}"
    # how much: the estimate, larger than the cap, with its unit
    amounts = [float(m) for m in re.findall(r"is (\d[\d.e+]*) (?:poses|nodes|steps|samples|weight updates|"
                                            r"activations)", msg)]
    assert amounts and amounts[0] > cap, f"does not say how much: {msg}"


SMALL_STEPS = [
    ("angle_ranges-step-1e-17", lambda: pw.angle_ranges(D, step=1e-17), "step", "poses a design"),
    ("angle_ranges-refine_tol-1e-17", lambda: pw.angle_ranges(D, refine_tol=1e-17), "refine_tol", "never ends"),
    ("fk_geometric-step-1e-4", lambda: pw.fk_geometric(D, LEGS, step=1e-4), "step", "distance checks"),
]


@pytest.mark.parametrize(("fn", "name", "why"), [pytest.param(f, n, w, id=i) for i, f, n, w in SMALL_STEPS])
def test_step_below_its_bound_says_why(fn, name, why):
    """Steps below a fixed bound: the message gives the range and what the step would cost."""
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=rf"^{name}: must lie in") as info:
        fn()
    assert time.perf_counter() - t0 < IMMEDIATE
    assert why in str(info.value)


# -------------------------------------------------------------------------------------------- the estimates
@pytest.mark.parametrize("deg", [30.0, 8.0, 2.0, 1.0, 0.7])
def test_grid_estimate_bounds_the_grid(deg):
    step = math.radians(deg)
    nodes = math.prod(EulerGrid.make(step).shape)
    assert nodes <= grid_nodes(step) <= 1.2 * nodes  # the +pi nodes of the periodic axes are counted


def test_map_cap_boundary_is_the_step_the_message_gives():
    with pytest.raises(ValueError) as info:
        map_step(0.005)
    finest = float(re.search(r"step >= ([\d.e-]+) rad", str(info.value)).group(1))
    assert "9.95e+08 nodes" in str(info.value) and "GB" in str(info.value)
    assert map_step(finest) == finest  # the step the message offers is accepted ...
    with pytest.raises(ValueError, match="step"):
        map_step(0.99 * finest)  # ... and a finer one is not
    assert math.prod(EulerGrid.make(finest).shape) <= tol.MAX_MAP_NODES


def test_walk_estimate():
    """Six walks from home to the limits, plus the bisections: about 1000 poses at the 1 deg default."""
    assert walk_poses(math.radians(1.0)) == pytest.approx(2 * 2.5 * 180 + 6)
    refined = walk_poses(math.radians(1.0), 1e-6)
    assert 1000 < refined < 1100
    assert walk_poses(1e-6) == pytest.approx(2 * 2.5 * math.pi / 1e-6, rel=1e-6)


def test_paper_sized_runs_are_inside_the_caps():
    """The defaults and the paper's runs are far from every cap (they are not refused)."""
    check_walks(3 * 200 + 3, DEFAULT_STEP, DEFAULT_REFINE_TOL)  # the paper's GA: 3 x 200
    check_walks(24 * 26, DEFAULT_STEP, DEFAULT_REFINE_TOL, extra=2 * grid_nodes(math.radians(8)))  # NSGA-II
    assert 86 * (grid_nodes(math.radians(2)) + walk_poses(math.radians(2), 1e-6)) < tol.MAX_POSE_CHECKS  # stroke sweep
    assert grid_nodes(math.radians(1)) < tol.MAX_MAP_NODES / 4  # the 1 deg map of the CLI
    assert map_step(math.radians(0.62)) == math.radians(0.62)


def test_one_design_at_the_smallest_step_is_allowed():
    """The fixed step bound (1e-6 rad) is the binding one for one design: ~1.6e7 poses, inside the cap."""
    check_walks(1, tol.MIN_ANGLE_STEP, tol.MIN_REFINE_TOL)
    with pytest.raises(ValueError, match=r"designs, step: 100 D-range walks"):
        check_walks(100, tol.MIN_ANGLE_STEP, tol.MIN_REFINE_TOL, name="designs, step")
