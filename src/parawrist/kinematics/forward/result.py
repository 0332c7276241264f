"""Result objects and solver settings shared by the forward-kinematics methods."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from ..._core.layout import pack_newton
from ..._validate import freeze, integer, real_number
from ...tolerances import LEG_TOL, SINGULAR_DET

__all__ = ["FKResult", "NewtonOptions", "AssemblyModes"]


@dataclass(frozen=True)
class NewtonOptions:
    """Settings of the Newton-Raphson solver on SO(3).

    tol : float, m
        Converged when every leg-length residual is below this (default
        :data:`parawrist.tolerances.LEG_TOL`, 1e-12 m).
    max_iter : int
        Newton / Levenberg-Marquardt trials per solve.
    max_step : float, rad
        Largest rotation of one step; keeps a tracking solve on its own branch.
    sing_tol : float
        Below ``|det J| / rp^3 < sing_tol`` a Newton step is ill-posed and the
        solver takes damped (Levenberg-Marquardt) steps instead (default
        :data:`parawrist.tolerances.SINGULAR_DET`, 1e-9).
    mu0 : float
        Initial damping, relative to ``rp^2``.
    fallback : bool
        If a local solve fails, take the assembly mode nearest the guess among
        all modes (:func:`parawrist.fk_all`).
    """

    tol: float = LEG_TOL
    max_iter: int = 50
    max_step: float = 0.5
    sing_tol: float = SINGULAR_DET
    mu0: float = 1e-6
    fallback: bool = True

    def __post_init__(self) -> None:
        for name in ("tol", "max_step", "sing_tol", "mu0"):
            real_number(name, getattr(self, name), positive=True)
        integer("max_iter", self.max_iter, 1)
        if not isinstance(self.fallback, (bool, np.bool_)):
            raise TypeError(f"fallback: expected True or False, got {self.fallback!r}")

    @cached_property
    def packed(self) -> NDArray[np.float64]:
        """The options as the read-only pack every Newton kernel takes (``_core.layout``)."""
        return pack_newton(self.tol, self.max_iter, self.max_step, self.sing_tol, self.mu0)


@dataclass(frozen=True)
class FKResult:
    """Forward-kinematics solution of a batch of leg sets.

    Attributes
    ----------
    q : ndarray (..., 3), rad
        ``[roll, pitch, yaw]``; roll and yaw unwrapped towards the guess.
    converged : ndarray (...,) bool
        True where the leg residual is below the tolerance.
    iterations : ndarray (...,) int
        Newton trials of the local solve (the fallback's work is not counted).
    residual : ndarray (...,), m
        Max-norm of ``ik(q) - legs``.
    fallback : ndarray (...,) bool
        True where the local solve failed and the nearest of all modes was taken.
    reason : str
        A one-line summary: ``"converged"`` or what went wrong.
    ambiguous : ndarray (...,) bool
        :func:`parawrist.fk_track`: True at a step where another assembly mode of the same
        legs may lie within reach of the step (a few step lengths, near ``det J = 0``), so the
        leg lengths alone could have put the track on another branch.  :func:`parawrist.fk`
        solves each leg set alone and never looks for other modes: always False there (use
        :func:`parawrist.fk_all` for all modes).

    For one pose (``legs`` of shape (3,)) the status fields are NumPy scalars (``np.bool_``,
    ``np.int64``, ``np.float64``): immutable, of shape ``()`` and with the array methods
    (``.all()``, ``.max()``, ...), whichever path (compiled single solve, batch, fallback)
    produced them.  Every array is read-only.
    """

    q: np.ndarray
    converged: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray
    fallback: np.ndarray
    reason: str
    ambiguous: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.ambiguous is None:  # not computed: False everywhere, the shape of `converged`
            conv = self.converged
            object.__setattr__(self, "ambiguous", np.zeros(conv.shape, dtype=np.bool_)
                               if isinstance(conv, np.ndarray) else np.False_)
        freeze(self.q, *(a for a in (self.converged, self.iterations, self.residual, self.fallback, self.ambiguous)
                         if isinstance(a, np.ndarray)))

    @classmethod
    def _single(cls, q: NDArray[np.float64], iterations: int, residual: float) -> FKResult:
        """A converged single solve, built without the per-field checks (hot path of ``fk``).

        ``q`` (3,) rad, a fresh array (made read-only here), ``iterations`` the Newton trials and
        ``residual`` the max-norm leg residual, m.  The fields have the types the batched path
        gives one pose: ``q`` a read-only (3,) array, the status fields NumPy scalars.  Only the
        three that vary are written into the instance dict; ``converged``, ``fallback``,
        ``reason`` and ``ambiguous``, the same for every converged single solve, are read from
        the class (:data:`_SINGLE_CONSTANTS`; the checked constructor always writes all seven).
        Writing the dict entries one by one is the cheapest: replacing the dict, or making the
        fields lazily, costs more once a field is read.
        """
        # write=False, passed by position (NumPy accepts it; its stubs say keyword): half the cost
        q.setflags(False)  # type: ignore[call-arg]
        self = _new(cls)
        d = self.__dict__
        d["q"] = q
        d["iterations"] = _INT64[iterations] if iterations < _N_INT64 else np.int64(iterations)
        d["residual"] = _f64(residual)
        return self


#: The fields every converged single solve shares, as class attributes of FKResult: an instance
#: made by ``FKResult._single`` has no entry of its own for them, and reads these (each the
#: value the checked path gives one converged pose).  A result built by the constructor has its
#: own entries, which shadow them.
_SINGLE_CONSTANTS = {"converged": np.True_, "fallback": np.False_, "reason": "converged", "ambiguous": np.False_}
for _name, _value in _SINGLE_CONSTANTS.items():
    setattr(FKResult, _name, _value)
del _name, _value

_new = object.__new__
_f64 = np.float64  # bound once: looking it up in the module is a fifth of what making the scalar costs

#: NumPy scalars of the usual iteration counts, made once (a fresh np.int64 costs about 7 % of a solve).
_N_INT64 = 64
_INT64 = tuple(np.int64(k) for k in range(_N_INT64))


@dataclass(frozen=True)
class AssemblyModes:
    """All real assembly modes of a batch of leg sets, padded to the 8 a wrist can have.

    Attributes
    ----------
    q : ndarray (N, 8, 3), rad
        Modes, sorted by yaw then pitch then roll; rows past ``count`` are zero.
    count : ndarray (N,) int
        Number of real modes of each leg set (0 if it cannot be assembled).
    valid : ndarray (N, 8) bool
        ``valid[k, j] = j < count[k]``.
    residual : ndarray (N, 8), m
        Max-norm leg residual of each mode (0 for padding).
    """

    q: np.ndarray
    count: np.ndarray
    valid: np.ndarray
    residual: np.ndarray

    def modes(self, k: int) -> NDArray[np.float64]:
        """The real modes of leg set ``k``, ``(count[k], 3)`` rad."""
        return self.q[k, : self.count[k]].copy()
