"""The sentry's targets and their verdicts (pass / fail computed from the metrics).

:data:`TARGETS` is the one table of the targets: each :class:`Target` holds its threshold, unit,
comparison, the metric and variant it judges, and where the number comes from.  :func:`judge`
measures them on a :class:`~parawrist.sentry.study.SentryStudy`; nothing here formats text.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..tolerances import ACQUIRE_WITHIN as SCENARIO_ACQUIRE_WITHIN
from ..tolerances import CHATTER_LIMIT

__all__ = ["Target", "TargetResult", "TARGETS", "ACQUIRE_WITHIN", "best_controller", "judge", "targets"]

#: The best controller of a variant is chosen among those acquiring within this time, s (the
#: acquisition target below; the one value the runs' ``late_acquisition`` status uses too).
ACQUIRE_WITHIN = SCENARIO_ACQUIRE_WITHIN


@dataclass(frozen=True)
class Target:
    """One target: ``metric`` of the best controller of ``variant`` compared with ``threshold``.

    ``comparison`` is ``"<="`` or ``"<"`` (measured against threshold), or ``"never"`` for the
    actuator limits (no run of any controller in any variant exceeds them; no threshold).  The
    ``"every"`` targets (``variant`` None, e.g. chatter) hold the worst value over every run.
    """

    key: str
    description: str
    threshold: float | None
    unit: str
    comparison: str
    variant: str | None
    metric: str | None
    source: str

    def passes(self, value: float | None) -> bool:
        """Whether a measured ``value`` meets the threshold (False when not measured)."""
        if value is None or self.threshold is None:
            return False
        return value <= self.threshold if self.comparison == "<=" else value < self.threshold


#: The targets of the sentry study, key -> :class:`Target` (RMS: of the pointing error after
#: acquisition, ``scenario_metrics``).
TARGETS: dict[str, Target] = {t.key: t for t in (
    Target("walking_rms", "best controller, walking intruder (1.4 m/s): RMS pointing error after acquisition",
           0.1, "deg", "<=", "walking", "rms_pointing_error_deg",
           "project requirement: a tenth of a degree on a walking intruder"),
    Target("running_rms", "best controller, running intruder (5 m/s): RMS pointing error after acquisition",
           0.5, "deg", "<=", "running", "rms_pointing_error_deg",
           "project requirement: half a degree on a running intruder"),
    Target("acquisition", "best controller, walking intruder: acquisition time (error inside the 1.1 deg FOV "
           "for 0.5 s)", ACQUIRE_WITHIN, "s", "<", "walking", "acquisition_time_s",
           "project requirement; acquisition as defined by scenario_metrics (1.1 deg FOV, 0.5 s hold)"),
    Target("limits", "every controller in every variant: actuator force (100 N) and speed (0.5 m/s) limits never "
           "exceeded", None, "", "never", None, None,
           "the design's actuator limits (Design.max_force, Design.max_speed), checked by scenario_metrics"),
    Target("no_aborts", "every controller in every variant: runs that aborted or failed to track (status not ok: "
           "an abort, not_acquired, late_acquisition, lost_lock or branch_error)", 0, "runs", "<=",
           None, "status", "issue 10: a run never aborts on a good track; issue 18: nor fails silently"),
    Target("chatter", "every controller in every variant: chatter fraction after acquisition (a leg's command "
           "reversing its change by more than 5 N)", CHATTER_LIMIT, "", "<", None, "chatter_fraction",
           "issue 10 / CONVENTIONS.md: a controller chatters above 1 % of the control steps"),
)}


@dataclass(frozen=True)
class TargetResult:
    """A target measured on a study.

    ``variant`` is the variant judged (for ``limits`` the list of every variant run),
    ``controller`` the best controller (:func:`best_controller`), ``measured`` the value (None when
    not measured; for ``limits`` ``{"runs_exceeding": [...]}``), ``passed`` True / False, or None
    when the variant was not run; ``all_runs_exceeding`` ("variant/controller") for ``limits`` only.
    """

    target: Target
    variant: str | list[str] | None
    controller: str | None
    measured: Any
    passed: bool | None
    all_runs_exceeding: list[str] | None = None

    def to_dict(self) -> dict:
        """The JSON form (``metrics.json`` ``targets``): description, threshold, unit, variant, controller,
        measured, passed (and all_runs_exceeding for ``limits``)."""
        t = self.target
        out = {"description": t.description, "threshold": t.threshold, "unit": t.unit, "variant": self.variant,
               "controller": self.controller, "measured": self.measured, "passed": self.passed}
        if self.all_runs_exceeding is not None:
            out["all_runs_exceeding"] = list(self.all_runs_exceeding)
        return out


def _metrics(run: Any) -> Mapping[str, Any]:
    return run.metrics


def best_controller(runs: Mapping[str, Any], *, acquire_within: float = ACQUIRE_WITHIN) -> str | None:
    """The controller of lowest RMS pointing error after acquisition among those acquiring within
    ``acquire_within`` s; among all that acquire when none does; None if none acquires.

    ``runs``: controller -> run (anything with ``.metrics``, a mapping of ``scenario_metrics`` keys).
    """
    def rms(c: str) -> Any:
        return _metrics(runs[c]).get("rms_pointing_error_mrad")

    have = [c for c in runs if rms(c) is not None]
    quick = [c for c in have if (_metrics(runs[c]).get("acquisition_time_s") is not None
                                 and _metrics(runs[c])["acquisition_time_s"] < acquire_within)]
    pool = quick or have
    return min(pool, key=rms) if pool else None


def judge(study: Any) -> dict[str, TargetResult]:
    """Every target of :data:`TARGETS` measured on ``study`` (a ``SentryStudy``): key -> :class:`TargetResult`."""
    out: dict[str, TargetResult] = {}
    best = {v: (best_controller(study.runs[v]) if study.runs.get(v) else None) for v in ("walking", "running")}
    for key, t in TARGETS.items():
        if t.comparison == "never" or t.variant is None or t.metric is None:
            continue
        runs = study.runs.get(t.variant)
        c = best[t.variant]
        v = _metrics(runs[c]).get(t.metric) if c else None
        out[key] = TargetResult(t, t.variant, c, v, None if not runs else t.passes(v))
    judged = [vn for vn in study.variants if vn in study.runs]
    exceeding = [f"{vn}/{c}" for vn, runs in study.runs.items() for c, x in runs.items()
                 if not (_metrics(x).get("force_limit_respected", False)
                         and _metrics(x).get("speed_limit_respected", False)
                         and _metrics(x).get("stroke_respected", True) is not False)]
    out["limits"] = TargetResult(TARGETS["limits"], judged, best["walking"], {"runs_exceeding": exceeding},
                                 not exceeding if study.runs else None, all_runs_exceeding=exceeding)
    aborted = [f"{vn}/{c}" for vn, runs in study.runs.items() for c, x in runs.items()
               if _metrics(x).get("status", "ok") != "ok"]
    out["no_aborts"] = TargetResult(TARGETS["no_aborts"], judged, aborted[0] if aborted else None, len(aborted),
                                    TARGETS["no_aborts"].passes(len(aborted)) if study.runs else None,
                                    all_runs_exceeding=aborted)
    chat: dict[str, float] = {f"{vn}/{c}": _metrics(x)["chatter_fraction"] for vn, runs in study.runs.items()
                              for c, x in runs.items() if _metrics(x).get("chatter_fraction") is not None}
    worst = max(chat, key=lambda k: chat[k]) if chat else None
    over = [k for k, v in chat.items() if not TARGETS["chatter"].passes(v)]
    out["chatter"] = TargetResult(TARGETS["chatter"], judged, worst, chat[worst] if worst else None,
                                  (not over) if chat else None, all_runs_exceeding=over)
    return out


def targets(study: Any) -> dict[str, dict]:
    """:func:`judge` in its JSON form: key -> :meth:`TargetResult.to_dict` (the ``targets`` of ``metrics.json``)."""
    return {k: r.to_dict() for k, r in judge(study).items()}
