"""The aim after a return into reach when its arc of feasible rolls vanishes (issue 10's deadlock case).

Over one barrel direction the feasible rolls form disjoint arcs; on ``paper-initial`` (gravity down,
mount 3.5 m) a target that walks under and behind the mount comes back into reach on an arc that
shrinks to nothing 1.4 s later, and the only other arc is joined to it far away (a detour of ~6 rad
through the orientations).  The aim must flag the change of arc as a jump, the shaped reference must
find a feasible way round instead of holding, and the metrics must report the lost lock.
"""

import math

import numpy as np
import pytest

import parawrist as pw
from parawrist._core import reach as core
from parawrist._core.feasibility import new_pose_work
from parawrist.control import closed_loop, tuned
from parawrist.control.controllers import CONTROLLERS
from parawrist.rotations import rotation
from parawrist.sentry.scenario import DEFAULT_BANDWIDTH, Scenario, build_reference, chatter_fraction, run_scenario
from parawrist.sentry.track import Track
from parawrist.workspace.feasibility import feasible
from parawrist.workspace.reach import margin_limits

MARGIN = 0.002
#: The track of the case (t, x, y, z): in front, under the mount, behind it, back beside it, away.
ROWS = [(0, 8, -6, 1.7), (6, 2, -1, 1.7), (12, -5, 3, 1.2), (20, 4, 9, 1.7), (28, 15, 2, 1.7)]
#: The reference has gone round by then (measured 19.9-20.1 s with every controller).
SETTLED = 21.0


@pytest.fixture(scope="module")
def design():
    return pw.Design.preset("paper-initial").replace(gravity=(0.0, 0.0, 9.81))


@pytest.fixture(scope="module")
def scenario():
    r = np.array(ROWS, dtype=float)
    return Scenario(track=Track(t=r[:, 0], xy=r[:, 1:3], z=r[:, 3], name="under-and-behind"), mount_height=3.5)


@pytest.fixture(scope="module")
def ref(design, scenario):
    return build_reference(design, scenario)


@pytest.fixture(scope="module")
def runs(design, scenario, ref):
    return {c: run_scenario(c, scenario, design=design, reference=ref) for c in CONTROLLERS}


@pytest.fixture(scope="module")
def kernel_args(design):
    _, lims = margin_limits(design, MARGIN)
    return design.packed_geometry, lims, new_pose_work()


def _barrel(q):
    return rotation(q)[..., :, 0]


ARC_STEP = math.radians(0.25)


def _roll_arcs(design, pitch, yaw, step=ARC_STEP):
    """Feasible rolls (rad) over one direction on a fine grid, with the 2 mm margin."""
    r = np.arange(-math.pi, math.pi, step)
    q = np.stack([r, np.full_like(r, pitch), np.full_like(r, yaw)], axis=-1)
    m = MARGIN
    return r[feasible(design.replace(stroke=(design.stroke[0] + m, design.stroke[1] - m)), q).ok]


# ---------------------------------------------------------------------------- the arc a roll is on
def test_connected_roll_stays_on_its_arc_and_says_when_it_vanishes(design, kernel_args, ref):
    geom, lims, W = kernel_args
    out = np.empty(1)
    k0 = int(round(16.5 / 1e-3))  # in reach again, on the arc that will vanish (rolls ~120-176 deg)
    pitch, yaw = ref.aim_q[k0, 1], ref.aim_q[k0, 2]
    rolls = _roll_arcs(design, pitch, yaw)
    upper = rolls[rolls > math.radians(100)]
    assert upper.size and rolls[rolls < math.radians(95)].size  # two arcs here
    r_in = float(np.median(upper))
    # a preference toward the other arc: the roll stays on its own, ROLL_INSET from the edge at most
    assert core.connected_roll(pitch, yaw, r_in, r_in - 1e-3, geom, lims, W, out)
    assert out[0] == r_in - 1e-3
    lo_edge = float(upper.min())
    assert core.connected_roll(pitch, yaw, lo_edge + 1e-4, lo_edge, geom, lims, W, out)
    assert lo_edge + core.ROLL_INSET - math.radians(0.3) <= out[0] <= lo_edge + core.ROLL_INSET + math.radians(0.3)
    # where the arc has gone (17.6 s: one arc left, below 90 deg) there is no connected roll
    k1 = int(round(17.6 / 1e-3))
    left = _roll_arcs(design, ref.aim_q[k1, 1], ref.aim_q[k1, 2])
    assert left.size and left.max() < math.radians(90)
    assert not core.connected_roll(ref.aim_q[k1, 1], ref.aim_q[k1, 2], math.radians(150), math.radians(150),
                                   geom, lims, W, out)


def test_the_aim_flags_each_change_of_arc_as_a_jump(ref):
    t, q, ok, jump = ref.t, ref.aim_q, ref.reachable, ref.aim_jump
    # the two arcs that vanish under the aim (5.9 s and 17.5 s): measured 5.883 s and 17.483 s
    arcs = t[jump & ok]
    assert arcs.size == 2 and abs(arcs[0] - 5.883) < 0.05 and abs(arcs[1] - 17.483) < 0.05
    # elsewhere in reach the roll moves continuously (the arc's edges move by far less than 5 deg a sample)
    both = ok[1:] & ok[:-1] & ~jump[1:]
    assert np.abs(np.diff(q[:, 0]))[both].max() < core.ROLL_CONNECT


# ---------------------------------------------------------------------------- the detour
def test_a_planned_path_is_feasible_all_along(design, kernel_args, ref):
    geom, lims, W = kernel_args
    qa = np.radians([160.7, -15.2, -80.7])  # where the reference is held when its arc has gone
    assert feasible(design.replace(stroke=(design.stroke[0] + MARGIN, design.stroke[1] - MARGIN)), qa).ok
    qt = np.ascontiguousarray(ref.aim_q)
    n_cells = core.PLAN_NR * core.PLAN_NP * core.PLAN_NR
    grid = np.zeros((core.PLAN_NR, core.PLAN_NP, core.PLAN_NR), dtype=np.uint8)
    g, parent = np.empty(n_cells), np.empty(n_cells, dtype=np.int64)
    way = np.empty((core.PLAN_MAX_WAYPOINTS, 3))
    k = int(round(17.6 / 1e-3))
    nw, j = core.plan_intercept(k, qt, np.zeros(3), qa, grid, geom, lims, W, g, parent, way, 1.5e-3)
    assert nw >= 2 and j > k
    assert np.array_equal(way[0], qa)
    end = way[nw - 1]
    np.testing.assert_allclose(_barrel(end), _barrel(qt[j]), atol=1e-12)  # the target, whole turns apart
    # every segment, sampled 8x finer than the planner checks it, keeps half the margin
    half = design.replace(stroke=(design.stroke[0] + MARGIN / 2, design.stroke[1] - MARGIN / 2))
    for a, b in zip(way[:nw - 1], way[1:nw]):
        n = int(math.ceil(np.abs(b - a).max() / (core.PATH_STEP / 8))) + 1
        s = np.linspace(0.0, 1.0, n)[:, None]
        assert feasible(half, a + s * (b - a)).ok.all()
    # the straight way is blocked (why it plans)
    s = np.linspace(0.0, 1.0, 400)[:, None]
    assert not feasible(design, qa + s * (qt[j] - qa)).ok.all()


def test_the_reference_goes_round_instead_of_holding(design, ref):
    t, q, aim = ref.t, ref.q, ref.aim_q
    # the reference is in the safe set at every sample
    safe = design.replace(stroke=(design.stroke[0] + MARGIN - 1e-9, design.stroke[1] - MARGIN + 1e-9))
    assert feasible(safe, q).ok.all()
    err = np.arccos(np.clip(np.einsum("ni,ni->n", _barrel(q), _barrel(aim)), -1.0, 1.0))
    # after the change of arc at 17.5 s it points with its target again within 3 s, and stays there
    k = np.searchsorted(t, 17.483)
    back = k + np.flatnonzero(err[k:] < 1e-3)[0]
    assert t[back] - t[k] < 3.0
    assert err[np.searchsorted(t, SETTLED):].max() < 1e-3
    # it never stands still for 0.3 s while far from its target (the deadlock it had: 11 s)
    still = (np.abs(np.diff(q, axis=0)).max(axis=1) < 1e-9) & (err[1:] > math.radians(1.0))
    runs = np.diff(np.concatenate([[0], still.astype(np.int8), [0]]))
    assert (np.flatnonzero(runs < 0) - np.flatnonzero(runs > 0)).max(initial=0) * 1e-3 < 0.3


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_every_controller_follows_it_and_the_lost_lock_is_reported(runs, controller):
    run = runs[controller]
    m = run.metrics
    assert m["status"] == "lost_lock" and m["stroke_respected"] and m["force_limit_respected"] and m["speed_limit_respected"]
    assert m["out_of_reach_s"] == pytest.approx(9.4, abs=0.2)
    assert m["reacquisition_time_s"] is not None and m["reacquisition_time_s"] < 1.0
    assert m["out_of_reach_error_gap_deg"] < 0.1
    # the ways round: 0.4 s at 5.9 s, 2.2 s at 17.5 s, in reach and out of view (before: 11 s, never back)
    assert 1.5 < m["lost_lock_s"] < 3.5 and 1.5 < m["longest_lost_lock_s"] <= m["lost_lock_s"]
    after = (run.t >= SETTLED) & run.reference.reachable
    assert np.degrees(run.pointing_error[after]).max() < 0.1


@pytest.mark.parametrize("controller", ["computed_torque", "kinematic"])
def test_the_model_based_controllers_barely_chatter_on_it(runs, controller):
    # measured 0.93 % and 1.03 %: the reversals come from the warm boundary search's refinement steps
    # while the target is out of reach (the 90-run battery's worst is 0.16 %)
    assert runs[controller].metrics["chatter_fraction"] < 0.015


@pytest.mark.parametrize("controller", ["pid", "fuzzy_pd", "fuzzy_smc"])
def test_the_euler_angle_laws_do_not_chatter_on_it(runs, controller):
    # measured 0.62-0.70 %; 4.7-6.1 % with fixed gains (they limit-cycled at poses the track visits)
    assert runs[controller].metrics["chatter_fraction"] < 0.01


@pytest.mark.parametrize("controller", ["pid", "fuzzy_pd", "fuzzy_smc"])
def test_the_euler_angle_laws_hold_still_at_poses_where_fixed_gains_limit_cycle(design, controller):
    # where dt lambda_max(M(q)^-1 Kd) nears 2 the paper's fixed-gain laws reversed +-100 N every period
    # (before the stability schedule: 7, 6 and 11 of 150 random feasible poses of this design); the
    # first pose is visited on this track, the others are random ones (seed 7) with the product >= 3
    # (with fixed gains all six reverse at 98-100 % of the steps; at 1.5-2.3 some are still stable)
    ctrl = tuned(controller, design, DEFAULT_BANDWIDTH[controller])
    kd = np.asarray(ctrl.pack(design).kd_eff)
    rng = np.random.default_rng(7)
    cand = rng.uniform([-math.pi, -1.3, -math.pi], [math.pi, 1.3, math.pi], (4000, 3))
    cand = cand[feasible(design, cand).ok]
    M = pw.mass_matrix(design, cand)
    lam = 1e-3 * np.abs(np.linalg.eigvals(np.linalg.solve(M, np.broadcast_to(np.diag(kd), M.shape)))).max(axis=1)
    poses = [np.radians([90.6, -54.39, 1.2])] + list(cand[lam >= 3.0][:5])
    assert len(poses) == 6
    n = 300
    for q0 in poses:
        qr, z = np.tile(q0, (n, 1)), np.zeros((n, 3))
        r = closed_loop(design, ctrl, qr, z, z, q0=q0)
        assert chatter_fraction(r.command, 100) < 0.05, np.degrees(q0)  # fixed gains: 1.0 (every step)
