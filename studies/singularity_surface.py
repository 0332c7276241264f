"""Singularity surface: where ``det J`` of Eq. 5 vanishes, and how the twist delta moves it.

Recomputes the numbers of docs/singularity.md (formerly the notes at the top of
``parawrist/kinematics/singularity.py``), all for ``paper-optimized``:

* the paper's line ``roll = yaw = 0`` (delta = 0): ``|det J| / rp^3`` on it, the sign changes
  across it (:func:`parawrist.kinematics.singular_line_check`);
* the singular surface as a graph ``yaw = g(roll, pitch)`` near the line (the root in yaw of
  ``det J / rp^3`` nearest to 0, bisected to 1e-15 rad);
* home with a twist: ``det J / rp^3`` measured and by the closed form, and the inverse condition;
* the nearest singular point per pitch (:func:`parawrist.kinematics.singular_curve`) at
  delta = 0.3, -0.3 and 0.05;
* the distance from home to the nearest singular node of a 2 deg workspace map at delta = 0.4
  (docs/workspace.md).

Full: about 5-10 s; ``--quick`` skips the workspace map and uses three pitches.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

import parawrist as pw
from parawrist.kinematics import singular_curve, singular_line_check, singularity_measure

from . import Result, Table, study_main

PITCHES = (-0.8, -0.6, -0.3, 0.0, 0.3, 0.6, 0.8)
GRAPH_POINTS = ((0.3, 0.3), (0.6, -0.5), (0.1, 0.0))


def surface_yaw(design: pw.Design, roll: float, pitch: float, *, span: float = 0.8, n: int = 1601) -> float:
    """The yaw (rad) nearest to 0 where ``det J / rp^3`` changes sign at ``(roll, pitch)``.

    Scans ``n`` yaws over ``+-span`` rad, then bisects the crossing to 1e-15 rad; NaN if none.
    """
    yaw = np.linspace(-span, span, n)
    D = singularity_measure(design, np.stack([np.full(n, roll), np.full(n, pitch), yaw], axis=-1))
    idx = np.nonzero(np.sign(D[:-1]) != np.sign(D[1:]))[0]
    if idx.size == 0:
        return float("nan")
    k = idx[np.argmin(np.abs(yaw[idx]))]
    lo, hi, dlo = yaw[k], yaw[k + 1], D[k]
    for _ in range(100):  # bisection to 1e-15 rad (about 50 halvings of one grid cell)
        if hi - lo <= 1e-15:
            break
        mid = 0.5 * (lo + hi)
        dm = float(singularity_measure(design, [roll, pitch, mid]))
        if np.sign(dm) == np.sign(dlo):
            lo, dlo = mid, dm
        else:
            hi = mid
    return float(0.5 * (lo + hi))


def home_closed_form(design: pw.Design) -> float:
    """``(3 sqrt(3) / 2) h^2 rb sin(delta) / d0^3``, d0 the home leg length (m)."""
    d0 = float(pw.ik(design, np.zeros(3))[0])
    return 1.5 * math.sqrt(3.0) * design.h**2 * design.rb * math.sin(design.delta) / d0**3


def run(quick: bool = False) -> Result:
    """Tables of the line, the surface graph, home with a twist and the moving singular curve."""
    d = pw.Design.preset("paper-optimized")
    res = Result("Singularities of paper-optimized (det J of Eq. 5, measure det J / rp^3)")
    pitch = np.linspace(-0.8, 0.8, 33 if quick else 321)
    chk = singular_line_check(d, pitch)
    res.values["max |det J| / rp^3 on roll = yaw = 0, pitch in [-0.8, 0.8]"] = float(np.abs(chk.det_on_line).max())
    res.values["sign change across roll = 0 at every pitch"] = bool(np.all(chk.roll_sign_change))
    res.values["sign change across yaw = 0 at every pitch"] = bool(np.all(chk.yaw_sign_change))
    rows = [[r, p, surface_yaw(d, r, p)] for r, p in GRAPH_POINTS]
    res.tables.append(Table("The singular surface as a graph yaw = g(roll, pitch), delta = 0",
                            ["roll (rad)", "pitch (rad)", "g (rad)"], rows, ".5g"))
    res.values["det J / rp^3 at (0.1, 0, 0)"] = float(singularity_measure(d, [0.1, 0.0, 0.0]))
    res.values["det J / rp^3 at (1 deg, 0, 0)"] = float(singularity_measure(d, [math.radians(1.0), 0.0, 0.0]))
    rows = []
    for delta in (0.05, 0.1, 0.3):
        dd = d.replace(delta=delta)
        rows.append([delta, float(singularity_measure(dd, np.zeros(3))), home_closed_form(dd),
                     float(singularity_measure(dd, np.zeros(3), kind="inverse_condition"))])
    res.tables.append(Table("Home with a twist", ["delta (rad)", "det J / rp^3", "closed form", "inverse condition"],
                            rows, ".4g"))
    pitches = (-0.8, 0.0, 0.8) if quick else PITCHES
    for delta in (0.3, -0.3, 0.05):
        c = singular_curve(d.replace(delta=delta), np.array(pitches))
        rows = [[p, float(qq[0]), float(qq[2]), float(dist)]
                for p, qq, dist in zip(pitches, c.q, c.distance, strict=True)]
        res.tables.append(Table(f"Nearest singular point per pitch, delta = {delta:g}",
                                ["pitch (rad)", "roll (rad)", "yaw (rad)", "distance (rad)"], rows, ".4f"))
    if not quick:
        m = pw.workspace_metrics(pw.workspace_map(d.replace(delta=0.4), math.radians(2.0)))
        res.values["singular_distance_home, delta = 0.4, 2 deg map (rad)"] = m["singular_distance_home"]
    return res


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point: ``python -m studies singularity_surface [--quick] [--json]``."""
    return study_main(run, __doc__, argv)
