"""The MJCF export beyond the plant: stroke limits, sensors, the barrel camera, the mount's gravity, the step.

Cross-checked against MuJoCo itself (skipped without the ``mujoco`` extra).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import parawrist as pw
from parawrist.dynamics.mjcf import MJCF_FOVY_DEG, MJCF_TIMESTEP, mjcf_sensor_names, mujoco_state
from parawrist.sentry.scenario import FOV_HALF_ANGLE_DEG, Scenario, sentry_design

mujoco = pytest.importorskip("mujoco")

#: Leg length held at the stroke's end under the full 100 N, m: the limit is a soft constraint (solref 2 steps,
#: impedance 0.9999), measured 0.5 um at a 1 ms step; 2 um leaves room for MuJoCo versions.
STROKE_HOLD_TOL = 2e-6
#: Peak overshoot of the stroke at impact, as a fraction of (impact speed x the limit's time constant 2 steps):
#: a critically damped soft limit stops within about 1/e of it (measured 0.34-0.46 at 1 ms and 0.1 ms steps).
OVERSHOOT_FRACTION = 0.6

OPT = pw.Design.preset("paper-optimized")
# a tilted pose set inside the stroke (the rotated poses of the checks)
POSES = [np.zeros(3), np.array([0.01, 0.0, 0.0]), np.array([0.1, -0.2, 0.3]), np.array([-0.25, 0.15, -0.4]),
         np.array([0.0, 0.3, 0.0])]


def _model(design, **kw):
    m = mujoco.MjModel.from_xml_string(pw.to_mjcf(design, **kw))
    return m, mujoco.MjData(m)


def _sensor(m, data, name):
    i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, name)
    assert i >= 0, name
    a, n = m.sensor_adr[i], m.sensor_dim[i]
    return np.array(data.sensordata[a:a + n])


def test_defaults_follow_the_simulation_and_the_sentry_camera():
    assert MJCF_TIMESTEP == next(f.default for f in dataclasses.fields(Scenario) if f.name == "physics_dt")
    assert MJCF_FOVY_DEG == pytest.approx(2 * FOV_HALF_ANGLE_DEG, abs=1e-15)


@pytest.mark.parametrize("design", [OPT, sentry_design(), OPT.replace(gravity=(1.0, -2.0, -9.0), delta=0.3)],
                         ids=["upright", "sentry-hanging", "tilted-mount"])
def test_model_loads_with_the_mounts_gravity_and_the_step(design):
    m, _ = _model(design)
    assert (m.nq, m.nv, m.nu, m.neq, m.ntendon) == (19, 15, 3, 3, 3)
    np.testing.assert_array_equal(m.opt.gravity, np.array(design.gravity))
    assert m.opt.timestep == 1e-3
    m2, _ = _model(design, timestep=2.5e-4)
    assert m2.opt.timestep == 2.5e-4
    # the hanging sentry: gravity along +z of the base frame
    if design.name == sentry_design().name and design.gravity == sentry_design().gravity:
        assert m.opt.gravity[2] == pytest.approx(9.81)
    # the stroke, relative to home (slide qpos = d - d_home)
    for i in range(3):
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"slide{i + 1}")
        assert m.jnt_limited[j] == 1
        np.testing.assert_allclose(m.jnt_range[j] + design.home_leg_length, design.stroke, rtol=0, atol=1e-15)


def test_sensor_layout():
    m, _ = _model(OPT)
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SENSOR, i) for i in range(m.nsensor)]
    assert names == mjcf_sensor_names()
    assert m.nsensordata == 12 + 4 + 3


@pytest.mark.parametrize("design", [OPT, sentry_design()], ids=["upright", "sentry-hanging"])
def test_sensors_read_the_ik_leg_lengths_rates_and_forces(design):
    m, data = _model(design)
    rng = np.random.default_rng(20261222)
    for q in POSES:
        qd = rng.normal(0.0, 0.5, 3)
        data.qpos[:], data.qvel[:] = mujoco_state(design, q, qd)
        data.ctrl[:] = [30.0, -150.0, 5.0]  # the second beyond the actuator's limit: MuJoCo clamps it
        mujoco.mj_forward(m, data)
        d = pw.ik(design, q)
        L = np.array([_sensor(m, data, f"leg{i}_length")[0] for i in (1, 2, 3)])
        ext = np.array([_sensor(m, data, f"leg{i}_extension")[0] for i in (1, 2, 3)])
        vel = np.array([_sensor(m, data, f"leg{i}_velocity")[0] for i in (1, 2, 3)])
        frc = np.array([_sensor(m, data, f"leg{i}_force")[0] for i in (1, 2, 3)])
        np.testing.assert_allclose(L, d, rtol=0, atol=1e-12)
        np.testing.assert_allclose(ext, d - design.home_leg_length, rtol=0, atol=1e-12)
        np.testing.assert_allclose(vel, pw.jacobian(design, q) @ (pw.euler_rate_matrix(q) @ qd), rtol=0, atol=1e-12)
        np.testing.assert_allclose(frc, [30.0, -design.max_force, 5.0], rtol=0, atol=1e-12)
        quat = _sensor(m, data, "platform_quat")
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, quat)
        np.testing.assert_allclose(R.reshape(3, 3), pw.rotation(q), rtol=0, atol=1e-12)
        w_body = pw.rotation(q).T @ (pw.euler_rate_matrix(q) @ qd)
        np.testing.assert_allclose(_sensor(m, data, "platform_gyro"), w_body, rtol=0, atol=1e-12)


@pytest.mark.parametrize("design", [OPT, sentry_design()], ids=["upright", "sentry-hanging"])
def test_camera_looks_along_the_barrel(design):
    m, data = _model(design, fovy_deg=3.5)
    cam = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, "barrel")
    assert cam >= 0 and m.cam_fovy[cam] == 3.5
    assert _model(design)[0].cam_fovy[cam] == pytest.approx(2.2)
    for q in POSES:
        data.qpos[:], data.qvel[:] = mujoco_state(design, q, np.zeros(3))
        mujoco.mj_forward(m, data)
        Rc = data.cam_xmat[cam].reshape(3, 3)  # columns: camera x (image right), y (image up), z (behind)
        R = pw.rotation(q)
        np.testing.assert_allclose(-Rc[:, 2], R[:, 0], rtol=0, atol=1e-12)  # looks along the barrel u
        np.testing.assert_allclose(Rc[:, 0], R[:, 1], rtol=0, atol=1e-12)  # image right along v
        np.testing.assert_allclose(-Rc[:, 1], R[:, 2], rtol=0, atol=1e-12)  # image down along w
        np.testing.assert_allclose(data.cam_xpos[cam], design.p, rtol=0, atol=1e-12)
        los = R[:, 0]
        assert pw.pointing_error(q, los) == pytest.approx(0.0, abs=1e-7)
    # at home on the hanging mount the camera looks along the ground X (base x), as CONVENTIONS "Camera" says
    data.qpos[:], data.qvel[:] = mujoco_state(design, np.zeros(3), np.zeros(3))
    mujoco.mj_forward(m, data)
    np.testing.assert_allclose(-data.cam_xmat[cam].reshape(3, 3)[:, 2], [1.0, 0.0, 0.0], atol=1e-15)


@pytest.mark.parametrize("ctrl", [[100.0, -100.0, 0.0], [-100.0, 0.0, 0.0], [100.0, 100.0, 100.0]],
                         ids=["push-pull", "retract", "all-extend"])
def test_a_leg_driven_past_the_stroke_stops_there(ctrl):
    design = sentry_design()
    lo, hi = design.stroke
    for timestep in (1e-3, 2e-4):
        m, data = _model(design, timestep=timestep)
        data.ctrl[:] = ctrl
        v_max = overshoot = 0.0
        for _ in range(int(round(2.0 / timestep))):
            mujoco.mj_step(m, data)
            L = np.array([_sensor(m, data, f"leg{i}_length")[0] for i in (1, 2, 3)])
            v_max = max(v_max, float(np.max(np.abs([_sensor(m, data, f"leg{i}_velocity")[0] for i in (1, 2, 3)]))))
            overshoot = max(overshoot, float(np.max(L - hi)), float(np.max(lo - L)))
        assert np.all(np.isfinite(data.qpos))
        # the driven legs end at the stroke's end (within the limit's softness) ...
        for i, u in enumerate(ctrl):
            if u > 0:
                assert abs(L[i] - hi) < STROKE_HOLD_TOL, (i, L[i])
            elif u < 0:
                assert abs(L[i] - lo) < STROKE_HOLD_TOL, (i, L[i])
        assert np.all(L < hi + STROKE_HOLD_TOL) and np.all(L > lo - STROKE_HOLD_TOL)
        # ... and overshot it at the impact by no more than a soft limit of time constant 2 steps lets through
        assert overshoot <= OVERSHOOT_FRACTION * v_max * 2 * timestep, (overshoot, v_max)


def test_without_limits_the_leg_would_have_gone_past():
    """The limit test can fail: the same drive in a model with the limits removed leaves the stroke."""
    design = sentry_design()
    xml = pw.to_mjcf(design).replace('limited="true"', 'limited="false"')
    m = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(m)
    data.ctrl[:] = [100.0, -100.0, 0.0]
    far = 0.0
    for _ in range(500):
        mujoco.mj_step(m, data)
        far = max(far, data.ten_length[0] - design.stroke[1], design.stroke[0] - data.ten_length[1])
    assert far > 0.01


def test_existing_agreement_holds_at_the_new_step():
    """The closed chain's angular acceleration agrees with forward_dynamics at the 1 ms default as it did at 0.1 ms
    (the stroke limits are inactive inside the stroke)."""
    rng = np.random.default_rng(20261213)
    for timestep in (1e-3, 1e-4):
        m, data = _model(OPT, timestep=timestep)
        worst = 0.0
        for _ in range(40):
            q, qd, tau = rng.uniform(-0.3, 0.3, 3), rng.normal(0, 1.0, 3), rng.normal(0, 20.0, 3)
            assert np.all((pw.ik(OPT, q) > OPT.stroke[0]) & (pw.ik(OPT, q) < OPT.stroke[1]))
            data.qpos[:], data.qvel[:] = mujoco_state(OPT, q, qd)
            data.ctrl[:] = np.clip(tau, -OPT.max_force, OPT.max_force)
            mujoco.mj_forward(m, data)
            wd_mj = pw.rotation(q) @ data.qacc[:3]
            qdd = pw.forward_dynamics(OPT, q, qd, data.ctrl)
            wd = pw.euler_rate_matrix(q) @ qdd + pw.euler_rate_matrix_dot(q, qd) @ qd
            worst = max(worst, float(np.linalg.norm(wd_mj - wd) / np.linalg.norm(wd)))
        assert worst < 1e-3


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, 180.0, "2", None])
def test_bad_fov_is_refused(bad):
    with pytest.raises((ValueError, TypeError), match="fovy_deg"):
        pw.to_mjcf(OPT, fovy_deg=bad)
