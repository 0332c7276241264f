"""Timing helpers for the benchmarks (not part of the test suite).

Machines here are noisy: every figure is the best of several repeats, and each
section prints ratios against a baseline measured in the same run.
"""

from __future__ import annotations

import os
import time

# One core: keep BLAS from spreading numpy's linear algebra over both.
for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")


def best_time(fn, *, repeat: int = 5, min_time: float = 0.2) -> float:
    """Best wall time of one call of ``fn()``, s: calls are looped until ``min_time`` per repeat."""
    fn()  # warm-up (compilation, caches)
    n = 1
    while True:
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        dt = time.perf_counter() - t0
        if dt >= min_time or n >= 1 << 20:
            break
        n *= 2
    best = dt / n
    for _ in range(repeat - 1):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - t0) / n)
    return best


def row(name: str, value: float, unit: str, *, target: str = "", ratio: float | None = None, vs: str = "") -> dict:
    """Print one aligned result line and return it as a dict."""
    rtxt = f"  {ratio:10.1f}x vs {vs}" if ratio is not None else ""
    ttxt = f"  [target {target}]" if target else ""
    print(f"  {name:<52s} {value:14.4g} {unit:<10s}{rtxt}{ttxt}", flush=True)
    return {"name": name, "value": value, "unit": unit, "ratio": ratio, "vs": vs, "target": target}
