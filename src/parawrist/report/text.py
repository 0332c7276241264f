"""Plain-text formatting of judged results: values, verdict words, the findings as sentences.

Formats only: every number comes from :mod:`parawrist.assessment` (or the metrics it reads).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from ..assessment import (
    BestController,
    ClaimVerdict,
    Finding,
    FreeRoll,
    LegServoAcquisition,
    ModelError,
    NoisyFixes,
    PaperClaim,
)

__all__ = ["fmt", "verdict_word", "finding_text", "findings_text", "subject"]


def fmt(v: Any, spec: str = ".3g", none: str = "n/a") -> str:
    """``v`` formatted with ``spec``; ``none`` for None or a non-finite float; yes / NO for a bool."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return none
    if isinstance(v, bool):
        return "yes" if v else "NO"
    return format(v, spec)


def verdict_word(passed: bool | None) -> str:
    """PASS, FAIL, or "not run" (None)."""
    return "not run" if passed is None else ("PASS" if passed else "FAIL")


def _values(d: Mapping[str, float | None], unit: str) -> str:
    return ", ".join(f"{c} {v:.3g} {unit}" if v is not None else f"{c} n/a" for c, v in d.items())


def _verdict(v: ClaimVerdict) -> str:
    if v.outcome == "tie":
        return (f"a tie (within {v.tolerance * 100:.0f} %)" if v.relative else
                f"a tie (within {v.tolerance * 1e3:.0f} ms)")
    return v.outcome


def subject(variant: str, track: str | None = None, *, speed: float | None = None) -> str:
    """What a variant's runs aim at, in words: "walking intruder" (Tab. 2), or "your track 'NAME'" with
    ``track`` (the name of a user's track; the variant in brackets unless it is the base, ``walking``)."""
    if track is not None:
        return f"your track {track!r}" + ("" if variant == "walking" else f" ({variant})")
    if variant == "walking":
        return "walking intruder"
    return f"{variant} intruder" + ("" if speed is None else f" ({speed:g} m/s)")


def _paper_claim(f: PaperClaim, track: str | None = None) -> str:
    pid, fpd, fsmc = f.verdicts
    label = subject(f.variant, track, speed=f.speed)
    return (
        f"The paper's claim (§10: PID poorest, fuzzy PD fastest, fuzzy sliding mode most accurate when the "
        f"{'intruder' if track is None else 'target'} turns), {label}: acquisition {_values(f.acquisition_s, 's')}; "
        f"RMS pointing error after acquisition {_values(f.rms_mrad, 'mrad')}; RMS error within 1 s of the turns "
        f"{_values(f.rms_at_turns_mrad, 'mrad')}. PID poorest: {_verdict(pid)} (poorest: {pid.winner}); fuzzy PD "
        f"fastest: {_verdict(fpd)} (fastest: {fpd.winner}); fuzzy sliding mode most accurate at the turns: "
        f"{_verdict(fsmc)} (most accurate: {fsmc.winner})."
    )


def _best(f: BestController, track: str | None = None) -> str:
    if f.variant == "walking":
        return (
            f"Best controller on {'the ' if track is None else ''}{subject(f.variant, track)} (of those acquiring within {f.acquire_within:g} s): "
            f"{f.controller}, RMS pointing error {f.rms_mrad:.3g} mrad ({f.rms_mrad / f.target_mrad:.3g} x the "
            f"{f.target_deg:g} deg = {f.target_mrad:.3g} mrad target), acquisition in {f.acquisition_s:.3g} s "
            f"(target < {f.acquire_within:g} s), peak leg force {f.peak_leg_force_N:.3g} N and speed "
            f"{f.peak_leg_speed_m_s:.3g} m/s (limits {'respected' if f.limits_respected else 'EXCEEDED'})."
        )
    lead = (f"Running intruder ({f.speed:g} m/s)" if track is None else
            subject(f.variant, track)[0].upper() + subject(f.variant, track)[1:])
    return (f"{lead}: best {f.controller} (of those acquiring within "
            f"{f.acquire_within:g} s), RMS {f.rms_mrad:.3g} mrad = {f.rms_deg:.3g} deg (target {f.target_deg:g} deg).")


def _leg_servo(f: LegServoAcquisition, track: str | None = None) -> str:
    if f.late:
        acq = f.acquisition_s if f.acquisition_s is not None else float("nan")
        return ("The kinematic (leg) controller servoes the leg lengths only; from the initial pose near the "
                "singular home it first drives the platform towards another orientation with the same leg lengths "
                f"(as §9.2 describes) and acquires the target only at {acq:.3g} s.")
    return f"The kinematic (leg) controller acquires in {f.acquisition_s:.3g} s."


def _noisy(f: NoisyFixes, track: str | None = None) -> str:
    return (f"Noisy fixes ({f.noise_m:g} m at {f.fix_rate_hz:g} Hz, constant-velocity Kalman filter): best "
            f"{f.controller}, RMS {f.rms_mrad:.3g} mrad; the error is set by the filtered fix itself "
            f"({f.noise_m:g} m at {f.closest_range_m:.2g} m range is {f.raw_mrad:.2g} mrad raw), not by the "
            "controller.")


def _model_error(f: ModelError, track: str | None = None) -> str:
    pct = f"{abs(f.mass_error) * 100:.0f} %"
    if f.rms_mrad is not None and f.exact_rms_mrad is not None:
        return (f"Plant masses {'+' if f.mass_error > 0 else '-'}{pct} off the controller's model: computed "
                f"torque RMS {f.rms_mrad:.3g} mrad (exact model: {f.exact_rms_mrad:.3g} mrad), acquisition "
                f"{f.acquisition_s:.3g} s.")
    return f"Plant masses off by {pct} ({f.variant}): computed torque did not acquire."


def _free_roll(f: FreeRoll, track: str | None = None) -> str:
    where = ("every roll crosses the singular surface between Tab. 2 points 3 and 5 (det J changes sign there "
             "whatever the roll)" if track is None else
             f"where your track {track!r} crosses the singular surface det J = 0, every roll crosses it (its sign "
             "does not depend on the roll)")
    return (
        f"The free roll: with delta = 0 {where}, so no schedule avoids it; the schedule keeps the "
        f"Jacobian better conditioned elsewhere (median inverse condition number along the path after "
        f"{f.after_s:g} s: {f.median_inverse_condition_schedule:.3g} with the schedule, "
        f"{f.median_inverse_condition_paper:.3g} with the paper's {f.paper_roll:g} rad) and the legs off their "
        f"stroke ends; best RMS pointing error {f.rms_schedule_mrad:.3g} mrad with the schedule ({f.best_schedule}), "
        f"{f.rms_paper_mrad:.3g} mrad with {f.paper_roll:g} rad ({f.best_paper})."
    )


_FORMATTERS: dict[type, Callable[..., str]] = {
    PaperClaim: _paper_claim, BestController: _best, LegServoAcquisition: _leg_servo, NoisyFixes: _noisy,
    ModelError: _model_error, FreeRoll: _free_roll}


def finding_text(f: Finding, track: str | None = None) -> str:
    """One finding as a sentence quoting its numbers; ``track``: the name of the user's track the study ran
    on (None: Tab. 2, whose words -- intruder, its points -- are used only then)."""
    return _FORMATTERS[type(f)](f, track)


def findings_text(findings: Sequence[Finding], track: str | None = None) -> list[str]:
    """Every finding as a sentence (the ``findings`` of ``metrics.json``); ``track`` as :func:`finding_text`."""
    return [finding_text(f, track) for f in findings]
