"""Issue 18, part 5: outlier target fixes are gated (innovation test) and counted; a glitch costs no more lost
lock than on the same track without it; a target that really turns or jumps is followed again at once."""

import functools

import numpy as np
import pytest

from parawrist.sentry import reference as refm
from parawrist.sentry import scenario as scn
from parawrist.sentry.reference import KALMAN_GATE, KALMAN_GATE_RESET, kalman_track, noisy_fixes
from parawrist.sentry.scenario import LOST_LOCK, STATUS_OK, Scenario, run_scenario
from parawrist.sentry.track import Track

#: A 10 Hz walk across the front of the mount, 16 m away (11.4 s).
WALK = Track.from_waypoints([(16.0, 8.0), (16.0, -8.0)], 1.4, name="walk")
GLITCH_AT = 4.0  # s after the start: one fix 20 m off


def _glitchy(path, *, rate=25.0, sigma=0.2, seed=0):
    t, xy = noisy_fixes(path, rate=rate, sigma=sigma, seed=seed)
    xy = xy.copy()
    xy[np.searchsorted(t, path.start + GLITCH_AT), 0] += 20.0
    return t, xy


def _run(monkeypatch, glitch, seed, gate=True):
    monkeypatch.setattr(scn, "noisy_fixes", _glitchy if glitch else noisy_fixes)
    monkeypatch.setattr(refm, "kalman_track", kalman_track if gate else functools.partial(kalman_track, gate=None))
    return run_scenario("kinematic", Scenario(track=WALK, noise=0.2, fix_rate=10.0, seed=seed))


@pytest.mark.parametrize("seed", [0, 1])
def test_one_glitch_costs_no_lost_lock(monkeypatch, seed):
    """Seeds whose clean track keeps the lock (0.2 m fixes at 10 Hz, 16 m away, cost 0.3-0.5 s of lock on
    their own with seeds 2 and 3): with the glitch it still does; the ungated filter loses ~0.4 s."""
    clean = _run(monkeypatch, glitch=False, seed=seed)
    glitch = _run(monkeypatch, glitch=True, seed=seed)
    assert glitch.metrics["lost_lock_s"] <= clean.metrics["lost_lock_s"]
    assert glitch.metrics["rejected_fixes"] == clean.metrics["rejected_fixes"] + 1  # the glitch, counted
    assert glitch.status == clean.status == STATUS_OK
    # without the gate the filter takes the glitch and the camera loses the target (the status says so)
    ungated = _run(monkeypatch, glitch=True, seed=seed, gate=False)
    assert ungated.metrics["lost_lock_s"] > 0.1 and LOST_LOCK in ungated.status.split("+")


def test_gate_counts_only_outliers():
    t, xy = noisy_fixes(WALK, rate=10.0, sigma=0.2, seed=1)
    kt = kalman_track(t, xy, t, sigma=0.2)
    assert kt.rejected_fixes <= 1 and kt.resets == 0  # 99.9 % gate: about one good fix in a thousand refused
    bad = xy.copy()
    k = 40
    bad[k] += (0.0, 20.0)
    kb = kalman_track(t, bad, t, sigma=0.2)
    assert kb.rejected[k] and kb.nis[k] > 1e3 and kb.resets == 0
    # the estimate is not pulled towards the glitch: it stays as close to the truth as without it
    truth = WALK.position(t)
    assert np.max(np.linalg.norm(kb.position - truth, axis=1)) < 1.0
    ku = kalman_track(t, bad, t, sigma=0.2, gate=None)
    assert ku.rejected_fixes == 0 and np.max(np.linalg.norm(ku.position - truth, axis=1)) > 5.0
    # the same bits as before gating where nothing is refused
    np.testing.assert_array_equal(kalman_track(t, xy, t, sigma=0.2, gate=1e300).position,
                                  kalman_track(t, xy, t, sigma=0.2, gate=None).position)


def _longest_refused_run(rejected):
    best = run = 0
    for r in rejected:
        run = run + 1 if r else 0
        best = max(best, run)
    return best


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sudden_turn_is_not_rejected_for_long(seed):
    """A runner turning 90 deg at once (5 m/s), and a target that really jumps 20 m: at most
    KALMAN_GATE_RESET fixes in a row are refused, then the filter resets and follows the new motion."""
    turn = Track.from_waypoints([(20.0, 10.0), (20.0, 0.0), (10.0, 0.0)], 5.0)
    t, xy = noisy_fixes(turn, rate=25.0, sigma=0.2, seed=seed)
    kt = kalman_track(t, xy, t, sigma=0.2)
    assert _longest_refused_run(kt.rejected) <= KALMAN_GATE_RESET
    after = t > turn.t[1] + 0.5
    assert np.max(np.linalg.norm(kt.position[after] - turn.position(t[after]), axis=1)) < 1.0
    jump = Track(np.array([0.0, 3.0, 3.001, 6.0]), np.array([[20.0, 0.0], [20.0, 3.0], [20.0, 23.0], [20.0, 26.0]]))
    t, xy = noisy_fixes(jump, rate=25.0, sigma=0.2, seed=seed)
    kj = kalman_track(t, xy, t, sigma=0.2)
    assert kj.resets >= 1 and _longest_refused_run(kj.rejected) <= KALMAN_GATE_RESET
    late = t > 3.0 + (KALMAN_GATE_RESET + 3) / 25.0
    assert np.max(np.linalg.norm(kj.position[late] - jump.position(t[late]), axis=1)) < 1.0


def test_gate_arguments():
    t = np.arange(5.0)
    xy = np.zeros((5, 2))
    for bad in (0.0, -1.0, float("nan"), True):
        with pytest.raises(ValueError, match="gate"):
            kalman_track(t, xy, t, gate=bad)
    for bad in (0, 1.5, True):
        with pytest.raises(ValueError, match="reset_after"):
            kalman_track(t, xy, t, reset_after=bad)
    assert KALMAN_GATE == pytest.approx(-2 * np.log(1e-3), abs=0.02)  # the 2-dof chi-square 99.9 % quantile
