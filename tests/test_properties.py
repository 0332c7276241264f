"""Property-based tests (hypothesis) of the public kinematics over random designs and poses.

Every run is reproducible (``derandomize=True``) and small (``max_examples`` 40 to
150) so the file runs in a few seconds on two cores.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import parawrist as pw
from parawrist.kinematics.singularity import singularity_measure
from parawrist.rotations import rotation_angle

SETTINGS = settings(
    max_examples=150, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow],
)
FAST = settings(SETTINGS, max_examples=40)

angle = st.floats(-0.8, 0.8, allow_nan=False, allow_infinity=False)
pose = st.tuples(angle, angle, angle).map(np.array)


@st.composite
def designs(draw):
    """Random valid wrists: h in [0.15, 0.35] m, rb, rp in [0.06, 0.2] m, delta in [-0.5, 0.5] rad.

    The stroke is drawn around the home leg length ``d0`` (which validation requires
    to lie inside it); the tubes are sized to that stroke (piston = minimum
    length, cylinder + piston = maximum) so every geometry is buildable.  The
    bodies do not enter the kinematics.
    """
    h = draw(st.floats(0.15, 0.35))
    rb = draw(st.floats(0.06, 0.2))
    rp = draw(st.floats(0.06, 0.2))
    delta = draw(st.floats(-0.5, 0.5))
    d0 = math.sqrt(rb**2 + rp**2 - 2 * rb * rp * math.cos(delta) + h**2)
    lo = d0 * draw(st.floats(0.55, 0.95))
    hi = d0 * draw(st.floats(1.05, 1.6))
    try:
        return pw.Design(h=h, rb=rb, rp=rp, delta=delta, stroke=(lo, hi), piston_length=lo,
                         cylinder_length=hi - lo)
    except ValueError:
        assume(False)


def finite(*arrays) -> bool:
    return all(np.all(np.isfinite(np.asarray(a, dtype=float))) for a in arrays)


def reach(design):
    """Per-leg bounds of the leg length: ``| |p - a_i| - rp |`` and ``|p - a_i| + rp``, m."""
    u = np.linalg.norm(design.p - design.a, axis=1)
    return np.abs(u - design.rp), u + design.rp


def pose_tolerance(design, q, base):
    """How well leg lengths pin down a pose, rad: ``base`` away from singularities.

    A leg residual ``r`` (FK stops at 1e-12 m) moves a regular pose by ~ ``r / sigma_min(J)``.
    At a singularity the legs are quadratic in the pose, ``d ~ d0 + c x^2`` with
    ``c ~ rb rp / (2 d0)``, so the error grows to ``sqrt(r / c)``: 1.05e-5 rad was seen at the
    singular home of h = 0.3125, rb = 0.0605, rp = 0.0859 m (c ~ 8e-3 m); the bound is capped
    at 1e-4 rad there.
    """
    s_min = np.linalg.svd(pw.jacobian(design, q), compute_uv=False)[-1]
    return float(np.clip(1e-10 / max(s_min, 1e-300), base, 1e-4))


# ---------------------------------------------------------------------------- nothing non-finite leaves
@SETTINGS
@given(design=designs(), q=pose, n=st.integers(1, 4))
def test_kinematics_outputs_are_finite(design, q, n):
    qs = q + 0.05 * np.arange(n)[:, None]  # a small batch
    R = pw.rotation(qs)
    assert R.shape == (n, 3, 3) and finite(R)
    legs = pw.ik(design, qs)
    assert legs.shape == (n, 3) and finite(legs) and np.all(legs > 0)
    for f in (pw.jacobian, pw.jacobian_euler):
        J = f(design, qs)
        assert J.shape == (n, 3, 3) and finite(J)
    for f in (pw.jacobian_det, pw.inverse_condition, singularity_measure):
        m = f(design, qs)
        assert m.shape == (n,) and finite(m)
    ic = pw.inverse_condition(design, qs)
    assert np.all((ic >= 0) & (ic <= 1))
    qe = pw.euler_from_matrix(R)
    assert finite(qe)
    assert np.all(rotation_angle(R, pw.rotation(qe)) < 1e-12)


@SETTINGS
@given(design=designs(), q=pose, dq=st.tuples(*[st.floats(-1e-3, 1e-3)] * 3).map(np.array))
def test_fk_after_ik_returns_the_pose(design, q, dq):
    legs = pw.ik(design, q)
    res = pw.fk(design, legs, q + dq)
    assert finite(res.q, res.residual)
    assert bool(res.converged)
    np.testing.assert_allclose(pw.ik(design, res.q), legs, atol=1e-11)
    # It is the pose itself, unless another assembly mode is nearly as close to the guess:
    # near a singularity two modes merge (e.g. delta = 5.5e-5 at home: the mirror mode is at
    # yaw = -2 delta, closer to a guess 7e-4 rad off than the pose is far), and the solve may
    # legitimately land on the other one.
    modes = pw.fk_all(design, legs)
    Rq, Rm = pw.rotation(q), pw.rotation(modes)
    to_modes = rotation_angle(pw.rotation(res.q)[None], Rm)
    assert to_modes.min() < pose_tolerance(design, q, 1e-9)  # it is one of the modes
    sep = rotation_angle(Rq[None], Rm)
    others = sep[sep > 1e-5]
    if others.size == 0 or others.min() > 20 * np.linalg.norm(dq) + 1e-4:
        assert rotation_angle(Rq, pw.rotation(res.q)) < pose_tolerance(design, q, 1e-9)


@SETTINGS
@given(design=designs(), q=pose)
def test_fk_from_home_is_finite_and_consistent(design, q):
    legs = pw.ik(design, q)
    res = pw.fk(design, legs)
    assert finite(res.q, res.residual)
    assert bool(res.converged)  # a mode exists, so the local solve or its fallback finds one
    np.testing.assert_allclose(pw.ik(design, res.q), legs, atol=1e-11)


@SETTINGS
@given(design=designs(), q=pose)
def test_fk_all_contains_the_pose_and_only_solutions(design, q):
    legs = pw.ik(design, q)
    modes = pw.fk_all(design, legs)
    assert modes.ndim == 2 and modes.shape[1] == 3 and 1 <= modes.shape[0] <= 8
    assert finite(modes)
    np.testing.assert_allclose(pw.ik(design, modes), np.broadcast_to(legs, modes.shape), atol=1e-10)
    dist = rotation_angle(pw.rotation(q)[None], pw.rotation(modes))
    assert dist.min() < pose_tolerance(design, q, 1e-8)


@FAST
@given(x=st.floats(-60, 60), y=st.floats(-60, 60), roll=st.floats(-1, 1))
def test_aim_angles_are_finite_and_aim(x, y, roll):
    assume(math.hypot(x, y) > 1e-3)
    q = pw.aim_angles(x, y, roll=roll)
    assert q.shape == (3,) and finite(q)
    assert pw.pointing_error(q, pw.line_of_sight(x, y)) < 1e-12


# ---------------------------------------------------------------------------- no solution: an error, not NaN
@SETTINGS
@given(design=designs(), q=pose, which=st.sets(st.integers(0, 2), min_size=1), f=st.floats(1.01, 3.0),
       too_long=st.booleans())
def test_unassemblable_legs_raise(design, q, which, f, too_long):
    lo, hi = reach(design)
    legs = pw.ik(design, q)
    idx = sorted(which)
    if too_long:
        legs[idx] = hi[idx] * f
    else:
        assume(np.all(lo[idx] > 1e-3))
        legs[idx] = lo[idx] / f
    with pytest.raises(pw.NoAssemblyError):
        pw.fk(design, legs)
    with pytest.raises(pw.NoAssemblyError):
        pw.fk(design, legs, q)
    with pytest.raises(pw.NoAssemblyError):
        pw.fk_all(design, legs)


# ---------------------------------------------------------------------------- bad input: ValueError
BAD_NUMBERS = [np.nan, np.inf, -np.inf]


def _design():
    return pw.Design.preset("paper-optimized")


ANGLE_FUNCTIONS = {
    "rotation": lambda q: pw.rotation(q),
    "ik": lambda q: pw.ik(_design(), q),
    "jacobian": lambda q: pw.jacobian(_design(), q),
    "jacobian_euler": lambda q: pw.jacobian_euler(_design(), q),
    "jacobian_det": lambda q: pw.jacobian_det(_design(), q),
    "inverse_condition": lambda q: pw.inverse_condition(_design(), q),
    "euler_rate_matrix": lambda q: pw.euler_rate_matrix(q),
    "euler_rate_matrix_dot(q)": lambda q: pw.euler_rate_matrix_dot(q, [0.1, 0.2, 0.3]),
    "euler_rate_matrix_dot(qd)": lambda q: pw.euler_rate_matrix_dot([0.1, 0.2, 0.3], q),
    "fk(guess)": lambda q: pw.fk(_design(), pw.ik(_design(), [0.1, 0.2, 0.3]), q),
    "singularity_measure": lambda q: singularity_measure(_design(), q),
}
LEG_FUNCTIONS = {
    "fk": lambda legs: pw.fk(_design(), legs),
    "fk_all": lambda legs: pw.fk_all(_design(), legs),
}


@FAST
@given(name=st.sampled_from(sorted(ANGLE_FUNCTIONS)), bad=st.sampled_from(BAD_NUMBERS), pos=st.integers(0, 5),
       q=pose)
def test_non_finite_angles_raise(name, bad, pos, q):
    qs = np.stack([q, q])
    qs.flat[pos] = bad
    with pytest.raises(ValueError):
        ANGLE_FUNCTIONS[name](qs if not name.startswith("fk") else qs[pos // 3])


@FAST
@given(name=st.sampled_from(sorted(LEG_FUNCTIONS)), bad=st.sampled_from(BAD_NUMBERS + [0.0, -0.25, -1e-9]),
       pos=st.integers(0, 2))
def test_non_finite_or_non_positive_legs_raise(name, bad, pos):
    legs = np.array(pw.FIG2_LEGS)
    legs[pos] = bad
    with pytest.raises(ValueError, match="legs"):
        LEG_FUNCTIONS[name](legs)


@FAST
@given(name=st.sampled_from(sorted(ANGLE_FUNCTIONS)),
       shape=st.sampled_from([(), (2,), (4,), (3, 2), (2, 4), (0,)]))
def test_wrong_angle_shapes_raise(name, shape):
    with pytest.raises(ValueError):
        ANGLE_FUNCTIONS[name](np.full(shape, 0.1))


@pytest.mark.parametrize(
    "call",
    [
        lambda: pw.fk(_design(), [0.25, 0.25]),
        lambda: pw.fk(_design(), np.full((2, 3), 0.25), np.zeros((3, 3))),  # guess does not broadcast
        lambda: pw.fk_all(_design(), np.full((2, 3), 0.25)),  # one leg set only
        lambda: pw.fk_all(_design(), [0.25, 0.25, 0.25, 0.25]),
        lambda: pw.euler_from_matrix(np.eye(2)),
        lambda: pw.euler_from_matrix(np.zeros((3, 3, 2))),
        lambda: pw.ik(_design(), "0, 0, 0"),
        lambda: pw.rotation([[0.1, 0.2, 0.3], [0.1, 0.2]]),  # ragged
    ],
)
def test_wrong_shapes_raise(call):
    with pytest.raises(ValueError):
        call()


@FAST
@given(bad=st.sampled_from(BAD_NUMBERS), i=st.integers(0, 2), j=st.integers(0, 2))
def test_non_finite_matrix_raises(bad, i, j):
    R = np.eye(3)
    R[i, j] = bad
    with pytest.raises(ValueError, match="R"):
        pw.euler_from_matrix(R)


@FAST
@given(bad=st.sampled_from(BAD_NUMBERS), arg=st.sampled_from(["x", "y", "roll", "mount_height", "target_height"]))
def test_aim_angles_rejects_non_finite(bad, arg):
    kw = {"x": 10.0, "y": -3.0}
    kw[arg] = bad
    x, y = kw.pop("x"), kw.pop("y")
    with pytest.raises(ValueError):
        pw.aim_angles(x, y, **kw)


def test_aim_straight_down_is_unreachable():
    with pytest.raises(pw.UnreachableError):
        pw.aim_angles(0.0, 0.0)


# Complex numbers are not angles: they should be refused, not truncated to their real part.
@pytest.mark.parametrize("name", ["rotation", "ik", "jacobian", "inverse_condition"])
def test_complex_angles_raise(name):
    with pytest.raises(ValueError):
        ANGLE_FUNCTIONS[name](np.array([0.1 + 1j, 0.0, 0.0]))


# ---------------------------------------------------------------------------- invalid designs name the field
INVALID_FIELDS = [
    ("h", 0.0), ("h", -0.2), ("h", np.nan), ("rb", np.nan), ("rb", 0.0), ("rp", np.inf), ("rp", -0.1),
    ("delta", np.nan), ("delta", 4.0), ("stroke", (0.33, 0.17)), ("stroke", (0.17, np.nan)),
    ("stroke", (0.17,)), ("stroke", (0.10, 0.30)), ("stroke", (0.17, 0.40)), ("stroke", (0.30, 0.33)),
    ("beta", (math.pi / 2 + 0.1, 1.0)), ("beta", (1.0, 0.0)), ("beta", (1.0, np.nan)),
    ("payload_com", (0.0, 0.0)), ("gravity", (0.0, np.inf, 0.0)), ("payload_mass", -1.0),
    ("density", 0.0), ("cylinder_inner_radius", 0.02), ("piston_outer_radius", 0.014),
    ("piston_inner_radius", 0.0125), ("max_force", np.nan), ("max_speed", -0.5), ("mast_radius", 0.0),
    ("h", "tall"),
]


@pytest.mark.parametrize("field, value", INVALID_FIELDS, ids=[f"{f}={v}" for f, v in INVALID_FIELDS])
def test_invalid_design_names_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        pw.Design.preset("paper-optimized").replace(**{field: value})
    geom = {"h": 0.2517, "rb": 0.1098, "rp": 0.1354, field: value}
    with pytest.raises(ValueError, match=field):
        pw.Design(**geom)


@FAST
@given(h=st.floats(-1.0, 0.0), rb=st.floats(0.06, 0.2))
def test_non_positive_height_is_rejected(h, rb):
    with pytest.raises(ValueError, match="h"):
        pw.Design(h=h, rb=rb, rp=0.13)


def test_unknown_field_is_rejected():
    with pytest.raises(ValueError, match="radius_b"):
        pw.Design.preset("paper-optimized").replace(radius_b=0.1)


@FAST
@given(design=designs())
def test_random_designs_are_valid_and_home_is_consistent(design):
    assert np.allclose(pw.ik(design, [0.0, 0.0, 0.0]), design.home_leg_length, atol=1e-15)
    lo, hi = design.stroke
    assert lo <= design.home_leg_length <= hi


# ---------------------------------------------------------------------------- regressions of bugs found by these tests
# A leg at the end of its reach, d_i = |p - a_i| -+ rp, puts B_i on the line A_i P: the pose exists (it is
# ik(q)) and is singular (row i of J vanishes).  fk_all used to report no assembly because the circle C_i
# of the mode polynomial degenerates to a point (rho_i = 0); it now relabels the legs so that the
# smallest circle enters only linearly.  This pose is inside the stroke [0.17, 0.33] m.
REACH_LIMIT_Q = np.array([-0.034906585039886646, 0.8960553845713441, -1.2916797168829357e-17])
REACH_LIMIT_LEGS = [0.17015621187164243, 0.3127546799252012, 0.31947401308206735]


def test_reach_limit_pose_is_assemblable_by_fk():
    d = pw.Design.preset("paper-fk-example")
    np.testing.assert_allclose(pw.ik(d, REACH_LIMIT_Q), REACH_LIMIT_LEGS, atol=1e-15)
    assert REACH_LIMIT_LEGS[0] == pytest.approx(np.linalg.norm(d.p - d.a[0]) - d.rp, abs=1e-15)
    res = pw.fk(d, REACH_LIMIT_LEGS, REACH_LIMIT_Q)
    assert bool(res.converged)
    assert abs(pw.jacobian_det(d, REACH_LIMIT_Q)) < 1e-15  # row 0 of J is zero: a singular pose


def test_fk_all_at_a_leg_reach_limit():
    d = pw.Design.preset("paper-fk-example")
    modes = pw.fk_all(d, REACH_LIMIT_LEGS)
    assert rotation_angle(pw.rotation(REACH_LIMIT_Q)[None], pw.rotation(modes)).min() < 1e-5


@pytest.mark.parametrize("near", [[np.nan, 0.0, 0.0], [0.0, 0.0, np.inf]])
def test_euler_from_matrix_rejects_non_finite_near(near):
    with pytest.raises(ValueError):
        pw.euler_from_matrix(pw.rotation([0.1, 0.2, 0.3]), near=near)


@pytest.mark.parametrize("q, los", [([0.0, 0.0, 0.0], [np.nan, 0.0, 0.0]), ([np.nan, 0.0, 0.0], [1.0, 0.0, 0.0]),
                                    ([0.0, 0.0], [1.0, 0.0, 0.0])])
def test_pointing_error_rejects_bad_input(q, los):
    with pytest.raises(ValueError):
        pw.pointing_error(q, los)
