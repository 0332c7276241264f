"""How often does ``fk_track`` switch assembly mode on smooth paths? (issue 9, section 2)

A measurement, not a test: ``python -m benchmarks.fk_track_switches [--quick]``.

Setup: seeded random smooth paths in Euler angles (a straight segment between two random
orientations in the box ``|roll|, |pitch|, |yaw| <= 0.4 rad`` plus two smooth sine bumps, fixed
ends), their leg lengths from ``pw.ik``, tracked with ``pw.fk_track`` from the true start.  A
*switch*: at some step the tracked pose is more than ``TOL_POSE`` rad (rotation angle) from the
true one while its legs reproduce the input to ``TOL_LEGS`` m, so the solver is on another
assembly mode, not lost.  Counted: paths that switch at some step, and paths still on the wrong
mode at the end; for all paths and for those whose path crosses the singular surface
(``det J`` changes sign, see ``docs/conventions.md``).

``tests/test_fk_track_branches.py`` uses the same generator and definitions.  Also counted:
switches *unannounced* by ``FKResult.ambiguous`` (not raised at or before the first wrong
step) and the share of flagged steps.

Measured (seed 9; before: the linear predictor without the flag; after: issue 9's tracker):

========================================================  ======  =====
paths (switched of)                                        before  after
========================================================  ======  =====
delta 0, 200 steps, box, q_prev default (1,200)                 5      4
delta 0, 200 steps, box, q_prev true (1,200)                    4      0
delta 0, 200 steps, started at home, at rest (1,200)          588    622
delta 0.3, 200 steps, box, q_prev default / true (400)       1 / 2  0 / 0
crossing delta 0, 200 steps, default / true (400)             5 / 2  2 / 0
crossing delta 0.3, 200 steps, default / true (400)           2 / 2  2 / 0
crossing, 2000 steps, either delta, either q_prev (100)         0      0
example path, q_prev default / true: first wrong step        1 / 0  1 / none
========================================================  ======  =====

After, every switch is flagged (0 unannounced).  What remains starts at rest on or within a
step of the singular set, where the legs and no history tell the branches apart (the home
row is a coin flip either way: the mirror path is as smooth as the true one).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import parawrist as pw

TOL_POSE = 1e-3  # rad: farther than any converged local solve on the right mode (1e-12 residual)
TOL_LEGS = 1e-9  # m: the tracked pose explains the measured legs
BOX = 0.4  # rad: half-width of the orientation box the path ends are drawn from
EXAMPLE = ([0.16, -0.24, -0.02], [0.38, 0.03, -0.35])  # the straight path, 200 steps
PRESETS = ("paper-initial", "paper-optimized", "paper-fk-example")


def designs(delta: float) -> list[pw.Design]:
    """The presets with the twist ``delta`` (rad)."""
    return [pw.Design.preset(n, delta=delta) for n in PRESETS]


def random_paths(rng: np.random.Generator, n_paths: int, n_steps: int, *, box: float = BOX,
                 bump: float = 0.08) -> np.ndarray:
    """``(n_paths, n_steps + 1, 3)`` rad: smooth paths, sample 0 is the step before the first.

    ``q(s) = qa + s (qb - qa) + sin(pi s) c1 + sin(2 pi s) c2`` on ``s in [-1/n_steps, 1]``, with
    ``qa, qb`` uniform in the box and ``c1, c2 ~ N(0, bump^2)`` per axis.
    """
    qa = rng.uniform(-box, box, (n_paths, 1, 3))
    qb = rng.uniform(-box, box, (n_paths, 1, 3))
    c1 = bump * rng.standard_normal((n_paths, 1, 3))
    c2 = bump * rng.standard_normal((n_paths, 1, 3))
    s = np.linspace(-1.0 / n_steps, 1.0, n_steps + 1)[None, :, None]
    return qa + s * (qb - qa) + np.sin(np.pi * s) * c1 + np.sin(2 * np.pi * s) * c2


def from_home(paths: np.ndarray) -> np.ndarray:
    """The paths shifted to start at home (singular for ``delta = 0``: the line roll = yaw = 0)."""
    return paths - paths[:, 1:2, :]


def surface_points(rng: np.random.Generator, design: pw.Design, n: int, *, box: float = BOX) -> np.ndarray:
    """``(n, 3)`` rad: random points of the singular surface ``det J = 0`` near the box.

    Random lines through random points of the box; the first sign change of ``det J`` on each
    is bisected (vectorised) to 1e-12 rad.
    """
    pts: list[np.ndarray] = []
    t = np.linspace(-box, box, 81)
    while sum(len(p) for p in pts) < n:
        q = rng.uniform(-box, box, (4 * n, 3))
        u = rng.standard_normal((4 * n, 3))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        P = q[:, None, :] + t[None, :, None] * u[:, None, :]
        m = pw.singularity_measure(design, P)
        ch = np.sign(m[:, 1:]) * np.sign(m[:, :-1]) < 0
        rows = np.nonzero(ch.any(axis=1))[0]
        j = np.argmax(ch[rows], axis=1)
        a, b = P[rows, j], P[rows, j + 1]
        sa = np.sign(pw.singularity_measure(design, a))
        for _ in range(45):
            mid = 0.5 * (a + b)
            same = (np.sign(pw.singularity_measure(design, mid)) == sa)[:, None]
            a, b = np.where(same, mid, a), np.where(same, b, mid)
        pts.append(0.5 * (a + b))
    return np.concatenate(pts)[:n]


def crossing_paths(rng: np.random.Generator, design: pw.Design, n_paths: int, n_steps: int, *,
                   s0: tuple[float, float] = (-0.02, 0.9), graze_fraction: float = 0.5) -> np.ndarray:
    """``(n_paths, n_steps + 1, 3)``: smooth paths through the singular surface (sample 0 as above).

    Each passes through a random surface point at path parameter ``s0`` (drawn from the range;
    near 0 the crossing is at the start, where ``q_prev`` matters), with a random length of 0.2 to
    0.8 rad.  A ``graze_fraction`` of them moves along the tangent plane with a bend towards or
    away from the surface (``k t^2 + offset`` along the normal, offset within +-0.03 rad): they touch,
    cross twice or just miss it; the others cross it along a random direction.
    """
    c = surface_points(rng, design, n_paths)
    h = 1e-6
    g = np.stack([(pw.singularity_measure(design, c + h * e) - pw.singularity_measure(design, c - h * e)) / (2 * h)
                  for e in np.eye(3)], axis=-1)
    nrm = g / np.linalg.norm(g, axis=1, keepdims=True)
    u = rng.standard_normal((n_paths, 3))
    graze = rng.random(n_paths) < graze_fraction
    u[graze] -= np.sum(u[graze] * nrm[graze], axis=1, keepdims=True) * nrm[graze]
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    s = np.linspace(-1.0 / n_steps, 1.0, n_steps + 1)[None, :, None]
    t = (s - rng.uniform(*s0, (n_paths, 1, 1))) * rng.uniform(0.2, 0.8, (n_paths, 1, 1))
    k = rng.choice([-1.0, 1.0], (n_paths, 1, 1)) * rng.uniform(0.5, 3.0, (n_paths, 1, 1))
    off = rng.uniform(-0.03, 0.03, (n_paths, 1, 1))
    bend = np.where(graze[:, None, None], k * t**2 + off, 0.0)
    return c[:, None, :] + t * u[:, None, :] + bend * nrm[:, None, :]


def straight_path(qa, qb, n_steps: int) -> np.ndarray:
    """``(n_steps + 1, 3)``: the straight segment, sample 0 one step before ``qa``."""
    s = np.linspace(-1.0 / n_steps, 1.0, n_steps + 1)[:, None]
    qa, qb = np.asarray(qa, float), np.asarray(qb, float)
    return qa + s * (qb - qa)


def rotation_distance(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """Angle (rad) of the rotation between orientations ``qa`` and ``qb``, shape (...)."""
    Ra, Rb = pw.rotation(qa), pw.rotation(qb)
    c = (np.einsum("...ij,...ij->...", Ra, Rb) - 1.0) / 2.0
    return np.arccos(np.clip(c, -1.0, 1.0))


def crosses_singular(design: pw.Design, path: np.ndarray) -> np.ndarray:
    """Does each path (..., n, 3) cross the singular surface (a sign change of det J)?"""
    m = pw.singularity_measure(design, path)
    return np.any(np.sign(m[..., 1:]) * np.sign(m[..., :-1]) <= 0, axis=-1)


def min_measure(design: pw.Design, path: np.ndarray) -> np.ndarray:
    """Smallest ``|det J| / rp^3`` along each path (..., n, 3)."""
    return np.min(np.abs(pw.singularity_measure(design, path)), axis=-1)


def track(design: pw.Design, path: np.ndarray, *, use_prev: bool) -> tuple[pw.FKResult, np.ndarray]:
    """Track the legs of ``path[1:]`` from the true start; the result and the true poses."""
    true = path[1:]
    legs = pw.ik(design, true)
    res = pw.fk_track(design, legs, true[0], q_prev=path[0] if use_prev else None)
    return res, true


def switch_steps(design: pw.Design, res: pw.FKResult, true: np.ndarray) -> np.ndarray:
    """Boolean (n,): the tracked pose is on another assembly mode at that step."""
    legs = pw.ik(design, true)
    with np.errstate(invalid="ignore"):
        leg_err = np.max(np.abs(pw.ik(design, np.nan_to_num(res.q)) - legs), axis=-1)
    return (rotation_distance(res.q, true) > TOL_POSE) & (leg_err < TOL_LEGS)


def count(design_list: list[pw.Design], paths: np.ndarray, *, use_prev: bool) -> dict:
    """Switch counts over ``paths`` (n_paths, n + 1, 3), designs taken in turn."""
    out = dict(paths=0, switched=0, wrong_at_end=0, crossing=0, crossing_switched=0, not_converged=0,
               unannounced=0, ambiguous_steps=0, steps=0)
    for i, path in enumerate(paths):
        d = design_list[i % len(design_list)]
        res, true = track(d, path, use_prev=use_prev)
        sw = switch_steps(d, res, true)
        cross = bool(crosses_singular(d, path))
        amb = np.asarray(getattr(res, "ambiguous", np.zeros(len(true), dtype=bool)))
        out["paths"] += 1
        out["switched"] += bool(sw.any())
        out["unannounced"] += bool(sw.any()) and not amb[: int(np.argmax(sw)) + 1].any()
        out["ambiguous_steps"] += int(amb.sum())
        out["steps"] += len(true)
        out["wrong_at_end"] += bool(sw[-1])
        out["crossing"] += cross
        out["crossing_switched"] += cross and bool(sw.any())
        out["not_converged"] += bool(not np.all(res.converged))
    return out


def _flags(c: dict) -> str:
    return (f"unannounced switches {c['unannounced']}, ambiguous steps "
            f"{100.0 * c['ambiguous_steps'] / max(c['steps'], 1):.1f} %")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a tenth of the paths")
    ap.add_argument("--seed", type=int, default=9)
    args = ap.parse_args(argv)
    k = 10 if args.quick else 1
    rng = np.random.default_rng(args.seed)
    t0 = time.perf_counter()
    print("fk_track assembly-mode switches (tracked pose off the true one by > 1e-3 rad, legs matched to 1e-9 m)")
    for delta, n_paths in ((0.0, 1200), (0.3, 400)):
        paths = random_paths(rng, n_paths // k, 200)
        for use_prev in (False, True):
            c = count(designs(delta), paths, use_prev=use_prev)
            print(f"  delta={delta:3.1f} 200 steps  q_prev={'true' if use_prev else 'default'}: "
                  f"{c['switched']:4d} of {c['paths']} switched, {c['wrong_at_end']:4d} wrong at the end; "
                  f"crossing the singular surface: {c['crossing_switched']} of {c['crossing']}; "
                  f"not converged: {c['not_converged']}; {_flags(c)}")
        c = count(designs(delta), from_home(paths), use_prev=False)
        print(f"  delta={delta:3.1f} 200 steps  the same paths started at home, q_prev=default: "
              f"{c['switched']:4d} of {c['paths']} switched, {c['wrong_at_end']:4d} wrong at the end; {_flags(c)}")
    print("paths through the singular surface (half crossing, half grazing; the crossing anywhere from the start on)")
    for delta in (0.0, 0.3):
        d = pw.Design.preset("paper-optimized", delta=delta)
        for n_steps, n_paths in ((200, 400), (2000, 100)):
            paths = crossing_paths(rng, d, n_paths // k, n_steps)
            for use_prev in (False, True):
                c = count([d], paths, use_prev=use_prev)
                print(f"  delta={delta:3.1f} {n_steps:4d} steps q_prev={'true' if use_prev else 'default'}: "
                      f"{c['switched']:4d} of {c['paths']} switched, {c['wrong_at_end']:4d} wrong at the end; "
                      f"not converged: {c['not_converged']}; {_flags(c)}")
    d = pw.Design.preset("paper-optimized")
    for use_prev in (False, True):
        path = straight_path(*EXAMPLE, 200)
        res, true = track(d, path, use_prev=use_prev)
        sw = switch_steps(d, res, true)
        first = int(np.argmax(sw)) if sw.any() else -1
        print(f"  example path, q_prev={'true' if use_prev else 'default'}: ends at {np.round(res.q[-1], 3)} "
              f"(true {np.round(true[-1], 3)}); first wrong step {first}; all converged: {bool(res.converged.all())}, "
              f"max residual {float(np.max(res.residual)):.1e}")
    print(f"  ({time.perf_counter() - t0:.1f} s)")


if __name__ == "__main__":
    main()
