"""Systematic choice of the closed-loop bandwidth of each controller family on the scenario."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from ..control.controllers import tuned
from .scenario import Scenario, build_reference, run_scenario, sentry_design

__all__ = ["BandwidthScan", "tune_bandwidth"]


@dataclass(frozen=True)
class BandwidthScan:
    """The scan behind a bandwidth choice.

    omegas : (k,) rad/s ; rms_mrad : (k,) RMS pointing error after acquisition (inf if not acquired or
    if a limit was exceeded or the loop failed) ; acquisition_s : (k,) ; best : rad/s ;
    acquire_s : (k, m) s, the acquisition time on each of the ``acquire`` scenarios (inf if not acquired
    or a limit was exceeded; (k, 0) without them)
    """

    name: str
    omegas: np.ndarray
    rms_mrad: np.ndarray
    acquisition_s: np.ndarray
    best: float
    acquire_s: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))


def _acquired(run) -> float:
    """A run's acquisition time (s), inf if it failed, never acquired or exceeded an actuator limit."""
    m = run.metrics
    ok = (run.status == "ok" and m.get("acquisition_time_s") is not None and m["force_limit_respected"]
          and m["speed_limit_respected"])
    return float(m["acquisition_time_s"]) if ok else math.inf


def tune_bandwidth(name: str, omegas: npt.ArrayLike = (10.0, 20.0, 30.0, 40.0, 60.0, 80.0, 100.0, 120.0),
                   scenario: Scenario | None = None, *,
                   max_acquisition: float = 1.0, acquire: Sequence[Scenario] = (),
                   max_first_slew: float = 1.5) -> BandwidthScan:
    """Pick the bandwidth ``omega`` of a controller family by a one-dimensional search.

    Each candidate is tuned by :func:`parawrist.control.tuned` (pole placement on the
    linearised plant) and run on the scenario; the admissible candidates acquire the
    target within ``max_acquisition`` s and keep the actuator limits; the one with the
    smallest RMS pointing error after acquisition wins (if none acquires in time, the
    best of those that acquire at all).  The default grid stops at 120 rad/s, about
    1/50 of the 1 kHz sampling frequency, so that the continuous-time pole placement
    still describes the sampled loop.

    ``acquire``: more scenarios (e.g. static targets around the reach, issue 18's first slews from
    the start pose) that an admissible candidate must also acquire, each within ``max_first_slew`` s
    (within the actuator limits); their times are the scan's ``acquire_s``.
    """
    scenario = Scenario() if scenario is None else scenario
    omegas = np.asarray(omegas, dtype=np.float64)
    if omegas.ndim != 1 or omegas.size == 0 or np.any(~np.isfinite(omegas)) or np.any(omegas <= 0):
        raise ValueError(f"omegas: expected positive bandwidths (rad/s), got {omegas!r}")
    if isinstance(acquire, Scenario) or not isinstance(acquire, Sequence) or \
            not all(isinstance(a, Scenario) for a in acquire):
        raise ValueError(f"acquire: expected a sequence of Scenario, got {acquire!r}")
    if isinstance(max_first_slew, bool) or not isinstance(max_first_slew, (int, float)) or \
            not (math.isfinite(max_first_slew) and max_first_slew > 0):
        raise ValueError(f"max_first_slew: expected a positive time in s, got {max_first_slew!r}")
    design = sentry_design()
    ref = build_reference(design, scenario)
    extra = [(a, build_reference(design, a)) for a in acquire]
    rms = np.full(omegas.size, np.inf)
    all_rms = np.full(omegas.size, np.inf)
    acq = np.full(omegas.size, np.inf)
    slews = np.full((omegas.size, len(extra)), np.inf)
    for i, w in enumerate(omegas):
        ctrl = tuned(name, design, float(w))
        for j, (sc, ref_j) in enumerate(extra):
            slews[i, j] = _acquired(run_scenario(ctrl, sc, design=design, reference=ref_j))
        r = run_scenario(ctrl, scenario, design=design, reference=ref)
        m = r.metrics
        assert m is not None  # run_scenario always sets the metrics
        ok = (r.status == "ok" and m.get("acquisition_time_s") is not None and m["force_limit_respected"]
              and m["speed_limit_respected"])
        if ok:
            acq[i] = m["acquisition_time_s"]
            all_rms[i] = m["rms_pointing_error_mrad"]
            if acq[i] <= max_acquisition and np.all(slews[i] <= max_first_slew):
                rms[i] = m["rms_pointing_error_mrad"]
    if not np.isfinite(rms).any():  # nothing acquires in time: the best of those that acquire at all
        rms = np.where(np.isfinite(acq), all_rms, np.inf)
    best = float(omegas[int(np.argmin(rms))]) if np.isfinite(rms).any() else float("nan")
    return BandwidthScan(name, omegas, rms, acq, best, slews)
