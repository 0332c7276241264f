import math

import numpy as np
import pytest

import parawrist as pw


def test_home_pose_of_each_preset(preset):
    d = preset
    expect = math.sqrt((d.rp - d.rb) ** 2 + d.h**2)  # all legs equal at home, delta = 0
    np.testing.assert_allclose(pw.ik(d, [0, 0, 0]), [expect] * 3, rtol=1e-15)


def test_home_paper_initial_is_h():
    np.testing.assert_allclose(pw.ik(pw.Design.preset("paper-initial"), [0, 0, 0]), [0.2] * 3, rtol=1e-15)


def test_pure_yaw_hand_computed(preset):
    d, th = preset, 0.4
    expect = math.sqrt(d.h**2 + d.rp**2 + d.rb**2 - 2 * d.rp * d.rb * math.cos(th))
    np.testing.assert_allclose(pw.ik(d, [0, 0, th]), [expect] * 3, rtol=1e-14)


def test_pure_pitch_leg_one_hand_computed(preset):
    d, ph = preset, 0.3
    # B_1 = P + rp (cos ph, 0, -sin ph), A_1 = (rb, 0, 0)
    expect = math.hypot(d.rp * math.cos(ph) - d.rb, d.h - d.rp * math.sin(ph))
    assert pw.ik(d, [0, ph, 0])[0] == pytest.approx(expect, rel=1e-14)


def test_twist_offset_home():
    d = pw.Design.preset("paper-optimized").replace(delta=0.2)
    expect = math.sqrt(d.rb**2 + d.rp**2 - 2 * d.rb * d.rp * math.cos(0.2) + d.h**2)
    np.testing.assert_allclose(pw.ik(d, np.zeros(3)), expect, rtol=1e-14)
    assert d.home_leg_length == pytest.approx(expect)


def test_batch_shapes_and_agreement_with_geometry(optimized, rng):
    q = rng.uniform(-0.6, 0.6, (3, 7, 3))
    d = pw.ik(optimized, q)
    assert d.shape == (3, 7, 3)
    g = pw.leg_geometry(optimized, q)
    np.testing.assert_allclose(d, g.d, rtol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(g.s, axis=-1), 1.0, rtol=1e-15)
    # Eq. 1 directly
    R = pw.rotation(q)
    L = optimized.p + np.einsum("...jk,ik->...ij", R, optimized.b) - optimized.a
    np.testing.assert_allclose(g.L, L, atol=1e-15)
    np.testing.assert_array_equal(pw.ik(optimized, q[1, 2]), d[1, 2])


def test_ik_rejects_bad_input(optimized):
    for bad in ([0, 0], [np.nan, 0, 0], np.ones((2, 4))):
        with pytest.raises(ValueError, match="q"):
            pw.ik(optimized, bad)
