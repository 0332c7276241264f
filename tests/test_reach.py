"""Reachability of a line of sight with any roll, and the nearest feasible orientation."""

import math

import numpy as np
import pytest

import parawrist as pw
from parawrist.rotations import rotation
from parawrist.workspace import nearest_feasible, reachable
from parawrist.workspace.reach import reach_track

MARGIN = 0.002
DESIGNS = {
    "paper-optimized": pw.Design.preset("paper-optimized"),
    "paper-initial": pw.Design.preset("paper-initial"),
    "twisted": pw.Design.preset("paper-optimized", delta=0.35),
}


def _with_margin(d, m=MARGIN):
    return d.replace(stroke=(d.stroke[0] + m, d.stroke[1] - m))


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _along(u, roll):
    """Euler angles ``(roll, pitch, yaw)`` pointing the barrel along unit vectors u (N, 3), every roll."""
    pitch = np.arctan2(-u[:, 2], np.hypot(u[:, 0], u[:, 1]))
    yaw = np.arctan2(u[:, 1], u[:, 0])
    return np.stack(np.broadcast_arrays(roll[None, :], pitch[:, None], yaw[:, None]), axis=-1)


def _barrel(q):
    return rotation(q)[..., :, 0]


def _angle(a, b):
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


@pytest.mark.parametrize("name", list(DESIGNS))
def test_against_brute_force_over_roll(name):
    d = DESIGNS[name]
    rng = np.random.default_rng(7)
    u = _unit(rng.normal(size=(600, 3)))
    r = reachable(d, u * rng.uniform(0.1, 10.0, (600, 1)))  # any nonzero vectors
    roll = np.radians(np.arange(-180.0, 180.0, 0.25))
    brute = pw.feasible(_with_margin(d), _along(u, roll)).ok.any(axis=1)
    # every reported orientation is feasible and points along the line of sight
    assert pw.feasible(_with_margin(d), r.q[r.ok]).ok.all()
    assert np.all(_angle(_barrel(r.q[r.ok]), u[r.ok]) < 1e-12)
    assert np.all(r.error[r.ok] == 0.0)
    # brute-force reachable ones are found (arcs of >= 0.25 deg)
    assert np.array_equal(r.ok | brute, r.ok)
    assert 0.1 < r.ok.mean() < 0.9


def test_analytic_cases():
    for d in DESIGNS.values():
        r = reachable(d, [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 0.0, 1.0]])
        assert r.ok.tolist() == [True, False, False]  # home direction; along the mast (down and up)
        np.testing.assert_array_equal(r.q[0], [0.0, 0.0, 0.0])  # the preferred roll 0 is feasible
        assert r.error[1] == math.pi  # not searched
    # the preferred roll is kept when feasible, else the nearest feasible one is taken
    d = DESIGNS["paper-optimized"]
    r = reachable(d, [1.0, 0.0, 0.0], roll=0.01)
    assert r.q.tolist() == [0.01, 0.0, 0.0] and r.q.shape == (3,)


def test_margin_monotone():
    d = DESIGNS["paper-optimized"]
    u = _unit(np.random.default_rng(3).normal(size=(2000, 3)))
    prev = None
    for m in (0.0, 0.002, 0.005, 0.01, 0.02):
        ok = reachable(d, u, margin=m).ok
        if prev is not None:
            assert not np.any(ok & ~prev)
        prev = ok
    assert prev.sum() < reachable(d, u, margin=0.0).ok.sum()


def test_roll_preference_and_workers():
    d = DESIGNS["twisted"]
    u = _unit(np.random.default_rng(5).normal(size=(500, 3)))
    r1 = reachable(d, u, roll=0.3)
    r2 = reachable(d, u, roll=np.full(500, 0.3), workers=2)
    np.testing.assert_array_equal(r1.ok, r2.ok)
    np.testing.assert_array_equal(r1.q, r2.q)
    # the chosen roll is the feasible grid roll nearest the preference
    roll = 0.3 + np.radians(np.arange(-180.0, 180.0, 1.0))
    f = pw.feasible(_with_margin(d), _along(u, roll)).ok
    dist = np.abs(roll - 0.3)
    best = np.where(f, dist[None, :], np.inf).min(axis=1)
    got = np.abs(r1.q[:, 0] - 0.3)
    ok = r1.ok & np.isfinite(best)
    assert np.all(got[ok] <= best[ok] + 1e-9)


@pytest.mark.parametrize("name", ["paper-optimized", "twisted"])
def test_nearest_feasible_against_brute_force(name):
    d = DESIGNS[name]
    dm = _with_margin(d)
    rng = np.random.default_rng(11)
    u = _unit(rng.normal(size=(200, 3)))
    first = reachable(d, u)
    near = nearest_feasible(d, u)
    assert np.all(near.error[first.ok] == 0.0)
    np.testing.assert_array_equal(near.q[first.ok], first.q[first.ok])
    assert pw.feasible(dm, near.q).ok.all()
    np.testing.assert_allclose(near.error, _angle(_barrel(near.q), u), atol=1e-9)
    # brute force: a 2 deg grid of the Euler box, then a fine grid around its best point
    step = math.radians(2.0)
    g = np.arange(-math.pi, math.pi, step)
    gp = np.arange(-math.pi / 2, math.pi / 2 + 1e-9, step)
    Q = np.stack(np.meshgrid(g, gp, g, indexing="ij"), axis=-1).reshape(-1, 3)
    Q = Q[pw.feasible(dm, Q).ok]
    B = _barrel(Q)
    idx = np.where(~first.ok)[0][:6]
    assert idx.size == 6
    for i in idx:
        e = _angle(B, u[i])
        q0 = Q[np.argmin(e)]
        fine = np.radians(np.arange(-2.5, 2.51, 0.1))
        local = q0 + np.stack(np.meshgrid(fine, fine, fine, indexing="ij"), axis=-1).reshape(-1, 3)
        local = local[pw.feasible(dm, local).ok]
        brute = min(e.min(), _angle(_barrel(local), u[i]).min())
        assert near.error[i] <= brute + math.radians(0.1), (i, math.degrees(near.error[i]), math.degrees(brute))
        # and no feasible orientation near the answer does better (the search found a minimum)
        P = near.q[i] + rng.uniform(-1.0, 1.0, (20000, 3)) * np.radians([6.0, 3.0, 3.0])
        P = P[pw.feasible(dm, P).ok]
        assert _angle(_barrel(P), u[i]).min() >= near.error[i] - math.radians(0.1)


@pytest.mark.parametrize("los, word", [
    ([0.0, 0.0, 0.0], "los"), ([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]], "los"), ([np.nan, 0.0, 1.0], "los"),
    ([np.inf, 0.0, 1.0], "los"), ([1.0, 0.0], "los"), (5.0, "los"), ("x", "los"),
])
def test_bad_los(los, word):
    with pytest.raises(ValueError, match=rf"\b{word}\b"):
        reachable(DESIGNS["paper-optimized"], los)


def test_bad_other_arguments():
    d = DESIGNS["paper-optimized"]
    with pytest.raises(TypeError, match=r"\bdesign\b"):
        reachable("paper-optimized", [1.0, 0.0, 0.0])
    with pytest.raises(TypeError, match=r"\bdesign\b"):
        nearest_feasible(None, [1.0, 0.0, 0.0])
    for kw, word in (({"margin": -1e-3}, "margin"), ({"margin": 0.08}, "margin"), ({"margin": np.nan}, "margin"),
                     ({"roll": np.nan}, "roll"), ({"roll": [0.0, 1.0]}, "roll"), ({"roll_step": 0.0}, "roll_step"),
                     ({"search_step": 1e-9}, "search_step"), ({"nearest": 1}, "nearest"), ({"workers": 0}, "workers")):
        with pytest.raises(ValueError, match=rf"\b{word}\b"):
            reachable(d, [1.0, 0.0, 0.0], **kw)
    # extreme but valid magnitudes
    assert reachable(d, [1e300, 0.0, 0.0]).ok and reachable(d, [1e-310, 0.0, 0.0]).ok
    assert reachable(d, np.zeros((0, 3))).ok.shape == (0,)


@pytest.mark.parametrize("name", ["paper-optimized", "twisted"])
def test_reach_track_against_reachable_and_nearest(name):
    """The warm-started sequence search (``reach_track``) against the batch functions on a seeded random
    walk of lines of sight (0.3 deg steps, round the vertical at 0.15 deg a step): the same
    reachability, feasible answers, errors never worse than the cold search by more than 0.02 deg
    where the aim can move to that one's point along a feasible straight path."""
    d = DESIGNS[name]
    rng = np.random.default_rng(17)
    yaw = np.radians(0.15) * np.arange(1500) + np.cumsum(rng.normal(size=1500)) * math.radians(0.3)
    pitch = np.cumsum(rng.normal(size=1500)) * math.radians(0.3)  # a random walk of the elevation
    u = np.stack([np.cos(yaw) * np.cos(pitch), np.sin(yaw) * np.cos(pitch), -np.sin(pitch)], axis=-1)
    tr = reach_track(d, u, refine_every=5, global_every=20)  # (a cold check every 20 samples: the contract below)
    np.testing.assert_array_equal(tr.ok, reachable(d, u).ok)
    assert pw.feasible(_with_margin(d), tr.q).ok.all()
    np.testing.assert_allclose(tr.error, _angle(_barrel(tr.q), u), atol=1e-9)
    out = np.flatnonzero(~tr.ok)
    assert out.size > 50
    k = out[::10]
    cold = nearest_feasible(d, u[k])
    # the contract: the aim moves to a nearer point only along a feasible straight Euler path (the
    # roll the short way, the yaw the short or the long way round); where such a path to the cold
    # search's point exists from the aim a sample before, the aim is no worse than it by 0.02 deg
    s = np.linspace(0.0, 1.0, 400)[:, None]
    movable = np.zeros(k.size, dtype=bool)
    for j, (qa, qb) in enumerate(zip(tr.q[k - 1], cold.q)):
        dq = np.angle(np.exp(1j * (qb - qa)))
        dq[1] = qb[1] - qa[1]
        for dy in (dq[2], dq[2] - 2.0 * math.pi * np.sign(dq[2])):
            path = qa + s * np.array([dq[0], dq[1], dy])
            movable[j] |= bool(pw.feasible(_with_margin(d), path).ok.all())
    assert movable.sum() >= 10
    assert np.all(tr.error[k][movable] <= cold.error[movable] + math.radians(0.02)), \
        np.degrees(tr.error[k] - cold.error)[movable].max()
