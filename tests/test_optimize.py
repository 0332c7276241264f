"""Tests of parawrist.optimize: Eq. 3, the paper GA, NSGA-II, Dask evaluation, the CLI hook.

Seeded and short (the whole file runs in well under a minute on two cores).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

import parawrist as pw
from parawrist.cli.optimize import add_parser, run
from parawrist.optimize import (
    INVALID_FITNESS,
    Evaluator,
    Weights,
    delta_finding,
    fitness,
    fitness_array,
    fitness_from_ranges,
    non_dominated,
    nsga2,
    objectives_array,
    paper_ga,
)

PRESETS = ("paper-initial", "paper-optimized")


# ---------------------------------------------------------------------------- Eq. 3
def test_eq3_by_hand_on_made_up_ranges():
    # D = (roll 10, pitch 20, yaw 30) deg, h 25 cm, r_b 10 cm, r_p 15 cm:
    # 2*20 + 2*30 + 0.05*10 - 10*|25-20| - 5*|10-15| - 5*|15-15| = 40 + 60 + 0.5 - 50 - 25 = 25.5
    D = np.radians([10.0, 20.0, 30.0])
    assert fitness_from_ranges(D, [0.25, 0.10, 0.15]) == pytest.approx(25.5, abs=1e-12)
    # other weights: only the yaw counts
    w = Weights(a=0, b=1, c=0, d=0, e=0, f=0)
    assert fitness_from_ranges(D, [0.25, 0.10, 0.15], weights=w) == pytest.approx(30.0, abs=1e-12)


@pytest.mark.parametrize("name", PRESETS)
def test_eq3_hand_checked_against_the_presets_ranges(name):
    d = pw.Design.preset(name)
    Dr, Dp, Dy = np.degrees(pw.angle_ranges(d)["D"])
    cm = lambda v: 100.0 * v  # noqa: E731
    hand = (2 * Dp + 2 * Dy + 0.05 * Dr
            - 10 * abs(cm(d.h) - 20) - 5 * abs(cm(d.rb) - 15) - 5 * abs(cm(d.rp) - 15))
    assert fitness(d) == pytest.approx(hand, abs=1e-9)
    if name == "paper-initial":  # the desired sizes themselves: no size penalty
        assert fitness(d) == pytest.approx(2 * Dp + 2 * Dy + 0.05 * Dr, abs=1e-9)
    else:  # 10*5.17 + 5*4.02 + 5*1.46 = 79.1 of size penalty
        assert 2 * Dp + 2 * Dy + 0.05 * Dr - fitness(d) == pytest.approx(79.1, abs=1e-9)
    # the array form agrees with the Design form
    assert fitness_array([[d.h, d.rb, d.rp, d.delta]])[0] == pytest.approx(fitness(d), abs=1e-12)


def test_fitness_batch_and_invalid_rows():
    ds = [pw.Design.preset(n) for n in PRESETS]
    f = fitness(ds)
    assert f.shape == (2,) and f[0] == fitness(ds[0]) and f[1] == fitness(ds[1])
    # h = 0.40 m: home legs 0.43 m, beyond the 0.33 m stroke -> invalid, penalised, never NaN
    X = np.array([[0.40, 0.15, 0.15], [0.20, 0.15, 0.15], [0.12, 0.01, 0.01], [-1.0, 0.1, 0.1]])
    fa = fitness_array(X)
    assert np.all(np.isfinite(fa))
    assert fa[0] == INVALID_FITNESS and fa[2] == INVALID_FITNESS and fa[3] == INVALID_FITNESS
    assert fa[1] == pytest.approx(fitness(pw.Design.preset("paper-initial")), abs=1e-12)
    with pytest.raises(TypeError, match="Design"):
        fitness([pw.Design.preset("paper-initial"), (0.2, 0.15, 0.15)])
    with pytest.raises(ValueError, match="six"):
        fitness(ds[0], weights=(1, 2, 3))


# ---------------------------------------------------------------------------- the paper GA
@pytest.fixture(scope="module")
def ga_run():
    return paper_ga(seed=11)


def test_ga_beats_both_presets(ga_run):
    r = ga_run
    assert r.fitness > r.paper_fitness and r.fitness > r.initial_fitness
    assert r.paper_fitness == pytest.approx(fitness(pw.Design.preset("paper-optimized")))
    assert r.initial_fitness == pytest.approx(fitness(pw.Design.preset("paper-initial")))
    # the result is self-consistent: its design scores its fitness, its ranges are the design's
    assert fitness(r.design) == pytest.approx(r.fitness, abs=1e-12)
    np.testing.assert_allclose(r.D, pw.angle_ranges(r.design)["D"], atol=1e-12)
    lo, hi = r.bounds.array(("h", "rb", "rp"))
    assert np.all(r.x[:3] >= lo) and np.all(r.x[:3] <= hi) and r.x[3] == 0.0
    # elitist replacement: the best never gets worse; one entry per generation
    assert len(r.history) == r.generations and np.all(np.diff(r.history) >= 0)
    assert r.history[-1] == pytest.approx(r.fitness, abs=1e-12)
    assert r.pop_size == 3 and r.n_evals <= 3 * r.generations
    json.dumps(r.summary(), allow_nan=False)


def test_ga_reproducible_from_seed():
    a = paper_ga(seed=5, generations=40)
    b = paper_ga(seed=5, generations=40)
    c = paper_ga(seed=6, generations=40)
    assert np.array_equal(a.x, b.x) and a.fitness == b.fitness and np.array_equal(a.history, b.history)
    assert a.n_evals == b.n_evals
    assert not np.array_equal(a.x, c.x)


def test_ga_bad_options():
    with pytest.raises(ValueError, match="pop_size"):
        paper_ga(pop_size=1)
    with pytest.raises(ValueError, match="generations"):
        paper_ga(generations=0)
    with pytest.raises(ValueError, match="bounds.h"):
        paper_ga(bounds={"h": (0.3, 0.2)})
    with pytest.raises(ValueError, match="positive"):
        paper_ga(bounds={"rb": (-0.1, 0.2)})
    with pytest.raises(ValueError, match="stroke"):  # every home pose needs legs > 0.33 m
        paper_ga(bounds={"h": (0.40, 0.50)})
    with pytest.raises(ValueError, match="unknown variable"):
        paper_ga(bounds={"height": (0.1, 0.2)})
    with pytest.raises(ValueError, match="seed"):
        paper_ga(seed=-1)
    with pytest.raises(ValueError, match="workers"):
        paper_ga(workers=0)


# ---------------------------------------------------------------------------- NSGA-II
NSGA_KW = dict(seed=3, pop_size=8, generations=3, grid_step=math.radians(10.0))


@pytest.fixture(scope="module")
def pareto():
    return nsga2(**NSGA_KW)


def _dominates(a, b):
    return bool(np.all(a <= b) and np.any(a < b))


def test_nsga2_pareto_set_is_non_dominated_and_feasible(pareto):
    r = pareto
    assert len(r) >= 2
    F = r.minimised
    for i in range(len(r)):
        for j in range(len(r)):
            assert i == j or not _dominates(F[i], F[j]), (i, j, F[i], F[j])
    assert non_dominated(F).all()
    # constraints hold: home legs within the stroke, D_yaw >= 150 deg, home feasible
    for d, Dy in zip(r.designs, r.D[:, 2]):
        assert d.stroke[0] <= d.home_leg_length <= d.stroke[1]
        assert Dy >= math.radians(150.0) - 1e-12
        assert bool(pw.feasible(d, np.zeros(3)).ok)
    lo, hi = r.bounds.array()
    assert np.all(r.x >= lo) and np.all(r.x <= hi)
    # the objectives are those of the designs (recomputed independently, one row at a time)
    v = objectives_array(r.x[:1], grid_step=r.grid_step)
    assert v[0, 0] == r.coverage[0] and v[0, 1] == r.dexterity[0] and v[0, 2] == r.size_deviation[0]
    m = pw.workspace_map(r.designs[0], grid=pw.workspace.EulerGrid.make(r.grid_step), workers=1)
    assert m.pointing_coverage == pytest.approx(r.coverage[0], abs=1e-12)
    json.dumps(r.summary(), allow_nan=False)


def test_nsga2_reproducible(pareto):
    again = nsga2(**NSGA_KW)
    assert np.array_equal(again.x, pareto.x)
    assert np.array_equal(again.objectives, pareto.objectives)


def test_non_dominated_by_hand():
    F = np.array([[0, 0, 0], [1, 1, 1], [0, 1, -1], [0, 0, 0]], dtype=float)
    # row 1 is dominated by row 0; rows 0 and 3 are equal (neither dominates)
    assert non_dominated(F).tolist() == [True, False, True, True]


def test_objectives_of_invalid_design_are_finite():
    v = objectives_array([[0.45, 0.15, 0.15, 0.0], [0.2517, 0.1098, 0.1354, 0.0]], grid_step=math.radians(10))
    assert np.all(np.isfinite(v))
    assert v[0, 3] > 0 and v[0, 0] == 0 and v[0, 1] == 0  # stroke constraint violated, no workspace
    assert v[1, 3] <= 0 and v[1, 0] > 0 and v[1, 9] < 1e-12  # paper-optimized: singular at home


def test_delta_finding_quotes_its_numbers():
    f = delta_finding(deltas=np.radians([0.0, 30.0]), grid_step=math.radians(10.0))
    assert f["home_inverse_condition"][0] < 1e-9  # the singular line of §6 passes through home
    assert f["pitch_line_min_inverse_condition"][0] < 1e-9
    assert f["home_inverse_condition"][1] > 0.1  # the twist lifts it ...
    assert f["pitch_line_min_inverse_condition"][1] > 0.1
    assert f["untwist_inverse_condition"][1] < 1e-9  # ... and moves it to yaw = -delta
    assert f"{f['home_inverse_condition'][1]:.3f}" in f["text"]
    assert f"{f['pointing_coverage_sr'][0]:.3f}" in f["text"]


# ---------------------------------------------------------------------------- Dask
def test_evaluator_options():
    with pytest.raises(ValueError, match="workers"):
        Evaluator(workers=0)
    with pytest.raises(ValueError, match="one or the other"):
        Evaluator(workers=2, scheduler="tcp://127.0.0.1:8786")
    with pytest.raises(ValueError, match="tcp://HOST:PORT"):
        Evaluator(scheduler="localhost:8786")
    with pytest.raises(ValueError, match="cannot reach"):
        Evaluator(scheduler="tcp://127.0.0.1:9", connect_timeout=0.5)
    ev = Evaluator()
    assert ev.mode == "serial" and ev.chunk_size(100_000) == 25_000 and ev.chunk_size(10) == 1000


def test_serial_chunking_does_not_change_results():
    rng = np.random.default_rng(1)
    X = rng.uniform([0.15, 0.05, 0.05, -1.0], [0.35, 0.25, 0.25, 1.0], (300, 4))
    whole = fitness_array(X)
    chunked = Evaluator(min_chunk=7).map(fitness_array, X)
    assert np.array_equal(whole, chunked)


@pytest.fixture(scope="module")
def cluster():
    with Evaluator(workers=2) as ev:
        yield ev


def test_dask_two_workers_equal_serial_on_a_sweep(cluster):
    """Required: a 2-worker LocalCluster gives exactly the serial array (runs everywhere, CI included)."""
    rng = np.random.default_rng(20261213)
    X = rng.uniform([0.15, 0.05, 0.05, -1.0], [0.35, 0.25, 0.25, 1.0], (3000, 4))
    serial = Evaluator().map(fitness_array, X)
    assert cluster.mode == "local" and cluster.n_workers == 2
    assert cluster.chunk_size(len(X)) == 1000  # three tasks over two workers
    dist = cluster.map(fitness_array, X)
    assert dist.dtype == serial.dtype and np.array_equal(dist, serial)
    assert np.any(serial == INVALID_FITNESS) and np.all(np.isfinite(serial))


def test_dask_ga_equals_serial_ga(cluster):
    a = paper_ga(seed=2, generations=15)
    b = paper_ga(seed=2, generations=15, evaluator=cluster)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.history, b.history)


# ---------------------------------------------------------------------------- CLI hook
def _args(argv):
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="command")
    add_parser(sub)
    return ap.parse_args(["optimize", *argv])


def test_cli_ga_writes_result(tmp_path):
    out_dir = tmp_path / "ga"
    out = run(_args(["--method", "ga", "--seed", "4", "--generations", "50", "--out", str(out_dir), "--no-progress"]))
    for k in ("best", "fitness", "paper_fitness", "initial_fitness", "files"):
        assert k in out
    assert set(out["best"]) >= {"h", "rb", "rp", "delta_rad"}
    assert out["fitness"] > max(out["paper_fitness"], out["initial_fitness"])
    assert sorted(os.listdir(out_dir)) == ["convergence.png", "design.json", "result.json", "timings.json"]  # no temp
    best = pw.Design.from_json(os.path.join(out_dir, "design.json"))  # the best design, as a design file
    assert (best.h, best.rb, best.rp, best.name) == (out["best"]["h"], out["best"]["rb"], out["best"]["rp"], "ga-best")
    saved = json.loads((out_dir / "result.json").read_text())
    assert saved["fitness"] == out["fitness"] and saved["best"] == out["best"]
    names = ("design.json", "convergence.png", "timings.json", "result.json")
    assert out["files"] == [str(out_dir / n) for n in names]
    assert saved["files"] == list(names) and "elapsed_s" not in saved  # the same bytes each run


def test_cli_nsga2_writes_pareto(tmp_path):
    out = run(_args(["--method", "nsga2", "--seed", "1", "--pop-size", "6", "--generations", "2",
                     "--grid-step-deg", "12", "--out", str(tmp_path), "--no-progress"]))
    names = sorted(os.listdir(tmp_path))
    assert names == ["design.json", "pareto.csv", "pareto.png", "result.json", "timings.json"]
    assert pw.Design.from_json(tmp_path / "design.json").name == "nsga2-best"
    rows = (tmp_path / "pareto.csv").read_text().splitlines()
    assert rows[0].startswith("h_m,rb_m,rp_m,delta_deg,coverage_sr") and len(rows) == len(out["pareto"]) + 1
    assert "delta_rad" in out["best"] and math.isfinite(out["fitness"])
    assert "singular" in out["delta_finding"]["text"]
    json.loads((tmp_path / "result.json").read_text())


@pytest.mark.parametrize("argv, match", [
    (["--method", "sa"], "unknown method"),
    (["--pop-size", "1"], "--pop-size"),
    (["--generations", "0"], "--generations"),
    (["--seed", "-3"], "--seed"),
    (["--h-bounds", "0.3", "0.2"], "bounds.h"),
    (["--scheduler", "nowhere"], "tcp://HOST:PORT"),
    (["--workers", "0"], "--workers"),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:9"], "one or the other"),
    (["--scheduler", "tcp://127.0.0.1:9", "--connect-timeout", "0.5"], "cannot reach"),
    (["--delta-bounds-deg", "-10", "10"], "only nsga2"),
])
def test_cli_bad_options(tmp_path, argv, match):
    with pytest.raises(ValueError, match=match):
        run(_args([*argv, "--out", str(tmp_path / "x"), "--no-progress"]))


def test_core_does_not_import_plotting_or_optimisers():
    code = ("import sys, parawrist.optimize; "
            "print(sorted(m for m in ('matplotlib', 'pymoo', 'distributed') if m in sys.modules))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.strip() == "[]"
