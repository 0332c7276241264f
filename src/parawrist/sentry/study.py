"""Every controller on every scenario variant (paper §9 and beyond).

Judging the study (targets, verdicts, findings) is :mod:`parawrist.assessment`'s job.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..control.controllers import CONTROLLERS, tuned
from ..design import Design
from .scenario import (
    DEFAULT_BANDWIDTH,
    Scenario,
    ScenarioRun,
    build_reference,
    run_scenario,
    sentry_design,
)

__all__ = ["VARIANTS", "SentryStudy", "run_study", "tuned_controllers"]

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

    runs: dict[str, dict[str, ScenarioRun]]
    wall: dict[str, dict[str, float]]
    reference_wall: dict[str, float]
    variants: dict[str, Scenario]


def run_study(variants: Mapping[str, Scenario] | None = None, controllers: Sequence[str] = CONTROLLERS, *,
              progress: Callable[[int, int, str], None] | None = None) -> SentryStudy:
    """Run every controller on every variant; ``progress(done, total, label)`` after each run."""
    variants = VARIANTS if variants is None else variants
    design = sentry_design()
    runs: dict[str, dict[str, ScenarioRun]] = {}
    wall: dict[str, dict[str, float]] = {}
    rwall: dict[str, float] = {}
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


def tuned_controllers(controllers: Sequence[str], design: Design | None = None) -> dict[str, tuple[float, Any]]:
    """The controllers as :func:`run_scenario` tunes them: name -> (bandwidth omega, rad/s; tuned controller).

    Each family at its :data:`~parawrist.sentry.scenario.DEFAULT_BANDWIDTH` on ``design`` (default
    :func:`sentry_design`); names without a default bandwidth are left out.
    """
    design = sentry_design() if design is None else design
    out = {}
    for c in controllers:
        omega = DEFAULT_BANDWIDTH.get(c)
        if omega is not None:
            out[c] = (omega, tuned(c, design, omega))
    return out
