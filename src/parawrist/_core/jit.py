"""The JIT options every compiled kernel uses (internal).

``cache=True`` writes the compiled code next to the sources, so only the first import of a
fresh install pays the compilation; ``nogil=True`` lets the chunked thread runners use both
cores; ``fastmath=False`` keeps IEEE semantics (the identities the tests check hold to 1e-15).
"""

from __future__ import annotations

from typing import TypedDict

import numba as nb


class _JitOptions(TypedDict):
    """The keyword arguments :data:`JIT` passes to ``numba.njit`` (typed so the stubs accept them)."""

    cache: bool
    nogil: bool
    fastmath: bool


JIT: _JitOptions = dict(cache=True, nogil=True, fastmath=False)

njit = nb.njit(**JIT)
njit_inline = nb.njit(inline="always", **JIT)

__all__ = ["JIT", "njit", "njit_inline"]
