import math

import numpy as np
import pytest

import parawrist as pw


def test_presets_match_the_paper():
    # Values from CONVENTIONS.md / paper §4.1, §5, §5.1.
    expect = {
        "paper-initial": (0.20, 0.15, 0.15),
        "paper-optimized": (0.2517, 0.1098, 0.1354),
        "paper-fk-example": (0.25, 0.20, 0.15),
    }
    for name, (h, rb, rp) in expect.items():
        d = pw.Design.preset(name)
        assert (d.h, d.rb, d.rp, d.delta) == (h, rb, rp, 0.0)
        assert d.stroke == (0.170, 0.330)
        assert d.beta == (math.pi / 2, math.pi / 2)
        assert d.payload_mass == 0.5 and d.payload_com == (0.0, 0.0, 0.05)
        assert d.gravity == (0.0, 0.0, -9.81)
        assert (d.max_force, d.max_speed) == (100.0, 0.5)
        assert (d.cylinder_inner_radius, d.cylinder_outer_radius, d.cylinder_length) == (0.013, 0.015, 0.16866)
        assert (d.piston_inner_radius, d.piston_outer_radius, d.piston_length) == (0.010, 0.0125, 0.16866)
        assert d.mast_radius == 0.015 and d.platform_thickness == 0.010 and d.density == 2700.0


def test_joint_positions(optimized):
    d = optimized
    np.testing.assert_allclose(d.a[0], [d.rb, 0, 0])
    np.testing.assert_allclose(d.a[1], [d.rb * math.cos(2 * math.pi / 3), d.rb * math.sin(2 * math.pi / 3), 0])
    np.testing.assert_allclose(d.b[2], [d.rp * math.cos(4 * math.pi / 3), d.rp * math.sin(4 * math.pi / 3), 0])
    np.testing.assert_allclose(d.p, [0, 0, d.h])
    tw = d.replace(delta=0.3)
    np.testing.assert_allclose(tw.b[0], [d.rp * math.cos(0.3), d.rp * math.sin(0.3), 0])


def test_design_is_immutable(optimized):
    import dataclasses

    with pytest.raises(dataclasses.FrozenInstanceError):
        optimized.h = 0.3
    with pytest.raises(ValueError):
        optimized.a[0, 0] = 1.0  # derived arrays are read-only
    assert hash(optimized) == hash(pw.Design.preset("paper-optimized"))


def test_replace_validates(optimized):
    d2 = optimized.replace(gravity=(0, 0, 9.81))
    assert d2.gravity == (0.0, 0.0, 9.81) and optimized.gravity == (0.0, 0.0, -9.81)
    with pytest.raises(ValueError, match="unknown field"):
        optimized.replace(height=0.3)


@pytest.mark.parametrize(
    "field,value",
    [
        ("h", 0.0), ("h", -0.1), ("h", float("nan")), ("rb", float("inf")), ("rp", 0.0),
        ("delta", 4.0), ("stroke", (0.3, 0.2)), ("stroke", (0.17,)), ("stroke", (0.30, 0.33)),
        ("stroke", (0.10, 0.33)), ("stroke", (0.17, 0.50)), ("beta", (0.0, 1.0)), ("beta", (1.0, 2.0)),
        ("density", -1.0), ("payload_mass", -0.1), ("payload_com", (0.0, 0.0)), ("gravity", (0, 0, float("nan"))),
        ("cylinder_inner_radius", 0.02), ("piston_outer_radius", 0.014), ("max_force", 0.0), ("h", "tall"),
    ],
)
def test_invalid_fields_name_themselves(optimized, field, value):
    with pytest.raises(ValueError, match=field.split("_")[0]):
        optimized.replace(**{field: value})


def test_home_outside_stroke_is_rejected():
    with pytest.raises(ValueError, match="home pose"):
        pw.Design(h=0.40, rb=0.15, rp=0.15)


def test_unknown_preset():
    with pytest.raises(ValueError, match="unknown preset"):
        pw.Design.preset("paper-best")


@pytest.mark.parametrize(("field", "value"), [
    ("density", 1e300), ("payload_com", (1e200, 0, 0)), ("cylinder_length", 1e308), ("platform_thickness", 1e300),
    ("rb", 1e-308), ("h", 1e308), ("name", None), ("beta", (True, True)), ("gravity", (0, 0, 1e9)),
    ("max_force", 1e300), ("payload_mass", 1e300),
])
def test_design_refuses_out_of_range_fields(field, value):
    """Issue 9 section 5: every field has a physically sane range, so downstream numbers stay finite."""
    d = pw.Design.preset("paper-optimized")
    with pytest.raises(ValueError, match=rf"^{field}:"):
        d.replace(**{field: value})


def test_preset_name_must_be_a_string():
    with pytest.raises(ValueError, match="design"):
        pw.Design.preset(["paper-optimized"])
