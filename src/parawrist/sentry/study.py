"""Every controller on every scenario variant, and the findings (paper §9 and beyond)."""

from __future__ import annotations

import time
from dataclasses import dataclass

from ..control.controllers import CONTROLLERS
from .scenario import Scenario, ScenarioRun, build_reference, run_scenario, sentry_design

__all__ = ["VARIANTS", "SentryStudy", "run_study", "findings"]

#: The scenario variants of the sentry study (name -> Scenario).
VARIANTS = {
    "walking": Scenario(),
    "running": Scenario(speed=5.0),
    "noisy_fixes": Scenario(noise=0.2, fix_rate=25.0),
    "mass_plus_20": Scenario(mass_error=0.2),
    "mass_minus_20": Scenario(mass_error=-0.2),
    "paper_roll": Scenario(roll=0.01),
}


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


def _best(runs: dict[str, ScenarioRun], key: str, lower=True):
    vals = {c: r.metrics.get(key) for c, r in runs.items() if r.metrics.get(key) is not None}
    if not vals:
        return None, None
    c = min(vals, key=vals.get) if lower else max(vals, key=vals.get)
    return c, vals[c]


def findings(study: SentryStudy) -> list[str]:
    """Plain-language findings measured by the study (each sentence quotes its numbers)."""
    out = []
    w = study.runs.get("walking")
    if w:
        m = {c: r.metrics for c, r in w.items()}
        paper = [c for c in ("pid", "fuzzy_pd", "fuzzy_smc") if c in m]
        if paper:
            acq = {c: m[c]["acquisition_time_s"] for c in paper}
            rms = {c: m[c]["rms_pointing_error_mrad"] for c in paper}
            turns = {c: m[c]["rms_error_at_turns_mrad"] for c in paper}
            fmt = lambda d, u: ", ".join(f"{c} {v:.3g} {u}" if v is not None else f"{c} n/a" for c, v in d.items())  # noqa: E731
            fastest = min((c for c in acq if acq[c] is not None), key=lambda c: acq[c], default=None)
            poorest = max((c for c in rms if rms[c] is not None), key=lambda c: rms[c], default=None)
            best_turn = min((c for c in turns if turns[c] is not None), key=lambda c: turns[c], default=None)
            out.append(
                "Paper's claim (§10: PID poorest, fuzzy PD fastest, fuzzy sliding mode most accurate when the "
                f"intruder turns), walking intruder: acquisition {fmt(acq, 's')}; RMS pointing error after "
                f"acquisition {fmt(rms, 'mrad')}; RMS error within 1 s of the turns {fmt(turns, 'mrad')}. "
                f"Fastest: {fastest} (paper: fuzzy_pd) - {'holds' if fastest == 'fuzzy_pd' else 'does not hold'}; "
                f"poorest: {poorest} (paper: pid) - {'holds' if poorest == 'pid' else 'does not hold'}; "
                f"most accurate at the turns: {best_turn} (paper: fuzzy_smc) - "
                f"{'holds' if best_turn == 'fuzzy_smc' else 'does not hold'}."
            )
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
        worst_p = max((x.metrics["peak_leg_speed_m_s"] for x in pr.values()), default=0.0)
        worst_w = max((x.metrics["peak_leg_speed_m_s"] for x in w.values()), default=0.0)
        out.append(
            "The free roll: every roll crosses the singular surface between Tab. 2 points 3 and 5 (det J changes "
            "sign there for any roll with delta = 0), so the schedule cannot avoid it, only cross it briskly and "
            f"keep the legs off their stroke ends; peak leg speed {worst_w:.3g} m/s with the schedule against "
            f"{worst_p:.3g} m/s with the paper's constant 0.01 rad."
        )
    return out
