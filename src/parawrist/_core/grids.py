"""Grid reductions: the exact squared Euclidean distance transform, one axis at a time (internal).

Felzenszwalb & Huttenlocher, Theory of Computing 8, 2012: the lower envelope of parabolas on
each line; a periodic axis is transformed on its line repeated three times.
"""

from __future__ import annotations

import numpy as np

from .jit import njit


@njit
def dt1(f, n, d, v, z):
    """1-D squared distance transform ``d[p] = min_q (p - q)^2 + f[q]`` (lower envelope of parabolas)."""
    k = -1
    for q in range(n):
        fq = f[q]
        if fq == np.inf:
            continue
        if k < 0:
            k = 0
            v[0] = q
            z[0] = -np.inf
            z[1] = np.inf
            continue
        while True:
            r = v[k]
            s = ((fq + q * q) - (f[r] + r * r)) / (2.0 * (q - r))
            if s <= z[k]:
                k -= 1  # z[0] = -inf stops this at k = 0
            else:
                break
        k += 1
        v[k] = q
        z[k] = s
        z[k + 1] = np.inf
    if k < 0:
        for p in range(n):
            d[p] = np.inf
        return
    k = 0
    for p in range(n):
        while z[k + 1] < p:
            k += 1
        r = v[k]
        d[p] = (p - r) * (p - r) + f[r]


@njit
def edt_pass(sq, axis, periodic, lo, hi):
    """Transform, in place, every line of ``sq`` along ``axis`` whose outer index lies in [lo, hi)."""
    n = sq.shape[axis]
    m = 3 * n if periodic else n
    f = np.empty(m)
    d = np.empty(m)
    v = np.empty(m, dtype=np.int64)
    z = np.empty(m + 1)
    n0, n1, n2 = sq.shape
    if axis == 2:
        for i in range(lo, hi):
            for j in range(n1):
                for t in range(m):
                    f[t] = sq[i, j, t % n]
                dt1(f, m, d, v, z)
                off = n if periodic else 0
                for t in range(n):
                    sq[i, j, t] = d[t + off]
    elif axis == 1:
        for i in range(lo, hi):
            for k in range(n2):
                for t in range(m):
                    f[t] = sq[i, t % n, k]
                dt1(f, m, d, v, z)
                off = n if periodic else 0
                for t in range(n):
                    sq[i, t, k] = d[t + off]
    else:
        for j in range(lo, hi):
            for k in range(n2):
                for t in range(m):
                    f[t] = sq[t % n, j, k]
                dt1(f, m, d, v, z)
                off = n if periodic else 0
                for t in range(n):
                    sq[t, j, k] = d[t + off]
