"""Dynamics benchmarks: forward-dynamics evaluations, one RK4 step vs MuJoCo's mj_step, the sentry horizon.

Targets: one compiled RK4 step at least as fast as ``mj_step`` on the exported
model (with the loop closed exactly instead of softly); the 55 s sentry path
at a 1 kHz control rate >= 200x real time.
"""

from __future__ import annotations

import time

import numpy as np

import parawrist as pw
from parawrist._core.dynamics import new_dyn_work, rk4_step
from parawrist.dynamics import forward_dynamics_simplified
from parawrist.dynamics.model import plant_record
from parawrist.sentry.path import reference_trajectory, tab2_path
from parawrist.sim import simulate

from ._util import best_time, row


def run(quick: bool = False) -> list[dict]:
    rows = []
    d = pw.Design.preset("paper-optimized", gravity=(0.0, 0.0, 9.81))
    rng = np.random.default_rng(0)
    n = 10_000 if quick else 100_000
    q = rng.uniform(-0.3, 0.3, (n, 3))
    qd = rng.normal(0, 1, (n, 3))
    tau = rng.normal(0, 20, (n, 3))
    t_one = best_time(lambda: pw.forward_dynamics(d, q[0], qd[0], tau[0]))
    t_batch = best_time(lambda: pw.forward_dynamics(d, q, qd, tau), repeat=3)
    t_simp = best_time(lambda: forward_dynamics_simplified(d, q[:10_000], qd[:10_000], tau[:10_000]),
                       repeat=3) * n / 10_000
    rows.append(row("forward dynamics, one state per call", 1 / t_one, "evals/s"))
    rows.append(row(f"forward dynamics, batched ({n})", n / t_batch, "evals/s", ratio=t_one * n / t_batch,
                    vs="one per call"))
    rows.append(row("  full model (compiled) vs §8 simplified (NumPy)", t_simp / t_batch, "x"))

    # ---- one RK4 step: compiled vs MuJoCo's mj_step (RK4) on the exported model
    plant, ws = plant_record(d), new_dyn_work()
    dt = 1e-4
    nstep = 2_000 if quick else 20_000
    qc, vc = np.array([0.05, 0.1, 0.2]), np.zeros(3)
    u = np.array([1.0, -1.0, 0.5])

    def ours():
        rk4_step(plant, qc, vc, u, dt, nstep, ws)

    t_ours = best_time(ours, repeat=3) / nstep
    rows.append(row("RK4 step, compiled full model (exact loop closure)", t_ours * 1e6, "us/step"))
    try:
        import mujoco

        from parawrist.dynamics.mjcf import mujoco_state

        m = mujoco.MjModel.from_xml_string(pw.to_mjcf(d, timestep=dt, integrator="RK4"))
        data = mujoco.MjData(m)
        data.qpos[:], data.qvel[:] = mujoco_state(d, [0.05, 0.1, 0.2], np.zeros(3))
        data.ctrl[:] = u
        t_mj = best_time(lambda: mujoco.mj_step(m, data, nstep=nstep), repeat=3) / nstep
        rows.append(row("mj_step (RK4, soft equality constraints)", t_mj * 1e6, "us/step", target="ours <= mj_step",
                        ratio=t_mj / t_ours, vs="ours is faster by"))
        m2 = mujoco.MjModel.from_xml_string(pw.to_mjcf(d, timestep=dt, integrator="implicitfast"))
        d2 = mujoco.MjData(m2)
        d2.qpos[:], d2.qvel[:] = data.qpos, data.qvel
        t_mj2 = best_time(lambda: mujoco.mj_step(m2, d2, nstep=nstep), repeat=3) / nstep
        rows.append(row("mj_step (implicitfast)", t_mj2 * 1e6, "us/step", ratio=t_mj2 / t_ours, vs="ours is faster by"))
    except ImportError:
        print("  (mujoco not installed: install the 'mujoco' extra for the comparison)")

    # ---- the sentry horizon: 55 s at 1 kHz control, physics step 1 ms, feed-forward forces
    path = tab2_path()
    tr, qr, qdr, qddr = reference_trajectory(path, 1e-3, roll=0.25)
    ff = pw.inverse_dynamics(d, qr, qdr, qddr)[:-1]
    t0 = time.perf_counter()
    r = simulate(d, qr[0], qdr[0], ff, (len(tr) - 1) * 1e-3, physics_dt=1e-3, control_dt=1e-3, limits=False,
                 check_stroke=False)
    wall = time.perf_counter() - t0
    rows.append(row(f"sentry path {r.t[-1]:.1f} s at 1 kHz, 1 ms RK4 (open-loop feed-forward)", r.t[-1] / wall,
                    "x realtime", target=">= 200x"))
    # ---- §8 simplified model on the sentry trajectory
    simp = forward_dynamics_simplified(d, qr, qdr, pw.inverse_dynamics(d, qr, qdr, qddr))
    err = np.linalg.norm(simp - qddr, axis=1)
    rel = np.sqrt(np.mean(err**2)) / np.sqrt(np.mean(np.linalg.norm(qddr, axis=1) ** 2))
    rows.append(row("§8 simplified vs full on the sentry path (RMS accel error)", 100 * rel, "%"))
    return rows
