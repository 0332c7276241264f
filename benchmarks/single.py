"""One state per call: the public functions as a user's own loop calls them (issue 12).

Every row is the best of fifteen runs of a few hundred to thousand calls with float64 (3,) arrays (the
shape a loop over a trajectory passes), timed in turn with its peer in the same run:

- ``forward_dynamics``: MuJoCo's ``mj_forward`` on the exported model (``pw.to_mjcf``), the
  per-call cost of one state of physics in a compiled engine (target: ours <= mj_forward);
- ``fk``: ``scipy.optimize.fsolve`` on the same equations from the same guess (target >= 50x).
  The residual is Eq. 2 written in plain NumPy in this file, so the peer does not get faster
  when ``pw.ik`` does; ``fsolve`` on ``pw.ik`` is printed too;
- ``fk_all``: the batched path per leg set (target: one call <= 100 us);
- ``ik``, ``jacobian``, ``feasible``, ``inverse_dynamics``, ``mass_matrix``: target <= 10 us
  each; the ratio printed is ``mj_forward / ours`` (>= 0.57 when mj_forward takes 5.7 us),
  a reference that moves with the machine's load as ours does.

Indented rows: the compiled FK solve alone (what is left without Python), a call followed by
reading a status field, and Python lists of floats (converted on the way in).
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import fsolve

import parawrist as pw
from parawrist._core.newton import fk_one_checked


def row(name: str, value: float, unit: str, *, target: str = "", ratio: float | None = None, vs: str = "") -> dict:
    """``_util.row`` with two decimals on the ratio (the ratios here are near 1)."""
    rtxt = f"  {ratio:9.2f}x {vs}" if ratio is not None else ""
    ttxt = f"  [target {target}]" if target else ""
    print(f"  {name:<44s} {value:10.4g} {unit:<8s}{rtxt}{ttxt}", flush=True)
    return {"name": name, "value": value, "unit": unit, "ratio": ratio, "vs": vs, "target": target}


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


def _interleaved(cases: dict, quick: bool, rounds: int = 15) -> dict:
    """Best time per call of each case, s: the cases are timed in turn, ``rounds`` times, so that
    peers and ours meet the same machine load (the machine is shared); each timing loops a case
    for about ``min_time``."""
    min_time = 0.005 if quick else 0.02
    counts = {}
    for name, fn in cases.items():
        fn()  # warm-up (compilation, caches)
        n = 1
        while True:
            t0 = time.perf_counter()
            for _ in range(n):
                fn()
            if time.perf_counter() - t0 >= min_time or n >= 1 << 20:
                break
            n *= 2
        counts[name] = n
    best = dict.fromkeys(cases, float("inf"))
    for _ in range(rounds):
        for name, fn in cases.items():
            n = counts[name]
            t0 = time.perf_counter()
            for _ in range(n):
                fn()
            best[name] = min(best[name], (time.perf_counter() - t0) / n)
    return best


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
    eq2 = _eq2_residual(d, legs)
    res_ik = lambda x: pw.ik(d, x) - legs  # noqa: E731
    na = 500 if quick else 5_000
    la = pw.ik(d, rng.uniform(-0.4, 0.4, (na, 3)))
    g, o, qk = d.packed_geometry, pw.NewtonOptions().packed, np.empty(3)
    ql, qdl, taul = q.tolist(), qd.tolist(), tau.tolist()
    cases = {
        "fsolve": lambda: fsolve(eq2, guess, xtol=1e-12),
        "fsolve_ik": lambda: fsolve(res_ik, guess, xtol=1e-12),
        "fd": lambda: pw.forward_dynamics(d, q, qd, tau),
        "fk": lambda: pw.fk(d, legs, guess),
        "fk_kernel": lambda: fk_one_checked(legs, guess, g, o, qk),
        "fk_used": lambda: pw.fk(d, legs, guess).converged,
        "fk_all": lambda: pw.fk_all(d, legs),
        "fk_all_batch": lambda: pw.fk_all_batch(d, la),
        "id": lambda: pw.inverse_dynamics(d, q, qd, qdd),
        "mm": lambda: pw.mass_matrix(d, q),
        "jac": lambda: pw.jacobian(d, q),
        "ik": lambda: pw.ik(d, q),
        "feas": lambda: pw.feasible(d, q),
        "feas_used": lambda: pw.feasible(d, q).ok,
        "fd_list": lambda: pw.forward_dynamics(d, ql, qdl, taul),
        "jac_list": lambda: pw.jacobian(d, ql),
    }
    try:
        import mujoco

        from parawrist.dynamics.mjcf import mujoco_state

        m = mujoco.MjModel.from_xml_string(pw.to_mjcf(d))
        data = mujoco.MjData(m)
        data.qpos[:], data.qvel[:] = mujoco_state(d, q, qd)
        data.ctrl[:] = tau
        cases["mj"] = lambda: mujoco.mj_forward(m, data)
    except ImportError:
        print("  (mujoco not installed: install the 'mujoco' extra for the comparison)")
    t = _interleaved(cases, quick)
    t_mj = t.get("mj")
    if t_mj is not None:
        rows.append(row("peer: MuJoCo mj_forward (exported model)", t_mj * 1e6, "us/call"))
    rows.append(row("peer: scipy fsolve, NumPy Eq. 2 (1 deg guess)", t["fsolve"] * 1e6, "us/call"))
    rows.append(row("  fsolve on pw.ik (moves with pw.ik)", t["fsolve_ik"] * 1e6, "us/call"))

    def vs_mj(name, key, target):
        if t_mj is None:
            rows.append(row(name, t[key] * 1e6, "us/call", target=target))
        else:
            rows.append(row(name, t[key] * 1e6, "us/call", target=target, ratio=t_mj / t[key], vs="mj_forward / ours"))

    vs_mj("forward_dynamics(d, q, qd, tau)", "fd", "<= mj_forward")
    rows.append(row("fk(d, legs, guess)", t["fk"] * 1e6, "us/call", target=">= 50x fsolve", ratio=t["fsolve"] / t["fk"],
                    vs="fsolve / ours"))
    rows.append(row("  the compiled solve alone (no Python around it)", t["fk_kernel"] * 1e6, "us/call",
                    ratio=t["fsolve"] / t["fk_kernel"], vs="fsolve / kernel"))
    rows.append(row("  fk, then .converged", t["fk_used"] * 1e6, "us/call", ratio=t["fsolve_ik"] / t["fk_used"],
                    vs="fsolve on pw.ik / this"))
    per_set = t["fk_all_batch"] / na
    rows.append(row("fk_all(d, legs)", t["fk_all"] * 1e6, "us/call", target="<= 100 us", ratio=per_set / t["fk_all"],
                    vs="batched per set / ours"))
    vs_mj("inverse_dynamics(d, q, qd, qdd)", "id", "<= 10 us")
    vs_mj("mass_matrix(d, q)", "mm", "<= 10 us")
    vs_mj("jacobian(d, q)", "jac", "<= 10 us")
    vs_mj("ik(d, q)", "ik", "<= 10 us")
    vs_mj("feasible(d, q)", "feas", "<= 10 us")
    vs_mj("  feasible(d, q).ok", "feas_used", "")
    vs_mj("  forward_dynamics, list inputs", "fd_list", "")
    vs_mj("  jacobian, list input", "jac_list", "")
    return rows
