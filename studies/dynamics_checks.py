"""Dynamics checks: body masses, the §8 simplified model's deviation, agreement with MuJoCo.

* masses of :func:`parawrist.mass_model` for paper-optimized;
* :func:`parawrist.forward_dynamics_simplified` against :func:`parawrist.forward_dynamics`:
  relative error of the Euler-angle accelerations at random states (seed 0; angles uniform in
  +-0.2 rad, rates N(0, 1) rad/s, forces N(0, 20) N) and, RMS over the path, along the Tab. 2
  sentry trajectory (inverted mount, roll 0.25 rad, 1 ms samples, inverse-dynamics forces);
* the platform angular acceleration of ``mujoco.mj_forward`` on :func:`parawrist.to_mjcf` against
  ours, at random states for two designs, and its dependence on the equality impedance ``solimp``.

Quoted in docs/dynamics.md.  Full: a few seconds; ``--quick``: fewer states.  The MuJoCo part is
skipped when ``mujoco`` is not installed.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

import parawrist as pw
from parawrist.dynamics import forward_dynamics_simplified, mujoco_state
from parawrist.sentry.path import reference_trajectory, tab2_path

from . import Result, Table, study_main


def random_states(rng: np.random.Generator, n: int, span: float = 0.2):
    """``(q, qd, tau)``: angles uniform in +-span rad, rates N(0, 1) rad/s, leg forces N(0, 20) N."""
    return rng.uniform(-span, span, (n, 3)), rng.normal(0.0, 1.0, (n, 3)), rng.normal(0.0, 20.0, (n, 3))


def mujoco_errors(design: pw.Design, n: int, seed: int, **mjcf) -> np.ndarray:
    """Relative error (n,) of MuJoCo's platform angular acceleration against ours at random states."""
    import mujoco

    m = mujoco.MjModel.from_xml_string(pw.to_mjcf(design, **mjcf))
    data = mujoco.MjData(m)
    q, qd, tau = random_states(np.random.default_rng(seed), n, span=0.3)
    out = np.empty(n)
    for k in range(n):
        data.qpos[:], data.qvel[:] = mujoco_state(design, q[k], qd[k])
        data.ctrl[:] = np.clip(tau[k], -design.max_force, design.max_force)
        mujoco.mj_forward(m, data)
        wd_mj = pw.rotation(q[k]) @ data.qacc[:3]
        qdd = pw.forward_dynamics(design, q[k], qd[k], data.ctrl)
        wd = pw.euler_rate_matrix(q[k]) @ qdd + pw.euler_rate_matrix_dot(q[k], qd[k]) @ qd[k]
        out[k] = np.linalg.norm(wd_mj - wd) / np.linalg.norm(wd)
    return out


def run(quick: bool = False) -> Result:
    """Masses table, simplified-model deviation values, MuJoCo agreement table."""
    d = pw.Design.preset("paper-optimized")
    bm = pw.mass_model(d)
    res = Result("Dynamics checks (paper-optimized)")
    res.tables.append(Table("Body masses (kg)", ["body", "mass"], [
        ["platform disc", bm.platform_mass - d.payload_mass], ["payload", d.payload_mass],
        ["cylinder i", bm.cylinder.mass], ["piston i", bm.piston.mass]],
        ".4g"))
    q, qd, tau = random_states(np.random.default_rng(0), 100 if quick else 10_000)
    full = pw.forward_dynamics(d, q, qd, tau)
    rel = np.linalg.norm(forward_dynamics_simplified(d, q, qd, tau) - full, axis=-1) / np.linalg.norm(full, axis=-1)
    res.values["simplified vs full, random states: median relative error"] = float(np.median(rel))
    ds = d.replace(gravity=(0.0, 0.0, 9.81))
    _, qr, qdr, qddr = reference_trajectory(tab2_path(), 1e-2 if quick else 1e-3, roll=0.25)
    simp = forward_dynamics_simplified(ds, qr, qdr, pw.inverse_dynamics(ds, qr, qdr, qddr))
    err = np.linalg.norm(simp - qddr, axis=1)
    res.values["simplified vs full, sentry path: RMS relative error"] = float(
        np.sqrt(np.mean(err**2)) / np.sqrt(np.mean(np.linalg.norm(qddr, axis=1) ** 2)))
    try:
        import mujoco  # noqa: F401
    except ImportError:
        res.notes.append("mujoco not installed: MuJoCo agreement skipped.")
        return res
    n = 10 if quick else 100
    rows = []
    twisted = d.replace(gravity=(0, 0, 9.81), delta=0.3)
    for label, des in (("paper-optimized", d), ("inverted, delta = 0.3", twisted)):
        e = mujoco_errors(des, n, 1)
        rows.append([label, "default export (0.9999, 0.9999)", str(n), float(np.median(e)), float(e.max())])
    n = 10 if quick else 50
    for imp in ((0.99, 0.99, 0.001, 0.5, 2), (0.9, 0.95, 0.001, 0.5, 2)):
        e = mujoco_errors(d, n, 2, solimp=imp)
        rows.append(["paper-optimized", f"solimp ({imp[0]:g}, {imp[1]:g})", str(n), float(np.median(e)),
                     float(e.max())])
    res.tables.append(Table("Platform angular acceleration, MuJoCo mj_forward vs ours (relative error)",
                            ["design", "equality impedance", "states", "median", "worst"], rows, ".2g"))
    return res


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point: ``python -m studies dynamics_checks [--quick] [--json]``."""
    return study_main(run, __doc__, argv)
