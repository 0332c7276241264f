"""The findings of the sentry study, as data: what was measured and what it says about the claims.

Each finding is a frozen dataclass of numbers and names taken from the study's metrics and
scenarios; :mod:`parawrist.report.text` turns them into sentences.  The paper's claims (§10) are
judged with ties: two controllers within :data:`TIE_ACQUISITION` of acquisition time or
:data:`TIE_RMS` (relative) of RMS error are a tie.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..kinematics import inverse_condition
from .targets import ACQUIRE_WITHIN, TARGETS, best_controller

__all__ = [
    "TIE_ACQUISITION", "TIE_RMS", "LATE_ACQUISITION", "CONDITION_AFTER", "ClaimVerdict", "PaperClaim",
    "BestController", "LegServoAcquisition", "NoisyFixes", "ModelError", "FreeRoll", "Finding", "findings",
    "claim_verdict",
]

#: Differences below these are ties: two control steps of acquisition time (s), and 5 % of RMS
#: pointing error.
TIE_ACQUISITION = 2e-3
TIE_RMS = 0.05
#: The leg servo's acquisition counts as late (the wrong assembly mode first, §9.2) after this, s.
LATE_ACQUISITION = 2.0
#: The free-roll finding compares the conditioning along the path from this time on, s (after the
#: first slew).
CONDITION_AFTER = 1.0
#: The three controllers of the paper's claim (§10), in the order the claim names them.
PAPER_CONTROLLERS = ("pid", "fuzzy_pd", "fuzzy_smc")


@dataclass(frozen=True)
class ClaimVerdict:
    """One part of the paper's claim: ``expected`` (the controller the paper names) against ``winner``
    (the one measured).  ``outcome``: ``"holds"``, ``"tie"`` (``expected`` within ``tolerance`` of the
    winner: relative when ``relative``, else s), ``"does not hold"`` or ``"not measured"``."""

    claim: str
    expected: str
    winner: str | None
    outcome: str
    tolerance: float
    relative: bool


@dataclass(frozen=True)
class PaperClaim:
    """The paper's claim (§10: PID poorest, fuzzy PD fastest, fuzzy sliding mode most accurate at the
    turns) on one variant (intruder ``speed``, m/s): the measured values per controller (s, mrad;
    None = not measured) and the three verdicts (``pid_poorest``, ``fuzzy_pd_fastest``,
    ``fuzzy_smc_most_accurate_at_turns``)."""

    variant: str
    speed: float
    acquisition_s: Mapping[str, float | None]
    rms_mrad: Mapping[str, float | None]
    rms_at_turns_mrad: Mapping[str, float | None]
    verdicts: tuple[ClaimVerdict, ...]


@dataclass(frozen=True)
class BestController:
    """The best controller of a variant among those acquiring within ``acquire_within`` s, against the
    variant's RMS target (``target_deg``; ``target_mrad`` the same in mrad)."""

    variant: str
    speed: float
    controller: str
    rms_mrad: float
    rms_deg: float
    target_deg: float
    target_mrad: float
    acquire_within: float
    acquisition_s: float
    peak_leg_force_N: float
    peak_leg_speed_m_s: float
    limits_respected: bool


@dataclass(frozen=True)
class LegServoAcquisition:
    """When the kinematic (leg) controller acquires (s, None = never), and whether that is late
    (after ``late_after`` s: it first drives the platform to another assembly mode)."""

    acquisition_s: float | None
    late_after: float

    @property
    def late(self) -> bool:
        return self.acquisition_s is None or self.acquisition_s > self.late_after


@dataclass(frozen=True)
class NoisyFixes:
    """Noisy fixes (``noise_m`` at ``fix_rate_hz``): the best controller's RMS, and the raw angular error
    of one fix at the path's closest horizontal range (``raw_mrad = noise / range``)."""

    variant: str
    controller: str
    rms_mrad: float
    noise_m: float
    fix_rate_hz: float
    closest_range_m: float
    raw_mrad: float


@dataclass(frozen=True)
class ModelError:
    """Computed torque with plant masses off the controller's model by ``mass_error`` (relative):
    its RMS (mrad, None = never acquired) and acquisition (s), against the exact model's RMS."""

    variant: str
    mass_error: float
    rms_mrad: float | None
    acquisition_s: float | None
    exact_rms_mrad: float | None


@dataclass(frozen=True)
class FreeRoll:
    """The roll schedule against the paper's constant roll (``paper_roll`` rad): median inverse
    condition number along the path after ``after_s`` s and the best RMS (mrad, NaN = none) of each."""

    paper_roll: float
    after_s: float
    median_inverse_condition_schedule: float
    median_inverse_condition_paper: float
    best_schedule: str | None
    best_paper: str | None
    rms_schedule_mrad: float
    rms_paper_mrad: float


Finding = PaperClaim | BestController | LegServoAcquisition | NoisyFixes | ModelError | FreeRoll


def _m(run: Any) -> Mapping[str, Any]:
    return run.metrics


def claim_verdict(claim: str, values: Mapping[str, Any], winner: str | None, expected: str, *,
                  relative: bool, tolerance: float) -> ClaimVerdict:
    """Judge "``expected`` is the one" against the measured ``winner`` of ``values``, tie-aware.

    A tie: ``|values[expected] - values[winner]| <= tolerance * |values[winner]|`` when ``relative``,
    else ``<= tolerance + 1e-9`` (s; the 1e-9 absorbs rounding of the control-step times).
    """
    if winner is None or values.get(expected) is None:
        outcome = "not measured"
    elif winner == expected:
        outcome = "holds"
    else:
        gap = abs(values[expected] - values[winner])
        tie = (gap <= tolerance * abs(values[winner])) if relative else (gap <= tolerance + 1e-9)
        outcome = "tie" if tie else "does not hold"
    return ClaimVerdict(claim, expected, winner, outcome, tolerance, relative)


def _pick(d: Mapping[str, Any], fn: Any) -> str | None:
    ok = [c for c in d if d[c] is not None]
    return fn(ok, key=lambda c: d[c]) if ok else None


def _paper_claim(variant: str, speed: float, runs: Mapping[str, Any]) -> PaperClaim | None:
    if not all(c in runs for c in PAPER_CONTROLLERS):
        return None
    acq = {c: _m(runs[c])["acquisition_time_s"] for c in PAPER_CONTROLLERS}
    rms = {c: _m(runs[c])["rms_pointing_error_mrad"] for c in PAPER_CONTROLLERS}
    turns = {c: _m(runs[c])["rms_error_at_turns_mrad"] for c in PAPER_CONTROLLERS}
    verdicts = (
        claim_verdict("pid_poorest", rms, _pick(rms, max), "pid", relative=True, tolerance=TIE_RMS),
        claim_verdict("fuzzy_pd_fastest", acq, _pick(acq, min), "fuzzy_pd", relative=False,
                      tolerance=TIE_ACQUISITION),
        claim_verdict("fuzzy_smc_most_accurate_at_turns", turns, _pick(turns, min), "fuzzy_smc", relative=True,
                      tolerance=TIE_RMS),
    )
    return PaperClaim(variant, speed, acq, rms, turns, verdicts)


def _lowest(runs: Mapping[str, Any], key: str) -> tuple[str | None, Any]:
    vals: dict[str, Any] = {c: _m(r).get(key) for c, r in runs.items() if _m(r).get(key) is not None}
    if not vals:
        return None, None
    c = min(vals, key=lambda k: vals[k])
    return c, vals[c]


def _quick(runs: Mapping[str, Any]) -> dict[str, Any]:
    return {c: r for c, r in runs.items() if (_m(r).get("acquisition_time_s") or 1e9) < ACQUIRE_WITHIN}


def _best_quick(study: Any, variant: str, target_key: str) -> BestController | None:
    runs = study.runs[variant]
    c, v = _lowest(_quick(runs), "rms_pointing_error_mrad")
    if not c:
        return None
    a = _m(runs[c])
    thr: Any = TARGETS[target_key].threshold
    return BestController(
        variant, study.variants[variant].speed, c, v, math.degrees(v / 1e3), thr, 1e3 * math.radians(thr),
        ACQUIRE_WITHIN, a["acquisition_time_s"], a["peak_leg_force_N"], a["peak_leg_speed_m_s"],
        bool(a["force_limit_respected"] and a["speed_limit_respected"]))


def findings(study: Any) -> list[Finding]:
    """The findings measured by ``study`` (a ``SentryStudy``), in the order the report lists them.

    The paper's claim on the walking and running variants; the best walking controller; when the
    leg servo acquires; the best running controller; the noisy fixes; computed torque under a wrong
    mass model; the free roll.  A finding whose variants were not run is left out.
    """
    out: list[Finding] = []
    for vname in ("walking", "running"):
        if vname in study.runs:
            claim = _paper_claim(vname, study.variants[vname].speed, study.runs[vname])
            if claim:
                out.append(claim)
    w = study.runs.get("walking")
    if w:
        b = _best_quick(study, "walking", "walking_rms")
        if b:
            out.append(b)
        if "kinematic" in w:
            out.append(LegServoAcquisition(_m(w["kinematic"])["acquisition_time_s"], LATE_ACQUISITION))
    if study.runs.get("running"):
        b = _best_quick(study, "running", "running_rms")
        if b:
            out.append(b)
    n = study.runs.get("noisy_fixes")
    if n:
        c, v = _lowest(n, "rms_pointing_error_mrad")
        if c:
            sc = study.variants["noisy_fixes"]
            rng = float(np.min(np.linalg.norm(sc.target_track.points, axis=1)))
            out.append(NoisyFixes("noisy_fixes", c, v, sc.noise, sc.fix_rate, rng, 1e3 * sc.noise / rng))
    for var in ("mass_plus_20", "mass_minus_20"):
        if var in study.runs and "computed_torque" in study.runs[var]:
            ct = _m(study.runs[var]["computed_torque"])
            base = _m(w["computed_torque"])["rms_pointing_error_mrad"] if w and "computed_torque" in w else None
            out.append(ModelError(var, study.variants[var].mass_error, ct["rms_pointing_error_mrad"],
                                  ct["acquisition_time_s"], base))
    pr = study.runs.get("paper_roll")
    if pr and w:
        design = study.design
        k = int(round(CONDITION_AFTER / study.variants["walking"].control_dt))
        kp = int(round(CONDITION_AFTER / study.variants["paper_roll"].control_dt))
        ic_w = inverse_condition(design, next(iter(w.values())).reference.q[k:])
        ic_p = inverse_condition(design, next(iter(pr.values())).reference.q[kp:])
        bw_, bp_ = best_controller(w), best_controller(pr)
        out.append(FreeRoll(
            study.variants["paper_roll"].roll, CONDITION_AFTER, float(np.median(ic_w)), float(np.median(ic_p)),
            bw_, bp_, _m(w[bw_])["rms_pointing_error_mrad"] if bw_ else float("nan"),
            _m(pr[bp_])["rms_pointing_error_mrad"] if bp_ else float("nan")))
    return out
