"""``parawrist._core.loop.borrow``: the closed loops' arrays without reference counts, same data.

The loops themselves are checked bit for bit elsewhere (tests/test_track.py against the stored
walking metrics, tests/test_realism.py); here the borrowed records: every array of a nested
record keeps its values, shape and dtype, and writes through a borrowed array land in its owner.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from parawrist._core.loop import borrow, keep_alive, new_ctrl_work
from parawrist.dynamics.model import plant_record
from parawrist.sentry.scenario import sentry_design


@nb.njit
def _roundtrip(plant, out):
    """Copy every array of ``plant`` (through a borrowed copy of it) into ``out``, write a borrowed
    scratch and read it back through its owner."""
    b = borrow(plant)
    k = 0
    for a in (b.geo.a, b.geo.b):
        for i in range(3):
            for j in range(3):
                out[k] = a[i, j]
                k += 1
    for v in (b.geo.p, b.bodies.cP, b.bodies.g):
        for i in range(3):
            out[k] = v[i]
            k += 1
    for i in range(3):
        for j in range(3):
            out[k] = b.bodies.IP[i, j]
            k += 1
    cw = new_ctrl_work()
    bw = borrow(cw)
    row = bw.vec[3]  # a view of a borrowed array is borrowed too
    row[1] = 7.5
    bw.dyn.mat[2, 1, 0] = -2.0
    keep_alive(cw)
    return cw.vec[3, 1], cw.dyn.mat[2, 1, 0], k


def test_borrowed_records_keep_their_data():
    plant = plant_record(sentry_design())
    out = np.full(40, np.nan)
    v, m, k = _roundtrip(plant, out)
    ref = np.concatenate([plant.geo.a.ravel(), plant.geo.b.ravel(), plant.geo.p, plant.bodies.cP, plant.bodies.g,
                          plant.bodies.IP.ravel()])
    assert k == ref.size
    np.testing.assert_array_equal(out[:k], ref)
    assert (v, m) == (7.5, -2.0)
