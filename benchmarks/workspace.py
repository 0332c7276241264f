"""Workspace benchmarks: feasibility throughput and the 1 deg map of the whole Euler box.

Targets: feasibility with all three conditions >= 2e6 poses/s on one core; the
1 deg grid of the whole roll x pitch x yaw box <= 15 s on this 2-core machine.
"""

from __future__ import annotations

import math
import time

import numpy as np

import parawrist as pw
from parawrist.kinematics.inverse import leg_geometry

from ._util import best_time, row


def _numpy_stroke_and_angles(design, q):
    # Baseline: the two cheap conditions in plain vectorised NumPy (no collisions).
    g = leg_geometry(design, q)
    s = np.all((g.d >= design.stroke[0]) & (g.d <= design.stroke[1]), axis=-1)
    nb = np.abs(g.s[..., 2]) >= np.cos(design.beta[0])
    npl = np.abs(np.einsum("...ij,...j->...i", g.s, g.R[..., :, 2])) >= np.cos(design.beta[1])
    return s & np.all(nb & npl, axis=-1)


def run(quick: bool = False) -> list[dict]:
    rows = []
    d = pw.Design.preset("paper-optimized")
    rng = np.random.default_rng(0)
    n = 200_000 if quick else 1_000_000
    q = rng.uniform(-1.0, 1.0, (n, 3))
    t_f = best_time(lambda: pw.feasible(d, q), repeat=3)
    t_ik = best_time(lambda: pw.ik(d, q), repeat=3)
    t_np = best_time(lambda: _numpy_stroke_and_angles(d, q[:200_000]), repeat=3) * n / 200_000
    rows.append(row("feasibility, 3 conditions, one core", n / t_f, "poses/s", target=">= 2e6",
                    ratio=t_np / t_f, vs="NumPy stroke+angles only"))
    rows.append(row("  cost relative to IK alone", t_f / t_ik, "x IK"))
    step = math.radians(4.0 if quick else 1.0)
    for w in (1, 2):
        t0 = time.perf_counter()
        m = pw.workspace_map(d, step, workers=w)
        dt = time.perf_counter() - t0
        rows.append(row(f"map of the whole box at {math.degrees(step):g} deg, {w} thread(s)", dt, "s",
                        target="<= 15 s (2 cores, 1 deg)" if w == 2 else ""))
        if w == 1:
            t1 = dt
    rows.append(row(f"  {m.grid.shape} nodes, 2 threads vs 1", t1 / dt, "x"))
    return rows
