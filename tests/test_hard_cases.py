"""The hard cases of issue 18 ("What it must show"; ``python -m studies hard_cases``): a target circling the mount
(3 m, 6 and 2 m/s), a walk straight under it, a GPS glitch, a design 1.3 times taller; every controller, ideal
and ``encoders+friction+latency``; no chatter on any (< 1 %).  The study's quick tracks (shorter than its full
run's): 2 laps at 6 m/s, 1.25 laps at 2 m/s, the 10 s walk under the mount, the 11.4 s glitch walk (seed 0),
12 s of Tab. 2."""

import json
import pathlib
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # studies/ is a top-level folder beside src/

from studies import hard_cases as hc  # noqa: E402

from parawrist.control.controllers import CONTROLLERS  # noqa: E402
from parawrist.errors import UnreachableError  # noqa: E402
from parawrist.sentry.scenario import (  # noqa: E402
    ACQUIRE_WITHIN,
    STATUS_OK,
    Scenario,
    run_scenario,
)
from parawrist.tolerances import CHATTER_LIMIT  # noqa: E402

VARIANTS = tuple(hc.VARIANTS)
#: deg, the conventions' boundary following: pointing error = distance to the boundary within 0.1 deg.
BOUNDARY_GAP_DEG = 0.1
#: s, the re-acquisition after a return into reach (issue 18, item 4).
REACQUIRE_WITHIN = 1.0


@pytest.fixture(scope="module")
def cases():
    return {**{c.name: c for c in (hc.circling(6.0, laps=2.0), hc.circling(2.0, laps=1.25))}, "under": hc.under()}


@pytest.fixture(scope="module")
def glitch():
    return hc.glitch(0)


@pytest.fixture(scope="module")
def tall():
    return hc.tall(quick=True)


# ---------------------------------------------------------------------------- the circles
def _spans(mask):
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return np.flatnonzero(d > 0), np.flatnonzero(d < 0)


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("name", ["circle_6", "circle_2"])
def test_circling_acquires_and_re_acquires_within_1_s_of_each_return(cases, name, variant):
    for c, run in cases[name].runs[variant].items():
        r = cases[name].rows[variant][c]
        ref = run.reference
        starts, ends = _spans(np.asarray(ref.reachable, dtype=bool))
        first = (ends[0] - starts[0]) * (ref.t[1] - ref.t[0])
        if name == "circle_6":
            # in reach 0.44 s at the start, less than the 0.5 s hold of an acquisition, so the earliest
            # acquisition is on the next pass, 2.7 s in: judged from that pass (acquirable_from), it is in time
            assert first < 0.5 and r["status"] == STATUS_OK, (c, first, r)
            back = ref.t[starts[1]] - ref.t[0]
            assert r["acquisition_time_s"] is not None and r["acquisition_time_s"] - back <= REACQUIRE_WITHIN, (c, r)
        else:
            assert first > 1.0 and r["status"] == STATUS_OK, (c, first, r)
            assert r["acquisition_time_s"] is not None and r["acquisition_time_s"] <= ACQUIRE_WITHIN, (c, r)
        assert r["reacquisition_time_s"] is not None and r["reacquisition_time_s"] <= REACQUIRE_WITHIN, (c, r)
        assert r["lost_lock_s"] == 0.0 and r["out_of_reach_s"] > 0, (c, r)
        # at 6 m/s the aim waits at the re-entry point (it could not get there in time from the boundary)
        assert (r["anticipating_s"] > 0) == (name == "circle_6"), (c, r)
        assert r["limits_respected"], (c, r)


@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("name", ["circle_6", "circle_2", "under"])
def test_no_chatter(cases, name, variant, controller):
    assert cases[name].rows[variant][controller]["chatter_fraction"] < CHATTER_LIMIT


@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("name", ["circle_6", "circle_2", "under"])
def test_the_boundary_is_followed_within_0_1_deg_or_the_departure_flagged(cases, name, variant, controller):
    """The metrics' gap leaves out the flagged departures (``aim_jump``) and the settling after each exit: what
    remains must be within 0.1 deg of the distance to the boundary."""
    r = cases[name].rows[variant][controller]
    assert r["boundary_gap_deg"] is not None and r["boundary_gap_deg"] <= BOUNDARY_GAP_DEG, r


# ---------------------------------------------------------------------------- under the mount
def test_a_walk_straight_under_the_mount_is_out_of_reach_not_an_error(cases):
    tr = hc.under_track()
    assert tr.xy[:, 1].tolist() == [0.0, 0.0]  # the rows: through the foot of the mount
    Scenario(track=tr)  # accepted (it was refused whole: "target: straight below (or above) the mount")
    for variant in VARIANTS:
        for c, r in cases["under"].rows[variant].items():
            assert r["status"] == STATUS_OK and r["limits_respected"], (variant, c, r)
            assert 3.0 < r["out_of_reach_s"] < 7.0, (variant, c, r)  # out of reach around the mount's foot
            assert r["acquisition_time_s"] is not None and r["acquisition_time_s"] <= ACQUIRE_WITHIN
            assert r["departures_flagged"] >= 1  # the swing along the boundary is flagged


# ---------------------------------------------------------------------------- the glitch
@pytest.mark.parametrize("variant", VARIANTS)
def test_the_glitch_is_refused_and_costs_no_lost_lock(glitch, variant):
    bad, clean = glitch
    for c in CONTROLLERS:
        g, k = bad.rows[variant][c], clean.rows[variant][c]
        assert g["lost_lock_s"] <= k["lost_lock_s"], (c, g, k)
        assert g["rejected_fixes"] == k["rejected_fixes"] + 1, (c, g, k)  # the glitch, counted
        assert g["status"] == k["status"] == STATUS_OK, (c, g, k)
        assert g["chatter_fraction"] < CHATTER_LIMIT and k["chatter_fraction"] < CHATTER_LIMIT, (c, g, k)
    t, xy, rejected = bad.extra["fixes"]
    at = t[rejected]
    assert any(abs(x - (bad.scenario.target_track.start + hc.GLITCH_AT)) < 1.0 / hc.GLITCH_RATE for x in at)


# ---------------------------------------------------------------------------- the tall design
def test_a_tall_design_is_refused_with_a_message_that_says_what_to_change(tall):
    design = hc.tall_design()
    msg = tall.extra["refusal"]
    lo, hi = design.stroke
    assert f"design {design.name!r}" in msg
    assert f"stroke [{lo:g}, {hi:g}] m" in msg  # the design's stroke, not the safe set's
    assert "2 mm margin" in msg  # the margin
    assert f"legs of {design.home_leg_length:.5f} m" in msg  # the home pose's legs (all three equal)
    assert f"make the stroke's maximum at least {design.home_leg_length + 0.002:.5f} m" in msg  # what to change
    with pytest.raises(UnreachableError, match=r"make the stroke's maximum at least"):
        run_scenario("pid", Scenario(track=hc.tab2_head(1.0)), design=design)
    # the stroke exactly as advised: accepted (but the home pose is on the safe set's edge: little in reach)
    assert tall.extra["minimal"].stroke == (lo, round(design.home_leg_length + 0.002, 5))
    assert tall.extra["minimal_refusal"] is None
    assert tall.extra["minimal_reachable_fraction"] < 0.5
    # and what to change to track: the preset's travel about home, and the tubes that hold that stroke
    assert "to track as far as the paper-optimized preset" in msg
    assert "stroke [0.24521, 0.40521] m, with cylinder_length 0.2071 m and piston_length 0.2071 m" in msg


@pytest.mark.parametrize("variant", VARIANTS)
def test_the_tall_design_with_its_stroke_moved_up_tracks_tab2(tall, variant):
    changed = tall.extra["changed"]
    assert changed == hc.as_advised_to_track(hc.tall_design(), tall.extra["refusal"])  # as the message says
    assert changed.stroke[1] >= round(hc.tall_design().home_leg_length + 0.002, 5)
    for c, r in tall.rows[variant].items():
        assert r["status"] == STATUS_OK and r["limits_respected"], (c, r)
        assert r["acquisition_time_s"] is not None and r["acquisition_time_s"] <= ACQUIRE_WITHIN, (c, r)
        assert r["out_of_reach_s"] == 0.0 and r["chatter_fraction"] < CHATTER_LIMIT, (c, r)


# ---------------------------------------------------------------------------- the study's outputs
def test_the_study_writes_its_figures_and_summary(cases, glitch, tall, tmp_path):
    bad, clean = glitch
    written = hc.write_outputs({**cases, bad.name: bad, clean.name: clean, "tall": tall}, tmp_path)
    names = sorted(pathlib.Path(p).name for p in written)
    assert names == sorted([*hc.FIGURES.values(), hc.SUMMARY])
    for f in hc.FIGURES.values():
        data = (tmp_path / f).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 50_000, f  # a real figure, not an empty canvas
    summary = json.loads((tmp_path / hc.SUMMARY).read_text())
    assert set(summary) == {"circle_6", "circle_2", "under", bad.name, clean.name, "tall"}
    row = summary["circle_6"]["runs"]["ideal"]["pid"]
    assert set(row) >= {"status", "acquisition_time_s", "reacquisition_time_s", "chatter_fraction",
                        "boundary_gap_deg", "lost_lock_s", "rejected_fixes"}
    assert summary["tall"]["refusal"] == tall.extra["refusal"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".tmp")]  # nothing half-written left
