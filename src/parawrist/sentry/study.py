"""Every controller on every scenario variant (paper §9 and beyond).

Judging the study (targets, verdicts, findings) is :mod:`parawrist.assessment`'s job.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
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
from .track import Track

__all__ = ["VARIANTS", "TAB2_ONLY_VARIANTS", "SentryStudy", "run_study", "scenario_variants", "tuned_controllers"]

#: The scenario variants of the sentry study (name -> Scenario).
VARIANTS = {
    "walking": Scenario(),
    "running": Scenario(speed=5.0),
    "noisy_fixes": Scenario(noise=0.2, fix_rate=25.0),
    "mass_plus_20": Scenario(mass_error=0.2),
    "mass_minus_20": Scenario(mass_error=-0.2),
    "paper_roll": Scenario(roll=0.01),
}
#: The variants that only make sense on Tab. 2 (they set the intruder's speed on it): on a user's track,
#: whose own times set the speed, they are not run.  The others (noisy fixes, mass errors, the paper's
#: constant roll) apply to any track.
TAB2_ONLY_VARIANTS = ("running",)


def scenario_variants(names: Sequence[str] | None = None, *, track: Track | None = None,
                      **options: Any) -> dict[str, Scenario]:
    """The named variants of :data:`VARIANTS` (default: all; on a ``track``, all but
    :data:`TAB2_ONLY_VARIANTS`), on ``track`` (None: Tab. 2) with the Scenario ``options`` (e.g.
    ``mount_height``, ``target_height``, ``fov_deg``; ``None`` values are left at the variant's).

    Raises
    ------
    ValueError
        ``variants:`` an unknown name, or a Tab. 2-only variant with a track; or a bad option
        (naming the Scenario field).
    """
    if names is None:
        names = [v for v in VARIANTS if track is None or v not in TAB2_ONLY_VARIANTS]
    bad = [v for v in names if v not in VARIANTS]
    if bad:
        raise ValueError(f"variants: unknown {', '.join(map(repr, bad))}; choose from {', '.join(VARIANTS)}")
    if track is not None:
        tied = [v for v in names if v in TAB2_ONLY_VARIANTS]
        if tied:
            raise ValueError(f"variants: {', '.join(map(repr, tied))} sets the intruder's speed on Tab. 2 and does "
                             "not apply to a track (its own times set the speed)")
    opts = {k: v for k, v in options.items() if v is not None}
    if track is not None:
        opts["track"] = track
    return {v: replace(VARIANTS[v], **opts) if opts else VARIANTS[v] for v in names}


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
