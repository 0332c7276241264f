"""Static-target battery: every controller acquires a standing target and ends on the plant's assembly mode.

Targets standing still at 5, 20 and 60 m ground distance, azimuth every 10 deg (-180 .. 170), 3 encoder
seeds, every controller family at ``DEFAULT_BANDWIDTH``, the ideal loop and ``encoders+friction+latency``
(and, in the full run, the same with the platform rate gyro, ``Realism(gyro=True)``) (issue 18, item 1: the sentry starts at (0.01, 0, 0), next to the singular line where the two assembly
modes meet, and the first slew must leave it on the branch the estimator believes).  Each run is a
track of ``DURATION`` s of one static target (:func:`parawrist.sentry.scenario.build_reference`,
:func:`parawrist.control.closed_loop` for the ideal loop, :func:`parawrist.sim.realism.real_closed_loop`,
the same loop reporting the branch, otherwise; :func:`parawrist.sentry.scenario.scenario_metrics`); per run:

* the acquisition time (the scenario's: the pointing error enters the 1.1 deg field of view and stays
  0.5 s) -- a failure if none within ``ACQUIRE_WITHIN`` s;
* the branch: the final estimate and the final true orientation more than ``WRONG_BRANCH_DEG`` apart
  (rotation angle) is a run on the wrong branch (the ideal loop reads the true state: never);
* the estimator's branch switches and the runs where its monitor found a wrong branch
  (:class:`parawrist.sim.realism.RealRun`: ``branch_switches``, ``branch_error_detected``);
* a target whose line of sight is out of the wrist's reach (the reference's ``reachable`` at the end)
  counts as "not in reach", not as a failure.

The ideal loop has no noise: its runs do not depend on the seed, so it runs once per target (and
counts for the three seeds: 3,240 runs in the table, 4,860 with the gyro's).  Full: 108 targets x
(5 ideal + 15 realism + 15 gyro) loops of 2.5 s, 3,780 loops, about 3 min on 2 loaded cores; ``--quick``: 20 m, azimuths -90 .. 0
every 10 deg, seed 0, computed torque and PID, a few seconds.  Quoted in docs/realism.md ("The branch
is known and kept").
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from parawrist.aiming import line_of_sight, pointing_error
from parawrist.control import closed_loop, tuned
from parawrist.control.controllers import CONTROLLERS
from parawrist.control.loop import real_closed_loop
from parawrist.kinematics.jacobian import jacobian_euler
from parawrist.rotations import rotation
from parawrist.sentry.scenario import (
    DEFAULT_BANDWIDTH,
    Scenario,
    ScenarioRun,
    build_reference,
    scenario_metrics,
    sentry_design,
)
from parawrist.sentry.track import Track
from parawrist.sim.realism import Realism

from . import Result, Table, study_main

#: s, each run's length: a 1.5 s acquisition needs 0.5 s of hold after it, plus margin.
DURATION = 2.5
#: s, the acquisition a run must reach (issue 18).
ACQUIRE_WITHIN = 1.5
#: deg, final estimate vs truth farther apart than this: the estimate is on the other assembly mode
#: (the modes of the sentry's poses are tens of degrees apart; the estimator's error is ~1e-4 deg).
WRONG_BRANCH_DEG = 5.0
DISTANCES = (5.0, 20.0, 60.0)
AZIMUTHS_DEG = tuple(range(-180, 180, 10))
SEEDS = (0, 1, 2)
VARIANTS = ("ideal", "encoders+friction+latency")
#: The extra variant of the full run: the realism options plus the platform rate gyro
#: (``Realism(gyro=True)``), the sensor that tells the modes apart where the legs cannot.
GYRO_VARIANT = "encoders+friction+latency+gyro"


def variant_realism(variant: str, seed: int) -> Realism:
    """The loop's realism of a battery variant (``"ideal"``, options joined by ``+``, ``+gyro``)."""
    if variant.endswith("+gyro"):
        return replace(Realism.parse(variant[:-len("+gyro")], seed=seed), gyro=True)
    return Realism.parse("" if variant == "ideal" else variant, seed=seed)


def _angle_deg(q1: np.ndarray, q2: np.ndarray) -> float:
    """The rotation angle between two orientations (roll, pitch, yaw rad), deg."""
    r = rotation(q1).T @ rotation(q2)
    return math.degrees(math.acos(max(-1.0, min(1.0, 0.5 * (np.trace(r) - 1.0)))))


def one_run(design, controller, ref, scenario: Scenario, rl: Realism, *, monitor: bool = True) -> dict:
    """One controller on one static-target scenario with a prebuilt reference and the loop's realism
    ``rl``: the battery's row (``monitor`` False: the estimator without its branch monitor)."""
    t0 = time.perf_counter()
    if rl.ideal:
        res = closed_loop(design, controller, ref.q, ref.qd, ref.qdd, q0=scenario.q0, qd0=np.zeros(3),
                          control_dt=scenario.control_dt, physics_dt=scenario.physics_dt)
        switches, detected = 0, False
    else:
        rr = real_closed_loop(design, controller, ref.q, ref.qd, ref.qdd, rl, q0=scenario.q0, qd0=np.zeros(3),
                              control_dt=scenario.control_dt, physics_dt=scenario.physics_dt, monitor=monitor)
        res, switches, detected = rr.response, rr.branch_switches, rr.branch_error_detected
    wall = time.perf_counter() - t0
    n = res.n_periods
    rf = ref if n >= ref.t.size else ref.head(n)
    q, qd = res.q[:n], res.qd[:n]
    perr = pointing_error(q, line_of_sight(rf.target_xy[:, 0], rf.target_xy[:, 1],
                                           mount_height=scenario.mount_height, target_height=scenario.target_height))
    run = ScenarioRun(controller=controller.name, t=rf.t, q=q, qd=qd, command=res.command, tau=res.tau,
                      legs=res.legs[:n], leg_speed=np.einsum("nij,nj->ni", jacobian_euler(design, q), qd),
                      saturated=res.saturated, reference=rf, pointing_error=perr, metrics=None,
                      status="ok" if res.success else res.message, track=scenario.target_track,
                      final_legs=np.array(res.legs[-1]))
    m = scenario_metrics(design, run, fov=scenario.fov, status=run.status)
    est = res.q_est[-1] if res.q_est is not None else q[-1]
    return {"status": run.status, "acquisition_s": m["acquisition_time_s"], "reachable": bool(rf.reachable[-1]),
            "branch_deg": _angle_deg(est, res.q[n - 1]), "switches": switches, "detected": detected, "wall": wall,
            "steps": n}


def run(quick: bool = False, *, monitor: bool = True) -> Result:
    """The battery: one row per (variant, controller), the failures listed (``monitor``: :func:`one_run`)."""
    design = sentry_design()
    dists = (20.0,) if quick else DISTANCES
    azs = tuple(range(-90, 10, 10)) if quick else AZIMUTHS_DEG
    seeds = (0,) if quick else SEEDS
    ctrls = ("computed_torque", "pid") if quick else CONTROLLERS
    variants = VARIANTS if quick else (*VARIANTS, GYRO_VARIANT)
    laws = {c: tuned(c, design, DEFAULT_BANDWIDTH[c]) for c in ctrls}
    rows: dict[tuple[str, str], dict] = {(v, c): {"runs": 0, "not_in_reach": 0, "late": 0, "wrong": 0, "failed": 0,
                                                   "acq": [], "switches": 0, "detected": 0, "wall": 0.0, "steps": 0}
                                         for v in variants for c in ctrls}
    failures: list[list] = []
    for dist in dists:
        for az in azs:
            x, y = dist * math.cos(math.radians(az)), dist * math.sin(math.radians(az))
            track = Track(t=np.array([0.0, DURATION]), xy=np.array([[x, y], [x, y]]), name=f"{dist:g}m {az:+d}deg")
            ref = build_reference(design, Scenario(track=track))
            for v in variants:
                for seed in (seeds[:1] if v == "ideal" else seeds):
                    sc = Scenario(track=track, seed=seed)
                    rl = variant_realism(v, seed)
                    weight = len(seeds) if v == "ideal" else 1  # the ideal loop does not depend on the seed
                    for c in ctrls:
                        r = one_run(design, laws[c], ref, sc, rl, monitor=monitor)
                        row = rows[(v, c)]
                        row["runs"] += weight
                        row["wall"] += r["wall"]
                        row["steps"] += r["steps"]
                        row["switches"] += r["switches"] * weight
                        row["detected"] += int(r["detected"]) * weight
                        if not r["reachable"]:
                            row["not_in_reach"] += weight
                            continue
                        acq = r["acquisition_s"]
                        bad = []
                        if r["status"] != "ok":
                            row["failed"] += weight
                            bad.append(r["status"])
                        if acq is None or acq > ACQUIRE_WITHIN:
                            row["late"] += weight
                            bad.append("no acquisition" if acq is None else f"acquired at {acq:.3f} s")
                        else:
                            row["acq"].append(acq)
                        if r["branch_deg"] > WRONG_BRANCH_DEG:
                            row["wrong"] += weight
                            bad.append(f"wrong branch ({r['branch_deg']:.1f} deg)")
                        if bad:
                            failures.append([v, c, dist, az, seed, "; ".join(bad), r["switches"]])
    res = Result("Static-target battery: acquisition and assembly mode (issue 18, item 1)")
    table = []
    for (v, c), row in rows.items():
        acq = np.asarray(row["acq"])
        table.append([v or "ideal", c, row["runs"], row["not_in_reach"], row["late"], row["wrong"], row["failed"],
                      f"{acq.min():.3f}-{acq.max():.3f}" if acq.size else "-",
                      float(np.median(acq)) if acq.size else None, row["switches"], row["detected"],
                      1e6 * row["wall"] / max(row["steps"], 1)])
    res.tables.append(Table(f"Runs per variant and controller (static targets at {', '.join(f'{d:g}' for d in dists)} m, "
                            f"azimuths {azs[0]}..{azs[-1]} deg every 10, seeds {list(seeds)}; a failure: no "
                            f"acquisition within {ACQUIRE_WITHIN} s, or the final estimate more than "
                            f"{WRONG_BRANCH_DEG:g} deg off the truth)",
                            ["variant", "controller", "runs", "not in reach", "not acquired in 1.5 s", "wrong branch",
                             "run failed", "acquisition (s)", "median (s)", "branch switches", "runs with a branch error",
                             "us/step"], table, spec=".3g"))
    res.tables.append(Table("Failures (runs in reach that did not acquire in time or ended on the wrong branch)",
                            ["variant", "controller", "distance (m)", "azimuth (deg)", "seed", "what", "switches"],
                            failures))
    res.values["failures"] = len(failures)
    return res


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point: ``python -m studies static_battery [--quick] [--json]``."""
    return study_main(run, __doc__, argv)
