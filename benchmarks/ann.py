"""ANN + Newton forward kinematics (paper §4.2) against Newton alone.

On the same validation leg sets (100 with ``--quick``, else 10,000 poses drawn
uniformly in the ANN's training box, ``paper-optimized`` design), three starts
for the same Newton-Raphson solver on SO(3) (:func:`parawrist.fk`):

* ``ann``     the ANN estimate (octants of the box centre: a cold start, no
  knowledge of the pose), then Newton;
* ``centre``  Newton from the box centre (the cold-start baseline);
* ``tracked`` Newton from the true pose moved by 1 deg in a random direction
  (a tracking solve from the previous pose; needs the answer, so not a cold
  start).

Each is timed batched (best of several repeats, per solve) and reported with
its mean Newton iterations and the fraction of poses recovered within 1e-9 rad.
Ratios are speed-ups against ``centre`` measured in the same run.  Two boxes:
one centred on (0.1, -0.05, 0.2) rad, away from the singular line roll = yaw = 0,
and the default box centred on home, which straddles it.
"""

from __future__ import annotations

import numpy as np

from benchmarks._util import best_time, row
from parawrist import Design
from parawrist.kinematics.forward.ann import RECOVERED_TOL, fk_ann, train_ann
from parawrist.kinematics.forward.local import fk
from parawrist.kinematics.inverse import ik
from parawrist.rotations import rotation, rotation_angle

BOXES = (("offset box", (0.1, -0.05, 0.2)), ("home box", (0.0, 0.0, 0.0)))
PERTURB = np.radians(1.0)  # rad, the "previous pose" of the tracked start


def _section(design: Design, label: str, centre, n: int) -> list[dict]:
    model = train_ann(design, centre=centre, seed=0)
    rng = np.random.default_rng(1)
    lo, hi = model.box
    q = rng.uniform(lo, hi, size=(n, 3))
    legs = ik(design, q)
    c = np.asarray(model.centre)  # one pose, broadcast by the solvers
    v = rng.normal(size=q.shape)
    q_tracked = q + PERTURB * v / np.linalg.norm(v, axis=1, keepdims=True)
    Rt = rotation(q)

    solvers = {
        "ann": lambda: fk_ann(model, legs, c),
        "centre": lambda: fk(design, legs, c),
        "tracked": lambda: fk(design, legs, q_tracked),
    }
    print(f"  -- {label}: centre {tuple(round(x, 3) for x in centre)} rad, +-4.5 deg, {n} leg sets; "
          f"ANN fit {model.fit_time:.2f} s, training RMS {np.degrees(model.train_rms):.3f} deg", flush=True)
    ann_err = rotation_angle(rotation(model.predict(legs, c)), Rt)
    rows = [
        row(f"{label}: ANN estimate alone, RMS error", float(np.degrees(np.sqrt(np.mean(ann_err**2)))), "deg"),
        row(f"{label}: ANN estimate alone, max error", float(np.degrees(ann_err.max())), "deg"),
    ]
    t_est = best_time(lambda: model.predict(legs, c), repeat=3)
    rows.append(row(f"{label}: ANN estimate alone, time", t_est / n * 1e6, "us/solve"))

    times, iters, recovered = {}, {}, {}
    for name, fn in solvers.items():
        res = fn()
        err = rotation_angle(rotation(res.q), Rt)
        times[name] = best_time(fn, repeat=3) / n
        iters[name] = float(res.iterations.mean())
        recovered[name] = float(np.mean(err < RECOVERED_TOL))
    for name in solvers:
        rows.append(row(f"{label}: {name}: Newton iterations, mean", iters[name], "iter",
                        ratio=iters["centre"] / iters[name], vs="centre (fewer iterations)"))
        rows.append(row(f"{label}: {name}: recovered (< {RECOVERED_TOL:g} rad)", recovered[name], "fraction"))
        rows.append(row(f"{label}: {name}: time", times[name] * 1e6, "us/solve",
                        ratio=times["centre"] / times[name], vs="centre (speed-up)"))
    cold = min(("ann", "centre"), key=times.get)
    print(f"  {label}: fastest cold start: {cold} "
          f"({max(times['ann'], times['centre']) / min(times['ann'], times['centre']):.2f}x); "
          f"tracked start (needs the previous pose) {times['tracked'] * 1e6:.2f} us/solve, "
          f"ANN + Newton / tracked = {times['ann'] / times['tracked']:.2f}", flush=True)
    return rows


def run(quick: bool = False) -> list[dict]:
    """Time ANN + Newton against warm-start Newton; return the printed rows."""
    design = Design.preset("paper-optimized")
    n = 100 if quick else 10_000
    rows = []
    for label, centre in BOXES:
        rows += _section(design, label, centre, n)
    return rows
