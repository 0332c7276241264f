"""Result objects and solver settings shared by the forward-kinematics methods."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["FKResult", "NewtonOptions", "AssemblyModes"]


@dataclass(frozen=True)
class NewtonOptions:
    """Settings of the Newton-Raphson solver on SO(3).

    tol : float, m
        Converged when every leg-length residual is below this (default 1e-12 m,
        about 10^4 machine epsilons of a 0.25 m leg).
    max_iter : int
        Newton / Levenberg-Marquardt trials per solve.
    max_step : float, rad
        Largest rotation of one step; keeps a tracking solve on its own branch.
    sing_tol : float
        Below ``|det J| / rp^3 < sing_tol`` a Newton step is ill-posed and the
        solver takes damped (Levenberg-Marquardt) steps instead.
    mu0 : float
        Initial damping, relative to ``rp^2``.
    fallback : bool
        If a local solve fails, take the assembly mode nearest the guess among
        all modes (:func:`parawrist.fk_all`).
    """

    tol: float = 1e-12
    max_iter: int = 50
    max_step: float = 0.5
    sing_tol: float = 1e-9
    mu0: float = 1e-6
    fallback: bool = True

    @property
    def packed(self) -> np.ndarray:
        """[tol, max_iter, max_step, sing_tol, mu0] for the compiled kernels (cached, read-only)."""
        return self._packed

    def __post_init__(self) -> None:
        for name in ("tol", "max_step", "sing_tol", "mu0"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise ValueError(f"{name}: must be a positive finite number, got {v!r}")
        if not (isinstance(self.max_iter, (int, np.integer)) and self.max_iter >= 1):
            raise ValueError(f"max_iter: must be a positive integer, got {self.max_iter!r}")
        packed = np.array([self.tol, self.max_iter, self.max_step, self.sing_tol, self.mu0], dtype=np.float64)
        packed.setflags(write=False)
        object.__setattr__(self, "_packed", packed)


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
    """

    q: np.ndarray
    converged: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray
    fallback: np.ndarray
    reason: str

    def __post_init__(self) -> None:
        for name in ("q", "converged", "iterations", "residual", "fallback"):
            getattr(self, name).setflags(write=False)

    @classmethod
    def _single(cls, q: np.ndarray, iterations: int, residual: float) -> "FKResult":
        """A converged single solve, built without the per-field checks (hot path of ``fk``).

        ``q`` is a read-only (3,) array; the status fields are immutable scalars
        (``converged`` and ``fallback`` NumPy booleans, ``iterations`` int, ``residual`` float).
        """
        self = object.__new__(cls)
        object.__setattr__(self, "__dict__", {"q": q, "converged": np.True_, "iterations": iterations,
                                              "residual": residual, "fallback": np.False_, "reason": "converged"})
        return self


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

    def modes(self, k: int) -> np.ndarray:
        """The real modes of leg set ``k``, ``(count[k], 3)`` rad."""
        return self.q[k, : self.count[k]].copy()
