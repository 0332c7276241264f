"""Feasibility of an orientation (paper §5): leg stroke, joint angles, collisions.

Three mechanical conditions decide whether an orientation belongs to the
workspace:

* **stroke**: ``stroke[0] <= d_i <= stroke[1]`` for every leg;
* **joint angles**: ``alpha_ij = 90 deg - arcsin(|n_j . A_iB_i| / |A_iB_i|) <= beta_j``,
  the angle between leg i and the normal ``n_j`` of the base (j = 1, ``n = z``) and
  of the platform (j = 2, ``n = R w``);
* **collisions** (Tsai & Lin's idea for Stewart platforms): each leg is a cylinder
  tube over ``[0, Lc]`` from A_i and a piston tube over ``[d_i - Lp, d_i]`` (ending
  at B_i), the mast a tube of radius ``mast_radius`` from O to P.  No two legs
  may touch and no leg may touch the mast.

What is exact and what is approximated: the closest distance between the tube
axes (segments) is exact (Ericson's clamped closed form, parallel segments
included).  Comparing it with the sum of radii treats each tube as a
**capsule** (a cylinder with hemispherical end caps): near the flat tube ends
this overestimates the body by at most one radius along the axis, so it is
conservative (it may flag a contact that a flat-ended tube would just miss,
never the reverse).  The joints themselves (balls at A_i, B_i, P) and the
platform disc are not bodies in this check, and a leg's own cylinder and
piston never collide with each other.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._core import feasibility as core
from .._core import single as _single
from .._core.layout import pack_limits
from .._validate import angles3_or_none, as_angles, as_vectors, pow2_scale
from ..design import Design, as_design
from ..kinematics.inverse import leg_geometry

__all__ = ["Feasibility", "feasible", "joint_angles", "segment_distance", "limits_vector"]


@dataclass(frozen=True)
class Feasibility:
    """Which conditions of §5 hold at each pose (True = the condition holds).

    Attributes
    ----------
    ok : ndarray (...,) bool
        All three conditions hold.
    stroke, joint_angle, collision : ndarray (...,) bool
        Each condition separately (``collision`` True = no collision).
    clearance : ndarray (...,), m
        Smallest surface gap between two tubes or a tube and the mast
        (negative: they interpenetrate).

    For one pose (``q`` of shape (3,)) every field is a 0-d array, whichever path made it; the
    single-state path builds each one on first access (:meth:`_single`).
    """

    ok: np.ndarray
    stroke: np.ndarray
    joint_angle: np.ndarray
    collision: np.ndarray
    clearance: np.ndarray

    @classmethod
    def _single(cls, raw: NDArray[np.float64]) -> Feasibility:
        """The result of one pose from the kernel's ``raw`` (4,) = stroke, joint angle, no collision
        (1.0 / 0.0) and the clearance; the 0-d fields are made when first read (``__getattr__``)."""
        self = object.__new__(cls)
        self.__dict__["_raw"] = raw
        return self

    def __getattr__(self, name: str) -> Any:
        # Only reached for an attribute not yet in the instance: a field of a lazy single result.
        raw = self.__dict__.get("_raw")
        k = _LAZY_FIELDS.get(name)
        if raw is None or k is None:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        if k == 4:
            v = np.array(raw[0] == 1.0 and raw[1] == 1.0 and raw[2] == 1.0)
        elif k == 3:
            v = np.array(float(raw[3]))
        else:
            v = np.array(raw[k] == 1.0)
        self.__dict__[name] = v
        return v

    def summary(self) -> dict[str, float]:
        """Fractions of poses meeting each condition (floats in [0, 1])."""
        return {k: float(np.mean(getattr(self, k))) for k in ("ok", "stroke", "joint_angle", "collision")}


#: Field name -> index in the raw single-pose result (4: ``ok``, from the three conditions).
_LAZY_FIELDS = {"stroke": 0, "joint_angle": 1, "collision": 2, "clearance": 3, "ok": 4}

#: The single-state kinematics pack of each design (``_core.single``), built on first use.
_KIN_PACKS = _single.PackCache()


def _kinematics_pack(design: Design, _: None) -> NDArray[np.float64]:
    return _single.pack_kinematics(design.packed_geometry, limits_vector(design))


def limits_vector(design: Design) -> NDArray[np.float64]:
    """The design's limits packed for the compiled kernels (layout in ``parawrist._core.layout``)."""
    return pack_limits(design.stroke, design.beta, design.cylinder_length, design.piston_length,
                       design.cylinder_outer_radius, design.piston_outer_radius, design.mast_radius)


def feasible(design: Design, q: ArrayLike) -> Feasibility:
    """Check the stroke, joint-angle and collision conditions of §5 at each pose.

    Parameters
    ----------
    design : Design
    q : array_like, shape (..., 3)
        ``[roll, pitch, yaw]``, rad.

    Returns
    -------
    Feasibility
        Boolean arrays of shape (...) and the clearance (m).
    """
    if type(design) is not Design:
        as_design(design)
    x = angles3_or_none(q)
    if x is not None:  # one pose: one compiled call, bit-identical to the batch (docs/architecture.md)
        raw = np.empty(4)
        if _single.feasible_one(x, _KIN_PACKS.get(design, None, _kinematics_pack), raw) == _single.OK:
            return Feasibility._single(raw)
    q = as_angles(q, "q")
    flat = np.ascontiguousarray(q.reshape(-1, 3))
    n = flat.shape[0]
    s = np.empty(n, dtype=np.bool_)
    a = np.empty(n, dtype=np.bool_)
    c = np.empty(n, dtype=np.bool_)
    gap = np.empty(n)
    core.feasible_batch(flat, design.packed_geometry, limits_vector(design), s, a, c, gap)
    shp = q.shape[:-1]
    return Feasibility(ok=(s & a & c).reshape(shp), stroke=s.reshape(shp), joint_angle=a.reshape(shp),
                       collision=c.reshape(shp), clearance=gap.reshape(shp))


def joint_angles(design: Design, q: ArrayLike) -> NDArray[np.float64]:
    """Angles ``alpha_ij`` between each leg and the base / platform normal (§5).

    Parameters
    ----------
    design : Design
    q : array_like, shape (..., 3), rad

    Returns
    -------
    alpha : ndarray, shape (..., 3, 2), rad
        ``alpha[..., i, 0]`` against the base normal z, ``alpha[..., i, 1]`` against
        the platform normal ``R w``; in ``[0, pi/2]``.
    """
    g = leg_geometry(design, q)
    nb = np.abs(g.s[..., 2])
    npl = np.abs(np.einsum("...ij,...j->...i", g.s, g.R[..., :, 2]))
    alpha = np.pi / 2 - np.arcsin(np.clip(np.stack([nb, npl], axis=-1), 0.0, 1.0))
    return alpha


def segment_distance(p: ArrayLike, q: ArrayLike, r: ArrayLike, s: ArrayLike) -> NDArray[np.float64]:
    """Exact closest distance between segments ``[p, q]`` and ``[r, s]``.

    Parameters
    ----------
    p, q, r, s : array_like, shape (..., 3), m

    Returns
    -------
    dist : ndarray, shape (...), m
    """
    p, q, r, s = (as_vectors(x, name) for x, name in ((p, "p"), (q, "q"), (r, "r"), (s, "s")))
    try:
        p, q, r, s = np.broadcast_arrays(p, q, r, s)
    except ValueError:
        raise ValueError(f"p, q, r, s: shapes {p.shape}, {q.shape}, {r.shape}, {s.shape} do not broadcast") from None
    out = np.empty(p.shape[:-1])
    pf, qf, rf, sf = (np.ascontiguousarray(x.reshape(-1, 3)) for x in (p, q, r, s))
    # The closed form squares coordinates: points of extreme magnitude are scaled by a power of
    # two first (exact) and the distance scaled back; the usual magnitudes take the path untouched.
    big = np.max(np.abs(np.stack([pf, qf, rf, sf])), axis=(0, 2), initial=0.0)
    scale = pow2_scale(big)
    if scale is not None:
        pf, qf, rf, sf = (np.ascontiguousarray(x / scale[:, None]) for x in (pf, qf, rf, sf))
        core.segment_distance_batch(pf, qf, rf, sf, out.reshape(-1))
        out.reshape(-1)[:] *= scale
        return out
    core.segment_distance_batch(pf, qf, rf, sf, out.reshape(-1))
    return out

