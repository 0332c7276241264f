"""The ``parawrist`` command line, run in-process (``main(argv)``) except for one end-to-end run."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

import parawrist as pw
from parawrist.cli import main


def run_json(capsys, argv):
    """Run ``main(argv + ['--json'])``; check status 0, one JSON object on stdout, empty stderr."""
    code = main([*argv, "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert err == ""
    assert out.count("\n") == 1
    return json.loads(out)


def run_error(capsys, argv):
    """Run ``main(argv)``; check status 2, nothing on stdout and exactly one line on stderr."""
    code = main(argv)
    out, err = capsys.readouterr()
    assert code == 2
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


# ---------------------------------------------------------------------------- ik
def test_ik_home_of_paper_initial(capsys):
    # §5 design: h = 0.20, rb = rp = 0.15, delta = 0 -> at home |A_i B_i| = h = 0.2 m.
    res = run_json(capsys, ["ik", "--design", "paper-initial", "--angles-deg", "0", "0", "0"])
    assert res["legs"] == pytest.approx([0.2, 0.2, 0.2], abs=1e-12)


def test_ik_matches_library_and_default_design(capsys):
    res = run_json(capsys, ["ik", "--angles-deg", "5", "-10", "20"])
    d = pw.Design.preset("paper-optimized")
    np.testing.assert_allclose(res["legs"], pw.ik(d, np.radians([5, -10, 20])), rtol=0, atol=1e-15)


def test_ik_accepts_exponent_and_negative_numbers(capsys):
    res = run_json(capsys, ["ik", "--angles-deg", "-1e-3", "-.5", "2E1"])
    d = pw.Design.preset("paper-optimized")
    np.testing.assert_allclose(res["legs"], pw.ik(d, np.radians([-1e-3, -0.5, 20.0])), atol=1e-15)


def test_ik_human_output(capsys):
    assert main(["ik", "--design", "paper-initial", "--angles-deg", "0", "0", "0"]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    assert "0.200000" in out and "legs" in out


def test_json_before_the_command(capsys):
    assert main(["--json", "ik", "--angles-deg", "0", "0", "0"]) == 0
    assert "legs" in json.loads(capsys.readouterr().out)


# ---------------------------------------------------------------------------- fk
def test_fk_all_fig2_two_modes(capsys):
    legs = [str(v) for v in pw.FIG2_LEGS]
    res = run_json(capsys, ["fk", "--design", "paper-fk-example", "--legs", *legs, "--all"])
    modes = np.array(res["modes_deg"])
    assert modes.shape == (2, 3)  # §4.1: exactly two real assembly modes
    d = pw.Design.preset("paper-fk-example")
    np.testing.assert_allclose(pw.ik(d, np.radians(modes)), np.tile(pw.FIG2_LEGS, (2, 1)), atol=1e-12)


def test_fk_local_round_trip(capsys):
    d = pw.Design.preset("paper-optimized")
    q = np.radians([5.0, -10.0, 20.0])
    legs = [repr(float(v)) for v in pw.ik(d, q)]
    res = run_json(capsys, ["fk", "--legs", *legs, "--guess-deg", "4", "-9", "19"])
    assert set(res) >= {"angles_deg", "converged", "iterations", "residual", "fallback"}
    assert res["converged"] is True
    assert res["fallback"] is False
    assert isinstance(res["iterations"], int) and res["iterations"] >= 1
    assert 0.0 <= res["residual"] < 1e-11
    np.testing.assert_allclose(res["angles_deg"], [5.0, -10.0, 20.0], atol=1e-9)


def test_fk_default_guess_is_home(capsys):
    d = pw.Design.preset("paper-optimized")
    legs = pw.ik(d, np.radians([2.0, 3.0, -4.0]))
    res = run_json(capsys, ["fk", "--legs", *map(repr, legs.tolist())])
    expect = pw.fk(d, legs, np.zeros(3))
    np.testing.assert_allclose(res["angles_deg"], np.degrees(expect.q), atol=1e-12)
    assert res["guess_deg"] == [0.0, 0.0, 0.0]


# ---------------------------------------------------------------------------- jacobian
def test_jacobian_generic_pose(capsys):
    res = run_json(capsys, ["jacobian", "--design", "paper-optimized", "--angles-deg", "10", "20", "30"])
    d = pw.Design.preset("paper-optimized")
    q = np.radians([10, 20, 30])
    np.testing.assert_allclose(res["jacobian"], pw.jacobian(d, q), atol=1e-15)
    np.testing.assert_allclose(res["jacobian_euler"], pw.jacobian_euler(d, q), atol=1e-15)
    assert res["det"] == pytest.approx(float(pw.jacobian_det(d, q)), rel=1e-12)
    assert res["cond"] == pytest.approx(float(pw.jacobian_cond(d, q)), rel=1e-12)
    assert res["singular"] is False


def test_jacobian_home_is_singular_and_json_has_no_inf(capsys):
    # §6: with delta = 0 the Jacobian is singular on roll = yaw = 0, home included.
    code = main(["jacobian", "--angles-deg", "0", "0", "0", "--json"])
    out, _ = capsys.readouterr()
    assert code == 0
    assert "Infinity" not in out and "NaN" not in out
    res = json.loads(out)
    assert res["singular"] is True
    assert res["cond"] is None
    assert abs(res["det"]) < 1e-15


# ---------------------------------------------------------------------------- aim
def test_aim_tab2_point1(capsys):
    # Tab. 2, point 1: X = 30.8, Y = 20.8 m -> pitch -2.31, yaw -34.03 deg (printed to 2 decimals).
    res = run_json(capsys, ["aim", "--x", "30.8", "--y", "20.8"])
    assert res["pitch_deg"] == pytest.approx(-2.31, abs=0.011)
    assert res["yaw_deg"] == pytest.approx(-34.03, abs=0.011)
    assert res["roll_deg"] == pytest.approx(math.degrees(0.01), abs=1e-12)
    assert res["angles_deg"] == [res["roll_deg"], res["pitch_deg"], res["yaw_deg"]]


def test_aim_with_a_design_says_reachability(capsys):
    d = pw.Design.preset("paper-optimized")
    res = run_json(capsys, ["aim", "--x", "30.8", "--y", "20.8", "--design", "paper-optimized"])
    assert res["reachable"] is True and res["out_of_reach_deg"] == 0.0
    q = np.radians(res["reach_angles_deg"])
    assert pw.feasible(d, q).ok  # the reported aim is feasible and on target
    assert pw.pointing_error(q, np.array(res["line_of_sight"])) < 1e-12
    np.testing.assert_allclose(res["reach_legs"], pw.ik(d, q), rtol=0, atol=1e-15)
    # behind the mount: out of reach, and the nearest feasible aim misses by its reported error
    far = run_json(capsys, ["aim", "--x", "-10", "--y", "0", "--design", "paper-optimized"])
    assert far["reachable"] is False and far["out_of_reach_deg"] > 1.0
    qn = np.radians(far["reach_angles_deg"])
    assert pw.feasible(d, qn).ok
    assert math.degrees(pw.pointing_error(qn, np.array(far["line_of_sight"]))) == pytest.approx(
        far["out_of_reach_deg"], abs=1e-9)
    assert "design" not in run_json(capsys, ["aim", "--x", "30.8", "--y", "20.8"])  # unchanged without it


def test_aim_options(capsys):
    res = run_json(capsys, ["aim", "--x", "3", "--y", "-4", "--mount-height", "6", "--target-height", "1",
                            "--roll-deg", "-7"])
    # rho = 5, dz = 5 -> pitch -45 deg; yaw = -atan2(-4, 3).
    assert res["pitch_deg"] == pytest.approx(-45.0, abs=1e-12)
    assert res["yaw_deg"] == pytest.approx(math.degrees(math.atan2(4, 3)), abs=1e-12)
    assert res["roll_deg"] == pytest.approx(-7.0, abs=1e-12)


# ---------------------------------------------------------------------------- demo
def test_demo_json(capsys):
    res = run_json(capsys, ["demo"])
    assert len(res["fig2_modes_deg"]) == 2
    assert max(res["fig2_ik_error"]) < 1e-12
    assert len(res["tab2"]) == 12
    for row in res["tab2"]:
        assert abs(row["pitch_deg"] - row["paper_pitch_deg"]) < 0.011
        assert abs(row["yaw_deg"] - row["paper_yaw_deg"]) < 0.011
    assert res["roundtrip"]["converged"] is True
    assert res["roundtrip"]["error_deg"] < 1e-9


def test_demo_human(capsys):
    assert main(["demo"]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    assert "Fig. 2" in out and "Tab. 2" in out and "round trip" in out


# ---------------------------------------------------------------------------- errors
BAD = {
    "unknown design": ["ik", "--design", "no-such-design", "--angles-deg", "0", "0", "0"],
    "two numbers": ["ik", "--angles-deg", "1", "2"],
    "four numbers": ["ik", "--angles-deg", "1", "2", "3", "4"],
    "nan": ["ik", "--angles-deg", "0", "nan", "0"],
    "-inf": ["jacobian", "--angles-deg", "0", "0", "-inf"],
    "not a number": ["fk", "--legs", "0.2", "abc", "0.2"],
    "no assembly": ["fk", "--design", "paper-fk-example", "--legs", "0.5", "0.5", "0.5", "--all"],
    "negative legs": ["fk", "--legs", "0.2", "-0.2", "0.2"],
    "guess and all": ["fk", "--legs", "0.29", "0.26", "0.22", "--all", "--guess-deg", "0", "0", "0"],
    "unknown command": ["frobnicate"],
    "no command": [],
    "unknown option": ["ik", "--angles-deg", "0", "0", "0", "--bogus"],
    "missing option": ["ik"],
    "aim straight down": ["aim", "--x", "0", "--y", "0"],
    "aim inf": ["aim", "--x", "inf", "--y", "0"],
}


@pytest.mark.parametrize("argv", BAD.values(), ids=BAD.keys())
def test_bad_input_human(capsys, argv):
    line = run_error(capsys, argv)
    assert line.startswith("parawrist")
    assert "error" in line


@pytest.mark.parametrize("argv", BAD.values(), ids=BAD.keys())
def test_bad_input_json(capsys, argv):
    line = run_error(capsys, [*argv, "--json"])
    obj = json.loads(line)
    assert list(obj) == ["error"]
    assert isinstance(obj["error"], str) and obj["error"]


def test_error_messages_say_what_is_wrong(capsys):
    assert "no-such-design" in run_error(capsys, BAD["unknown design"])
    assert "expected 3 arguments" in run_error(capsys, BAD["two numbers"])
    assert "nan" in run_error(capsys, BAD["nan"])
    assert "no real assembly" in run_error(capsys, BAD["no assembly"])
    assert "frobnicate" in run_error(capsys, BAD["unknown command"])


# a wrong word names the command and the nearest option or command (difflib, over that command's own options)
SUGGESTIONS = {
    "option of sentry": (["sentry", "--out", "x", "--varaints", "walking"],
                         "parawrist sentry: error: unrecognized argument --varaints (did you mean --variants?)"),
    "option=value": (["sentry", "--out", "x", "--varaints=walking"],
                     "parawrist sentry: error: unrecognized argument --varaints=walking (did you mean --variants?)"),
    "another command's option": (["workspace", "--grid-step-deg", "3"],
                                 "parawrist workspace: error: unrecognized argument --grid-step-deg "
                                 "(did you mean --step-deg?)"),
    "and the other way": (["optimize", "--out", "x", "--step-deg", "3"],
                          "parawrist optimize: error: unrecognized argument --step-deg (did you mean --grid-step-deg?)"),
    "nothing near": (["ik", "--angles-deg", "0", "0", "0", "--bogus"],
                     "parawrist ik: error: unrecognized argument --bogus"),
    "a spare value": (["ik", "--angles-deg", "1", "2", "3", "4"], "parawrist ik: error: unrecognized argument 4"),
    "a top-level option": (["--jsn", "ik", "--angles-deg", "0", "0", "0"],
                           "parawrist: error: unrecognized argument --jsn (did you mean --json?)"),
    "a misspelt command": (["sentyr", "--out", "x"],
                           "parawrist: error: argument COMMAND: invalid choice: 'sentyr' (did you mean 'sentry'? "
                           "choose from 'ik', 'fk', 'jacobian', 'aim', 'demo', 'feasible', 'fk-track', 'mjcf', "
                           "'workspace', 'optimize', 'sentry')"),
}


SUGGESTIONS["a misspelt preset"] = (
    ["ik", "--design", "paper-optimised", "--angles-deg", "0", "0", "0"],
    "parawrist ik: error: --design: 'paper-optimised' is neither a design preset (paper-fk-example, paper-initial, "
    "paper-optimized) nor a design file; did you mean 'paper-optimized'?")
SUGGESTIONS["a misspelt method"] = (
    ["optimize", "--method", "nsga", "--out", "never-made"],
    "parawrist optimize: error: --method: unknown method 'nsga' (did you mean 'nsga2'?); choose one of ga, nsga2")


@pytest.mark.parametrize("argv, line", SUGGESTIONS.values(), ids=SUGGESTIONS.keys())
def test_errors_name_the_command_and_suggest(capsys, argv, line):
    assert run_error(capsys, argv) == line
    prog, _, msg = line.partition(": error: ")
    assert json.loads(run_error(capsys, [*argv, "--json"])) == {"error": f"{prog}: {msg}"}


def test_top_level_help_describes_the_toolkit(capsys):
    from parawrist.cli import DESCRIPTION

    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    assert " ".join(out.split()).count(DESCRIPTION) == 1 and "\n" not in DESCRIPTION
    for part in ("kinematics", "workspace", "optimisation", "dynamics", "control", "sentry"):
        assert part in DESCRIPTION


def test_help_exits_zero(capsys):
    assert main(["--help"]) == 0
    assert "ik" in capsys.readouterr().out


# ---------------------------------------------------------------------------- end to end
def test_python_m_parawrist_end_to_end():
    proc = subprocess.run(
        [sys.executable, "-m", "parawrist", "ik", "--design", "paper-initial", "--angles-deg", "0", "0", "0", "--json"],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    assert json.loads(proc.stdout)["legs"] == pytest.approx([0.2, 0.2, 0.2], abs=1e-12)
