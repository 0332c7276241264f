"""Workspace metrics, comparison study, figures and the ``workspace`` command (paper §5, §6).

Coarse grids (6 deg) keep the whole file within a few seconds after compilation.
"""

import argparse
import json
import math
import os

import numpy as np
import pytest
from scipy import ndimage

import parawrist as pw
from parawrist.workspace.feasibility import feasible
from parawrist.workspace.maps import SO3_VOLUME, EulerGrid, angle_ranges, workspace_map
from parawrist.workspace.metrics import (
    det_grid,
    jacobian_measures,
    singular_nodes,
    singular_values3,
    singularity_distance,
    workspace_metrics,
)
from parawrist.workspace.study import (
    compare_designs,
    finding_text,
    paper_designs,
    stroke_sensitivity,
)

STEP = math.radians(6.0)
PRESETS = ("paper-initial", "paper-optimized")


@pytest.fixture(scope="module")
def maps():
    return {n: workspace_map(pw.Design.preset(n), STEP, workers=2) for n in PRESETS}


@pytest.fixture(scope="module")
def metrics(maps):
    return {n: workspace_metrics(m, workers=2) for n, m in maps.items()}


# ---------------------------------------------------------------------------- closed-form singular values
def test_singular_values_match_svd_random():
    rng = np.random.default_rng(11)
    J = rng.normal(size=(20000, 3, 3)) * 10.0 ** rng.uniform(-3, 3, size=(20000, 1, 1))
    sv = singular_values3(J)
    ref = np.linalg.svd(J, compute_uv=False)
    scale = ref[:, :1]
    assert np.max(np.abs(sv - ref) / scale) < 1e-12


def test_singular_values_match_svd_near_singular():
    # J = U diag(1, s2, s3) V^T with s2 >= 1e-3 (as for the wrist's Jacobian, which loses one rank)
    # and s3 down to 1e-14: the closed form keeps sigma_min to eps * sigma_1^2 / sigma_2, like LAPACK.
    rng = np.random.default_rng(12)
    n = 5000
    U = np.linalg.qr(rng.normal(size=(n, 3, 3)))[0]
    V = np.linalg.qr(rng.normal(size=(n, 3, 3)))[0]
    s = np.stack([np.ones(n), 10 ** rng.uniform(-3, 0, n), 10 ** rng.uniform(-14, -4, n)], axis=-1)
    s = -np.sort(-s, axis=-1)
    J = U @ (s[..., None] * V)
    sv = singular_values3(J)
    ref = np.linalg.svd(J, compute_uv=False)
    assert np.max(np.abs(sv - ref)) < 1e-12
    big = ref[:, 2] > 1e-9  # well above rounding: relative agreement
    np.testing.assert_allclose(sv[big, 2], ref[big, 2], rtol=1e-5)


@pytest.mark.parametrize("J", [
    np.eye(3), np.zeros((3, 3)), np.diag([3.0, 2.0, 0.0]), np.diag([2.0, 2.0, 1.0]), np.diag([1.0, 1e-8, 1e-8]),
    np.outer([1.0, 2.0, 3.0], [1.0, 0.0, 1.0]), -np.eye(3)[[1, 0, 2]],
])
def test_singular_values_special(J):
    np.testing.assert_allclose(singular_values3(J), np.linalg.svd(J, compute_uv=False), rtol=1e-12, atol=1e-14)


def test_jacobian_measures_match_library(preset, rng):
    q = rng.uniform(-1.2, 1.2, size=(400, 3))
    det, ic = jacobian_measures(preset, q)
    np.testing.assert_allclose(det, pw.jacobian_det(preset, q), rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(ic, pw.inverse_condition(preset, q), rtol=1e-9, atol=1e-12)
    assert det.shape == ic.shape == (400,)
    d1, i1 = jacobian_measures(preset, q[7])
    assert d1.shape == () and float(d1) == det[7] and float(i1) == ic[7]


# ---------------------------------------------------------------------------- distance transform
def test_distance_transform_matches_scipy_without_wrap():
    g = EulerGrid.make(math.radians(3), roll_max=1.0, yaw_max=1.5)
    assert g.periodic == (False, False)
    s = np.random.default_rng(3).random(g.shape) < 0.002
    ref = ndimage.distance_transform_edt(~s, sampling=g.step)
    np.testing.assert_allclose(singularity_distance(s, g, workers=2), ref, rtol=0, atol=1e-12)


def test_distance_transform_wraps_roll_and_yaw():
    g = EulerGrid.make(math.radians(10))
    assert g.periodic == (True, True)
    s = np.random.default_rng(4).random(g.shape) < 0.003
    s[0, 3, 0] = True
    tiled = np.tile(~s, (3, 1, 3))  # three copies along roll and yaw: the middle one sees every image
    n0, _, n2 = g.shape
    ref = ndimage.distance_transform_edt(tiled, sampling=g.step)[n0:2 * n0, :, n2:2 * n2]
    np.testing.assert_allclose(singularity_distance(s, g, workers=1), ref, rtol=0, atol=1e-12)
    # the node across the roll seam from a singular node is one step away
    assert singularity_distance(s, g)[-1, 3, 0] <= g.step + 1e-12


def test_no_singular_node_gives_inf():
    g = EulerGrid.make(math.radians(20))
    assert np.all(np.isinf(singularity_distance(np.zeros(g.shape, bool), g)))


# ---------------------------------------------------------------------------- metrics
_NULLABLE = {"singular_distance_home", "singular_distance_mean"}


@pytest.mark.parametrize("name", PRESETS)
def test_metrics_finite_and_in_range(metrics, maps, name):
    m = metrics[name]
    for k, v in m.items():
        if v is None:
            assert k in _NULLABLE
            continue
        assert isinstance(v, (int, float)) and not isinstance(v, bool), k
        assert math.isfinite(v), k
    for k in ("reachable_fraction", "feasible_fraction", "haar_fraction", "pointing_fraction",
              "dexterity_mean", "dexterity_min", "dexterity_p10", "dexterity_mean_haar",
              "singular_clear_fraction", "singular_node_fraction"):
        assert 0.0 <= m[k] <= 1.0, k
    assert 0.0 < m["reachable_fraction"] <= m["feasible_fraction"]
    assert m["haar_volume"] == pytest.approx(m["haar_fraction"] * SO3_VOLUME)
    assert m["pointing_coverage"] == pytest.approx(4 * math.pi * m["pointing_fraction"])
    assert m["reachable_fraction"] == maps[name].reachable_fraction
    assert m["dexterity_min"] <= m["dexterity_p10"] <= m["dexterity_mean"]
    for k in ("roll", "pitch", "yaw"):
        assert m[f"{k}_min"] <= 0.0 <= m[f"{k}_max"]
        assert m[f"D_{k}"] == pytest.approx(m[f"{k}_max"] - m[f"{k}_min"])
        # refinement only moves each limit outwards, by less than one step
        assert m[f"D_{k}"] - 1e-9 <= m[f"D_{k}_refined"] < m[f"D_{k}"] + 2 * STEP
    assert m["step"] == STEP and m["reachable_nodes"] == int(maps[name].reachable.sum())


@pytest.mark.parametrize("name", PRESETS)
def test_home_is_singular_for_delta_zero(metrics, name):
    # delta = 0: det J = 0 on the line roll = yaw = 0 (§6, CONVENTIONS.md), home included.
    m = metrics[name]
    assert m["singular_distance_home"] == 0.0
    assert m["dexterity_min"] < 1e-9
    assert 0.0 < m["singular_distance_mean"]


def test_home_is_regular_for_twisted_platform():
    # delta = 0.4: the singular set moves rigidly to S_0 Rz(-delta), about |delta| of yaw from home.
    d = pw.Design.preset("paper-optimized", delta=0.4)
    m = workspace_metrics(workspace_map(d, STEP, workers=2), workers=2)
    assert m["singular_distance_home"] > STEP
    assert m["singular_distance_home"] <= 0.4 + STEP
    assert m["dexterity_min"] > 0.0


def test_singular_nodes_mark_sign_changes(maps):
    m = maps["paper-optimized"]
    det = det_grid(m.design, m.grid, workers=2)
    sing = singular_nodes(det, m.grid, m.design.rp)
    i, _, k = m.grid.home_index
    assert sing[i, :, k].all()  # the whole line roll = yaw = 0
    assert not sing[(i + 5) % m.grid.shape[0], m.grid.home_index[1], (k + 5) % m.grid.shape[2]]
    # every sign change along yaw has a marked node on one side
    pos = det >= 0
    change = pos[:, :, :-1] != pos[:, :, 1:]
    assert np.all(sing[:, :, :-1][change] | sing[:, :, 1:][change])


def test_metrics_do_not_depend_on_workers(maps):
    m = maps["paper-optimized"]
    assert workspace_metrics(m, workers=1) == workspace_metrics(m, workers=2)


# ---------------------------------------------------------------------------- Eq. 3 ranges
def _scan(design, axis, sign, step, limit):
    """Independent reference: last feasible multiple of ``step`` walking one angle from home."""
    k = np.arange(1, int(math.floor(limit / step + 1e-9)) + 1)
    q = np.zeros((k.size, 3))
    q[:, axis] = sign * k * step
    ok = feasible(design, q).ok
    bad = np.flatnonzero(~ok)
    return (k[bad[0]] - 1) * step if bad.size else k[-1] * step


@pytest.mark.parametrize("name", PRESETS)
def test_ranges_match_one_angle_scan(metrics, maps, name):
    design = maps[name].design
    m = metrics[name]
    assert feasible(design, np.zeros(3)).ok
    for axis, (k, limit) in enumerate((("roll", math.pi), ("pitch", math.pi / 2), ("yaw", math.pi))):
        hi = _scan(design, axis, +1.0, STEP, limit)
        lo = -_scan(design, axis, -1.0, STEP, limit)
        assert m[f"{k}_max"] == pytest.approx(hi, abs=1e-9)
        assert m[f"{k}_min"] == pytest.approx(lo, abs=1e-9)
        # the map agrees: the run of reachable nodes along this axis through home
        g = maps[name].grid
        idx = list(g.home_index)
        idx[axis] = slice(None)
        line = maps[name].reachable[tuple(idx)]
        axis_vals = (g.roll, g.pitch, g.yaw)[axis]
        assert line[np.isclose(axis_vals, hi)].all() and line[np.isclose(axis_vals, lo)].all()


@pytest.mark.parametrize("name", PRESETS)
def test_refined_limits_are_transitions(metrics, name):
    design = pw.Design.preset(name)
    m = metrics[name]
    r = angle_ranges(design, step=STEP, refine_tol=1e-7)
    for axis, k in enumerate(("roll", "pitch", "yaw")):
        for end, sign in ((r[k][1], 1.0), (r[k][0], -1.0)):
            if abs(end) >= (math.pi / 2 if axis == 1 else math.pi) - 1e-9:
                continue  # walked to the box edge, no transition
            inside = np.zeros(3)
            outside = np.zeros(3)
            inside[axis] = end
            outside[axis] = end + sign * 1e-6
            assert feasible(design, inside).ok and not feasible(design, outside).ok
        assert r["D"][axis] == pytest.approx(m[f"D_{k}_refined"], abs=2e-6)


# ---------------------------------------------------------------------------- study
def test_compare_designs_and_changes():
    cmp = compare_designs(paper_designs(), STEP, workers=2, keep_maps=True)
    assert cmp["baseline"] == "paper-initial"
    assert set(cmp["metrics"]) == set(PRESETS) and set(cmp["maps"]) == set(PRESETS)
    ch = cmp["changes"]["paper-optimized"]
    for k, v in ch.items():
        assert v["change"] in ("grows", "shrinks", "same", "n/a")
        if v["ratio"] is not None:
            a, b = cmp["metrics"]["paper-initial"][k], cmp["metrics"]["paper-optimized"][k]
            assert v["ratio"] == pytest.approx(b / a)
    # the measured direction of the §5.1 comparison under the default limits
    assert ch["D_roll"]["change"] == "grows" and ch["D_pitch"]["change"] == "grows"
    assert ch["reachable_fraction"]["change"] == "shrinks"


def test_stroke_sensitivity_small_sweep():
    r = stroke_sensitivity(step=STEP, stroke_min=(0.17, 0.199), stroke_max=(0.30, 0.20), workers=2,
                           full_default=False)
    assert r["baseline"] == "paper-initial" and r["candidate"] == "paper-optimized"
    assert len(r["sweep"]) == 4
    invalid = [row for row in r["sweep"] if row["stroke_max"] == 0.20]
    assert all(not row["valid"] and "stroke" in row["reason"] for row in invalid)  # optimized's home legs 0.253 m
    valid = [row for row in r["sweep"] if row["valid"]]
    assert len(valid) == 2
    for row in valid:
        assert row["claim_holds"] == all(row["ratio"][k] > 1 for k in r["volume_metrics"])
    text = finding_text(r)
    assert "paper-optimized" in text and "0.170" in text and "deg Euler grid" in text
    assert "reachable fraction" in text


# ---------------------------------------------------------------------------- figures
def _is_png(path):
    with open(path, "rb") as fh:
        return fh.read(8) == b"\x89PNG\r\n\x1a\n" and os.path.getsize(path) > 5000


def test_figures_are_written(maps, metrics, tmp_path):
    from parawrist.report import workspace_figs as wf

    m = maps["paper-optimized"]
    files = wf.workspace_3d_figure(m, tmp_path / "ws3d.png", metrics=metrics["paper-optimized"], svg=True)
    files += wf.pointing_figure(m, tmp_path / "pointing.png")
    files += wf.pointing_figure(m, tmp_path / "pointing_rect", projection="rect")
    files += wf.comparison_figure(maps, tmp_path / "cmp.png", metrics=metrics)
    assert [os.path.basename(f) for f in files] == ["ws3d.png", "ws3d.svg", "pointing.png", "pointing_rect.png",
                                                    "cmp.png"]
    for f in files:
        assert os.path.getsize(f) > 0
        if f.endswith(".png"):
            assert _is_png(f)
    assert sorted(os.listdir(tmp_path)) == sorted(os.path.basename(f) for f in files)  # no temp files left
    with pytest.raises(ValueError, match="projection"):
        wf.pointing_figure(m, tmp_path / "x.png", projection="polar")


def test_boundary_mask(maps):
    from parawrist.report.workspace_figs import boundary_mask

    m = maps["paper-optimized"]
    b = boundary_mask(m)
    assert b.any() and not (b & ~m.reachable).any()
    assert b.sum() < m.reachable.sum()


# ---------------------------------------------------------------------------- command
def _ns(out, **kw):
    base = dict(design="paper-optimized", step_deg=6.0, out=str(out), workers=2, compare=False, json=True)
    base.update(kw)
    return argparse.Namespace(**base)


def test_cli_run_writes_metrics(tmp_path):
    from parawrist.cli import workspace as wcli

    out = tmp_path / "ws"
    r = wcli.run(_ns(out, compare=True))
    assert 0.0 < r["reachable_fraction"] < 1.0
    assert set(r["range_deg"]) == {"roll", "pitch", "yaw"}
    assert all(isinstance(v, float) and v > 0 for v in r["range_deg"].values())
    path = out / "metrics.json"
    assert str(path) in r["files"] and all(os.path.exists(f) for f in r["files"])
    assert json.loads(path.read_text()) == {**r, "files": [os.path.basename(f) for f in r["files"]]}  # names relative to DIR
    json.dumps(r, allow_nan=False)
    assert {os.path.basename(f) for f in r["files"]} == {"workspace_3d.png", "pointing.png", "comparison.png",
                                                         "metrics.json"}
    # range_deg is the D ranges of Eq. 3 walked at the step (multiples of 6 deg)
    for v in r["range_deg"].values():
        assert v / 6.0 == pytest.approx(round(v / 6.0), abs=1e-6)
    assert set(r["comparison"]["designs"]) == set(PRESETS)


def test_cli_parser_and_command(tmp_path):
    from parawrist.cli import workspace as wcli

    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="command")
    wcli.add_parser(sub)
    args = ap.parse_args(["workspace", "--design", "paper-initial", "--step-deg", "6", "--out", str(tmp_path),
                          "--workers", "2", "--json"])
    assert args.json is True and args.compare is False
    out, lines = args.func(args)
    assert out["design"] == "paper-initial" and any("reachable fraction" in s for s in lines)


@pytest.mark.parametrize("kw, match", [
    (dict(step_deg=0.0), "step-deg"), (dict(step_deg=-1.0), "step-deg"), (dict(step_deg=31.0), "step-deg"),
    (dict(step_deg=float("nan")), "step-deg"), (dict(design="paper-nope"), "design"),
    (dict(workers=0), "workers"),
])
def test_cli_bad_options(tmp_path, kw, match):
    from parawrist.cli import workspace as wcli

    with pytest.raises(ValueError, match=match):
        wcli.run(_ns(tmp_path, **kw))


def test_cli_out_not_writable(tmp_path):
    from parawrist.cli import workspace as wcli

    f = tmp_path / "a_file"
    f.write_text("x")
    with pytest.raises(ValueError, match="--out"):
        wcli.run(_ns(f))
    with pytest.raises(ValueError, match="--out"):
        wcli.run(_ns(f / "sub"))


# ---------------------------------------------------------------------------- the metrics record
WORKSPACE_KEYS = [
    "step", "grid_nodes", "reachable_nodes", "reachable_fraction", "feasible_fraction", "haar_fraction",
    "haar_volume", "box_volume", "pointing_coverage", "pointing_fraction",
    "D_roll", "roll_min", "roll_max", "D_pitch", "pitch_min", "pitch_max", "D_yaw", "yaw_min", "yaw_max",
    "D_roll_refined", "D_pitch_refined", "D_yaw_refined",
    "dexterity_mean", "dexterity_min", "dexterity_p10", "dexterity_mean_haar",
    "singular_distance_home", "singular_distance_mean", "singular_clear_fraction", "singular_node_fraction",
    "clear_angle",
]


def test_metrics_record_is_a_frozen_read_only_mapping(metrics):
    import dataclasses
    import pickle

    m = metrics["paper-optimized"]
    assert isinstance(m, pw.workspace.WorkspaceMetrics)
    assert list(m.to_dict()) == WORKSPACE_KEYS == list(m.keys()) == list(m)
    assert m["reachable_fraction"] == m.reachable_fraction and "step" in m and len(m) == len(WORKSPACE_KEYS)
    assert dict(m.items()) == m.to_dict() == m  # equal to the plain dict of the same items
    assert json.loads(json.dumps(m)) == json.loads(json.dumps(m.to_dict()))
    with pytest.raises(TypeError):
        m["step"] = 1.0
    with pytest.raises(TypeError):
        m.update(step=1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.step = 1.0  # type: ignore[misc]
    again = pickle.loads(pickle.dumps(m))
    assert type(again) is type(m) and again == m
