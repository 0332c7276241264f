"""The assessment layer (targets, verdicts, findings as data) and its text formatting (report.text).

Synthetic studies (metrics typed by hand) so every verdict is checked against hand-computed values.
"""

import ast
import math
import pathlib
from types import SimpleNamespace

import pytest

from parawrist.assessment import (
    TARGETS,
    BestController,
    LegServoAcquisition,
    ModelError,
    NoisyFixes,
    PaperClaim,
    assess,
    best_controller,
    findings,
    judge,
)
from parawrist.assessment.findings import claim_verdict
from parawrist.report.text import finding_text, findings_text, fmt, verdict_word
from parawrist.sentry.scenario import Scenario
from parawrist.sentry.study import SentryStudy

SRC = pathlib.Path(__file__).resolve().parents[1] / "src" / "parawrist"


def run(rms_mrad, acq, *, turns=None, force=True, speed=True, peak_force=50.0, peak_speed=0.3):
    return SimpleNamespace(metrics={
        "rms_pointing_error_mrad": rms_mrad,
        "rms_pointing_error_deg": None if rms_mrad is None else math.degrees(rms_mrad / 1e3),
        "rms_error_at_turns_mrad": rms_mrad if turns is None else turns,
        "acquisition_time_s": acq, "force_limit_respected": force, "speed_limit_respected": speed,
        "peak_leg_force_N": peak_force, "peak_leg_speed_m_s": peak_speed})


# ---------------------------------------------------------------------------- targets
def test_target_table_is_complete():
    assert list(TARGETS) == ["walking_rms", "running_rms", "acquisition", "limits", "no_aborts", "chatter"]
    for key, t in TARGETS.items():
        assert t.key == key and t.description and t.source
        assert (t.threshold is None) == (t.comparison == "never")
    assert TARGETS["walking_rms"].threshold == 0.1 and TARGETS["walking_rms"].unit == "deg"
    assert TARGETS["running_rms"].threshold == 0.5 and TARGETS["acquisition"].threshold == 1.0


def test_threshold_comparisons_at_the_boundary():
    assert TARGETS["walking_rms"].passes(0.1) and not TARGETS["walking_rms"].passes(0.1000001)  # <=
    assert not TARGETS["acquisition"].passes(1.0) and TARGETS["acquisition"].passes(0.999)     # <
    assert not TARGETS["walking_rms"].passes(None)


def test_best_controller_prefers_quick_acquisition_then_falls_back():
    runs = {"a": run(0.1, 1.5), "b": run(0.5, 0.6), "c": run(None, None)}
    assert best_controller(runs) == "b"  # "a" is more accurate but acquires after 1 s
    assert best_controller({"a": run(0.1, 1.5), "c": run(None, None)}) == "a"  # none quick: all that acquire
    assert best_controller({"c": run(None, None)}) is None


def test_judge_reads_the_metrics_and_serialises_as_before():
    deg = lambda d: 1e3 * math.radians(d)  # noqa: E731  (deg -> mrad)
    study = SentryStudy({"walking": {"a": run(deg(0.08), 0.6)}, "running": {"a": run(deg(0.6), 0.7, force=False)}},
                        {}, {}, {"walking": Scenario(), "running": Scenario(speed=5.0)})
    r = judge(study)
    assert r["walking_rms"].passed is True and r["running_rms"].passed is False
    assert r["acquisition"].measured == 0.6 and r["acquisition"].passed is True
    assert r["limits"].passed is False and r["limits"].all_runs_exceeding == ["running/a"]
    d = assess(study).targets_dict()
    assert list(d["walking_rms"]) == ["description", "threshold", "unit", "variant", "controller", "measured",
                                      "passed"]
    assert d["limits"]["measured"] == {"runs_exceeding": ["running/a"]} and d["limits"]["threshold"] is None
    assert d["limits"]["variant"] == ["walking", "running"]


# ---------------------------------------------------------------------------- verdicts
@pytest.mark.parametrize("values, winner, relative, tol, outcome", [
    ({"pid": 1.0, "x": 1.0}, "pid", True, 0.05, "holds"),
    ({"pid": 1.04, "x": 1.0}, "x", True, 0.05, "tie"),             # 4 % < 5 %
    ({"pid": 1.06, "x": 1.0}, "x", True, 0.05, "does not hold"),   # 6 % > 5 %
    ({"pid": 0.522, "x": 0.520}, "x", False, 2e-3, "tie"),         # 2 ms, rounding absorbed
    ({"pid": 0.523, "x": 0.520}, "x", False, 2e-3, "does not hold"),
    ({"pid": None, "x": 0.5}, "x", False, 2e-3, "not measured"),
    ({"x": 0.5}, None, False, 2e-3, "not measured"),
])
def test_claim_verdict_is_tie_aware(values, winner, relative, tol, outcome):
    v = claim_verdict("c", values, winner, "pid", relative=relative, tolerance=tol)
    assert v.outcome == outcome and v.winner == winner and v.expected == "pid"


# ---------------------------------------------------------------------------- findings
@pytest.fixture()
def study():
    walking = {"pid": run(0.0578, 0.541, turns=0.0714), "fuzzy_pd": run(0.0614, 0.52, turns=0.0689),
               "fuzzy_smc": run(0.0609, 0.519, turns=0.0676), "kinematic": run(0.2, 22.8),
               "computed_torque": run(0.0571, 0.577, peak_force=100.0, peak_speed=0.452)}
    runs = {"walking": walking, "noisy_fixes": {"pid": run(5.0, 0.6), "fuzzy_smc": run(6.0, 0.6)},
            "mass_plus_20": {"computed_torque": run(0.0771, 0.621)},
            "mass_minus_20": {"computed_torque": run(None, None)}}
    variants = {"walking": Scenario(), "noisy_fixes": Scenario(noise=0.2, fix_rate=25.0),
                "mass_plus_20": Scenario(mass_error=0.2), "mass_minus_20": Scenario(mass_error=-0.2)}
    return SentryStudy(runs, {}, {}, variants)


def test_findings_are_data(study):
    f = findings(study)
    assert [type(x) for x in f] == [PaperClaim, BestController, LegServoAcquisition, NoisyFixes, ModelError,
                                    ModelError]
    claim = f[0]
    assert [v.outcome for v in claim.verdicts] == ["does not hold", "tie", "holds"]
    assert claim.verdicts[0].winner == "fuzzy_pd" and claim.verdicts[1].winner == "fuzzy_smc"
    best = f[1]
    assert best.controller == "computed_torque" and best.rms_mrad == 0.0571
    assert best.target_deg == 0.1 and best.target_mrad == pytest.approx(1.7453292519943295)
    assert f[2].late and f[2].acquisition_s == 22.8
    noisy = f[3]
    assert noisy.controller == "pid" and noisy.noise_m == 0.2 and noisy.fix_rate_hz == 25.0
    assert noisy.closest_range_m == pytest.approx(math.hypot(2.0, 3.0))  # Tab. 2 point 12, (2, -3) m
    assert f[4].mass_error == 0.2 and f[4].exact_rms_mrad == 0.0571 and f[5].rms_mrad is None


def test_findings_text_quotes_the_numbers(study):
    text = findings_text(findings(study))
    assert text[0].endswith("PID poorest: does not hold (poorest: fuzzy_pd); fuzzy PD fastest: a tie (within 2 ms) "
                            "(fastest: fuzzy_smc); fuzzy sliding mode most accurate at the turns: holds "
                            "(most accurate: fuzzy_smc).")
    assert text[1] == ("Best controller on the walking intruder (of those acquiring within 1 s): computed_torque, RMS "
                       "pointing error 0.0571 mrad (0.0327 x the 0.1 deg = 1.75 mrad target), acquisition in 0.577 s "
                       "(target < 1 s), peak leg force 100 N and speed 0.452 m/s (limits respected).")
    assert text[2].endswith("acquires the target only at 22.8 s.")
    assert "(0.2 m at 25 Hz, constant-velocity Kalman filter): best pid, RMS 5 mrad" in text[3]
    assert "(0.2 m at 3.6 m range is 55 mrad raw)" in text[3]
    assert text[4] == ("Plant masses +20 % off the controller's model: computed torque RMS 0.0771 mrad "
                       "(exact model: 0.0571 mrad), acquisition 0.621 s.")
    assert text[5] == "Plant masses off by 20 % (mass_minus_20): computed torque did not acquire."
    assert finding_text(LegServoAcquisition(0.9, 2.0)) == "The kinematic (leg) controller acquires in 0.9 s."


def test_fmt_and_verdict_words():
    assert fmt(None) == "n/a" and fmt(float("nan")) == "n/a" and fmt(True) == "yes" and fmt(False) == "NO"
    assert fmt(0.123456) == "0.123" and fmt(None, ".3f", "never") == "never"
    assert [verdict_word(p) for p in (True, False, None)] == ["PASS", "FAIL", "not run"]


# ---------------------------------------------------------------------------- layering
def _imports(path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            yield ("." * node.level) + (node.module or ""), [a.name for a in node.names]
        elif isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, []


@pytest.mark.parametrize("package", ["sentry", "workspace", "optimize", "control", "kinematics", "dynamics", "sim"])
def test_domain_packages_do_not_import_cli_report_or_assessment(package):
    for path in (SRC / package).rglob("*.py"):
        for mod, _ in _imports(path):
            assert not any(x in mod for x in ("cli", "report", "assessment")), (path, mod)


def test_report_and_assessment_import_only_downwards_and_no_private_names():
    for layer, forbidden in (("report", ("cli",)), ("assessment", ("cli", "report"))):
        for path in (SRC / layer).rglob("*.py"):
            for mod, names in _imports(path):
                assert not any(x in mod for x in forbidden), (path, mod)
                if mod.startswith("..") and mod != ".._io":  # another package: public names only
                    assert not [n for n in names if n.startswith("_")], (path, mod, names)


# ---------------------------------------------------------------------------- JSON of typed metrics
def test_plain_serialises_typed_metrics_like_dicts():
    from collections.abc import Mapping
    from dataclasses import asdict, dataclass

    import numpy as np

    from parawrist._io import plain

    @dataclass(frozen=True)
    class Metrics(Mapping):
        rms: float
        q: tuple

        def __getitem__(self, k):
            return getattr(self, k)

        def __iter__(self):
            return iter(asdict(self))

        def __len__(self):
            return 2

    class WithToDict:
        def to_dict(self):
            return {"a": np.float64(1.5), "b": float("inf")}

    m = Metrics(np.float64(0.25), (1, np.int64(2)))
    assert plain({"m": m, "t": WithToDict()}) == {"m": {"rms": 0.25, "q": [1, 2]}, "t": {"a": 1.5, "b": None}}
