"""Every controller on every scenario variant (paper §9 and beyond).

Judging the study (targets, verdicts, findings) is :mod:`parawrist.assessment`'s job.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from .._validate import callable_or_none
from ..control.controllers import CONTROLLERS, Controller, tuned
from ..design import Design, as_design
from ..sim.realism import REALISM_OPTIONS, Realism
from ..tolerances import MAX_STUDY_BYTES, STUDY_REFERENCE_BYTES, STUDY_RUN_BYTES
from .reference import CONTROL_SAMPLE_BYTES, check_start_pose, control_samples, memory_words
from .scenario import (
    DEFAULT_BANDWIDTH,
    Scenario,
    ScenarioRun,
    build_reference,
    run_scenario,
    sentry_design,
)
from .track import Track

__all__ = ["VARIANTS", "TAB2_ONLY_VARIANTS", "DEFAULT_BASE_VARIANT", "SentryStudy", "run_study", "scenario_variants",
           "variant_parts", "tuned_controllers", "check_study", "MAX_STUDY_BYTES"]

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


#: The base variant of a variant name made of realism options only (``"encoders+latency"``).
DEFAULT_BASE_VARIANT = "walking"


def variant_parts(name: str) -> tuple[str, str]:
    """Split a variant name into ``(base variant of VARIANTS, realism options)``.

    A name is tokens joined by ``+``: at most one base variant of :data:`VARIANTS` (default
    :data:`DEFAULT_BASE_VARIANT`) and any of the realism options ``encoders``, ``friction``,
    ``latency`` (``CONVENTIONS.md``, "Sensing and actuation realism"), each once, in any order:
    ``"walking"`` -> ``("walking", "")``, ``"encoders+friction+latency"`` -> ``("walking",
    "encoders+friction+latency")``, ``"latency+running"`` -> ``("running", "latency")``.  The
    realism comes back in canonical order (:meth:`Realism.canonical`).

    Raises
    ------
    ValueError
        ``variants:`` naming the bad token (unknown, repeated, a second base variant, empty).
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"variants: expected a variant name, got {name!r}")
    base: str | None = None
    opts: list[str] = []
    for tok in name.split("+"):
        if tok in VARIANTS:
            if base is not None:
                raise ValueError(f"variants: {name!r} names two base variants ({base!r} and {tok!r}); join at most "
                                 "one base variant with realism options")
            base = tok
        elif tok in REALISM_OPTIONS:
            if tok in opts:
                raise ValueError(f"variants: {name!r} repeats the option {tok!r}")
            opts.append(tok)
        else:
            raise ValueError(f"variants: unknown {tok!r} in {name!r}; choose a variant of {', '.join(VARIANTS)} "
                             f"and/or realism options {', '.join(REALISM_OPTIONS)}, joined by '+'")
    return (DEFAULT_BASE_VARIANT if base is None else base), Realism.canonical("+".join(opts))


def scenario_variants(names: Sequence[str] | None = None, *, track: Track | None = None, noise_scale: float = 1.0,
                      friction_scale: float = 1.0, **options: Any) -> dict[str, Scenario]:
    """The named variants (default: all of :data:`VARIANTS`; on a ``track``, all but
    :data:`TAB2_ONLY_VARIANTS`), on ``track`` (None: Tab. 2) with the Scenario ``options`` (e.g.
    ``mount_height``, ``target_height``, ``fov_deg``; ``None`` values are left at the variant's).
    ``noise_scale`` and ``friction_scale`` (dimensionless) scale the encoder noise and the legs'
    friction of every variant with ``encoders`` or ``friction`` (:meth:`Realism.parse`; its
    ``Scenario.realism`` is then that :class:`Realism`, seeded by the variant's ``seed``).

    A name is a variant of :data:`VARIANTS`, realism options joined by ``+`` (on the walking
    scenario: ``"encoders+friction+latency"``) or one base variant with options
    (``"running+encoders"``): :func:`variant_parts`.  The returned mapping keeps the given names.

    Raises
    ------
    ValueError
        ``variants:`` an unknown name or token, or a Tab. 2-only variant with a track; or a bad
        option (naming the Scenario field).
    """
    if names is None:
        names = [v for v in VARIANTS if track is None or v not in TAB2_ONLY_VARIANTS]
    if isinstance(names, str):
        names = [names]
    parts = {v: variant_parts(v) for v in names}
    if track is not None:
        tied = [v for v, (b, _) in parts.items() if b in TAB2_ONLY_VARIANTS]
        if tied:
            raise ValueError(f"variants: {', '.join(map(repr, tied))} sets the intruder's speed on Tab. 2 and does "
                             "not apply to a track (its own times set the speed)")
    opts = {k: v for k, v in options.items() if v is not None}
    if track is not None:
        opts["track"] = track
    scales = {"noise_scale": noise_scale, "friction_scale": friction_scale}
    for name, option in (("noise_scale", "encoders"), ("friction_scale", "friction")):
        Realism.parse(option, noise_scale=scales["noise_scale"] if name == "noise_scale" else 1.0,
                      friction_scale=scales["friction_scale"] if name == "friction_scale" else 1.0)  # a bad scale named
        if scales[name] != 1.0 and not any(option in realism.split("+") for _, realism in parts.values()):
            raise ValueError(f"{name}: scales '{option}' of the realism, but none of the variants "
                             f"{', '.join(map(repr, parts))} has it")
    out = {}
    for v, (base, realism) in parts.items():
        kw = dict(opts, realism=realism) if realism else dict(opts)
        if realism:
            own = {n: x for n, x in scales.items()
                   if x != 1.0 and {"noise_scale": "encoders", "friction_scale": "friction"}[n] in realism.split("+")}
            if own:
                kw["realism"] = Realism.parse(realism, seed=kw.get("seed", VARIANTS[base].seed),
                                              noise_scale=own.get("noise_scale", 1.0),
                                              friction_scale=own.get("friction_scale", 1.0))
        out[v] = replace(VARIANTS[base], **kw) if kw else VARIANTS[base]
    return out


@dataclass(frozen=True)
class SentryStudy:
    """runs[variant][controller] -> ScenarioRun ; wall[variant][controller] -> s ; reference_wall[variant] -> s ;
    design : the wrist of every run (default :func:`sentry_design`)."""

    runs: dict[str, dict[str, ScenarioRun]]
    wall: dict[str, dict[str, float]]
    reference_wall: dict[str, float]
    variants: dict[str, Scenario]
    design: Design = field(default_factory=sentry_design)




def check_study(variants: Any, controllers: Any, design: Design) -> tuple[dict[str, Scenario], list[Any]]:
    """The checked variants (name -> Scenario) and controllers of :func:`run_study` on ``design``, before any
    work: the types, the controller names, every variant's start pose
    (:func:`~parawrist.sentry.reference.check_start_pose`) and the memory the study would keep (at most
    :data:`MAX_STUDY_BYTES`); raises as :func:`run_study` does."""
    if not isinstance(variants, Mapping):
        raise TypeError(f"variants: expected a mapping of variant names to Scenario (e.g. scenario_variants()), "
                        f"got {type(variants).__name__}")
    for k, sc in variants.items():
        if not isinstance(k, str):
            raise TypeError(f"variants: expected variant names (str) as keys, got {type(k).__name__} {k!r}")
        if not isinstance(sc, Scenario):
            raise TypeError(f"variants[{k!r}]: expected a Scenario, got {type(sc).__name__}")
    if isinstance(controllers, (str, Controller)):
        controllers = [controllers]
    if not isinstance(controllers, Sequence) or isinstance(controllers, bytes):
        raise TypeError(f"controllers: expected a sequence of controller names, got {type(controllers).__name__}")
    controllers = list(controllers)
    if not controllers:
        raise ValueError(f"controllers: name at least one controller, of {', '.join(CONTROLLERS)}")
    for c in controllers:
        if not isinstance(c, (str, Controller)):
            raise TypeError(f"controllers: expected controller names ({', '.join(CONTROLLERS)}) or controllers of "
                            f"parawrist.control, got {type(c).__name__} {c!r}")
        if isinstance(c, str) and c not in CONTROLLERS:
            raise ValueError(f"controllers: unknown {c!r}; choose from {', '.join(CONTROLLERS)}")
    for q0 in dict.fromkeys(sc.q0 for sc in variants.values()):
        check_start_pose(design, q0)
    samples = {k: control_samples(sc.target_track.duration, sc.control_dt) for k, sc in variants.items()}
    kept = sum(n * (len(controllers) * STUDY_RUN_BYTES + STUDY_REFERENCE_BYTES) for n in samples.values())
    need = kept + max(samples.values(), default=0.0) * CONTROL_SAMPLE_BYTES
    if need > MAX_STUDY_BYTES:
        runs = len(variants) * len(controllers)
        raise ValueError(f"variants, controllers: the study would keep {runs} runs of {len(variants)} variant(s) "
                         f"x {len(controllers)} controller(s) of up to {max(samples.values()):.3g} control samples "
                         f"(about {memory_words(need)} of memory); at most {memory_words(MAX_STUDY_BYTES)}: run "
                         f"fewer variants or controllers, or a shorter track")
    return dict(variants), controllers


def run_study(variants: Mapping[str, Scenario] | None = None, controllers: Sequence[str] = CONTROLLERS, *,
              progress: Callable[[int, int, str], None] | None = None, design: Design | None = None) -> SentryStudy:
    """Run every controller on every variant of ``design`` (default :func:`sentry_design`);
    ``progress(done, total, label)`` after each run.

    ``variants`` maps names to :class:`Scenario` (default :data:`VARIANTS`); ``controllers`` are names of
    :data:`~parawrist.control.controllers.CONTROLLERS` (one name alone is one controller) or controllers.

    Raises
    ------
    TypeError
        ``variants`` not a mapping of names to Scenario, a controller of the wrong kind, ``design`` not a
        Design, ``progress`` not callable; before any work.
    ValueError
        An unknown controller name; a study that would keep more than :data:`MAX_STUDY_BYTES` of runs
        (saying how many samples and about how much memory); before any work.
    parawrist.errors.UnreachableError
        The sentry cannot start at a variant's ``q0`` on ``design``
        (:func:`~parawrist.sentry.reference.check_start_pose`), before any work.
    """
    variants = VARIANTS if variants is None else variants
    design = sentry_design() if design is None else as_design(design)
    callable_or_none("progress", progress)
    variants, controllers = check_study(variants, controllers, design)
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
    return SentryStudy(runs, wall, rwall, dict(variants), design)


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
