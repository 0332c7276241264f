"""Reachability benchmarks: the roll scan per line of sight, the nearest-feasible search (cold, and
warm-started along a track), and the sentry's aim reference on a track that leaves the reach.

Targets: >= 1e5 lines of sight/s for a batch (``parawrist.workspace.reachable``), against a brute
force over roll (every 1 deg roll checked with ``pw.feasible`` in NumPy) measured in the same run;
the aim reference of a 60 s track at 1 kHz, half of it out of reach, built in well under a few
seconds (``parawrist.sentry.scenario.build_reference``; the warm-started
``parawrist.workspace.reach.reach_track`` against ``nearest_feasible`` per sample).
"""

from __future__ import annotations

import numpy as np

import parawrist as pw
from parawrist.sentry.scenario import Scenario, build_reference, sentry_design
from parawrist.sentry.track import Track
from parawrist.workspace import nearest_feasible, reachable
from parawrist.workspace.reach import reach_track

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
    rows += run_track(quick)
    return rows


def half_out_track(duration: float = 60.0) -> Track:
    """From in front of the sentry to the side and behind it and back, walked in ``duration`` s: the
    target is out of the reach of ``sentry_design()`` (yaw beyond ~118 deg) about half of the time."""
    pts = np.array([[12.0, 0.0], [1.5, -8.0], [-12.0, -8.0], [1.5, -8.0], [12.0, 0.0]])
    length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    return Track.from_waypoints(pts, length / duration, name="half_out")


def run_track(quick: bool = False) -> list[dict]:
    """The warm-started nearest-feasible search and the reference build on :func:`half_out_track`."""
    rows = []
    d = sentry_design()
    tr = half_out_track()
    sc = Scenario(track=tr)
    t = tr.start + np.arange(int(np.floor(tr.duration / sc.control_dt)) + 1) * sc.control_dt
    xy = tr.position(t)
    los = pw.line_of_sight(xy[:, 0], xy[:, 1])
    warm = reach_track(d, los)
    out = ~warm.ok
    t_w = best_time(lambda: reach_track(d, los), repeat=1 if quick else 3, min_time=0.0)
    rows.append(row(f"  track {tr.duration:.0f} s at 1 kHz: out of reach", float(out.mean()), "of the time"))
    rows.append(row("reachable, along the track (reach_track, in reach)",
                    1e6 * best_time(lambda: reach_track(d, los[~out]), repeat=2, min_time=0.0) / max(1, int((~out).sum())),
                    "us/los"))
    idx = np.flatnonzero(out)[:: (200 if quick else 50)]
    t_c = best_time(lambda: nearest_feasible(d, los[idx]), repeat=1, min_time=0.0) / idx.size
    per_warm = t_w / max(1, int(out.sum()))  # the whole sequence's time, charged to the samples out of reach
    rows.append(row("nearest feasible, cold, per los out of reach", 1e3 * t_c, "ms/los"))
    rows.append(row("nearest feasible, warm along the track (reach_track)", 1e3 * per_warm, "ms/los",
                    ratio=t_c / per_warm, vs="cold"))
    cold = nearest_feasible(d, los[idx])
    gap = warm.error[idx] - cold.error
    # the cold search may land on the flipped branch (roll near pi, looking up) that no feasible straight
    # path reaches from the upright aim; the warm aim stays upright there (a local minimum)
    up = np.abs(np.angle(np.exp(1j * cold.q[:, 0]))) < np.pi / 2
    rows.append(row("  warm - cold error, max (cold upright)", float(np.degrees(gap[up].max())), "deg"))
    rows.append(row("  warm - cold error, min", float(np.degrees(gap.min())), "deg"))
    rows.append(row("  samples where the cold search is on the flipped branch", float(np.mean(~up)), "fraction"))
    t_ref = best_time(lambda: build_reference(d, sc), repeat=1 if quick else 3, min_time=0.0)
    rows.append(row("aim reference, 60 s track half out of reach (build_reference)", t_ref, "s",
                    target="well under a few s", ratio=tr.duration / t_ref, vs="real time"))
    return rows
