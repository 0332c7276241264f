"""Reachability benchmarks: the roll scan per line of sight and the nearest-feasible search.

Target: >= 1e5 lines of sight/s for a batch (``parawrist.workspace.reachable``), against a brute
force over roll (every 1 deg roll checked with ``pw.feasible`` in NumPy) measured in the same run.
"""

from __future__ import annotations

import numpy as np

import parawrist as pw
from parawrist.workspace import nearest_feasible, reachable

from ._util import best_time, row


def _brute(design, u, margin=0.002):
    dm = design.replace(stroke=(design.stroke[0] + margin, design.stroke[1] - margin))
    roll = np.radians(np.arange(-180.0, 180.0, 1.0))
    pitch = np.arctan2(-u[:, 2], np.hypot(u[:, 0], u[:, 1]))
    yaw = np.arctan2(u[:, 1], u[:, 0])
    q = np.stack(np.broadcast_arrays(roll[None, :], pitch[:, None], yaw[:, None]), axis=-1)
    return pw.feasible(dm, q).ok.any(axis=1)


def run(quick: bool = False) -> list[dict]:
    rows = []
    d = pw.Design.preset("paper-optimized")
    rng = np.random.default_rng(0)
    n = 20_000 if quick else 200_000
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    nb = 1_000 if quick else 5_000
    t_b = best_time(lambda: _brute(d, u[:nb]), repeat=2) / nb
    for w in (1, 2):
        t = best_time(lambda w=w: reachable(d, u, workers=w), repeat=3) / n
        rows.append(row(f"reachable, random lines of sight, {w} thread(s)", 1.0 / t, "los/s",
                        target=">= 1e5" if w == 1 else "", ratio=t_b / t, vs="brute force over roll"))
    ok = reachable(d, u[:nb]).ok
    assert np.array_equal(ok, _brute(d, u[:nb]) | ok)
    rows.append(row(f"  reachable fraction (random directions, {nb})", float(ok.mean()), ""))
    # the sentry's lines of sight: inverted mount, the target below P (base z > 0), 1-23 deg down
    th = rng.uniform(-np.pi, np.pi, n)
    el = rng.uniform(0.02, 0.4, n)
    s = np.stack([np.cos(th) * np.cos(el), np.sin(th) * np.cos(el), np.sin(el)], axis=-1)
    t = best_time(lambda: reachable(d, s, workers=1), repeat=3) / n
    t_bs = best_time(lambda: _brute(d, s[:nb]), repeat=2) / nb
    rows.append(row("reachable, sentry-like lines of sight, 1 thread", 1.0 / t, "los/s",
                    ratio=t_bs / t, vs="brute force over roll"))
    far = u[:nb][~ok][: (20 if quick else 100)]
    t_n = best_time(lambda: nearest_feasible(d, far), repeat=1, min_time=0.0) / len(far)
    rows.append(row("nearest feasible, unreachable random lines of sight", t_n * 1e3, "ms/los"))
    r = reachable(d, s[:nb])
    out = s[:nb][~r.ok][: (20 if quick else 100)]
    if len(out):
        t_s = best_time(lambda: nearest_feasible(d, out), repeat=1, min_time=0.0) / len(out)
        e = nearest_feasible(d, out).error
        rows.append(row(f"nearest feasible, unreachable sentry-like ({len(out)}, median {np.degrees(np.median(e)):.1f} deg out)",
                        t_s * 1e3, "ms/los"))
        # just out of reach (a target walking along the boundary): part way from the nearest barrel to the los
        b = pw.rotations.rotation(nearest_feasible(d, out).q)[:, :, 0]
        close = b + 0.1 * (out - b)
        close /= np.linalg.norm(close, axis=1, keepdims=True)
        close = close[~reachable(d, close).ok]
        t_c = best_time(lambda: nearest_feasible(d, close), repeat=1, min_time=0.0) / len(close)
        e = nearest_feasible(d, close).error
        rows.append(row(f"nearest feasible, just out of reach ({len(close)}, median {np.degrees(np.median(e)):.2f} deg out)",
                        t_c * 1e3, "ms/los"))
    return rows
