"""Sentry benchmarks: simulated seconds per wall second per controller, and the whole study.

The closed loop (controller + full-dynamics plant, RK4 at the 1 kHz control rate)
runs in one compiled call per controller; the baseline is the same plant stepped
from a Python loop with a Python controller (``Controller.step``), measured on a
short stretch in the same run.
"""

from __future__ import annotations

import time

import numpy as np

from parawrist._core.dynamics import new_dyn_work, rk4_step
from parawrist.control import CONTROLLERS, tuned
from parawrist.dynamics.model import plant_record
from parawrist.sentry.scenario import (
    DEFAULT_BANDWIDTH,
    Scenario,
    build_reference,
    run_scenario,
    sentry_design,
)
from parawrist.sentry.study import run_study

from ._util import row


def run(quick: bool = False) -> list[dict]:
    rows = []
    d = sentry_design()
    sc = Scenario()
    t0 = time.perf_counter()
    ref = build_reference(d, sc)
    rows.append(row("reference (roll schedule, shaping)", time.perf_counter() - t0, "s"))
    for c in CONTROLLERS:
        run_scenario(c, sc, design=d, reference=ref)  # compile / warm the cache
        t0 = time.perf_counter()
        r = run_scenario(c, sc, design=d, reference=ref)
        wall = time.perf_counter() - t0
        rows.append(row(f"{c}: {r.t[-1]:.1f} s simulated (closed loop + metrics)", r.t[-1] / wall, "x realtime"))
    # baseline: a Python loop over the same plant and controller
    ctrl = tuned("pid", d, DEFAULT_BANDWIDTH["pid"])
    plant, ws = plant_record(d), new_dyn_work()
    n = 2000
    q, qd, st = np.array(sc.q0, dtype=float), np.zeros(3), ctrl.init_state()
    t0 = time.perf_counter()
    for k in range(n):
        tau, st = ctrl.step(d, st, q, qd, (ref.q[k], ref.qd[k], ref.qdd[k]), sc.control_dt)
        rk4_step(plant, q, qd, tau, sc.physics_dt, 1, ws)
    py = (time.perf_counter() - t0) / n
    t0 = time.perf_counter()
    r = run_scenario("pid", sc, design=d, reference=ref)
    comp = (time.perf_counter() - t0) / r.t.size
    rows.append(row("pid closed loop: compiled vs Python loop per step", comp * 1e6, "us/step", ratio=py / comp,
                    vs="Python loop"))
    if not quick:
        t0 = time.perf_counter()
        s = run_study()
        wall = time.perf_counter() - t0
        n_runs = sum(len(v) for v in s.runs.values())
        rows.append(row(f"whole study ({len(s.runs)} variants x {len(CONTROLLERS)} controllers = {n_runs} runs)",
                        wall, "s", target="sentry run < 60 s"))
    rows += realism_speed(quick)
    return rows


def realism_speed(quick: bool = False) -> list[dict]:
    """Closed-loop speed per controller with ``encoders+friction+latency`` on, against the ideal loop.

    One compiled ``closed_loop`` call on the walking scenario's reference (its first 10 s with
    ``quick``), best of 3; the time per control step includes the physics (RK4 with friction and
    the force lag), the encoders, the estimator (FK Newton, model prediction, alpha-beta filter)
    and the controller.  Target: >= 100x real time at 1 kHz, i.e. <= 10 us per step.
    """
    from parawrist.control import closed_loop
    from parawrist.sim.realism import Realism

    from ._util import best_time

    print("  -- closed loop with encoders+friction+latency vs ideal (per control step, physics included)")
    rows = []
    d = sentry_design()
    sc = Scenario()
    ref = build_reference(d, sc)
    n = 10_000 if quick else ref.t.size
    q, qd, qdd = ref.q[:n], ref.qd[:n], ref.qdd[:n]
    real = Realism.parse("encoders+friction+latency")
    for c in CONTROLLERS:
        ctrl = tuned(c, d, DEFAULT_BANDWIDTH[c])
        t_ideal = best_time(lambda ctrl=ctrl: closed_loop(d, ctrl, q, qd, qdd, q0=sc.q0), repeat=3, min_time=0.0) / n
        t_real = best_time(lambda ctrl=ctrl: closed_loop(d, ctrl, q, qd, qdd, q0=sc.q0, realism=real), repeat=3,
                           min_time=0.0) / n
        rows.append(row(f"{c}: ideal loop", t_ideal * 1e6, "us/step"))
        rows.append(row(f"{c}: encoders+friction+latency", t_real * 1e6, "us/step", ratio=t_real / t_ideal,
                        vs="ideal (cost)", target="<= 10 us/step (100x real time)"))
        rows.append(row(f"{c}: encoders+friction+latency real time", sc.control_dt / t_real, "x realtime",
                        target=">= 100x"))
    return rows


def robustness(quick: bool = False) -> list[dict]:
    """The robustness study's wall time (``sentry --study robustness``): serial and on a 2-worker Dask
    LocalCluster (start-up reported apart), the ratio serial / 2 workers, and whether the two agree.

    ``quick``: the smoke battery (every track cut to 6 s, one random walk); else the full battery
    (6 tracks + 3 random walks) x (ideal, encoders+friction+latency) x every controller.
    """
    from parawrist.sentry.robustness import TaskRunner, run_robustness

    rows = []
    run_robustness(quick=True, controllers=CONTROLLERS, realisms=("ideal",))  # compile / warm the cache
    t0 = time.perf_counter()
    serial = run_robustness(quick=quick)
    t_serial = time.perf_counter() - t0
    n_runs = sum(len(c) for t in serial.status.values() for c in t.values())
    label = "quick battery" if quick else "full battery"
    rows.append(row(f"robustness study, {label} ({n_runs} runs), serial", t_serial, "s"))
    t0 = time.perf_counter()
    with TaskRunner(workers=2) as runner:
        t_up = time.perf_counter() - t0
        # every worker imports parawrist and loads the compiled kernels on its first task: warm both
        run_robustness(quick=True, controllers=CONTROLLERS, realisms=("ideal",), runner=runner)
        t_warm = time.perf_counter() - t0
        t0 = time.perf_counter()
        dist = run_robustness(quick=quick, runner=runner)
        t_dist = time.perf_counter() - t0
    rows.append(row("Dask LocalCluster start-up (2 workers)", t_up, "s"))
    rows.append(row("  and warm-up (kernels loaded in each worker)", t_warm, "s"))
    rows.append(row(f"robustness study, {label}, Dask 2 workers (warm)", t_dist, "s",
                    ratio=t_serial / t_dist, vs="serial", target="> 1x"))
    rows.append(row("  incl. start-up and warm-up", t_dist + t_warm, "s", ratio=t_serial / (t_dist + t_warm),
                    vs="serial"))
    same = dist.metrics == serial.metrics and dist.status == serial.status
    rows.append(row(f"  2-worker results identical to serial: {same}", float(same), "bool"))
    return rows
