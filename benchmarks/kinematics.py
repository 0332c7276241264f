"""Kinematics benchmarks: IK, local FK, all-modes FK, the geometric scan (issue: kinematics).

Targets (one core): batched IK >= 1e7 poses/s; local FK one warm call >= 30x
faster than scipy.optimize.fsolve, batched >= 1e6 solves/s; all-modes FK
>= 1e4 leg sets/s and >= 1000x faster than the 0.1 deg geometric scan.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import fsolve

import parawrist as pw
from parawrist.kinematics.forward.geometric import fk_geometric
from parawrist.kinematics.inverse import leg_geometry

from ._util import best_time, row


def run(quick: bool = False) -> list[dict]:
    rows = []
    rng = np.random.default_rng(0)
    d = pw.Design.preset("paper-optimized")

    # ---- IK
    n = 200_000 if quick else 2_000_000
    q = rng.uniform(-0.5, 0.5, (n, 3))
    t_np = best_time(lambda: leg_geometry(d, q[:200_000]).d) * (n / 200_000)
    t_ik = best_time(lambda: pw.ik(d, q))
    rows.append(row("IK batched (compiled)", n / t_ik, "poses/s", target=">= 1e7",
                    ratio=t_np / t_ik, vs="NumPy vectorised Eq. 1"))

    # ---- local FK
    qs = rng.uniform(-0.5, 0.5, (20_000, 3))
    qs = qs[pw.inverse_condition(d, qs) > 0.02]
    legs = pw.ik(d, qs)
    guess = qs + np.radians(1.0) * rng.standard_normal(qs.shape)
    k = 0
    res_ik = lambda x: pw.ik(d, x) - legs[k]  # noqa: E731
    t_fsolve = best_time(lambda: fsolve(res_ik, guess[k], xtol=1e-12), min_time=0.3)
    t_one = best_time(lambda: pw.fk(d, legs[k], guess[k]), min_time=0.3)
    rows.append(row("local FK, one call, warm start (1 deg)", t_one * 1e6, "us/call", target=">= 30x fsolve",
                    ratio=t_fsolve / t_one, vs="scipy fsolve"))
    m = len(legs)
    t_batch = best_time(lambda: pw.fk(d, legs, guess))
    r = pw.fk(d, legs, guess)
    rows.append(row(f"local FK batched ({m} solves, 1 deg guess)", m / t_batch, "solves/s", target=">= 1e6",
                    ratio=t_fsolve / (t_batch / m), vs="scipy fsolve per solve"))
    rows.append(row("  mean Newton iterations", float(r.iterations.mean()), "iter"))
    traj = np.cumsum(np.full((m, 3), 1e-4), axis=0) + qs[0]
    lt = pw.ik(d, traj)
    t_track = best_time(lambda: pw.fk_track(d, lt, traj[0]))
    rows.append(row("FK tracking a 1e-4 rad/step path", m / t_track, "steps/s",
                    ratio=t_fsolve / (t_track / m), vs="scipy fsolve per solve"))

    # ---- all modes
    na = 2_000 if quick else 20_000
    la = pw.ik(d, rng.uniform(-0.5, 0.5, (na, 3)))
    t_all = best_time(lambda: pw.fk_all_batch(d, la), repeat=3)
    dfig = pw.Design.preset("paper-fk-example")
    t_all1 = best_time(lambda: pw.fk_all(dfig, pw.FIG2_LEGS))
    rows.append(row(f"all-modes FK batched ({na} leg sets)", na / t_all, "sets/s", target=">= 1e4"))
    rows.append(row("all-modes FK, one call (Fig. 2)", t_all1 * 1e6, "us/call"))
    geo = fk_geometric(dfig, pw.FIG2_LEGS, step=np.radians(0.1))
    same = np.allclose(geo.q, pw.fk_all(dfig, pw.FIG2_LEGS), atol=1e-9)
    t_geo = best_time(lambda: fk_geometric(dfig, pw.FIG2_LEGS, step=np.radians(0.1)), repeat=3, min_time=0.5)
    rows.append(row(f"geometric scan 0.1 deg (Fig. 2, same modes: {same})", t_geo * 1e3, "ms/call"))
    rows.append(row("all-modes batched vs geometric 0.1 deg", (t_geo / (t_all / na)), "x", target=">= 1000x"))
    rows.append(row("all-modes one call vs geometric 0.1 deg", t_geo / t_all1, "x"))
    return rows
