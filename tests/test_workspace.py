"""Feasibility (paper §5) and workspace maps: hand-built cases, brute-force references."""

import math
from collections import deque

import numpy as np
import pytest

import parawrist as pw
from parawrist.workspace import EulerGrid, joint_angles, segment_distance
from parawrist.workspace.maps import _home_component


def _brute_segment_distance(p, q, r, s, n=400):
    t = np.linspace(0, 1, n)[:, None]
    A = p + t * (q - p)
    B = r + t * (s - r)
    return np.min(np.linalg.norm(A[:, None] - B[None], axis=-1))


def test_segment_distance_against_brute_force(rng):
    for _ in range(200):
        p, q, r, s = rng.normal(size=(4, 3))
        exact = segment_distance(p, q, r, s)
        brute = _brute_segment_distance(p, q, r, s)
        # sampling overestimates by at most half a sample spacing times the segment lengths
        tol = 0.5 * (np.linalg.norm(q - p) + np.linalg.norm(s - r)) / 399
        assert exact <= brute + 1e-12
        assert brute - exact <= tol


def test_segment_distance_special_cases():
    z = np.zeros(3)
    ex, ey = np.eye(3)[0], np.eye(3)[1]
    assert segment_distance(z, ex, ey, ey + ex) == pytest.approx(1.0)  # parallel
    assert segment_distance(z, ex, 2 * ex, 3 * ex) == pytest.approx(1.0)  # collinear, disjoint
    assert segment_distance(z, z, ey, ey) == pytest.approx(1.0)  # two points
    assert segment_distance(-ex, ex, -ey + 0.5 * np.eye(3)[2], ey + 0.5 * np.eye(3)[2]) == pytest.approx(0.5)
    with pytest.raises(ValueError):
        segment_distance(z, [np.nan, 0, 0], ey, ex)


def _tubes(design, q):
    g = pw.leg_geometry(design, q)
    segs = []
    for i in range(3):
        a = design.a[i]
        s = g.s[i]
        segs.append(((a, a + design.cylinder_length * s, design.cylinder_outer_radius),
                     (a + (g.d[i] - design.piston_length) * s, a + g.d[i] * s, design.piston_outer_radius)))
    return segs


def _leg_leg_and_mast_gaps(design, q):
    segs = _tubes(design, q)
    legleg = min(_brute_segment_distance(u[0], u[1], v[0], v[1]) - u[2] - v[2]
                 for i in range(3) for j in range(i + 1, 3) for u in segs[i] for v in segs[j])
    mast = min(_brute_segment_distance(u[0], u[1], np.zeros(3), design.p) - u[2] - design.mast_radius
               for i in range(3) for u in segs[i])
    return legleg, mast


def test_home_is_feasible_for_every_preset(preset):
    f = pw.feasible(preset, [0, 0, 0])
    assert f.ok and f.stroke and f.joint_angle and f.collision and f.clearance > 0


def test_over_extended_leg_fails_stroke_only(optimized):
    q = np.array([0.0, 0.25, 0.0])
    legs = pw.ik(optimized, q)
    assert legs.max() > optimized.home_leg_length
    tight = optimized.replace(stroke=(0.170, legs.max() - 1e-4))
    f = pw.feasible(tight, q)
    assert not f.stroke and f.joint_angle and f.collision and not f.ok
    loose = optimized.replace(stroke=(0.170, legs.max() + 1e-4))
    assert pw.feasible(loose, q).ok


def test_tilted_leg_fails_reduced_beta(optimized):
    q = np.array([0.2, -0.1, 0.3])
    alpha = joint_angles(optimized, q)
    # hand check of the paper's formula for leg 1 against the base normal
    g = pw.leg_geometry(optimized, q)
    assert alpha[0, 0] == pytest.approx(math.pi / 2 - math.asin(abs(g.L[0, 2]) / g.d[0]))
    base_max, plat_max = alpha[:, 0].max(), alpha[:, 1].max()
    f = pw.feasible(optimized.replace(beta=(base_max - 1e-3, math.pi / 2)), q)
    assert not f.joint_angle and f.stroke and not f.ok
    f = pw.feasible(optimized.replace(beta=(math.pi / 2, plat_max - 1e-3)), q)
    assert not f.joint_angle
    assert pw.feasible(optimized.replace(beta=(base_max + 1e-3, plat_max + 1e-3)), q).joint_angle


def _find_collision(design, rng, kind):
    q = rng.uniform([-1.0, -1.0, -math.pi], [1.0, 1.0, math.pi], (200_000, 3))
    f = pw.feasible(design, q)
    for k in np.flatnonzero(~f.collision)[:200]:
        legleg, mast = _leg_leg_and_mast_gaps(design, q[k])
        if kind == "legs" and legleg < -1e-3 and mast > 1e-3:
            return q[k], f.clearance[k], legleg
        if kind == "mast" and mast < -1e-3 and legleg > 1e-3:
            return q[k], f.clearance[k], mast
    raise AssertionError(f"no {kind} collision found")


def test_two_legs_crossing_is_a_collision(optimized, rng):
    q, clearance, brute = _find_collision(optimized, rng, "legs")
    assert clearance == pytest.approx(brute, abs=2e-4)  # exact gap vs dense sampling
    f = pw.feasible(optimized, q)
    assert not f.collision and not f.ok


def test_leg_hitting_the_mast_is_a_collision(optimized, rng):
    q, clearance, brute = _find_collision(optimized, rng, "mast")
    assert clearance == pytest.approx(brute, abs=2e-4)
    assert not pw.feasible(optimized, q).collision


def test_pure_yaw_half_turn_hits_the_mast():
    # Hand-built: at yaw = 180 deg every leg of paper-initial (rb = rp) passes through the mast axis.
    d = pw.Design.preset("paper-initial")
    _, mast = _leg_leg_and_mast_gaps(d, [0, 0, math.pi])
    assert mast < 0
    assert not pw.feasible(d, [0, 0, math.pi]).collision


def test_feasible_batch_shapes(optimized, rng):
    q = rng.uniform(-0.5, 0.5, (4, 6, 3))
    f = pw.feasible(optimized, q)
    assert f.ok.shape == (4, 6) and f.clearance.shape == (4, 6)
    assert np.array_equal(f.ok, f.stroke & f.joint_angle & f.collision)
    assert pw.feasible(optimized, q[2, 3]).ok == f.ok[2, 3]
    with pytest.raises(ValueError, match="q"):
        pw.feasible(optimized, [0, np.nan, 0])


# ---------------------------------------------------------------- maps
def test_home_component_excludes_an_island_and_wraps():
    grid = EulerGrid.make(math.radians(30))
    ok = np.zeros(grid.shape, dtype=bool)
    hr, hp, hy = grid.home_index
    ok[hr - 1:hr + 2, hp, hy] = True  # the home blob
    ok[hr, hp, 0] = ok[hr, hp, -1] = True  # a blob across the yaw seam (-180 / +150 deg)...
    ok[hr, hp, 1] = True
    ok[0, 0, 3] = True  # ...and an island
    comp = _home_component(ok, grid)
    assert comp[hr, hp, hy] and comp[hr + 1, hp, hy]
    assert not comp[0, 0, 3] and not comp[hr, hp, 0]
    ok[hr, hp, hy + 1:] = True  # now join the seam blob to home along yaw
    comp = _home_component(ok, grid)
    assert comp[hr, hp, 0] and comp[hr, hp, 1]  # reached through the +180 = -180 seam
    assert not comp[0, 0, 3]


def _bfs_component(ok, start, wrap):
    seen = np.zeros_like(ok)
    seen[start] = True
    dq = deque([start])
    sh = ok.shape
    while dq:
        c = dq.popleft()
        for ax in range(3):
            for dlt in (-1, 1):
                n = list(c)
                n[ax] += dlt
                if wrap[ax]:
                    n[ax] %= sh[ax]
                elif not 0 <= n[ax] < sh[ax]:
                    continue
                n = tuple(n)
                if ok[n] and not seen[n]:
                    seen[n] = True
                    dq.append(n)
    return seen


def test_workspace_map_matches_an_independent_flood_fill(optimized):
    m = pw.workspace_map(optimized, math.radians(6))
    ref = _bfs_component(m.feasible, m.grid.home_index, (True, False, True))
    assert np.array_equal(m.reachable, ref)
    assert m.reachable.sum() < m.feasible.sum()  # paper-optimized has feasible islands out of reach
    # every node's feasibility agrees with the public check
    pts = m.grid.points()
    assert np.array_equal(pw.feasible(optimized, pts).ok.reshape(m.grid.shape), m.feasible)


def test_workspace_map_threads_agree_and_progress(optimized):
    calls = []
    m1 = pw.workspace_map(optimized, math.radians(8), workers=1)
    m2 = pw.workspace_map(optimized, math.radians(8), workers=2, progress=lambda d, t: calls.append((d, t)))
    assert np.array_equal(m1.reachable, m2.reachable)
    assert calls and calls[-1][0] == calls[-1][1]


def test_workspace_metrics_basic(optimized):
    m = pw.workspace_map(optimized, math.radians(5))
    assert 0 < m.reachable_fraction < 1 and 0 < m.haar_fraction < 1
    assert 0 < m.pointing_coverage < 4 * math.pi
    full = EulerGrid.make(math.radians(5))
    assert m.grid.shape == full.shape and full.home_index == (36, 18, 36)


def _independent_ok(design, q):
    """Feasibility from first principles: stroke and joint angles in NumPy, collisions by dense sampling."""
    g = pw.leg_geometry(design, q)
    if np.any(g.d < design.stroke[0]) or np.any(g.d > design.stroke[1]):
        return False
    nrm = (np.array([0.0, 0.0, 1.0]), g.R[:, 2])
    for j in range(2):
        alpha = np.pi / 2 - np.arcsin(np.clip(np.abs(g.s @ nrm[j]), 0, 1))
        if np.any(alpha > design.beta[j]):
            return False
    legleg, mast = _leg_leg_and_mast_gaps(design, q)
    return legleg > 0 and mast > 0


def test_d_range_limits_checked_from_first_principles(preset):
    # The walk's last feasible angle passes an independent check and one step further fails it.
    step = math.radians(0.5)
    r = pw.angle_ranges(preset, step=step, refine_tol=0.0)
    for i, k in enumerate(("roll", "pitch", "yaw")):
        top = math.pi / 2 if k == "pitch" else math.pi
        for j, sign in ((0, -1), (1, 1)):
            lim = r[k][j]
            q = np.zeros(3)
            q[i] = lim
            assert _independent_ok(preset, q), (k, sign, lim)
            if abs(lim) + step <= top:
                q[i] = lim + sign * step
                assert not _independent_ok(preset, q), (k, sign, lim)


def test_d_ranges_against_an_independent_scan(preset):
    # Walk each angle from home at 0.25 deg with pw.feasible until it fails.
    step = math.radians(0.25)
    r = pw.angle_ranges(preset, step=step, refine_tol=0.0)
    for i, k in enumerate(("roll", "pitch", "yaw")):
        for sign, j in ((1, 1), (-1, 0)):
            top = math.pi / 2 if k == "pitch" else math.pi
            x = np.arange(0, top + 1e-12, step)
            q = np.zeros((x.size, 3))
            q[:, i] = sign * x
            ok = pw.feasible(preset, q).ok
            last = x[np.argmin(ok) - 1] if not ok.all() else x[-1]
            assert r[k][j] == pytest.approx(sign * last, abs=1e-9), (k, sign)
    refined = pw.angle_ranges(preset, step=step, refine_tol=1e-9)
    for i, k in enumerate(("roll", "pitch", "yaw")):
        assert abs(refined[k][1] - r[k][1]) < step and refined["D"][i] >= r["D"][i]


def test_bad_grid_and_unreachable_home(optimized):
    with pytest.raises(ValueError, match="step"):
        pw.workspace_map(optimized, 0.0)
    with pytest.raises(ValueError, match="step"):
        EulerGrid.make(math.radians(45))
    with pytest.raises(pw.UnreachableError, match="home"):
        pw.workspace_map(optimized.replace(beta=(0.05, math.pi / 2)), math.radians(10))


@pytest.mark.parametrize(("kw", "name"), [({"step": 1e-17}, "step"), ({"step": 1e-7}, "step"),
                                          ({"refine_tol": 1e-13}, "refine_tol"), ({"refine_tol": 1e-308}, "refine_tol"),
                                          ({"step": None}, "step"), ({"refine_tol": True}, "refine_tol")])
def test_angle_ranges_refuses_unbounded_work(kw, name):
    """Issue 9 section 1: a step or tolerance that would make the walk unbounded is refused by name."""
    with pytest.raises(ValueError, match=f"^{name}:"):
        pw.angle_ranges(pw.Design.preset("paper-optimized"), **kw)


def test_segment_distance_of_far_points_is_finite():
    d = segment_distance([1e308, 1e308, 1e308], [1, 0, 0], [0, 1, 0.5], [1, 1, 0.5])
    assert np.isfinite(d) and d >= 0.0


def test_segment_distance_exact_at_extreme_magnitudes():
    # the closed form squares coordinates: tiny and huge inputs are rescaled by a power of two first
    for s in (1e-200, 1e-120, 1.0, 1e120, 1e200):
        d = pw.workspace.segment_distance([0, 0, 0], [s, 0, 0], [0, s, 0], [s, s, 0])
        assert d == s
