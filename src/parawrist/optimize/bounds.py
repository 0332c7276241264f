"""The search box of the optimisers: bounds on h, r_b, r_p (m) and the platform twist delta (rad)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..design import Design

__all__ = ["Bounds", "GA_BOUNDS", "NSGA2_BOUNDS"]


def _pair(name: str, v, *, positive: bool) -> tuple[float, float]:
    try:
        lo, hi = (float(x) for x in v)
    except (TypeError, ValueError):
        raise ValueError(f"bounds.{name}: expected two numbers (low, high), got {v!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ValueError(f"bounds.{name}: must be finite, got ({lo}, {hi})")
    if not lo < hi:
        raise ValueError(f"bounds.{name}: need low < high, got ({lo}, {hi})")
    if positive and lo <= 0.0:
        raise ValueError(f"bounds.{name}: lengths must be positive (m), got low = {lo}")
    if not positive and not (-math.pi <= lo and hi <= math.pi):
        raise ValueError(f"bounds.{name}: the twist must lie in [-pi, pi] rad, got ({lo}, {hi})")
    return lo, hi


@dataclass(frozen=True)
class Bounds:
    """Lower and upper bound of each design variable.

    Attributes
    ----------
    h, rb, rp : (float, float), m
    delta : (float, float), rad
        Platform twist offset (the GA of the paper keeps it fixed; NSGA-II searches it).

    The defaults, h in [0.15, 0.35] m and r_b, r_p in [0.05, 0.25] m, bracket the
    paper's designs; with the default stroke [0.170, 0.330] m about 80 % of that
    box (delta = 0) has its home pose inside the stroke (the rest is invalid and
    penalised by the GA).
    """

    h: tuple[float, float] = (0.15, 0.35)
    rb: tuple[float, float] = (0.05, 0.25)
    rp: tuple[float, float] = (0.05, 0.25)
    delta: tuple[float, float] = (-math.radians(60.0), math.radians(60.0))

    def __post_init__(self) -> None:
        for name in ("h", "rb", "rp"):
            object.__setattr__(self, name, _pair(name, getattr(self, name), positive=True))
        object.__setattr__(self, "delta", _pair("delta", self.delta, positive=False))

    @classmethod
    def coerce(cls, b) -> Bounds:
        """A :class:`Bounds` from itself, None (defaults) or a mapping ``{"h": (lo, hi), ...}``."""
        if b is None:
            return cls()
        if isinstance(b, cls):
            return b
        if isinstance(b, dict):
            unknown = set(b) - {"h", "rb", "rp", "delta"}
            if unknown:
                raise ValueError(f"bounds: unknown variable(s) {sorted(unknown)}; use h, rb, rp, delta")
            return cls(**b)
        raise ValueError(f"bounds: expected a Bounds or a mapping, got {type(b).__name__}")

    def array(self, names=("h", "rb", "rp", "delta")) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of the named variables as two arrays."""
        lo = np.array([getattr(self, n)[0] for n in names])
        hi = np.array([getattr(self, n)[1] for n in names])
        return lo, hi

    def check_has_valid(self, base: Design, delta: float | None = None, n: int = 9) -> None:
        """Raise ``ValueError`` if no design on an ``n^4`` grid of the box has its home legs in the stroke."""
        dl = (delta, delta) if delta is not None else self.delta
        g = np.meshgrid(np.linspace(*self.h, n), np.linspace(*self.rb, n), np.linspace(*self.rp, n),
                        np.linspace(dl[0], dl[1], n if delta is None else 1), indexing="ij")
        h, rb, rp, de = (x.ravel() for x in g)
        d0 = np.sqrt(rb**2 + rp**2 - 2 * rb * rp * np.cos(de) + h**2)
        lo, hi = base.stroke
        if not np.any((d0 >= lo) & (d0 <= hi)):
            raise ValueError(
                f"bounds: no design in the box h {self.h}, rb {self.rb}, rp {self.rp} m has its home legs "
                f"({d0.min():.4f} to {d0.max():.4f} m) within the stroke [{lo}, {hi}] m"
            )


#: Default box of the paper GA (delta fixed at 0).
GA_BOUNDS = Bounds()
#: Default box of NSGA-II: the GA box and delta in [-60, 60] deg.
NSGA2_BOUNDS = Bounds()
