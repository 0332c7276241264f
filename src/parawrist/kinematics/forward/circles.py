"""The circles C_i on which the platform joints can lie, shared by the all-modes solvers (§4.1).

Sphere S_p (centre P, radius rp) meets sphere S_i (centre A_i, radius d_i) in the circle C_i of
possible positions of B_i.  With ``e_i = R b_i^P / rp`` (unit vectors from P towards B_i), leg i
reads ``e_i . u_i = k_i`` with ``u_i = p - a_i`` and ``k_i = (d_i^2 - |u_i|^2 - rp^2) / (2 rp)``:
``e_i`` lies on a circle of the unit sphere with centre ``kappa_i u_hat_i``, ``kappa_i = k_i / |u_i|``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ...design import Design

__all__ = ["circles", "platform_rotation"]


def circles(design: Design, legs: NDArray[np.float64], order: Sequence[int] = (0, 1, 2)) -> tuple[NDArray[np.float64], ...]:
    """Circles C_i on the unit sphere: centre ``kappa_i u_hat_i``, radius rho_i, basis (f_i, g_i).

    ``legs`` (N, 3) m; ``order`` relabels the legs cyclically (leg ``order[0]`` plays the role of
    leg 1, ...).  Returns ``(uh (3, 3), kappa (N, 3), rho (N, 3), f (3, 3), g (3, 3))``; ``rho`` is 0
    where a leg cannot reach the platform sphere (``|kappa| > 1``).
    """
    order = list(order)
    legs = legs[:, order]
    u = (design.p - design.a)[order]  # (3, 3)
    nu = np.linalg.norm(u, axis=1)
    uh = u / nu[:, None]
    k = (legs**2 - nu**2 - design.rp**2) / (2.0 * design.rp)  # (N, 3)
    kappa = k / nu
    z = np.array([0.0, 0.0, 1.0])
    f = np.cross(z, uh)
    f /= np.linalg.norm(f, axis=1)[:, None]
    g = np.cross(uh, f)
    rho = np.sqrt(np.clip(1.0 - kappa**2, 0.0, None))
    return uh, kappa, rho, f, g


def platform_rotation(design: Design, e1: NDArray[np.float64], e2: NDArray[np.float64],
                      order: Sequence[int] = (0, 1, 2)) -> NDArray[np.float64]:
    """The rotation nearest to mapping the platform directions of legs ``order[0], order[1]`` to ``e1, e2``.

    ``e1, e2`` (..., 3) unit vectors from P towards the two joints; R maps ``(v1, v2, w)`` to
    ``(e1, e2, e1 x e2 / sin 120 deg)`` and is projected onto SO(3) (the candidate is only
    approximately orthogonal).  Returns (..., 3, 3).
    """
    v = design.b[list(order)] / design.rp  # cyclic relabelling keeps v1 x v2 = sin(120 deg) w
    V = np.stack([v[0], v[1], np.array([0.0, 0.0, 1.0])], axis=1)
    n3 = np.cross(e1, e2) / np.sin(2.0 * np.pi / 3.0)
    Rc = np.stack([e1, e2, n3], axis=-1) @ np.linalg.inv(V)
    U, _, Vt = np.linalg.svd(Rc)
    dets = np.linalg.det(U @ Vt)
    U[..., :, 2] *= dets[..., None]
    return U @ Vt
