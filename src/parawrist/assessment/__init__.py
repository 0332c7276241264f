"""Judging results: the sentry's targets, their verdicts and the findings, as data.

Above the domain packages (it reads a :class:`~parawrist.sentry.study.SentryStudy`), below
:mod:`parawrist.report` and :mod:`parawrist.cli`, which only format what it returns:

* :mod:`.targets` -- :data:`TARGETS` (one table: threshold, unit, comparison, source),
  :func:`best_controller`, :func:`judge` / :func:`targets` (pass / fail from the metrics);
* :mod:`.robustness` -- :data:`ROBUSTNESS_TARGETS` and :func:`judge_robustness` (the robustness
  study), :func:`realism_costs` (what each realism variant costs against its base);
* :mod:`.findings` -- :func:`findings`: frozen dataclasses of the measured numbers behind each
  finding, the paper's claims judged tie-aware (:data:`TIE_ACQUISITION`, :data:`TIE_RMS`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .findings import (
    TIE_ACQUISITION,
    TIE_RMS,
    BestController,
    ClaimVerdict,
    Finding,
    FreeRoll,
    LegServoAcquisition,
    ModelError,
    NoisyFixes,
    PaperClaim,
    findings,
)
from .robustness import ROBUSTNESS_TARGETS, RealismCost, judge_robustness, realism_costs
from .targets import ACQUIRE_WITHIN, TARGETS, Target, TargetResult, best_controller, judge, targets

__all__ = [
    "Assessment", "assess", "TARGETS", "Target", "TargetResult", "ACQUIRE_WITHIN", "best_controller", "judge",
    "targets", "findings", "Finding", "PaperClaim", "ClaimVerdict", "BestController", "LegServoAcquisition",
    "NoisyFixes", "ModelError", "FreeRoll", "TIE_ACQUISITION", "TIE_RMS", "ROBUSTNESS_TARGETS", "judge_robustness",
    "RealismCost", "realism_costs",
]


@dataclass(frozen=True)
class Assessment:
    """A study judged: ``targets`` key -> :class:`TargetResult`, ``findings`` (in report order)."""

    targets: dict[str, TargetResult]
    findings: tuple[Finding, ...]

    def targets_dict(self) -> dict[str, dict]:
        """The targets in their JSON form (``metrics.json`` ``targets``)."""
        return {k: r.to_dict() for k, r in self.targets.items()}


def assess(study: Any) -> Assessment:
    """Judge a ``SentryStudy``: its targets (:func:`judge`) and findings (:func:`findings`)."""
    return Assessment(judge(study), tuple(findings(study)))
