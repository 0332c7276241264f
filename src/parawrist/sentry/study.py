"""Every controller on every scenario variant, and the findings (paper §9 and beyond)."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..control.controllers import CONTROLLERS
from .scenario import (
    Scenario,
    ScenarioRun,
    build_reference,
    run_scenario,
    sentry_design,
)

__all__ = ["VARIANTS", "SentryStudy", "run_study", "findings", "best_controller", "TIE_ACQUISITION", "TIE_RMS"]

#: The scenario variants of the sentry study (name -> Scenario).
VARIANTS = {
    "walking": Scenario(),
    "running": Scenario(speed=5.0),
    "noisy_fixes": Scenario(noise=0.2, fix_rate=25.0),
    "mass_plus_20": Scenario(mass_error=0.2),
    "mass_minus_20": Scenario(mass_error=-0.2),
    "paper_roll": Scenario(roll=0.01),
}


#: Differences below these are reported as ties: two control steps of acquisition time (s), and 5 %
#: of RMS pointing error.
TIE_ACQUISITION = 2e-3
TIE_RMS = 0.05


@dataclass(frozen=True)
class SentryStudy:
    """runs[variant][controller] -> ScenarioRun ; wall[variant][controller] -> s ; reference_wall[variant] -> s."""

    runs: dict
    wall: dict
    reference_wall: dict
    variants: dict


def run_study(variants: dict | None = None, controllers=CONTROLLERS, *, progress=None) -> SentryStudy:
    """Run every controller on every variant; ``progress(done, total, label)`` after each run."""
    variants = VARIANTS if variants is None else variants
    design = sentry_design()
    runs, wall, rwall = {}, {}, {}
    total = len(variants) * len(controllers)
    done = 0
    for vname, sc in variants.items():
        t0 = time.perf_counter()
        ref = build_reference(design, sc)
        rwall[vname] = time.perf_counter() - t0
        runs[vname], wall[vname] = {}, {}
        for c in controllers:
            t0 = time.perf_counter()
            runs[vname][c] = run_scenario(c, sc, design=design, reference=ref)
            wall[vname][c] = time.perf_counter() - t0
            done += 1
            if progress is not None:
                progress(done, total, f"{vname}/{c}")
    return SentryStudy(runs, wall, rwall, dict(variants))


def best_controller(runs: dict[str, ScenarioRun], *, acquire_within: float = 1.0) -> str | None:
    """The controller of lowest RMS pointing error after acquisition among those acquiring within
    ``acquire_within`` s; among all that acquire when none does; None if none acquires."""
    def rms(c):
        return runs[c].metrics.get("rms_pointing_error_mrad")

    have = [c for c in runs if rms(c) is not None]
    quick = [c for c in have if (runs[c].metrics.get("acquisition_time_s") is not None
                                 and runs[c].metrics["acquisition_time_s"] < acquire_within)]
    pool = quick or have
    return min(pool, key=rms) if pool else None


def _best(runs: dict[str, ScenarioRun], key: str, lower=True):
    vals = {c: r.metrics.get(key) for c, r in runs.items() if r.metrics.get(key) is not None}
    if not vals:
        return None, None
    c = min(vals, key=vals.get) if lower else max(vals, key=vals.get)
    return c, vals[c]


def _paper_claim(runs: dict, label: str) -> str | None:
    m = {c: r.metrics for c, r in runs.items()}
    paper = [c for c in ("pid", "fuzzy_pd", "fuzzy_smc") if c in m]
    if len(paper) < 3:
        return None
    acq = {c: m[c]["acquisition_time_s"] for c in paper}
    rms = {c: m[c]["rms_pointing_error_mrad"] for c in paper}
    turns = {c: m[c]["rms_error_at_turns_mrad"] for c in paper}

    def fmt(d, u):
        return ", ".join(f"{c} {v:.3g} {u}" if v is not None else f"{c} n/a" for c, v in d.items())

    def pick(d, fn):
        ok = [c for c in d if d[c] is not None]
        return fn(ok, key=lambda c: d[c]) if ok else None

    fastest, poorest, best_turn = pick(acq, min), pick(rms, max), pick(turns, min)

    def verdict(d, got, want, rel, tol):
        """'holds' / 'does not hold' / 'tie' (the claimed one within ``tol`` of the best)."""
        if got is None or d.get(want) is None:
            return "not measured"
        if got == want:
            return "holds"
        gap = abs(d[want] - d[got])
        if (gap <= tol * abs(d[got])) if rel else (gap <= tol + 1e-9):
            return f"a tie (within {tol * 100:.0f} %)" if rel else f"a tie (within {tol * 1e3:.0f} ms)"
        return "does not hold"

    return (
        f"The paper's claim (§10: PID poorest, fuzzy PD fastest, fuzzy sliding mode most accurate when the "
        f"intruder turns), {label}: acquisition {fmt(acq, 's')}; RMS pointing error after acquisition "
        f"{fmt(rms, 'mrad')}; RMS error within 1 s of the turns {fmt(turns, 'mrad')}. PID poorest: "
        f"{verdict(rms, poorest, 'pid', True, TIE_RMS)} (poorest: {poorest}); fuzzy PD fastest: "
        f"{verdict(acq, fastest, 'fuzzy_pd', False, TIE_ACQUISITION)} (fastest: {fastest}); fuzzy sliding mode "
        f"most accurate at the turns: {verdict(turns, best_turn, 'fuzzy_smc', True, TIE_RMS)} "
        f"(most accurate: {best_turn})."
    )


def findings(study: SentryStudy) -> list[str]:
    """Plain-language findings measured by the study (each sentence quotes its numbers)."""
    out = []
    for vname, label in (("walking", "walking intruder"), ("running", "running intruder (5 m/s)")):
        if vname in study.runs:
            claim = _paper_claim(study.runs[vname], label)
            if claim:
                out.append(claim)
    w = study.runs.get("walking")
    if w:
        m = {c: r.metrics for c, r in w.items()}
        quick = {k: x for k, x in w.items() if (x.metrics.get("acquisition_time_s") or 1e9) < 1.0}
        c, v = _best(quick, "rms_pointing_error_mrad")
        if c:
            a = w[c].metrics
            out.append(
                f"Best controller on the walking intruder (of those acquiring within 1 s): {c}, RMS pointing error "
                f"{v:.3g} mrad ({v / 1.7453:.3g} x the 0.1 deg = 1.75 mrad target), acquisition in "
                f"{a['acquisition_time_s']:.3g} s (target "
                f"< 1 s), peak leg force {a['peak_leg_force_N']:.3g} N and speed {a['peak_leg_speed_m_s']:.3g} m/s "
                f"(limits {'respected' if a['force_limit_respected'] and a['speed_limit_respected'] else 'EXCEEDED'})."
            )
        if "kinematic" in m:
            k = m["kinematic"]
            out.append(
                "The kinematic (leg) controller servoes the leg lengths only; from the initial pose near the "
                "singular home it first drives the platform towards another orientation with the same leg lengths "
                f"(as §9.2 describes) and acquires the target only at {k['acquisition_time_s'] or float('nan'):.3g} s."
                if k["acquisition_time_s"] is None or k["acquisition_time_s"] > 2.0 else
                f"The kinematic (leg) controller acquires in {k['acquisition_time_s']:.3g} s."
            )
    r = study.runs.get("running")
    if r:
        quick = {k: x for k, x in r.items() if (x.metrics.get("acquisition_time_s") or 1e9) < 1.0}
        c, v = _best(quick, "rms_pointing_error_mrad")
        if c:
            out.append(f"Running intruder (5 m/s): best {c} (of those acquiring within 1 s), RMS {v:.3g} mrad = "
                       f"{v * 0.0572958:.3g} deg (target 0.5 deg).")
    n = study.runs.get("noisy_fixes")
    if n:
        c, v = _best(n, "rms_pointing_error_mrad")
        if c:
            out.append(f"Noisy fixes (0.2 m at 25 Hz, constant-velocity Kalman filter): best {c}, RMS {v:.3g} mrad; "
                       "the error is set by the filtered fix itself (0.2 m at 3.6 m range is 55 mrad raw), not "
                       "by the controller.")
    for var in ("mass_plus_20", "mass_minus_20"):
        if var in study.runs and "computed_torque" in study.runs[var]:
            ct = study.runs[var]["computed_torque"].metrics
            rms = ct["rms_pointing_error_mrad"]
            base = w["computed_torque"].metrics["rms_pointing_error_mrad"] if w and "computed_torque" in w else None
            out.append(f"Plant masses {'+' if 'plus' in var else '-'}20 % off the controller's model: computed "
                       f"torque RMS {rms:.3g} mrad (exact model: {base:.3g} mrad), acquisition "
                       f"{ct['acquisition_time_s']:.3g} s." if rms is not None and base is not None else
                       f"Plant masses off by 20 % ({var}): computed torque did not acquire.")
    pr = study.runs.get("paper_roll")
    if pr and w:
        from ..workspace.metrics import jacobian_measures

        design = sentry_design()
        any_w, any_p = next(iter(w.values())), next(iter(pr.values()))
        ic_w = jacobian_measures(design, any_w.reference.q[1000:])[1]
        ic_p = jacobian_measures(design, any_p.reference.q[1000:])[1]
        bw_, bp_ = best_controller(w), best_controller(pr)
        rms_w = w[bw_].metrics["rms_pointing_error_mrad"] if bw_ else float("nan")
        rms_p = pr[bp_].metrics["rms_pointing_error_mrad"] if bp_ else float("nan")
        out.append(
            "The free roll: with delta = 0 every roll crosses the singular surface between Tab. 2 points 3 and 5 "
            "(det J changes sign there whatever the roll), so no schedule avoids it; the schedule keeps the "
            f"Jacobian better conditioned elsewhere (median inverse condition number along the path after 1 s: "
            f"{np.median(ic_w):.3g} with the schedule, {np.median(ic_p):.3g} with the paper's 0.01 rad) and the "
            f"legs off their stroke ends; best RMS pointing error {rms_w:.3g} mrad with the schedule ({bw_}), "
            f"{rms_p:.3g} mrad with 0.01 rad ({bp_})."
        )
    return out
