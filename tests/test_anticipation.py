"""Out of reach, the aim anticipates a predicted re-entry and follows the boundary as the conventions say
(``CONVENTIONS.md``, "Reachability and the safe set"; issue 18, items 4, 6 and 8): a target circling the
mount just outside its reach (3 m, at 6 m/s and 2 m/s) and a walk straight under the mount."""

import dataclasses
import math

import numpy as np
import pytest

from parawrist.control.controllers import CONTROLLERS
from parawrist.sentry.reference import (
    ANTICIPATION_HORIZON,
    anticipate,
    constant_velocity_paths,
    slew_time,
)
from parawrist.sentry.scenario import Scenario, build_reference, run_scenario, scenario_metrics, sentry_design
from parawrist.sentry.track import Track

DT = 1e-3


def _circle(speed, radius=3.0, laps=2.0, step=0.02, name="circle"):
    """A target circling the foot of the mount, as many CSV-like rows (every ``step`` s)."""
    t = np.arange(0.0, laps * 2.0 * math.pi * radius / speed + 1e-9, step)
    a = speed / radius * t
    return Track(t=t, xy=np.c_[radius * np.cos(a), radius * np.sin(a)], name=name)


#: The mount at 3 m, the aim 1.5 m above the ground (the defaults): at 3 m from its foot the target is in
#: reach over ~100 deg of bearing in front only (0.9 s of a lap at 6 m/s).
TRACKS = {
    "circle_6": _circle(6.0, laps=3.0, name="circle_6"),
    "circle_2": _circle(2.0, laps=2.0, name="circle_2"),
    # 0.5 m beside the foot of the mount (exactly through it is another case: aiming.py)
    "under": Track.from_waypoints([[10.0, 0.5], [-10.0, 0.5]], 1.4, name="under"),
}


@pytest.fixture(scope="module")
def design():
    return sentry_design()


@pytest.fixture(scope="module")
def refs(design):
    return {name: build_reference(design, Scenario(track=tr)) for name, tr in TRACKS.items()}


@pytest.fixture(scope="module")
def runs(design, refs):
    return {name: {c: run_scenario(c, Scenario(track=TRACKS[name]), design=design, reference=refs[name])
                   for c in CONTROLLERS} for name in TRACKS}


def _gap(design, run):
    """The metrics' boundary gap (deg) without the anticipating samples (as the conventions say; with them
    counted as in reach: ``reachable`` is read only by the gap's mask here)."""
    ref = run.reference
    held = dataclasses.replace(ref, reachable=ref.reachable | ref.anticipating)
    return scenario_metrics(design, dataclasses.replace(run, reference=held)).out_of_reach_error_gap_deg


def _runs_of(mask):
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return np.flatnonzero(d > 0), np.flatnonzero(d < 0)


# ---------------------------------------------------------------------------- the reference
def test_the_aim_waits_at_the_re_entry_point_shortly_before_each_return(refs):
    ref = refs["circle_6"]
    out = ~ref.reachable
    starts, ends = _runs_of(ref.anticipating)
    _, returns = _runs_of(out)
    returns = returns[returns < out.size]
    assert starts.size == returns.size == 3  # one anticipation before each of the three returns
    assert np.array_equal(ends, returns)  # each lasts until the target is back in reach
    assert not np.any(ref.anticipating & ref.reachable)
    for a, b in zip(starts, ends):
        span = (b - a) * DT
        assert 0.1 < span <= ANTICIPATION_HORIZON  # no longer than the conventions' 2 s
        # and no longer than the slew from the boundary to the re-entry point at the reference's limits
        assert span <= float(slew_time(ref.aim_q[b - 1] - ref.aim_q[a - 1], 3.0, 60.0)) + 0.02
        # the aim is there when the target comes back: near its line of sight at the return
        assert abs(ref.aim_q[b - 1, 2] - ref.aim_q[b, 2]) < math.radians(3.0)


def test_a_walk_under_the_mount_flags_where_the_reference_cannot_follow_the_boundary(refs):
    ref = refs["under"]
    out = ~ref.reachable
    assert out.sum() * DT > 5.0 and not ref.anticipating.any()  # it never comes back: nothing to anticipate
    # the nearest point swings from yaw -13 deg to -118 deg at 7.0-8.0 s, faster than the reference's limits:
    # the departure is flagged (measured at 7.54 s) before the jump of the nearest point (7.58 s); before,
    # only the jump was, and the reference's 1.9 deg lag before it counted as a gap of 0.37-0.43 deg
    jumps = ref.t[ref.aim_jump]
    assert jumps.size >= 2 and 7.0 < jumps[0] < 7.57 and np.any(np.abs(jumps - 7.584) < 0.005)


def test_a_track_in_reach_is_not_anticipated(design):
    ref = build_reference(design, Scenario())  # Tab. 2 walking: always in reach
    assert ref.reachable.all() and not ref.anticipating.any() and not ref.aim_jump.any()


def test_the_boundary_point_s_roll_moves_continuously_with_the_line_of_sight(refs):
    # the boundary point the shaping follows, 60 samples (60 ms) away from any exit, return, anticipation or
    # jump, the line of sight turning ~1.8e-3 rad a sample at 6 m/s: before, its roll stood still and then
    # stepped by up to 0.81 deg (64 steps above 0.2 deg at 6 m/s: the boundary search's 1 deg roll grid and
    # safe_roll's 0.5 deg inset); now at most 0.15 deg (measured; checked failing on the code before)
    for name in ("circle_6", "circle_2"):
        ref = refs[name]
        off = ref.reachable | ref.anticipating | ref.aim_jump
        c = np.concatenate([[0], np.cumsum(off)])
        k = np.arange(off.size)
        inner = (c[np.clip(k + 61, 0, off.size)] - c[np.clip(k - 60, 0, off.size)]) == 0
        m = inner[:-1] & inner[1:]
        assert m.sum() > 500
        assert np.abs(np.diff(ref.aim_q[:, 0]))[m].max() < math.radians(0.25), name


# ---------------------------------------------------------------------------- every controller
@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.parametrize("name", ["circle_6", "circle_2"])
def test_every_controller_re_acquires_within_1_s_of_each_return(runs, name, controller):
    m = runs[name][controller].metrics
    assert m.acquisition_time_s is not None  # at 6 m/s it was never acquired (the aim arrived 2 s late)
    assert m.reacquisition_time_s is not None and m.reacquisition_time_s <= 1.0
    assert m.stroke_respected and m.force_limit_respected and m.speed_limit_respected


@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.parametrize("name", list(TRACKS))
def test_the_boundary_is_followed_within_0_1_deg_or_the_departure_flagged(design, runs, name, controller):
    assert _gap(design, runs[name][controller]) <= 0.1


@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.parametrize("name", list(TRACKS))
def test_no_controller_chatters(runs, name, controller):
    # at 6 m/s the model-based controllers chattered 3.4 % (the boundary point's roll stepping by 0.5 deg);
    # measured now: 0.76 % (kinematic, computed_torque), 0.11-0.15 % (the others); 2 m/s: 0.09 % at most
    assert runs[name][controller].metrics.chatter_fraction < 0.01


@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.parametrize("name", ["circle_6", "circle_2"])
def test_no_controller_chatters_with_encoders_friction_and_latency(design, refs, name, controller):
    # measured at 6 m/s: 1.0-3.2 % before, 0.5 % at most now (kinematic, computed_torque)
    run = run_scenario(controller, Scenario(track=TRACKS[name], realism="encoders+friction+latency"), design=design,
                       reference=refs[name])
    assert run.metrics.chatter_fraction < 0.01
    assert run.metrics.reacquisition_time_s is not None and run.metrics.reacquisition_time_s <= 1.0
    assert _gap(design, run) <= 0.1


# ---------------------------------------------------------------------------- the pieces
def test_constant_velocity_paths_and_slew_time():
    s, p = constant_velocity_paths(np.array([[1.0, 2.0]]), np.array([[3.0, -1.0]]), horizon=1.0, step=0.25)
    np.testing.assert_allclose(s, [0.25, 0.5, 0.75, 1.0])
    np.testing.assert_allclose(p[0, -1], [4.0, 1.0])
    with pytest.raises(ValueError, match=r"^xy, velocity:"):
        constant_velocity_paths(np.zeros((2, 2)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"^step:"):
        constant_velocity_paths(np.zeros((2, 2)), np.zeros((2, 2)), step=0.0)
    # 3 rad at 3 rad/s and 60 rad/s^2: 1 s coasting plus 0.05 s; 0.0375 rad: 2 sqrt(d / a) = 0.05 s
    np.testing.assert_allclose(slew_time([[0.0, 3.0, -0.0375]], 3.0, 60.0), [1.05])
    np.testing.assert_allclose(slew_time([0.0, 0.0375, 0.0], 3.0, 60.0), 0.05)


def test_anticipate_leaves_a_track_in_reach_alone(design):
    t = np.arange(5) * DT
    q = np.zeros((5, 3))
    s, p = constant_velocity_paths(np.full((5, 2), 10.0), np.zeros((5, 2)))
    out, antic, start = anticipate(design, t, q, np.ones(5, dtype=bool), s, p, np.full((5, 2), 10.0),
                                   np.full(5, 1.5), rate_max=3.0, accel_max=60.0, mount_height=3.0)
    assert out is not q and np.array_equal(out, q) and not antic.any() and not start.any()
