"""One state per call: the public functions as a user's own loop calls them (issue 12).

Every row is the best of three runs of a few thousand calls with float64 (3,) arrays (the
shape a loop over a trajectory passes), against a peer timed in the same run:

- ``forward_dynamics``: MuJoCo's ``mj_forward`` on the exported model (``pw.to_mjcf``), the
  per-call cost of one state of physics in a compiled engine (target: ours <= mj_forward);
- ``fk``: ``scipy.optimize.fsolve`` on the same equations from the same guess (target >= 50x).
  The residual is Eq. 2 written in plain NumPy in this file, so the peer does not get faster
  when ``pw.ik`` does; ``fsolve`` on ``pw.ik`` is printed too;
- ``fk_all``: the batched path per leg set (target: one call <= 100 us);
- ``ik``, ``jacobian``, ``feasible``, ``inverse_dynamics``, ``mass_matrix``: target <= 10 us
  each; the ratio printed is ``mj_forward / ours`` (>= 0.57 when mj_forward takes 5.7 us),
  a reference that moves with the machine's load as ours does.

A second block times the same calls with Python lists (the fallback conversion) and the
compiled kernels alone (what is left when Python is removed).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import fsolve

import parawrist as pw
from parawrist._core.newton import fk_one_checked

from ._util import best_time


def row(name: str, value: float, unit: str, *, target: str = "", ratio: float | None = None, vs: str = "") -> dict:
    """``_util.row`` with two decimals on the ratio (the ratios here are near 1)."""
    rtxt = f"  {ratio:9.2f}x {vs}" if ratio is not None else ""
    ttxt = f"  [target {target}]" if target else ""
    print(f"  {name:<44s} {value:10.4g} {unit:<8s}{rtxt}{ttxt}", flush=True)
    return {"name": name, "value": value, "unit": unit, "ratio": ratio, "vs": vs, "target": target}


def _t(fn, quick: bool) -> float:
    return best_time(fn, repeat=3, min_time=0.02 if quick else 0.1)


def _eq2_residual(design: pw.Design, legs: np.ndarray):
    """Eq. 2 in plain NumPy (what a user of scipy would write): ``|p + R b_i - a_i| - d_i``."""
    a, b, p = np.array(design.a), np.array(design.b), np.array(design.p)

    def f(x):
        cr, sr, cp, sp, cy, sy = np.cos(x[0]), np.sin(x[0]), np.cos(x[1]), np.sin(x[1]), np.cos(x[2]), np.sin(x[2])
        R = np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                      [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                      [-sp, cp * sr, cp * cr]])
        return np.linalg.norm(p + b @ R.T - a, axis=1) - legs

    return f


def run(quick: bool = False) -> list[dict]:
    rows = []
    d = pw.Design.preset("paper-optimized", gravity=(0.0, 0.0, 9.81))
    rng = np.random.default_rng(0)
    q = np.array([0.05, 0.1, 0.2])
    qd = np.array([0.3, -0.2, 0.1])
    qdd = np.array([1.0, -0.5, 0.2])
    tau = np.array([5.0, -3.0, 2.0])
    legs = pw.ik(d, q)
    guess = q + np.radians(1.0) * rng.standard_normal(3)

    # ---- the peers
    t_mj = None
    try:
        import mujoco

        from parawrist.dynamics.mjcf import mujoco_state

        m = mujoco.MjModel.from_xml_string(pw.to_mjcf(d))
        data = mujoco.MjData(m)
        data.qpos[:], data.qvel[:] = mujoco_state(d, q, qd)
        data.ctrl[:] = tau
        t_mj = _t(lambda: mujoco.mj_forward(m, data), quick)
        rows.append(row("peer: MuJoCo mj_forward (exported model)", t_mj * 1e6, "us/call"))
    except ImportError:
        print("  (mujoco not installed: install the 'mujoco' extra for the comparison)")
    eq2 = _eq2_residual(d, legs)
    t_fsolve = _t(lambda: fsolve(eq2, guess, xtol=1e-12), quick)
    rows.append(row("peer: scipy fsolve, NumPy Eq. 2 (1 deg guess)", t_fsolve * 1e6, "us/call"))
    res_ik = lambda x: pw.ik(d, x) - legs  # noqa: E731
    t_fsolve_ik = _t(lambda: fsolve(res_ik, guess, xtol=1e-12), quick)
    rows.append(row("  fsolve on pw.ik (moves with pw.ik)", t_fsolve_ik * 1e6, "us/call"))

    def vs_mj(name, t, target):
        if t_mj is None:
            rows.append(row(name, t * 1e6, "us/call", target=target))
        else:
            rows.append(row(name, t * 1e6, "us/call", target=target, ratio=t_mj / t, vs="mj_forward / ours"))

    # ---- one state per call, float64 (3,) arrays
    vs_mj("forward_dynamics(d, q, qd, tau)", _t(lambda: pw.forward_dynamics(d, q, qd, tau), quick),
          "<= mj_forward")
    t_fk = _t(lambda: pw.fk(d, legs, guess), quick)
    rows.append(row("fk(d, legs, guess)", t_fk * 1e6, "us/call", target=">= 50x fsolve", ratio=t_fsolve / t_fk,
                    vs="fsolve / ours"))
    g, o, qk = d.packed_geometry, pw.NewtonOptions().packed, np.empty(3)
    t_kernel = _t(lambda: fk_one_checked(legs, guess, g, o, qk), quick)
    rows.append(row("  the compiled solve alone (no Python around it)", t_kernel * 1e6, "us/call",
                    ratio=t_fsolve / t_kernel, vs="fsolve / kernel"))
    rows.append(row("  fk, then .q and .converged", _t(lambda: pw.fk(d, legs, guess).converged, quick) * 1e6,
                    "us/call", ratio=t_fsolve_ik / t_fk, vs="fsolve on pw.ik / fk"))
    na = 500 if quick else 5_000
    la = pw.ik(d, rng.uniform(-0.4, 0.4, (na, 3)))
    t_all_batch = _t(lambda: pw.fk_all_batch(d, la), quick) / na
    t_all = _t(lambda: pw.fk_all(d, legs), quick)
    rows.append(row("fk_all(d, legs)", t_all * 1e6, "us/call", target="<= 100 us", ratio=t_all_batch / t_all,
                    vs="batched per set / ours"))
    vs_mj("inverse_dynamics(d, q, qd, qdd)", _t(lambda: pw.inverse_dynamics(d, q, qd, qdd), quick), "<= 10 us")
    vs_mj("mass_matrix(d, q)", _t(lambda: pw.mass_matrix(d, q), quick), "<= 10 us")
    vs_mj("jacobian(d, q)", _t(lambda: pw.jacobian(d, q), quick), "<= 10 us")
    vs_mj("ik(d, q)", _t(lambda: pw.ik(d, q), quick), "<= 10 us")
    vs_mj("feasible(d, q)", _t(lambda: pw.feasible(d, q), quick), "<= 10 us")

    # ---- the same with Python lists of floats (converted on the way in)
    ql, qdl, taul = q.tolist(), qd.tolist(), tau.tolist()
    vs_mj("  forward_dynamics, list inputs", _t(lambda: pw.forward_dynamics(d, ql, qdl, taul), quick), "")
    vs_mj("  jacobian, list input", _t(lambda: pw.jacobian(d, ql), quick), "")
    return rows
