"""The sentry scenario: every controller on every variant (paper §9.2 and beyond).

:func:`parawrist.sentry.study.run_study` over ``VARIANTS`` and every controller family at
``DEFAULT_BANDWIDTH``, the metrics table of docs/sentry.md ("Measured") and the findings of
:func:`parawrist.assessment.findings`.  The same numbers as ``parawrist sentry --out DIR``
(``metrics.json``).  Full: 6 variants x 5 controllers, about 25 s; ``--quick``: walking, pid and
fuzzy_smc.
"""

from __future__ import annotations

from collections.abc import Sequence

from parawrist.assessment import findings
from parawrist.report.text import findings_text
from parawrist.sentry.study import VARIANTS, run_study

from . import Result, Table, fmt, study_main

#: (metric key, column header, format).
COLUMNS = (
    ("acquisition_time_s", "acquisition (s)", ".3g"),
    ("rms_pointing_error_mrad", "RMS (mrad)", ".3g"),
    ("max_pointing_error_deg", "max (deg)", ".3g"),
    ("rms_error_at_turns_mrad", "RMS at turns (mrad)", ".3g"),
    ("fov_fraction", "in FOV", ".3f"),
    ("peak_leg_force_N", "peak force (N)", ".3g"),
    ("peak_leg_speed_m_s", "peak leg speed (m/s)", ".3f"),
)


def run(quick: bool = False) -> Result:
    """One row per (variant, controller); the findings as notes."""
    if quick:
        study = run_study({"walking": VARIANTS["walking"]}, ("pid", "fuzzy_smc"))
    else:
        study = run_study()
    rows = []
    for vname, runs in study.runs.items():
        for c, r in runs.items():
            rows.append([vname, c, *[fmt(r.metrics.get(k), spec) for k, _, spec in COLUMNS]])
    res = Result("Sentry scenario: controllers side by side")
    res.tables.append(Table("Metrics (acquisition: the error enters the 1.1 deg field of view and stays 0.5 s)",
                            ["variant", "controller", *[h for _, h, _ in COLUMNS]], rows))
    res.notes += [f"- {s}" for s in findings_text(findings(study))]
    res.values["wall time of the references and runs (s)"] = sum(sum(w.values()) for w in study.wall.values()) + sum(
        study.reference_wall.values())
    return res


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point: ``python -m studies sentry_scenario [--quick] [--json]``."""
    return study_main(run, __doc__, argv)
