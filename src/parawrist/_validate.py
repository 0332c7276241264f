"""Small input checks shared by the public functions (internal)."""

from __future__ import annotations

import numpy as np


def as_vectors(x, name: str, last: int = 3) -> np.ndarray:
    """Return ``x`` as a float64 array of shape ``(..., last)``; raise ``ValueError`` otherwise.

    Rejects non-numeric input, a wrong trailing dimension and non-finite values,
    naming ``name`` in the message.
    """
    if np.iscomplexobj(x):
        raise ValueError(f"{name}: expected real numbers, got complex values")
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected numbers, got {type(x).__name__}") from exc
    if arr.ndim == 0 or arr.shape[-1] != last:
        raise ValueError(f"{name}: expected an array of shape (..., {last}), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"{name}: contains a non-finite value at index {tuple(int(i) for i in bad)}")
    return arr
