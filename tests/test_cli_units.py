"""Every command's JSON says its units (CONVENTIONS.md, README "Command line"; issue 19).

The rule, checked on the JSON of every command run on small inputs:

* SI with radians is the default; a key whose value is in any other unit ends in that unit
  (:data:`UNIT_SUFFIXES`, the one list of them): ``_deg``, ``_mm``, ``_mrad``, ``_s`` ...
* an angle in radians says so too (``_rad``; measures of angles ``_rad3``, ``_sr``): every command's
  output also holds degrees, so an unlabelled angle could be either.  :data:`SI_KEYS` lists the keys
  that go without a suffix, each with its SI unit, and none of them is an angle.
* a number without a label of its own takes the one of a labelled key above it
  (``range_deg.roll``, ``wall_s.runs.walking.pid``), or of the ``unit`` key beside it
  (``targets.*.threshold`` with ``unit``).

The trajectory CSVs keep their column names (outside tools read them); their units are the
JSON's ``csv_columns``.
"""

import contextlib
import io
import json
import math

import pytest

from parawrist.cli import main

#: The unit suffixes of JSON keys, the one list: suffix -> unit.
UNIT_SUFFIXES = {
    "_deg": "degree", "_rad": "radian", "_mrad": "milliradian", "_rad3": "rad^3 (a volume of Euler angles or of SO(3))",
    "_sr": "steradian", "_m": "metre", "_mm": "millimetre", "_s": "second", "_m_s": "m/s", "_m_s2": "m/s^2", "_N": "newton",
    "_fraction": "a share of 1",
}
#: Keys whose numbers go without a suffix: their SI unit (never an angle: an angle says _rad or _deg).
SI_KEYS = {
    # lengths and positions, m
    "legs": "m", "reach_legs": "m", "fig2_legs": "m", "fig2_mode_legs": "m", "fig2_ik_error": "m", "residual": "m",
    "stroke_limits": "m", "x": "m", "y": "m", "h": "m", "rb": "m", "rp": "m", "mount_height": "m",
    "target_height": "m", "noise": "m", "sigma": "m",
    # velocities, rates, times
    "speed": "m/s", "fix_rate": "Hz", "control_dt": "s", "physics_dt": "s", "lead": "s", "accel_psd": "m^2/s^3",
    # Jacobians
    "jacobian": "m/rad", "jacobian_euler": "m/rad", "det": "m^3/rad^3",
    # dimensionless: unit vectors, ratios, condition numbers, fitness values, shares
    "line_of_sight": "1", "cond": "1", "inverse_condition": "1", "home_inverse_condition": "1",
    "pitch_line_min_inverse_condition": "1", "untwist_inverse_condition": "1", "mean_inverse_condition": "1",
    "sentry_path_min_inverse_condition": "1", "worst_condition_number": "1",
    "worst_condition_number_after_acquisition": "1", "near_singular": "1", "dexterity": "1", "dexterity_mean": "1",
    "dexterity_min": "1", "dexterity_p10": "1", "dexterity_mean_haar": "1", "fitness": "1", "paper_fitness": "1",
    "initial_fitness": "1", "eq3_fitness": "1", "history": "1", "ratio": "1", "mass_error": "1",
    "fov_fraction_after_acquisition": "1", "chatter_fraction_run": "1", "max_chatter_fraction_run": "1",
    # counts and indices
    "iterations": "count", "count": "count", "samples": "count", "first_unconverged": "index",
    "ambiguous_steps": "count", "ambiguous_first": "index", "bytes": "count", "grid_nodes": "count",
    "reachable_nodes": "count", "n_evals": "count", "generations": "count", "pop_size": "count", "seed": "count",
    "workers": "count", "point": "index", "rows": "count", "turns": "count", "rejected_fixes": "count",
    "runs": "count", "runs_made": "count",
}
#: Keys allowed to break the rule (none).
PENDING: set = set()


def _labelled(key):
    return any(key.endswith(s) for s in UNIT_SUFFIXES) or key in SI_KEYS


def unlabelled(obj, path=(), pending=PENDING):
    """The paths (keys joined by ".", list indices left out) of the numbers of ``obj`` that say no unit
    (but those of ``pending``)."""
    bad = []
    if isinstance(obj, dict):
        for k, v in obj.items():
            if isinstance(v, (int, float)) and not isinstance(v, bool) and "unit" in obj:
                continue  # labelled by the object's own "unit"
            bad += unlabelled(v, (*path, k), pending)
    elif isinstance(obj, list):
        for v in obj:
            bad += unlabelled(v, path, pending)
    elif isinstance(obj, (int, float)) and not isinstance(obj, bool):
        keys = [k for k in path if isinstance(k, str)]
        # its own key says the unit, or one above it does (range_deg.roll, wall_s.runs.walking.pid,
        # changes.D_roll_rad.baseline, max_chatter_fraction_run.pid)
        if not any(_labelled(k) for k in keys) and (not keys or (keys[0], keys[-1]) not in pending):
            bad.append(".".join(keys))
    return sorted(set(bad))


def _json(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([*argv, "--json"])
    assert code == 0, err.getvalue()
    return json.loads(out.getvalue())


@pytest.fixture(scope="module")
def outputs(tmp_path_factory):
    """The JSON of every command (``parawrist --help``), each on a small input."""
    d = tmp_path_factory.mktemp("units")
    (d / "legs.csv").write_text("d1,d2,d3\n0.2517,0.2517,0.2517\n0.26,0.25,0.25\n")
    (d / "track.csv").write_text("t,x,y\n0,10,0\n0.6,10,0.5\n1.0,10,1\n")
    runs = {
        "ik": ["ik", "--angles-deg", "5", "-10", "20"],
        "fk": ["fk", "--legs", "0.29", "0.26", "0.22", "--design", "paper-fk-example"],
        "fk --all": ["fk", "--legs", "0.29", "0.26", "0.22", "--design", "paper-fk-example", "--all"],
        "jacobian": ["jacobian", "--angles-deg", "5", "-10", "20"],
        "aim": ["aim", "--x", "3", "--y", "2"],
        "aim --design": ["aim", "--x", "3", "--y", "2", "--design", "paper-optimized"],
        "demo": ["demo"],
        "feasible": ["feasible", "--angles-deg", "5", "-10", "20", "--margin-mm", "2"],
        "fk-track": ["fk-track", "--legs-csv", str(d / "legs.csv"), "--out", str(d / "fk.csv")],
        "mjcf": ["mjcf", "--out", str(d / "m.xml")],
        "workspace": ["workspace", "--step-deg", "30", "--compare", "--no-progress", "--out", str(d / "ws")],
        "optimize ga": ["optimize", "--method", "ga", "--pop-size", "3", "--generations", "2", "--no-figure",
                        "--no-progress", "--out", str(d / "ga")],
        "optimize nsga2": ["optimize", "--method", "nsga2", "--pop-size", "4", "--generations", "1",
                           "--grid-step-deg", "30", "--no-figure", "--no-progress", "--out", str(d / "nsga2")],
        "sentry": ["sentry", "--track", str(d / "track.csv"), "--controllers", "pid", "--variants", "walking",
                   "paper_roll", "--no-progress", "--out", str(d / "sentry")],
        "sentry --study": ["sentry", "--study", "robustness", "--quick", "--controllers", "pid", "--no-figures",
                           "--no-progress", "--out", str(d / "study")],
    }
    res = {name: _json(argv) for name, argv in runs.items()}
    res["workspace metrics.json"] = json.loads((d / "ws" / "metrics.json").read_text())
    res["optimize result.json"] = json.loads((d / "nsga2" / "result.json").read_text())
    return res


def test_every_command_is_audited(outputs):
    commands = {name.split()[0] for name in outputs}
    from parawrist.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    assert commands == set(sub.choices)


def test_every_number_says_its_unit(outputs):
    bad = {name: unlabelled(obj) for name, obj in outputs.items()}
    assert {n: b for n, b in bad.items() if b} == {}


def test_no_unsuffixed_key_is_an_angle():
    assert not {k for k, u in SI_KEYS.items() if "rad" in u.split("/")[0] or "deg" in u}
    assert not any(k.endswith(s) for k in SI_KEYS for s in UNIT_SUFFIXES)


def test_the_check_finds_an_unlabelled_angle():
    # the case: radians without a suffix beside *_deg keys
    assert unlabelled({"step_deg": 5.0, "metrics": {"step": 0.087, "D_roll": 1.396}}) == ["metrics.D_roll",
                                                                                         "metrics.step"]
    assert unlabelled({"best": {"delta": -1.0, "delta_deg": -57.3}}) == ["best.delta"]
    assert unlabelled({"range_deg": {"roll": 80.0}, "wall_s": {"runs": {"pid": 0.3}},
                       "targets": {"a": {"threshold": 0.1, "unit": "deg"}}}) == []


def test_radians_and_degrees_agree(outputs):
    ws = outputs["workspace"]
    m = ws["metrics"]
    assert math.degrees(m["step_rad"]) == pytest.approx(ws["step_deg"], rel=1e-12)
    for k in ("roll", "pitch", "yaw"):
        assert math.degrees(m[f"D_{k}_rad"]) == pytest.approx(ws["range_deg"][k], abs=1e-8)
        assert math.degrees(m[f"{k}_max_rad"]) == pytest.approx(ws["limits_deg"][k][1], abs=1e-8)
    assert math.degrees(m["singular_distance_mean_rad"]) == pytest.approx(ws["singular_distance_mean_deg"], abs=1e-8)
    assert m["pointing_coverage_sr"] == ws["pointing_coverage_sr"] == pytest.approx(4 * math.pi * m["pointing_fraction"])
    assert set(ws["comparison"]["changes"]["paper-optimized"]) >= {"D_roll_rad", "haar_volume_rad3"}
    assert outputs["workspace metrics.json"]["metrics"] == m
    best = outputs["optimize nsga2"]["best"]
    assert math.degrees(best["delta_rad"]) == pytest.approx(best["delta_deg"], rel=1e-12)
    assert outputs["optimize result.json"]["best"] == best
    assert "delta" not in best and "delta_rad" in outputs["optimize ga"]["best"]


def test_trajectory_csv_columns_keep_their_names(outputs):
    cols = outputs["sentry"]["csv_columns"]
    assert cols["roll"] == "rad" and cols["t"] == "s" and cols["leg_1"] == "m" and cols["tau_1"] == "N"
