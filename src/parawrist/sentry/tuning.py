"""Systematic choice of the closed-loop bandwidth of each controller family on the scenario."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..control.controllers import tuned
from .scenario import Scenario, build_reference, run_scenario, sentry_design

__all__ = ["BandwidthScan", "tune_bandwidth"]


@dataclass(frozen=True)
class BandwidthScan:
    """The scan behind a bandwidth choice.

    omegas : (k,) rad/s ; rms_mrad : (k,) RMS pointing error after acquisition (inf if not acquired or
    if a limit was exceeded or the loop failed) ; acquisition_s : (k,) ; best : rad/s
    """

    name: str
    omegas: np.ndarray
    rms_mrad: np.ndarray
    acquisition_s: np.ndarray
    best: float


def tune_bandwidth(name: str, omegas: npt.ArrayLike = (10.0, 20.0, 30.0, 40.0, 60.0, 80.0, 100.0, 120.0),
                   scenario: Scenario | None = None, *,
                   max_acquisition: float = 1.0) -> BandwidthScan:
    """Pick the bandwidth ``omega`` of a controller family by a one-dimensional search.

    Each candidate is tuned by :func:`parawrist.control.tuned` (pole placement on the
    linearised plant) and run on the scenario; the admissible candidates acquire the
    target within ``max_acquisition`` s and keep the actuator limits; the one with the
    smallest RMS pointing error after acquisition wins (if none acquires in time, the
    best of those that acquire at all).  The default grid stops at 120 rad/s, about
    1/50 of the 1 kHz sampling frequency, so that the continuous-time pole placement
    still describes the sampled loop.
    """
    scenario = Scenario() if scenario is None else scenario
    omegas = np.asarray(omegas, dtype=np.float64)
    if omegas.ndim != 1 or omegas.size == 0 or np.any(~np.isfinite(omegas)) or np.any(omegas <= 0):
        raise ValueError(f"omegas: expected positive bandwidths (rad/s), got {omegas!r}")
    design = sentry_design()
    ref = build_reference(design, scenario)
    rms = np.full(omegas.size, np.inf)
    all_rms = np.full(omegas.size, np.inf)
    acq = np.full(omegas.size, np.inf)
    for i, w in enumerate(omegas):
        r = run_scenario(tuned(name, design, float(w)), scenario, design=design, reference=ref)
        m = r.metrics
        assert m is not None  # run_scenario always sets the metrics
        ok = (r.status == "ok" and m.get("acquisition_time_s") is not None and m["force_limit_respected"]
              and m["speed_limit_respected"])
        if ok:
            acq[i] = m["acquisition_time_s"]
            all_rms[i] = m["rms_pointing_error_mrad"]
            if acq[i] <= max_acquisition:
                rms[i] = m["rms_pointing_error_mrad"]
    if not np.isfinite(rms).any():  # nothing acquires in time: the best of those that acquire at all
        rms = np.where(np.isfinite(acq), all_rms, np.inf)
    best = float(omegas[int(np.argmin(rms))]) if np.isfinite(rms).any() else float("nan")
    return BandwidthScan(name, omegas, rms, acq, best)
