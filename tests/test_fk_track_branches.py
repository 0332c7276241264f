"""``fk_track`` keeps its assembly mode, or says where it cannot be sure (issue 9, section 2).

Seeded random smooth paths across the singular surface ``det J = 0`` (``docs/conventions.md``:
through the line ``roll = yaw = 0`` for ``delta = 0``, rotated rigidly by a twist ``delta``), for
``delta = 0`` and ``delta = 0.3``, coarse (200 steps) and sensor-rate (2000 steps) sampling,
tracked from the true start with and without the true ``q_prev``; some cross at their start, some
start at home (on the singular line for ``delta = 0``), some are random paths in the box.  A
*switch* is a step where the tracked pose is more than 1e-3 rad from the true one while its legs
reproduce the input to 1e-9 m
(``benchmarks/fk_track_switches.py`` measures the same with the same generator).

* every switch is announced: ``FKResult.ambiguous`` is raised at or before its first wrong step;
* the flag is never raised on paths that stay well away from singular poses:
  ``|det J| / rp^3 >= AWAY`` at every sample (there the nearest other assembly mode is more than
  0.18 rad away, dozens of steps at these samplings).
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import numpy as np
import pytest

import parawrist as pw

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the benchmarks package, beside tests/
from benchmarks.fk_track_switches import (  # noqa: E402
    EXAMPLE,
    crossing_paths,
    from_home,
    min_measure,
    random_paths,
    straight_path,
    switch_steps,
    track,
)

AWAY = 0.1  # |det J| / rp^3 along the whole path: "well away from singular poses"

#: (delta, n_steps, crossing paths, random box paths); each path is tracked with and without q_prev.
CONFIGS = [
    (0.0, 200, 300, 150),
    (0.3, 200, 300, 150),
    (0.0, 2000, 40, 10),
    (0.3, 2000, 40, 10),
]


@functools.cache
def _paths(delta: float, n_steps: int, n_cross: int, n_box: int) -> tuple[pw.Design, np.ndarray]:
    d = pw.Design.preset("paper-optimized", delta=delta)
    rng = np.random.default_rng([9, int(delta * 10), n_steps])
    start = crossing_paths(rng, d, n_cross // 3, n_steps, s0=(-0.02, 0.05))  # crossing at the start
    mid = crossing_paths(rng, d, n_cross - n_cross // 3, n_steps)
    box = random_paths(rng, n_box, n_steps)
    home = from_home(random_paths(rng, n_box // 3, n_steps))  # singular start for delta = 0
    return d, np.concatenate([start, mid, box, home])


def _ambiguous(res) -> np.ndarray:
    amb = getattr(res, "ambiguous", None)
    assert amb is not None, "FKResult has no per-step `ambiguous` flag (issue 9, section 2)"
    amb = np.asarray(amb)
    assert amb.shape == res.converged.shape and amb.dtype == np.bool_
    return amb


@pytest.mark.parametrize("use_prev", [False, True], ids=["q_prev-default", "q_prev-true"])
@pytest.mark.parametrize(("delta", "n_steps", "n_cross", "n_box"), CONFIGS,
                         ids=[f"delta{c[0]}-{c[1]}steps" for c in CONFIGS])
def test_no_unannounced_switch(delta, n_steps, n_cross, n_box, use_prev):
    d, paths = _paths(delta, n_steps, n_cross, n_box)
    switched, unflagged, false_alarms, away = [], [], [], 0
    flags_missing = False
    for i, path in enumerate(paths):
        res, true = track(d, path, use_prev=use_prev)
        sw = switch_steps(d, res, true)
        amb = getattr(res, "ambiguous", None)
        if amb is None:
            flags_missing = True
            amb = np.zeros(len(true), dtype=bool)
        amb = np.asarray(amb, dtype=bool)
        if sw.any():
            k = int(np.argmax(sw))
            switched.append(i)
            if not amb[: k + 1].any():
                unflagged.append((i, k))
        if min_measure(d, path) >= AWAY:
            away += 1
            if amb.any():
                false_alarms.append((i, int(np.argmax(amb))))
    summary = (f"{len(paths)} paths, {len(switched)} switched, {len(unflagged)} without the ambiguous flag "
               f"(path, first wrong step): {unflagged[:8]}; {len(false_alarms)} of {away} far-from-singular paths "
               f"flagged: {false_alarms[:8]}")
    assert not flags_missing, "FKResult has no per-step `ambiguous` flag (issue 9, section 2); " + summary
    assert not unflagged and not false_alarms, summary


def test_enough_paths_of_each_sort():
    """The generator gives >= 1,000 paths in all, crossing ones and far-from-singular ones."""
    total = far = crossing = 0
    for cfg in CONFIGS:
        d, paths = _paths(*cfg)
        total += len(paths)
        far += int(np.sum(min_measure(d, paths) >= AWAY))
        m = pw.singularity_measure(d, paths)
        crossing += int(np.sum(np.any(np.sign(m[:, 1:]) != np.sign(m[:, :-1]), axis=1)))
    assert total >= 1000 and crossing >= 500 and far >= 50, (total, crossing, far)


@pytest.mark.parametrize("use_prev", [False, True], ids=["q_prev-default", "q_prev-true"])
def test_issue_example_path(use_prev):
    """[0.16, -0.24, -0.02] -> [0.38, 0.03, -0.35] rad in 200 steps (today ends at yaw +0.368)."""
    d = pw.Design.preset("paper-optimized")
    res, true = track(d, straight_path(*EXAMPLE, 200), use_prev=use_prev)
    sw = switch_steps(d, res, true)
    amb = _ambiguous(res)
    if sw.any():
        k = int(np.argmax(sw))
        assert amb[: k + 1].any(), f"switch at step {k} without the ambiguous flag; ends at {res.q[-1]}"
    # the start is within 1e-3 of the singular surface: another mode is within reach there
    assert amb[:3].any()


def test_flag_quiet_far_from_singular():
    """A slow path deep inside the non-singular region: no flag at any step, and on the true mode."""
    d = pw.Design.preset("paper-optimized")
    path = straight_path([0.3, -0.1, 0.4], [0.1, 0.2, 0.5], 200)
    assert min_measure(d, path) >= AWAY
    res, true = track(d, path, use_prev=False)
    assert not switch_steps(d, res, true).any()
    assert not _ambiguous(res).any()
