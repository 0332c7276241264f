"""The branch is known and kept (issue 18, item 1): the estimator of a real device keeps the plant's
assembly mode across the sentry's singular start, and its branch monitor finds a wrong one.

The sentry starts at (0.01, 0, 0), next to the singular line roll = yaw = 0 where the two assembly
modes meet; before, computed torque with ``encoders+friction+latency`` left it on the mirror mode for
most azimuths between -40 and -90 deg at 20 m (never acquiring, 119 deg off at -60 deg)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

import parawrist as pw
from parawrist._core import realism as kr
from parawrist.control import closed_loop, tuned
from parawrist.control.loop import real_closed_loop
from parawrist.kinematics.inverse import ik
from parawrist.rotations import rotation
from parawrist.sentry.scenario import DEFAULT_BANDWIDTH, Scenario, build_reference, run_scenario, sentry_design
from parawrist.sentry.track import Track
from parawrist.sim.realism import (
    GYRO_NOISE,
    Realism,
    branch_summary,
    encoder_noise,
    loop_act,
)

DESIGN = sentry_design()
REALISM = "encoders+friction+latency"
#: deg: the final estimate farther than this from the truth is on the other assembly mode.
WRONG_BRANCH_DEG = 5.0


def _angle_deg(a, b) -> float:
    r = rotation(a).T @ rotation(b)
    return math.degrees(math.acos(max(-1.0, min(1.0, 0.5 * (np.trace(r) - 1.0)))))


def _static(az_deg: float, dist: float = 20.0, duration: float = 2.5) -> Track:
    x, y = dist * math.cos(math.radians(az_deg)), dist * math.sin(math.radians(az_deg))
    return Track(t=np.array([0.0, duration]), xy=np.array([[x, y], [x, y]]))


def _law(name: str):
    return tuned(name, DESIGN, DEFAULT_BANDWIDTH[name])


def test_the_issue_case_acquires_on_the_plant_branch():
    """The issue's track (a target standing at 20 m, azimuth -60 deg; rows 0 and 6 s): computed torque
    with every realism option acquires (was: never, ending 119 deg off with the estimate at +60 deg
    yaw and the plant at -60) and ends at yaw +60 deg, the estimate with it."""
    track = Track(t=np.array([0.0, 6.0]), xy=np.array([[10.0, -17.320508], [10.0, -17.320508]]))
    sc = Scenario(track=track, realism=REALISM)
    run = run_scenario("computed_torque", sc)
    assert run.status == "ok"
    acq = run.metrics["acquisition_time_s"]
    assert acq is not None and acq < 1.5, acq
    assert abs(math.degrees(run.q[-1, 2]) - 60.0) < 0.1
    ref = build_reference(DESIGN, sc)
    rr = real_closed_loop(DESIGN, _law("computed_torque"), ref.q, ref.qd, ref.qdd, sc.loop_realism, q0=sc.q0)
    n = rr.response.n_periods
    np.testing.assert_array_equal(rr.response.q, closed_loop(DESIGN, _law("computed_torque"), ref.q, ref.qd, ref.qdd,
                                                             q0=sc.q0, realism=sc.loop_realism).q)
    assert _angle_deg(rr.response.q_est[-1], rr.response.q[n - 1]) < 0.01


@pytest.mark.parametrize("az, seed", [(-90, 1), (-80, 0), (-70, 2), (-50, 1), (-40, 0), (-40, 2)])
def test_computed_torque_keeps_the_branch_where_it_lost_it(az, seed):
    """Azimuths and seeds of the failing range (20 m, -40..-90 deg): acquired within 1.5 s, the
    estimate on the plant's mode at the end."""
    sc = Scenario(track=_static(az), realism=REALISM, seed=seed)
    ref = build_reference(DESIGN, sc)
    rr = real_closed_loop(DESIGN, _law("computed_torque"), ref.q, ref.qd, ref.qdd, sc.loop_realism, q0=sc.q0)
    r = rr.response
    assert r.success
    run = run_scenario("computed_torque", sc, reference=ref)
    acq = run.metrics["acquisition_time_s"]
    assert acq is not None and acq < 1.5, acq
    assert _angle_deg(r.q_est[-1], r.q[r.n_periods - 1]) < WRONG_BRANCH_DEG


def _mirror(q):
    """The other assembly mode of ``q``'s legs nearest to it (rad)."""
    modes = pw.fk_all(DESIGN, ik(DESIGN, q))
    others = [m for m in modes if _angle_deg(m, q) > 1e-3]
    return min(others, key=lambda m: _angle_deg(m, q))


def _forced(plant_q, target_az, realism, *, monitor=True, name="pid"):
    """The plant at ``plant_q`` and the estimator started on its mirror mode (same legs), slewing to a
    static target at 20 m: the forced wrong branch."""
    qe = _mirror(plant_q)
    assert np.allclose(ik(DESIGN, qe), ik(DESIGN, plant_q), atol=1e-9)  # the same legs
    sc = Scenario(track=_static(target_az), q0=tuple(qe))
    ref = build_reference(DESIGN, sc)
    rr = real_closed_loop(DESIGN, _law(name), ref.q, ref.qd, ref.qdd, realism, q0=plant_q, q0_estimate=qe,
                          monitor=monitor)
    r = rr.response
    return rr, _angle_deg(r.q_est[-1], r.q[r.n_periods - 1])


#: A pose 0.06 deg from its mirror, off the fold (det J_q of -1.4e-6 m^3 against +1.4e-6 on the
#: mirror): where the computed torque run of the issue crossed over.
NEAR_FOLD = np.radians([12.42, -12.32, -1.443])


@pytest.mark.parametrize("name", ["pid", "computed_torque"])
def test_monitor_finds_a_plant_started_on_the_mirror_near_the_fold(name):
    """Near the fold the modes' dynamics differ under the same forces: the legs' innovations find the
    wrong branch (within 0.5 s of the slew's start) and the estimate switches; without the monitor it
    stays on the mirror (80 deg off at the end)."""
    rl = Realism.parse(REALISM)
    rr, off = _forced(NEAR_FOLD, -40.0, rl, name=name)
    assert rr.branch_error_detected and rr.branch_switches >= 1
    assert rr.first_branch_error_s is not None and rr.first_branch_error_s < 0.5
    assert off < WRONG_BRANCH_DEG
    assert np.count_nonzero(rr.flags & kr.BRANCH_SWITCH) == rr.branch_switches
    assert np.max(rr.branch_evidence) > 1.0  # the evidence that decided
    rr0, off0 = _forced(NEAR_FOLD, -40.0, rl, monitor=False, name=name)
    assert not rr0.branch_error_detected and rr0.branch_switches == 0
    assert off0 > 60.0


def test_the_gyro_finds_a_plant_started_on_the_mirror_far_from_the_fold():
    """Far from the fold (yaw -60 deg against the estimate's +60, the issue's final poses) the two modes'
    leg-space dynamics are alike: during a slew the mirror's leg innovations stay at the encoders' noise
    and the legs cannot tell.  A rate gyro on the platform can: the modes turn it the opposite way."""
    plant = np.array([-0.00106, -0.07487, -1.04716])
    # the estimate believes it aims at the issue's target (azimuth -60 deg, yaw +60); it then walks to -30 deg
    track = Track(t=np.array([0.0, 0.5, 2.5]), xy=np.array([[10.0, -17.320508], [10.0, -17.320508],
                                                             [17.320508, -10.0]]))
    qe = _mirror(plant)
    assert _angle_deg(qe, plant) > 100.0
    sc = Scenario(track=track, q0=tuple(qe))
    ref = build_reference(DESIGN, sc)
    law = _law("pid")
    rl = Realism.parse(REALISM)
    off = {}
    for gyro in (False, True):
        rr = real_closed_loop(DESIGN, law, ref.q, ref.qd, ref.qdd, replace(rl, gyro=gyro), q0=plant, q0_estimate=qe)
        r = rr.response
        off[gyro] = (rr, _angle_deg(r.q_est[-1], r.q[r.n_periods - 1]))
    rr, err = off[True]
    assert rr.branch_error_detected and rr.branch_switches == 1
    assert 0.5 <= rr.first_branch_error_s < 0.6  # as soon as the slew starts (at 0.5 s)
    assert err < WRONG_BRANCH_DEG
    assert off[False][1] > 50.0 and not off[False][0].branch_error_detected  # yaw +30 against -30


def test_real_closed_loop_is_closed_loop_bit_for_bit():
    """The runner that reports the branch runs the very loop closed_loop runs (same Act, same noise)."""
    sc = Scenario(track=_static(-30.0, duration=0.6), realism=REALISM, seed=4)
    ref = build_reference(DESIGN, sc)
    law = _law("fuzzy_smc")
    a = closed_loop(DESIGN, law, ref.q, ref.qd, ref.qdd, q0=sc.q0, realism=sc.loop_realism)
    b = real_closed_loop(DESIGN, law, ref.q, ref.qd, ref.qdd, sc.loop_realism, q0=sc.q0).response
    for f in ("q", "qd", "legs", "command", "tau", "saturated", "q_est", "qd_est", "readings", "friction"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)
    assert (a.ambiguous_steps, a.rejected_steps) == (b.ambiguous_steps, b.rejected_steps)


def test_the_monitor_stays_quiet_away_from_the_fold():
    """A tracking run far from the singular set (test_realism's reference): no other hypothesis ever
    wins, no flag; and the run with the monitor off is the same run."""
    t = np.arange(1500) * 1e-3
    q_ref = np.array([0.3, -0.07, 0.5]) + 0.05 * np.sin(2 * math.pi * t)[:, None] * np.array([1.0, 0.5, -1.0])
    qd_ref = np.gradient(q_ref, 1e-3, axis=0)
    qdd_ref = np.gradient(qd_ref, 1e-3, axis=0)
    rl = Realism.parse(REALISM, seed=7)
    on = real_closed_loop(DESIGN, _law("pid"), q_ref, qd_ref, qdd_ref, rl)
    off = real_closed_loop(DESIGN, _law("pid"), q_ref, qd_ref, qdd_ref, rl, monitor=False)
    assert on.branch_switches == 0 and not on.branch_error_detected and on.first_branch_error_s is None
    assert not np.any(on.flags & (kr.BRANCH_SWITCH | kr.BRANCH_ERROR))
    np.testing.assert_array_equal(on.response.q, off.response.q)


def test_branch_summary():
    f = np.zeros(10, dtype=np.int8)
    assert branch_summary(f, 1e-3) == (0, False, None)
    f[3] = kr.BRANCH_ERROR | kr.BRANCH_SWITCH
    f[7] = kr.BRANCH_ERROR | kr.BRANCH_SWITCH | kr.AMBIGUOUS
    f[8] = kr.AMBIGUOUS | kr.OTHER_MODE
    assert branch_summary(f, 1e-3) == (2, True, pytest.approx(3e-3))


def test_gyro_option():
    """The gyro needs the estimator; its noise is drawn after the encoders' (their noise unchanged)."""
    rl = Realism.parse(REALISM, seed=3)
    g = replace(rl, gyro=True)
    a, b = encoder_noise(rl, 50), encoder_noise(g, 50)
    assert a.shape == (50, 3) and b.shape == (50, 6)
    np.testing.assert_array_equal(a, b[:, :3])
    assert 0.5 * GYRO_NOISE < np.std(b[:, 3:]) < 2 * GYRO_NOISE
    act = loop_act(g, 1e-3)
    assert act.gyro and act.gyro_noise == GYRO_NOISE and act.monitor
    assert not loop_act(rl, 1e-3, monitor=False).monitor
    assert not g.ideal
    with pytest.raises(ValueError, match="gyro"):
        Realism(gyro=True)
    with pytest.raises(ValueError, match="gyro_noise"):
        Realism(estimate=True, gyro=True, gyro_noise=0.0)
    with pytest.raises(ValueError, match="gyro"):
        Realism(estimate=True, gyro=1)  # type: ignore[arg-type]


def test_real_closed_loop_refuses_bad_input():
    law = _law("pid")
    q = np.tile([0.3, -0.07, 0.5], (10, 1))
    z = np.zeros((10, 3))
    with pytest.raises(TypeError, match="realism"):
        real_closed_loop(DESIGN, law, q, z, z, "encoders")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="estimate"):
        real_closed_loop(DESIGN, law, q, z, z, Realism.parse("friction"))
    with pytest.raises(TypeError, match="controller"):
        real_closed_loop(DESIGN, "pid", q, z, z, Realism.parse(REALISM))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="monitor"):
        loop_act(Realism.parse(REALISM), 1e-3, monitor=1)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="q0"):
        real_closed_loop(DESIGN, law, q, z, z, Realism.parse(REALISM), q0_estimate=[0.0, 0.0])
