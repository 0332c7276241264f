"""Argument checks shared by the dynamics, the simulators and the controllers (internal).

Each names the offending argument in a one-line ``ValueError``/``TypeError`` and gives the
accepted range (the bounds, with their reasons, are in :mod:`parawrist.tolerances`).  They are
cheap on the single-state paths: one pass over a ``(3,)`` array each.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from .._validate import as_vectors, real_number

__all__ = ["vectors", "number"]


def vectors(x: npt.ArrayLike, name: str, bound: float | None = None, unit: str = "") -> npt.NDArray[np.float64]:
    """``x`` as a finite float64 ``(..., 3)`` array with ``|x| <= bound`` (if given); else ``ValueError``."""
    arr = as_vectors(x, name)
    if bound is not None and arr.size:
        if arr.ndim == 1:  # one state: plain floats are 3x cheaper than two NumPy reductions
            v = arr.tolist()
            big = max(max(v), -min(v))
        else:
            big = float(np.abs(arr).max())
        if not big <= bound:
            raise ValueError(f"{name}: |values| must be at most {bound:g} {unit}, got {big:g} {unit}".rstrip())
    return arr


def number(name: str, v: Any, *, lo: float | None = None, hi: float | None = None, positive: bool = False,
           unit: str = "") -> float:
    """``v`` as a finite float (not a bool, string or complex), ``> 0`` if ``positive``, in ``[lo, hi]``;
    else ``ValueError`` naming ``name``."""
    x = real_number(name, v, positive=positive)
    u = f" {unit}" if unit else ""
    if lo is not None and x < lo:
        raise ValueError(f"{name}: must be >= {lo:g}{u}, got {x:g}")
    if hi is not None and x > hi:
        raise ValueError(f"{name}: must be <= {hi:g}{u}, got {x:g}")
    return x
