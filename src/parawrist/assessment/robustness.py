"""The robustness study judged (issue 10, "What it must show"), and the cost of each realism option.

:data:`ROBUSTNESS_TARGETS` holds the issue's requirements over the whole battery, with and without
the realism options: no aborted run, no stroke or actuator-limit violation, every controller's
chatter fraction below 1 %, and the best controller's RMS pointing error (after acquisition, over
the reachable time) within 0.1 deg on the walking-pace tracks and 0.5 deg on the 5-7 m/s ones.
:func:`judge_robustness` measures them on :func:`parawrist.sentry.robustness.robustness_summary`;
:func:`realism_costs` measures, on a sentry study, what each realism variant costs in pointing error
against its base variant.  Data only: :mod:`parawrist.report` formats it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..sentry.study import variant_parts
from ..tolerances import CHATTER_LIMIT
from .targets import TARGETS, Target, TargetResult, best_controller

__all__ = ["ROBUSTNESS_TARGETS", "judge_robustness", "RealismCost", "realism_costs"]

#: The targets of the robustness study, key -> :class:`~parawrist.assessment.targets.Target`.
ROBUSTNESS_TARGETS: dict[str, Target] = {t.key: t for t in (
    Target("aborted_runs", "every track, controller and realism: runs that aborted or failed to track (status not "
           "ok: an abort, not_acquired, late_acquisition, lost_lock or branch_error)", 0, "runs",
           "<=", None, "status", "issue 10: 0 aborted runs over the whole battery, with and without realism; "
           "issue 18: none failing silently"),
    Target("limit_violations", "every run: stroke, actuator force (100 N) or speed (0.5 m/s) limit crossed", 0,
           "runs", "<=", None, "stroke_respected, force_limit_respected, speed_limit_respected",
           "issue 10: 0 stroke or actuator-limit violations"),
    Target("chatter", "every controller: largest chatter fraction after acquisition over its runs", CHATTER_LIMIT,
           "", "<", None, "chatter_fraction", "issue 10 / CONVENTIONS.md: chatter below 1 % for every controller"),
    Target("walking_rms", "walking-pace tracks: the best controller's RMS pointing error after acquisition (worst "
           "track)", TARGETS["walking_rms"].threshold, "deg", "<=", None, "rms_pointing_error_deg",
           "issue 10: <= 0.1 deg for walking-speed tracks, realism on and off"),
    Target("sprint_rms", "5-7 m/s tracks: the best controller's RMS pointing error after acquisition (worst "
           "track)", TARGETS["running_rms"].threshold, "deg", "<=", None, "rms_pointing_error_deg",
           "issue 10: <= 0.5 deg at 5-7 m/s, realism on and off"),
)}


def judge_robustness(summary: Mapping[str, Any]) -> dict[str, TargetResult]:
    """Every target of :data:`ROBUSTNESS_TARGETS` on a robustness summary: key -> TargetResult.

    ``summary`` is :func:`parawrist.sentry.robustness.robustness_summary`.  Runs that could not be
    made (``not_run``) leave a target unjudged (``passed`` None) unless it already fails; an RMS
    target is judged on its tracks' best runs: it fails when a track has none (every run aborted).
    ``all_runs_exceeding`` lists the runs (or ``track/realism``) that fail it.
    """
    T = ROBUSTNESS_TARGETS
    missing = bool(summary.get("not_run"))
    out: dict[str, TargetResult] = {}

    def verdict(ok: bool) -> bool | None:
        return False if not ok else (None if missing else True)

    aborted = list(summary.get("aborted", {}))
    out["aborted_runs"] = TargetResult(T["aborted_runs"], None, None, len(aborted),
                                       verdict(T["aborted_runs"].passes(len(aborted))), all_runs_exceeding=aborted)
    viol = list(summary.get("limit_violations", {}))
    out["limit_violations"] = TargetResult(T["limit_violations"], None, None, len(viol),
                                           verdict(T["limit_violations"].passes(len(viol))), all_runs_exceeding=viol)
    chat = {c: v for c, v in summary.get("max_chatter_fraction", {}).items() if v is not None}
    worst = max(chat, key=lambda c: chat[c]) if chat else None
    over = [c for c, v in chat.items() if not T["chatter"].passes(v)]
    out["chatter"] = TargetResult(T["chatter"], None, worst, chat[worst] if worst else None,
                                  verdict(not over) if chat else None, all_runs_exceeding=over)
    for key, pace in (("walking_rms", "walking"), ("sprint_rms", "sprint")):
        vals: dict[str, float | None] = {}
        who: dict[str, str | None] = {}
        for tn, by_r in summary.get("best", {}).items():
            for r, b in by_r.items():
                if b.get("pace") == pace and b.get("runs_made", 1) > 0:  # not made: unjudged
                    vals[f"{tn}/{r}"], who[f"{tn}/{r}"] = b.get("rms_pointing_error_deg"), b.get("controller")
        if not vals:
            out[key] = TargetResult(T[key], [], None, None, None, all_runs_exceeding=[])
            continue
        fails = [k for k, v in vals.items() if not T[key].passes(v)]
        have = {k: v for k, v in vals.items() if v is not None}
        w = max(have, key=lambda k: have[k]) if have else None
        out[key] = TargetResult(T[key], list(dict.fromkeys(k.split("/")[0] for k in vals)),
                                who[w] if w else None, have[w] if w else None, verdict(not fails),
                                all_runs_exceeding=fails)
    return out


@dataclass(frozen=True)
class RealismCost:
    """What a realism variant costs against its base variant (``CONVENTIONS.md`` options; deg).

    ``variant`` (e.g. ``"encoders+friction+latency"``), ``base`` (``"walking"``), ``realism`` (the
    options); ``per_controller`` {controller: (base RMS, variant RMS, variant - base)} (None where a run
    has no RMS); ``best_base`` / ``best_variant`` the best controller of each
    (:func:`~parawrist.assessment.targets.best_controller`) and ``best_delta_deg`` the difference of
    their RMS pointing errors (None when one is missing).
    """

    variant: str
    base: str
    realism: str
    per_controller: Mapping[str, tuple[float | None, float | None, float | None]]
    best_base: str | None
    best_variant: str | None
    best_base_deg: float | None
    best_variant_deg: float | None
    best_delta_deg: float | None

    def to_dict(self) -> dict[str, Any]:
        """The JSON form (``metrics.json`` ``realism_costs``)."""
        return {"variant": self.variant, "base": self.base, "realism": self.realism,
                "per_controller": {c: {"base_rms_deg": b, "rms_deg": v, "delta_rms_deg": d}
                                   for c, (b, v, d) in self.per_controller.items()},
                "best_base": self.best_base, "best_variant": self.best_variant, "best_base_rms_deg": self.best_base_deg,
                "best_rms_deg": self.best_variant_deg, "best_delta_rms_deg": self.best_delta_deg}


def realism_costs(study: Any) -> list[RealismCost]:
    """The cost of each realism variant of a sentry study against its base variant, in variant order.

    A variant name with realism options (``"encoders"``, ``"running+friction"``, ...;
    :func:`parawrist.sentry.study.variant_parts`) is compared with its base (``"walking"``,
    ``"running"``) when the base was run too: per controller the change of
    ``rms_pointing_error_deg``, and the change of the best controller's.  Variants without options,
    or whose base was not run, are left out.
    """
    out = []
    for vn, runs in study.runs.items():
        try:
            base, realism = variant_parts(vn)
        except ValueError:
            continue
        if not realism or base not in study.runs:
            continue
        b_runs = study.runs[base]
        per = {}
        for c in runs:
            v = runs[c].metrics.get("rms_pointing_error_deg")
            b = b_runs[c].metrics.get("rms_pointing_error_deg") if c in b_runs else None
            per[c] = (b, v, None if (b is None or v is None) else v - b)
        cb, cv = best_controller(b_runs), best_controller(runs)
        bb = b_runs[cb].metrics.get("rms_pointing_error_deg") if cb else None
        bv = runs[cv].metrics.get("rms_pointing_error_deg") if cv else None
        out.append(RealismCost(vn, base, realism, per, cb, cv, bb, bv,
                               None if (bb is None or bv is None) else bv - bb))
    return out
