"""Optimisation benchmarks: the paper GA, Eq. 3 throughput, serial vs Dask (issue: optimize).

Targets (this 2-core machine): one paper GA run (population 3, 200 generations)
<= 30 s; a 2-worker local Dask cluster faster than serial on a sweep of 10^5
designs (quick: 10^4), cluster start-up reported separately.
"""

from __future__ import annotations

import math
import time

import numpy as np

import parawrist as pw
from parawrist.optimize import (
    Evaluator,
    fitness,
    fitness_array,
    objectives_array,
    paper_ga,
)

from ._util import best_time, row

BOX_LO = (0.15, 0.05, 0.05, -math.radians(60))
BOX_HI = (0.35, 0.25, 0.25, math.radians(60))


def run(quick: bool = False) -> list[dict]:
    rows = []
    rng = np.random.default_rng(0)

    # ---- one paper GA run
    res = paper_ga(seed=0)
    t_ga = best_time(lambda: paper_ga(seed=0), repeat=3, min_time=0.0)
    rows.append(row(f"paper GA run (pop {res.pop_size}, {res.generations} generations, {res.n_evals} evals)",
                    t_ga, "s", target="<= 30 s"))
    rows.append(row("  GA best Eq. 3 fitness (seed 0)", res.fitness, "",
                    ratio=res.fitness / res.paper_fitness, vs="paper-optimized"))
    rows.append(row("  Eq. 3 of paper-optimized / paper-initial", res.paper_fitness, "",
                    ratio=res.paper_fitness / res.initial_fitness, vs="paper-initial"))

    # ---- Eq. 3 throughput, serial
    n = 2_000 if quick else 10_000
    X = rng.uniform(BOX_LO, BOX_HI, (n, 4))
    t_arr = best_time(lambda: fitness_array(X), repeat=3, min_time=0.0)
    designs = [d for d in pw.optimize.designs_from_array(X[:500]) if d is not None]
    t_one = best_time(lambda: [fitness(d) for d in designs], repeat=3, min_time=0.0) / len(designs)
    rows.append(row(f"Eq. 3 fitness_array, serial ({n} rows)", n / t_arr, "evals/s",
                    ratio=t_one / (t_arr / n), vs="fitness(Design) one at a time"))

    # ---- NSGA-II objectives (8 deg workspace map per design), serial
    m = 40 if quick else 200
    Xm = rng.uniform(BOX_LO, BOX_HI, (m, 4))
    t_obj = best_time(lambda: objectives_array(Xm), repeat=2, min_time=0.0)
    rows.append(row(f"NSGA-II objectives, 8 deg grid, serial ({m} designs)", m / t_obj, "designs/s"))

    # ---- serial vs a 2-worker Dask LocalCluster on a sweep
    N = 10_000 if quick else 100_000
    S = rng.uniform(BOX_LO, BOX_HI, (N, 4))
    serial = Evaluator()
    t_serial = best_time(lambda: serial.map(fitness_array, S), repeat=1, min_time=0.0)
    t0 = time.perf_counter()
    with Evaluator(workers=2) as ev:
        ev.map(fitness_array, S[:8])  # workers up and kernels loaded
        t_start = time.perf_counter() - t0
        t_dask = best_time(lambda: ev.map(fitness_array, S), repeat=1, min_time=0.0)
        same = bool(np.array_equal(ev.map(fitness_array, S[:5000]), serial.map(fitness_array, S[:5000])))
    rows.append(row("Dask LocalCluster start-up (2 workers, first task)", t_start, "s"))
    rows.append(row(f"sweep of {N} designs, serial", t_serial, "s"))
    rows.append(row(f"sweep of {N} designs, Dask 2 workers (chunks {ev.chunk_size(N)})", t_dask, "s",
                    ratio=t_serial / t_dask, vs="serial", target="> 1x"))
    rows.append(row(f"  Dask result identical to serial: {same}", float(same), "bool"))
    rows.append(row(f"  incl. start-up: {N} designs Dask", t_dask + t_start, "s",
                    ratio=t_serial / (t_dask + t_start), vs="serial"))
    return rows
