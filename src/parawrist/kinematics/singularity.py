"""Singularities of the 3-SPS-1S wrist: where the Jacobian of paper §6 loses rank.

The Jacobian of Eq. 5 (:func:`parawrist.jacobian`, ``d_dot = J w``, rows
``(b_i x s_i)^T``) is singular where ``det J = 0``.  Row i is the moment about P
of the line of leg i, so ``J`` is singular exactly when some line through P
meets (or is parallel to) all three leg lines: a rotation ``w`` about it changes
no leg length to first order.

Measure.  ``|det J| <= prod_i |b_i x s_i| <= rp^3`` (Hadamard), so
``det J / rp^3`` is a dimensionless number in ``[-1, 1]``; it is the measure used
throughout this module (:func:`singularity_measure`).

What the numbers show (verified by the tests, ``tests/test_singularity.py``):

* ``delta = 0`` (the paper's layout, all three presets).  ``det J(0, pitch, 0)``
  is zero to rounding (``|det| / rp^3 < 1e-15``) for every pitch, and ``det J``
  changes sign across ``roll = 0`` and across ``yaw = 0``: the paper's line
  ``roll = yaw = 0`` is singular, home included.  But it is **not the whole
  singular set**: ``det J`` is one scalar on the 3-D space of orientations and it
  changes sign, so its zero set is a surface.  For ``paper-optimized`` it is a
  graph ``yaw = g(roll, pitch)`` over the box ``[-0.8, 0.8]^2`` with
  ``g(0, pitch) = 0``; e.g. ``g(0.3, 0.3) = 0.04230`` rad,
  ``g(0.6, -0.5) = -0.18198`` rad, ``g(0.1, 0) = 5.5e-5`` rad (there
  ``det J(roll, 0, 0)`` is cubic in roll: ``det/rp^3 = -6.1e-5`` at roll = 0.1).
  In the plane ``roll = 0`` the only zeros are ``yaw = 0``; the line is the
  slice ``roll = 0`` of the surface, which is what a one-angle-at-a-time scan
  such as the paper's finds.
* ``delta != 0``.  The twist is a fixed rotation of the platform joints,
  ``b_i^P(delta) = Rz(delta) b_i^P(0)``, so ``J_delta(R) = J_0(R Rz(delta))`` exactly and
  the singular set moves rigidly: ``S_delta = S_0 Rz(-delta)``.  The paper's line
  becomes the curve ``R = Ry(pitch) Rz(-delta)`` (:func:`singular_line`), through
  ``(0, 0, -delta)`` instead of home.  Home is then regular, with the closed form
  (:func:`home_measure`)
  ``det J(home) / rp^3 = (3 sqrt(3) / 2) h^2 rb sin(delta) / d0^3``:
  for ``paper-optimized`` 0.0557 at ``delta = 0.05``, 0.1110 at 0.1, 0.3198 at 0.3
  (inverse condition number 0.031, 0.062, 0.182).  With ``pitch`` fixed, the
  singular point of the ``(roll, yaw)`` plane nearest to the old line
  (:func:`singular_curve`) is ``(0, -delta)`` at ``pitch = 0`` and drifts with pitch,
  not symmetrically.  ``paper-optimized``, ``delta = 0.3``:

  =======  ===================  =========
  pitch    (roll, yaw)          distance
  =======  ===================  =========
  -0.8     (-0.1066, -0.2160)   0.2408
  -0.6     (-0.0879, -0.2585)   0.2730
  -0.3     (-0.0458, -0.2915)   0.2951
   0.0     ( 0.0000, -0.3000)   0.3000
  +0.3     (+0.0429, -0.2951)   0.2982
  +0.6     (+0.0814, -0.2892)   0.3004
  +0.8     (+0.1087, -0.2955)   0.3149
  =======  ===================  =========

  (``delta = -0.3`` mirrors it: roll and yaw change sign, distances stay; for
  ``delta = 0.05`` the distances are 0.0390 at pitch -0.8, 0.0500 at 0, 0.0546 at
  +0.8.)  So the singular set leaves home by about ``|delta|`` rad of yaw.
  By the closed form, home is singular only for ``sin(delta) = 0`` (``delta = 0``
  or ``+-pi``); a twist of 120 deg is not a relabelling (leg i would join A_i to
  where B_(i+1) was), so it does not bring the singularity back.

Angles are ``[roll, pitch, yaw]`` in rad (``R = Rz(yaw) Ry(pitch) Rx(roll)``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validate import as_vectors
from ..design import Design
from ..rotations import _rotation, euler_from_matrix
from .jacobian import inverse_condition, jacobian

__all__ = [
    "singularity_measure",
    "home_measure",
    "project_to_singular",
    "find_singularities",
    "SingularSet",
    "singular_line",
    "singular_line_check",
    "SingularLineCheck",
    "singular_curve",
    "SingularCurve",
]

#: ``|det J| / rp^3`` at or below this counts as zero.  Rounding of a 3x3 determinant
#: with entries of size ``rp`` is a few ``eps * rp^3`` (~1e-16); 1e-12 leaves four
#: decades, the same margin as the FK tolerance (``NewtonOptions.tol``).
NEAR_ZERO = 1e-12

_KINDS = ("det", "inverse_condition")


def _check_design(design) -> Design:
    if not isinstance(design, Design):
        raise ValueError(f"design: expected a parawrist.Design, got {type(design).__name__}")
    return design


def _det(design: Design, q: np.ndarray) -> np.ndarray:
    """Normalised determinant of already-validated angles, (..., 3) -> (...)."""
    return np.linalg.det(jacobian(design, q)) / design.rp**3


def _positive(name: str, v, *, integer: bool = False):
    try:
        x = float(v)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected a number, got {v!r}") from exc
    if not (math.isfinite(x) and x > 0.0):
        raise ValueError(f"{name}: must be a positive finite number, got {v!r}")
    if integer:
        if x != int(x):
            raise ValueError(f"{name}: must be a positive integer, got {v!r}")
        return int(x)
    return x


def _readonly(*arrays):
    for a in arrays:
        a.setflags(write=False)


# ---------------------------------------------------------------------------- measures
def singularity_measure(design: Design, q, *, kind: str = "det") -> np.ndarray:
    """How close orientations are to a singularity of the Jacobian :func:`parawrist.jacobian`.

    Parameters
    ----------
    design : Design
    q : array_like, shape (..., 3)
        ``[roll, pitch, yaw]``, rad.
    kind : {"det", "inverse_condition"}
        ``"det"``: ``det J / rp^3``, signed, dimensionless, in ``[-1, 1]``; zero on the
        singular set and smooth, so it has sign changes to root-find on.
        ``"inverse_condition"``: ``sigma_min / sigma_max`` of J, in ``[0, 1]``
        (:func:`parawrist.inverse_condition`).

    Returns
    -------
    m : ndarray, shape (...)
    """
    _check_design(design)
    q = as_vectors(q, "q")
    if kind == "det":
        return _det(design, q)
    if kind == "inverse_condition":
        return inverse_condition(design, q)
    raise ValueError(f"kind: expected one of {_KINDS}, got {kind!r}")


def home_measure(design: Design) -> float:
    """``det J / rp^3`` at the home pose, in closed form.

    At home ``b_i x s_i = rp (h sin t_i', -h cos t_i', rb sin delta) / d0`` with
    ``t_i' = t_i + delta``, whence

        det J(home) / rp^3 = (3 sqrt(3) / 2) h^2 rb sin(delta) / d0^3,

    ``d0`` the home leg length.  Zero iff ``sin delta = 0``: with the paper's layout
    (``delta = 0``) home is singular, any other twist in ``(-pi, pi)`` but 0 makes it
    regular (dimensionless).
    """
    _check_design(design)
    return 1.5 * math.sqrt(3.0) * design.h**2 * design.rb * math.sin(design.delta) / design.home_leg_length**3


def _gradient(design: Design, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central-difference gradient of ``det J / rp^3`` w.r.t. the angles, (N, 3) -> (N, 3), 1/rad."""
    e = np.eye(3) * h
    qq = np.concatenate([q[:, None, :] + e, q[:, None, :] - e], axis=1)  # (N, 6, 3)
    D = _det(design, qq)
    return (D[:, :3] - D[:, 3:]) / (2.0 * h)


def project_to_singular(design: Design, q, *, tol: float = NEAR_ZERO, max_iter: int = 50):
    """Move orientations onto the singular surface ``det J = 0`` by Newton's method.

    The minimum-norm Newton step of the scalar equation ``D(q) = det J(q) / rp^3 = 0``,
    ``q <- q - D grad D / |grad D|^2`` (gradient by central differences, step 1e-6
    rad), moves (to first order) to the nearest point of the surface; it converges
    quadratically where the surface is crossed transversally and linearly (halving)
    at a tangential zero.  Steps are capped at 0.1 rad.

    Parameters
    ----------
    design : Design
    q : array_like, shape (..., 3), rad
        Starting orientations.
    tol : float
        Stop when ``|D| <= tol``.
    max_iter : int

    Returns
    -------
    q : ndarray, shape (..., 3), rad
        Projected orientations.
    converged : ndarray, shape (...), bool
        ``|D(q)| <= tol``.
    """
    _check_design(design)
    q = as_vectors(q, "q")
    tol = _positive("tol", tol)
    max_iter = _positive("max_iter", max_iter, integer=True)
    shape = q.shape
    x = np.array(q.reshape(-1, 3), dtype=np.float64)
    D = _det(design, x)
    active = np.abs(D) > tol
    for _ in range(max_iter):
        if not active.any():
            break
        xa = x[active]
        g = _gradient(design, xa)
        gg = np.sum(g * g, axis=1)
        ok = gg > 0.0
        step = np.where(ok[:, None], D[active][:, None] * g / np.where(ok, gg, 1.0)[:, None], 0.0)
        norm = np.linalg.norm(step, axis=1)
        step *= np.minimum(1.0, 0.1 / np.maximum(norm, 1e-300))[:, None]  # at most 0.1 rad per step
        xa = xa - step
        x[active] = xa
        Da = _det(design, xa)
        D[active] = Da
        idx = np.flatnonzero(active)
        active[idx[(np.abs(Da) <= tol) | ~ok]] = False
    return x.reshape(shape), (np.abs(D) <= tol).reshape(shape[:-1])


# ---------------------------------------------------------------------------- grid finder
@dataclass(frozen=True)
class SingularSet:
    """Singular orientations found by :func:`find_singularities`.

    Attributes
    ----------
    q : ndarray (N, 3), rad
        ``[roll, pitch, yaw]`` of points on the singular surface (read-only).
    det : ndarray (N,)
        ``det J / rp^3`` at each point (zero up to the refinement).
    inverse_condition : ndarray (N,)
        ``sigma_min / sigma_max`` of J at each point.
    axes : tuple of 3 ndarrays, rad
        The roll, pitch and yaw values of the scanned grid.
    n_sign_changes : int
        Grid edges on which ``det J`` changed sign (each refined by bisection).
    n_near_zero : int
        Grid nodes already singular (``|det J| / rp^3 <= near_zero``).
    n_tangent : int
        Points found by Newton from local minima of ``|det J|`` without a sign change.
    reason : str
        One-line summary.
    """

    q: np.ndarray
    det: np.ndarray
    inverse_condition: np.ndarray
    axes: tuple
    n_sign_changes: int
    n_near_zero: int
    n_tangent: int
    reason: str

    def __post_init__(self) -> None:
        _readonly(self.q, self.det, self.inverse_condition, *self.axes)

    def __len__(self) -> int:
        return int(self.q.shape[0])


def _axis(name: str, rng, step: float) -> np.ndarray:
    try:
        lo, hi = (float(v) for v in rng)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected (min, max) in rad, got {rng!r}") from exc
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ValueError(f"{name}: bounds must be finite, got {rng!r}")
    if lo > hi:
        raise ValueError(f"{name}: need min <= max, got {rng!r}")
    n = int(math.ceil((hi - lo) / step - 1e-9)) + 1
    return np.linspace(lo, hi, n) if n > 1 else np.array([lo])


def _bisect(design: Design, qa, qb, Da, xtol: float, max_iter: int = 80):
    """Vectorised bisection between ``qa`` and ``qb`` (M, 3) where ``D`` changes sign."""
    sa = np.sign(Da)
    for _ in range(max_iter):
        if np.max(np.abs(qb - qa), initial=0.0) <= xtol:
            break
        qm = 0.5 * (qa + qb)
        Dm = _det(design, qm)
        same = np.sign(Dm) == sa
        qa = np.where(same[:, None], qm, qa)
        qb = np.where(same[:, None], qb, qm)
    Dq_a = _det(design, qa)
    Dq_b = _det(design, qb)
    return np.where((np.abs(Dq_a) <= np.abs(Dq_b))[:, None], qa, qb)


def _dedupe(q: np.ndarray, tol: float) -> np.ndarray:
    """Indices of ``q`` (N, 3) keeping one point per cluster of max-norm diameter ``tol``."""
    if q.shape[0] < 2:
        return np.arange(q.shape[0])
    from scipy.spatial import cKDTree

    tree = cKDTree(q)
    keep = np.ones(q.shape[0], dtype=bool)
    for i, j in sorted(tree.query_pairs(tol, p=np.inf)):
        if keep[i] and keep[j]:
            keep[j] = False
    return np.flatnonzero(keep)


def find_singularities(
    design: Design,
    *,
    roll_range=(-0.8, 0.8),
    pitch_range=(-0.8, 0.8),
    yaw_range=(-0.8, 0.8),
    step: float = 0.05,
    near_zero: float = NEAR_ZERO,
    tangent: bool = True,
    xtol: float = 1e-14,
    dedupe: float = 1e-9,
    chunk: int = 1 << 16,
    max_grid_points: int = 20_000_000,
) -> SingularSet:
    """Points of the singular surface ``det J = 0`` inside an Euler-angle box.

    ``det J / rp^3`` is evaluated on a regular grid (vectorised, ``chunk`` poses at a
    time).  Every grid edge (along roll, pitch or yaw) whose two ends have opposite
    signs is bisected to ``xtol`` rad: the result lies on the surface where it
    crosses that edge, so a surface yields points spaced about ``step`` apart.  Grid
    nodes with ``|det J| / rp^3 <= near_zero`` are singular already and kept as they
    are (on the paper's line with ``delta = 0`` every node ``(0, pitch, 0)`` is one).
    With ``tangent``, nodes where ``|det J|`` has a strict local minimum without a
    neighbouring sign change (a surface touched, not crossed) are polished by
    :func:`project_to_singular` and kept if they reach ``near_zero`` inside the box.
    Points closer than ``dedupe`` rad (max-norm) are merged.

    Parameters
    ----------
    design : Design
    roll_range, pitch_range, yaw_range : (float, float), rad
        Closed bounds of the box; ``min == max`` scans a plane.
    step : float, rad
        Largest grid spacing (each axis is divided evenly).
    near_zero : float
        Threshold on ``|det J| / rp^3`` for a node to count as singular.
    tangent : bool
        Also look for tangential zeros (see above).
    xtol : float, rad
        Bisection tolerance along an edge.
    dedupe : float, rad
    chunk : int
        Poses per vectorised evaluation (memory ~ ``chunk`` * 1 kB).
    max_grid_points : int
        Refuse larger grids (they would take minutes).

    Returns
    -------
    SingularSet
        ``q`` (N, 3) rad, ``det`` (N,), ``inverse_condition`` (N,), sorted by pitch,
        then yaw, then roll.
    """
    _check_design(design)
    step = _positive("step", step)
    near_zero = _positive("near_zero", near_zero)
    xtol = _positive("xtol", xtol)
    dedupe = _positive("dedupe", dedupe)
    chunk = _positive("chunk", chunk, integer=True)
    axes = (_axis("roll_range", roll_range, step), _axis("pitch_range", pitch_range, step),
            _axis("yaw_range", yaw_range, step))
    shape = tuple(a.size for a in axes)
    n_total = int(np.prod(shape))
    if n_total > max_grid_points:
        raise ValueError(
            f"step: a grid of {shape} = {n_total} poses exceeds max_grid_points = {max_grid_points}; "
            "use a larger step or a smaller box"
        )
    r, p, y = axes

    # det J / rp^3 on the grid, a slab of roll values at a time.
    D = np.empty(shape)
    slab = max(1, chunk // (shape[1] * shape[2]))
    for i0 in range(0, shape[0], slab):
        i1 = min(shape[0], i0 + slab)
        g = np.stack(np.meshgrid(r[i0:i1], p, y, indexing="ij"), axis=-1)
        D[i0:i1] = _det(design, g)

    def node(idx):
        return np.stack([r[idx[0]], p[idx[1]], y[idx[2]]], axis=-1)

    zero = np.abs(D) <= near_zero
    found = [node(np.nonzero(zero))]
    n_zero = int(zero.sum())

    # Sign changes along each axis, neither end already zero.
    n_sign = 0
    crossed = np.zeros(shape, dtype=bool)
    for ax in range(3):
        if shape[ax] < 2:
            continue
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[ax] = slice(0, -1)
        hi[ax] = slice(1, None)
        lo, hi = tuple(lo), tuple(hi)
        ch = (D[lo] * D[hi] < 0.0) & ~zero[lo] & ~zero[hi]
        crossed[lo] |= ch
        crossed[hi] |= ch
        ia = np.nonzero(ch)
        if ia[0].size == 0:
            continue
        ib = list(ia)
        ib[ax] = ib[ax] + 1
        qa, qb = node(ia), node(tuple(ib))
        n_sign += qa.shape[0]
        for k0 in range(0, qa.shape[0], chunk):
            sl = slice(k0, k0 + chunk)
            found.append(_bisect(design, qa[sl], qb[sl], D[ia][sl], xtol))

    # Tangential zeros: strict local minima of |D| with no sign change around them.
    n_tan = 0
    if tangent:
        A = np.abs(D)
        pad = np.pad(A, 1, mode="constant", constant_values=np.inf)
        is_min = ~zero & ~crossed
        for ax in range(3):
            for sh in (-1, 1):
                nb = [slice(1, -1)] * 3
                nb[ax] = slice(1 + sh, pad.shape[ax] - 1 + sh)
                is_min &= A < pad[tuple(nb)]
        is_min &= A < 0.5  # a dip below half the Hadamard bound, not a regular maximum region
        seeds = node(np.nonzero(is_min))
        if seeds.shape[0]:
            qs, ok = project_to_singular(design, seeds, tol=near_zero)
            box_lo = np.array([a[0] for a in axes]) - 1e-12
            box_hi = np.array([a[-1] for a in axes]) + 1e-12
            ok &= np.all((qs >= box_lo) & (qs <= box_hi), axis=1)
            found.append(qs[ok])
            n_tan = int(ok.sum())

    q = np.concatenate(found, axis=0) if found else np.zeros((0, 3))
    q = q[_dedupe(q, dedupe)]
    order = np.lexsort((q[:, 0], q[:, 2], q[:, 1]))
    q = np.ascontiguousarray(q[order])
    det = _det(design, q) if q.shape[0] else np.zeros(0)
    ic = inverse_condition(design, q) if q.shape[0] else np.zeros(0)
    reason = (
        f"{q.shape[0]} singular points on a {shape[0]}x{shape[1]}x{shape[2]} grid: "
        f"{n_sign} sign changes, {n_zero} singular nodes, {n_tan} tangential zeros"
    )
    return SingularSet(
        q=q, det=np.asarray(det, dtype=float), inverse_condition=np.asarray(ic, dtype=float),
        axes=tuple(np.array(a) for a in axes), n_sign_changes=n_sign, n_near_zero=n_zero,
        n_tangent=n_tan, reason=reason,
    )


# ---------------------------------------------------------------------------- the paper's line
def _pitch_values(pitch) -> np.ndarray:
    try:
        pitch = np.asarray(pitch, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"pitch: expected numbers, got {type(pitch).__name__}") from exc
    if not np.all(np.isfinite(pitch)):
        raise ValueError("pitch: contains a non-finite value")
    return pitch


def singular_line(design: Design, pitch) -> np.ndarray:
    """The paper's singular line carried to the design's twist: ``R = Ry(pitch) Rz(-delta)``.

    For ``delta = 0`` these are the orientations ``(0, pitch, 0)``, the paper's
    line.  Because ``J_delta(R) = J_0(R Rz(delta))`` (the twist rotates the platform
    joints by ``Rz(delta)``), the same platform-joint positions, hence the same singularity,
    are reached by ``R = Ry(pitch) Rz(-delta)`` for any delta: every returned pose
    has ``det J = 0`` exactly (up to rounding).

    Parameters
    ----------
    design : Design
    pitch : array_like, shape (...), rad
        Parameter of the line (the pitch of the ``delta = 0`` line).

    Returns
    -------
    q : ndarray, shape (..., 3), rad
        ``[roll, pitch, yaw]`` of the singular orientations.
    """
    _check_design(design)
    pitch = _pitch_values(pitch)
    zeros = np.zeros(pitch.shape)
    Ry = _rotation(np.stack([zeros, pitch, zeros], axis=-1))
    Rz = _rotation(np.array([0.0, 0.0, -design.delta]))
    return euler_from_matrix(Ry @ Rz)


@dataclass(frozen=True)
class SingularLineCheck:
    """Whether the line ``roll = yaw = 0`` is singular, pitch by pitch (:func:`singular_line_check`).

    Attributes (shape ``(n,)`` each; ``det_*`` are ``det J / rp^3``)
    -------------------------------------------------------------------
    pitch : rad
    det_on_line : at ``(0, pitch, 0)``
    det_roll_plus, det_roll_minus : at ``(+-offset, pitch, 0)``
    det_yaw_plus, det_yaw_minus : at ``(0, pitch, +-offset)``
    singular : bool, ``|det_on_line| <= near_zero``
    roll_sign_change, yaw_sign_change : bool, ``det`` has opposite signs on the two sides
    offset : float, rad
    """

    pitch: np.ndarray
    det_on_line: np.ndarray
    det_roll_plus: np.ndarray
    det_roll_minus: np.ndarray
    det_yaw_plus: np.ndarray
    det_yaw_minus: np.ndarray
    singular: np.ndarray
    roll_sign_change: np.ndarray
    yaw_sign_change: np.ndarray
    offset: float

    def __post_init__(self) -> None:
        _readonly(self.pitch, self.det_on_line, self.det_roll_plus, self.det_roll_minus, self.det_yaw_plus,
                  self.det_yaw_minus, self.singular, self.roll_sign_change, self.yaw_sign_change)

    @property
    def max_deviation(self) -> float:
        """``max |det J(0, pitch, 0)| / rp^3`` over the pitches: 0 (to rounding) iff the line is singular."""
        return float(np.max(np.abs(self.det_on_line), initial=0.0))

    @property
    def all_singular(self) -> bool:
        """The line is singular at every pitch and ``det`` changes sign across it in roll and yaw."""
        return bool(np.all(self.singular & self.roll_sign_change & self.yaw_sign_change))


def singular_line_check(design: Design, pitch, *, offset: float = 1e-3, near_zero: float = NEAR_ZERO):
    """Test the paper's claim that ``roll = yaw = 0`` is singular for every pitch.

    Evaluates ``det J / rp^3`` on the line and at ``+-offset`` in roll and in yaw.
    For ``delta = 0`` (all presets) ``|det|`` on the line is ~1e-17 and the sign flips
    both ways (across roll the change is weak near pitch 0, where
    ``det J(roll, 0, 0)`` is cubic in roll: ``+-6e-11`` at ``offset = 1e-3`` for
    ``paper-optimized``).  For ``delta != 0`` the line is not singular
    (``det J(home) = home_measure(design)``).

    Parameters
    ----------
    design : Design
    pitch : array_like, shape (n,) or scalar, rad
    offset : float, rad
    near_zero : float

    Returns
    -------
    SingularLineCheck
    """
    _check_design(design)
    pitch = np.atleast_1d(_pitch_values(pitch)).ravel()
    offset = _positive("offset", offset)
    near_zero = _positive("near_zero", near_zero)
    z = np.zeros_like(pitch)
    o = np.full_like(pitch, offset)

    def det(r, yv):
        return _det(design, np.stack([r, pitch, yv], axis=-1))

    d0 = det(z, z)
    rp_, rm_ = det(o, z), det(-o, z)
    yp_, ym_ = det(z, o), det(z, -o)
    return SingularLineCheck(
        pitch=pitch, det_on_line=d0, det_roll_plus=rp_, det_roll_minus=rm_, det_yaw_plus=yp_,
        det_yaw_minus=ym_, singular=np.abs(d0) <= near_zero, roll_sign_change=rp_ * rm_ < 0.0,
        yaw_sign_change=yp_ * ym_ < 0.0, offset=offset,
    )


# ---------------------------------------------------------------------------- the moving line
@dataclass(frozen=True)
class SingularCurve:
    """For each pitch, the singular orientation with that pitch nearest to ``roll = yaw = 0``.

    Attributes
    ----------
    pitch : ndarray (n,), rad
    q : ndarray (n, 3), rad
        ``[roll, pitch, yaw]`` of the nearest singular point (NaN where none was found).
    distance : ndarray (n,), rad
        ``hypot(roll, yaw)`` (``inf`` where none was found within the search radius).
    det : ndarray (n,)
        ``det J / rp^3`` at ``q`` (NaN where none was found).
    found : ndarray (n,) bool
    """

    pitch: np.ndarray
    q: np.ndarray
    distance: np.ndarray
    det: np.ndarray
    found: np.ndarray

    def __post_init__(self) -> None:
        _readonly(self.pitch, self.q, self.distance, self.det, self.found)


def _ray_crossing(design: Design, pitch, theta, rho, D0, near_zero):
    """First radius where ``D`` leaves the sign of ``D0`` along rays ``theta`` (M, K) at ``pitch`` (M,).

    ``rho`` (R,) is the radial grid (starting at 0).  Returns ``(M, K)`` radii, ``inf`` if none.
    """
    M, K = theta.shape
    c, s = np.cos(theta)[..., None], np.sin(theta)[..., None]
    pit = np.broadcast_to(pitch[:, None, None], (M, K, rho.size))
    q = np.stack([c * rho, pit, s * rho], axis=-1)  # (M, K, R, 3)
    D = _det(design, q)
    s0 = np.sign(D0)[:, None, None]
    left = (np.sign(D) != s0) | (np.abs(D) <= near_zero)
    left[..., 0] = False
    any_left = left.any(axis=-1)
    j = np.argmax(left, axis=-1)  # first crossing index (>= 1 where any_left)
    j = np.where(any_left, j, 1)
    lo = rho[j - 1].copy()
    hi = rho[j].copy()
    pm = np.broadcast_to(pitch[:, None], (M, K))
    sgn = np.broadcast_to(np.sign(D0)[:, None], (M, K))
    for _ in range(60):
        if np.max(hi - lo, initial=0.0) <= 1e-15:
            break
        mid = 0.5 * (lo + hi)
        Dm = _det(design, np.stack([np.cos(theta) * mid, pm, np.sin(theta) * mid], axis=-1))
        inside = np.sign(Dm) == sgn
        lo = np.where(inside, mid, lo)
        hi = np.where(inside, hi, mid)
    return np.where(any_left, hi, np.inf)


def singular_curve(
    design: Design,
    pitch,
    *,
    radius: float = 1.2,
    n_directions: int = 180,
    n_radii: int = 120,
    near_zero: float = NEAR_ZERO,
) -> SingularCurve:
    """How the singular line moves with the twist: the nearest singular ``(roll, yaw)`` per pitch.

    For each pitch, the singular point of the plane ``pitch = const`` nearest (in
    ``hypot(roll, yaw)``) to the paper's line ``roll = yaw = 0``.  It is found as the
    minimum over ray directions ``theta`` of the first radius where
    ``det J / rp^3`` changes sign along ``(rho cos theta, pitch, rho sin theta)``:
    ``n_directions`` rays, each scanned on ``n_radii`` radii up to ``radius`` and
    bisected to 1e-15 rad, then three refinements of 33 rays each around the best
    direction (the distance is quadratic in the direction error, so it is exact to
    ~1e-12 rad).  A zero touched without a sign change is not seen.

    For ``delta = 0`` the distance is 0 at every pitch (the line itself).  For
    ``paper-optimized`` with ``delta = 0.3`` it is 0.3000 rad at pitch 0, at
    ``(roll, yaw) = (0, -0.3000)``, and 0.2730 rad at ``(-0.0879, -0.2585)`` for pitch
    -0.6 (the module docstring has a table).

    Parameters
    ----------
    design : Design
    pitch : array_like, shape (n,) or scalar, rad
    radius : float, rad
        Search radius in the ``(roll, yaw)`` plane; the default covers twists
        ``|delta|`` up to about 1 rad (the distance is about ``|delta|``).
    n_directions, n_radii : int
    near_zero : float
        ``|det J| / rp^3`` below this counts as singular (also at the line itself).

    Returns
    -------
    SingularCurve
    """
    _check_design(design)
    pitch = np.atleast_1d(_pitch_values(pitch)).ravel()
    radius = _positive("radius", radius)
    n_directions = _positive("n_directions", n_directions, integer=True)
    n_radii = _positive("n_radii", n_radii, integer=True)
    near_zero = _positive("near_zero", near_zero)
    n = pitch.size
    zeros = np.zeros(n)
    D0 = _det(design, np.stack([zeros, pitch, zeros], axis=-1))
    on_line = np.abs(D0) <= near_zero
    rho = np.linspace(0.0, radius, n_radii + 1)
    theta0 = np.linspace(-np.pi, np.pi, n_directions, endpoint=False)
    rr = np.linspace(0.0, 1.0, 129)
    best_t = np.zeros(n)
    best_d = np.zeros(n)
    for m in range(n):  # one slice at a time keeps the memory at ~n_directions * n_radii poses
        if on_line[m]:
            continue
        pm, dm = pitch[m : m + 1], D0[m : m + 1]
        dist = _ray_crossing(design, pm, theta0[None, :], rho, dm, near_zero)[0]
        k = int(np.argmin(dist))
        t, d = theta0[k], dist[k]
        if not np.isfinite(d):
            best_d[m] = np.inf
            continue
        half = 1.5 * np.pi / n_directions
        for _ in range(3):
            fine = t + np.linspace(-half, half, 33)
            r_m = rr * min(radius, 1.25 * d + 1e-6)
            d_f = _ray_crossing(design, pm, fine[None, :], r_m, dm, near_zero)[0]
            kk = int(np.argmin(d_f))
            if d_f[kk] < d:
                t, d = fine[kk], d_f[kk]
            half /= 16.0
        best_t[m], best_d[m] = t, d

    found = np.isfinite(best_d)
    roll = np.where(found, best_d * np.cos(best_t), np.nan)
    yaw = np.where(found, best_d * np.sin(best_t), np.nan)
    q = np.stack([roll, pitch, yaw], axis=-1)
    det = np.full(n, np.nan)
    if found.any():
        det[found] = _det(design, q[found])
    return SingularCurve(pitch=pitch, q=q, distance=np.where(found, best_d, np.inf), det=det, found=found)
