"""Stronger sensing and actuation than the conventions' (issue 18, item 8): 10x the encoder noise and
3x the friction.  Before, every controller chattered on Tab. 2 walking with 10x the noise (1.5-2.7 % of
the steps, the limit 1 %): the estimator's rate tracker kept the bandwidth tuned for the nominal
encoders (300 rad/s) and passed the noise into the rates the controllers feed back.  Its default
bandwidth is now noise-aware (``Realism.tracker_bandwidth``).  With 3x the friction the regularised
Coulomb slope was next to RK4's stability limit (``friction_speed_scale``), and a heavier plant let the
branch monitor switch falsely (``BRANCH_MIN_HOLD``)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from parawrist._core import realism as kr
from parawrist.sentry.scenario import Scenario, run_scenario
from parawrist.sim.realism import MAX_REALISM_SCALE, NOMINAL_READING_ERROR, Realism, friction_speed_scale, loop_act
from parawrist.tolerances import ESTIMATOR_BANDWIDTH, FRICTION_V_EPS

SPEC = "encoders+friction+latency"
#: CONVENTIONS.md, "Chatter": a controller chatters above 1 % of the control steps after acquisition.
CHATTER_LIMIT = 0.01


def test_parse_scales_the_noise_and_the_friction():
    r = Realism.parse(SPEC, seed=3, noise_scale=10, friction_scale=3)
    assert r.encoder_noise == pytest.approx(3e-6, rel=1e-12) and r.encoder_resolution == 1e-6
    assert (r.coulomb, r.viscous, r.force_lag, r.latency_steps, r.seed) == (15.0, 30.0, 2e-3, 1, 3)
    # at 1 the nominal record, field for field
    assert Realism.parse(SPEC, seed=3, noise_scale=1, friction_scale=1.0) == Realism.parse(SPEC, seed=3)
    assert Realism.parse("encoders", noise_scale=0.5).encoder_noise == 0.15e-6


@pytest.mark.parametrize("kw, name", [
    ({"noise_scale": 0.0}, "noise_scale"), ({"noise_scale": -2.0}, "noise_scale"),
    ({"noise_scale": math.nan}, "noise_scale"), ({"noise_scale": True}, "noise_scale"),
    ({"noise_scale": "10"}, "noise_scale"), ({"noise_scale": MAX_REALISM_SCALE * 2}, "noise_scale"),
    ({"friction_scale": math.inf}, "friction_scale"), ({"friction_scale": 0}, "friction_scale"),
])
def test_parse_refuses_bad_scales(kw, name):
    with pytest.raises(ValueError, match=name):
        Realism.parse(SPEC, **kw)


def test_a_scale_needs_its_option():
    with pytest.raises(ValueError, match="noise_scale.*encoders"):
        Realism.parse("friction+latency", noise_scale=10)
    with pytest.raises(ValueError, match="friction_scale.*friction"):
        Realism.parse("encoders", friction_scale=3)


def test_scenario_takes_a_realism_with_its_own_seed():
    r = Realism.parse(SPEC, seed=11, noise_scale=10)
    sc = Scenario(realism=r, seed=4)
    assert sc.loop_realism is r and sc.loop_realism.seed == 11
    assert Scenario(realism=SPEC, seed=4).loop_realism == Realism.parse(SPEC, seed=4)  # a spec: seeded by seed
    assert isinstance(sc.summary()["realism"], dict)
    for bad in (3, None, ["encoders"]):
        with pytest.raises(ValueError, match="realism"):
            Scenario(realism=bad)
    with pytest.raises(ValueError, match="realism: unknown option"):
        Scenario(realism="encoder")


def test_tracker_bandwidth_is_noise_aware():
    nominal = Realism.parse(SPEC)
    assert nominal.reading_error == NOMINAL_READING_ERROR
    assert nominal.tracker_bandwidth == ESTIMATOR_BANDWIDTH
    # the nominal gains are those of the tuned bandwidth, bit for bit
    assert nominal.tracker_gains(1e-3) == Realism(rate_bandwidth=ESTIMATOR_BANDWIDTH).tracker_gains(1e-3)
    noisy = Realism.parse(SPEC, noise_scale=10)
    e = math.sqrt(1e-12 / 12 + 9e-12)
    assert noisy.tracker_bandwidth == pytest.approx(ESTIMATOR_BANDWIDTH * math.sqrt(NOMINAL_READING_ERROR / e))
    assert 105.0 < noisy.tracker_bandwidth < 115.0
    assert Realism.parse(SPEC, noise_scale=0.1).tracker_bandwidth == ESTIMATOR_BANDWIDTH  # never raised
    assert replace(noisy, rate_bandwidth=250.0).tracker_bandwidth == 250.0  # an explicit one wins
    with pytest.raises(ValueError, match="rate_bandwidth"):
        Realism(rate_bandwidth=-1.0)


def test_alpha_beta_correct_is_the_weighted_correction():
    """The one correction of the estimate and the other hypothesis: r_w = B^-1 y, x = g + alpha r_w,
    v = vg + beta r_w / dt, with y = A (qm - g) (FK) or J_q^T (reading - dg) (legs)."""
    rng = np.random.default_rng(5)
    Jq = rng.standard_normal((3, 3)) * 0.1
    A = Jq.T @ Jq
    B = A + 0.01 ** 2 * np.eye(3)
    qm, g, vg, reading, dg = (rng.standard_normal(3) * 1e-3 for _ in range(5))
    act = kr.Act(True, 1e-6, 1, 0.45, 0.067, 1.0, 0.0, 0.05, 0.01, 0.0, 0.0, 0.0, 0.01, False)
    for use_fk, y in ((True, A @ (qm - g)), (False, Jq.T @ (reading - dg))):
        xo, vo = np.empty(3), np.empty(3)
        kr.alpha_beta_correct(act, use_fk, qm, g, vg, reading, dg, Jq, A, B, np.empty(3), np.empty(3), np.empty(3),
                              1e-3, xo, vo)
        rw = np.linalg.solve(B, y)
        np.testing.assert_allclose(xo, g + 0.45 * rw, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(vo, vg + 0.067 * rw / 1e-3, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", ["kinematic", "fuzzy_smc"])
def test_ten_times_the_noise_and_three_times_the_friction_do_not_chatter(name):
    """Tab. 2 walking, 10x the noise and 3x the friction, seed 1: below the limit with the noise-aware
    bandwidth (measured 0.09-0.13 %); with the nominal 300 rad/s the same run chatters (2.2-2.6 %), so
    the tracker's bandwidth, not the controller, is what passes the noise on."""
    r = Realism.parse(SPEC, seed=1, noise_scale=10, friction_scale=3)
    run = run_scenario(name, Scenario(realism=r))
    assert run.status == "ok"
    assert run.metrics["chatter_fraction"] < CHATTER_LIMIT / 4
    old = run_scenario(name, Scenario(realism=replace(r, rate_bandwidth=ESTIMATOR_BANDWIDTH)))
    assert old.metrics["chatter_fraction"] > CHATTER_LIMIT
    # and not at the cost of the pointing: the RMS error after acquisition is no larger
    assert run.metrics["rms_pointing_error_mrad"] < old.metrics["rms_pointing_error_mrad"]


def test_a_heavier_plant_does_not_switch_the_branch():
    """Computed torque on Tab. 2 with every option but the gyro and a 20 % heavier plant, seed 2: the
    estimate lags the plant by 0.9 deg next to the fold at 0.59 s, and a mirror seeded by reflection
    from that period's reading won the period after (status branch_error+not_acquired, 110 deg off at
    the end).  A hypothesis now needs BRANCH_MIN_HOLD periods of evidence."""
    run = run_scenario("computed_torque", Scenario(realism=SPEC, mass_error=0.2, seed=2))
    assert run.status == "ok"
    assert run.metrics["acquisition_time_s"] is not None


def test_the_coulomb_slope_keeps_its_step_ratio():
    """The regularised Coulomb friction's speed scale grows with the friction above the nominal 5 N, so
    that its slope at rest keeps the RK4 step ratio FRICTION_V_EPS was chosen for (0.86)."""
    assert friction_speed_scale(Realism.parse(SPEC)) == FRICTION_V_EPS
    assert loop_act(Realism.parse(SPEC), 1e-3).v_eps == FRICTION_V_EPS  # the nominal loop, unchanged
    assert friction_speed_scale(Realism(coulomb=2.0)) == FRICTION_V_EPS
    strong = Realism.parse(SPEC, friction_scale=3)
    assert friction_speed_scale(strong) == pytest.approx(3 * FRICTION_V_EPS, rel=1e-15)
    assert loop_act(strong, 1e-3).v_eps == friction_speed_scale(strong)


def test_three_times_the_friction_leaves_the_fuzzy_pd_on_its_aim():
    """Tab. 2 walking with 3x the friction, seed 0: the fuzzy PD (no integral action) stuck 0.57 mrad off
    its aim with the nominal speed scale (RMS 0.70 mrad, the step ratio 2.6, next to RK4's stability
    limit); with the scaled one it tracks as with the nominal friction (measured 0.063 mrad)."""
    run = run_scenario("fuzzy_pd", Scenario(realism=Realism.parse(SPEC, friction_scale=3)))
    assert run.status == "ok"
    assert run.metrics["rms_pointing_error_mrad"] < 0.15
    assert run.metrics["chatter_fraction"] < CHATTER_LIMIT


def test_a_record_says_its_options_and_what_differs_from_nominal():
    assert Realism().label == "ideal" and Realism().options == ()
    assert Realism.parse(SPEC, seed=4).label == SPEC
    strong = Realism.parse(SPEC, noise_scale=10, friction_scale=3)
    assert strong.options == ("encoders", "friction", "latency")
    assert strong.label == f"{SPEC} (encoder_noise 3e-06, coulomb 15, viscous 30)"
    assert Realism.parse("gyro+encoders").label == "encoders+gyro"


def test_variants_take_the_scales_only_where_their_option_is():
    from parawrist.sentry.study import scenario_variants
    v = scenario_variants(["walking", SPEC, "encoders"], noise_scale=10, friction_scale=3)
    assert v["walking"].realism == ""
    assert v[SPEC].loop_realism == Realism.parse(SPEC, seed=v[SPEC].seed, noise_scale=10, friction_scale=3)
    assert v["encoders"].loop_realism == Realism.parse("encoders", seed=v["encoders"].seed, noise_scale=10)
    assert scenario_variants([SPEC])[SPEC].realism == SPEC  # at 1: the spec string, as before
    with pytest.raises(ValueError, match="friction_scale: scales 'friction'.*'walking', 'encoders'"):
        scenario_variants(["walking", "encoders"], friction_scale=3)
    with pytest.raises(ValueError, match="noise_scale: must be positive"):
        scenario_variants([SPEC], noise_scale=-1)


def test_the_sentry_command_takes_the_scales(tmp_path):
    import json

    from parawrist.cli import main
    track = tmp_path / "t.csv"
    track.write_text("t,x,y\n0,10,-17.320508\n2,10,-17.320508\n")
    out = tmp_path / "o"
    assert main(["sentry", "--track", str(track), "--variants", SPEC, "--noise-scale", "10", "--controllers", "pid",
                 "--out", str(out), "--no-figures"]) == 0
    rec = json.loads((out / "metrics.json").read_text())["scenario"][SPEC]["realism"]
    assert rec["encoder_noise"] == pytest.approx(3e-6) and rec["coulomb"] == 5.0
    assert f"{SPEC} (encoder_noise 3e-06)" in (out / "report.html").read_text()
    assert main(["sentry", "--track", str(track), "--variants", "walking", "--friction-scale", "3",
                 "--out", str(tmp_path / "p")]) == 2
    assert not (tmp_path / "p").exists()
