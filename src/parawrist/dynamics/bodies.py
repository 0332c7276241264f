"""Mass model of the wrist: platform + payload and, per leg, a cylinder and a piston tube.

From the design's dimensions (``docs/conventions.md``): hollow aluminium tubes (the
paper's §7: cylinder 1.3/1.5 cm radii, piston 1.0/1.25 cm, both 16.866 cm
long), an aluminium platform disc of radius ``rp`` and thickness 1 cm centred
at P, and a payload point mass.  Legs do not spin about their own axis, so the
tubes' axial inertia never enters the dynamics (it is reported for the MJCF
export).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .._core.dynamics import Bodies
from ..design import Design, as_design
from ..tolerances import TUBE_MAX_DENSITY, TUBE_MAX_SIZE
from ._checks import number

__all__ = ["Tube", "MassModel", "mass_model", "tube", "bodies_arg"]


@dataclass(frozen=True)
class Tube:
    """A hollow cylinder.

    mass : kg ; length : m
    inertia_axial : kg m^2 about its axis ; inertia_transverse : kg m^2 about a
    transverse axis through its centre of mass.
    """

    mass: float
    length: float
    inertia_axial: float
    inertia_transverse: float


def tube(inner: float, outer: float, length: float, density: float) -> Tube:
    """Mass properties of a hollow cylinder (radii and length in m, density kg/m^3).

    ``0 <= inner < outer <= 100 m``, ``0 < length <= 100 m``, ``0 <= density <= 1e5 kg/m^3``
    (:data:`~parawrist.tolerances.TUBE_MAX_SIZE`, ``TUBE_MAX_DENSITY``), else ``ValueError``.

    ``m = rho pi (ro^2 - ri^2) L``, ``I_axial = m (ro^2 + ri^2) / 2``,
    ``I_transverse = m (3 (ro^2 + ri^2) + L^2) / 12``.
    """
    inner = number("inner", inner, lo=0.0, hi=TUBE_MAX_SIZE, unit="m")
    outer = number("outer", outer, lo=0.0, hi=TUBE_MAX_SIZE, unit="m")
    length = number("length", length, positive=True, hi=TUBE_MAX_SIZE, unit="m")
    density = number("density", density, lo=0.0, hi=TUBE_MAX_DENSITY, unit="kg/m^3")
    if not outer > inner:
        raise ValueError(f"outer: the outer radius must exceed the inner one, got outer={outer:g} m, inner={inner:g} m")
    return _tube(inner, outer, length, density)


def _tube(inner: float, outer: float, length: float, density: float) -> Tube:
    m = density * math.pi * (outer**2 - inner**2) * length
    r2 = outer**2 + inner**2
    return Tube(m, length, 0.5 * m * r2, m * (3.0 * r2 + length**2) / 12.0)


#: The Design fields the default bodies are built from, with their range (the ranges of :func:`tube`).
_SIZE_FIELDS = ("cylinder_inner_radius", "cylinder_outer_radius", "cylinder_length", "piston_inner_radius",
                "piston_outer_radius", "piston_length", "rp", "platform_thickness")


def _check_body_fields(design: Design) -> None:
    """Refuse, naming the field, a design whose bodies would overflow (sizes above TUBE_MAX_SIZE, a
    density above TUBE_MAX_DENSITY, a payload whose inertia overflows)."""
    for f in _SIZE_FIELDS:
        if not getattr(design, f) <= TUBE_MAX_SIZE:
            raise ValueError(f"{f}: must be <= {TUBE_MAX_SIZE:g} m for the mass model, got {getattr(design, f):g}")
    if not design.density <= TUBE_MAX_DENSITY:
        raise ValueError(f"density: must be <= {TUBE_MAX_DENSITY:g} kg/m^3 for the mass model, got {design.density:g}")
    if not max(abs(v) for v in design.payload_com) <= TUBE_MAX_SIZE:
        raise ValueError(f"payload_com: components must lie within +-{TUBE_MAX_SIZE:g} m for the mass model, "
                         f"got {design.payload_com}")
    if not design.payload_mass * TUBE_MAX_SIZE**2 < 1e300:
        raise ValueError(f"payload_mass: {design.payload_mass:g} kg overflows the payload's inertia")


@dataclass(frozen=True)
class MassModel:
    """Everything the dynamics needs about the bodies of one wrist.

    Attributes
    ----------
    cylinder, piston : Tube
    cylinder_com : float, m
        Distance of the cylinder's centre of mass from A_i along the leg (``Lc / 2``).
    piston_com_from_b : float, m
        Distance of the piston's centre of mass from B_i back along the leg (``Lp / 2``).
    platform_mass : float, kg
        Disc plus payload.
    platform_com : (3,) m
        Centre of mass of disc plus payload in the platform frame (from P).
    platform_inertia : (3, 3) kg m^2
        Inertia of disc plus payload about P, platform frame.
    gravity : (3,) m/s^2, base frame
    """

    cylinder: Tube
    piston: Tube
    cylinder_com: float
    piston_com_from_b: float
    platform_mass: float
    platform_com: tuple
    platform_inertia: tuple
    gravity: tuple

    @property
    def platform_inertia_matrix(self) -> np.ndarray:
        """:attr:`platform_inertia` as a (3, 3) array."""
        return np.array(self.platform_inertia)

    def scaled(self, mass: float = 1.0, inertia: float | None = None) -> MassModel:
        """Every mass scaled by ``mass`` and every inertia by ``inertia`` (default: same factor).

        For robustness studies: a controller's model that is off by +-20 % is
        ``mass_model(design).scaled(1.2)``.  Centres of mass do not move.
        """
        inertia = mass if inertia is None else inertia
        if not (mass > 0 and inertia > 0 and math.isfinite(mass) and math.isfinite(inertia)):
            raise ValueError(f"mass, inertia: scale factors must be positive and finite, got {mass}, {inertia}")

        def st(t: Tube) -> Tube:
            return Tube(t.mass * mass, t.length, t.inertia_axial * inertia, t.inertia_transverse * inertia)

        I = tuple(tuple(float(v) * inertia for v in row) for row in self.platform_inertia)
        return replace(self, cylinder=st(self.cylinder), piston=st(self.piston),
                       platform_mass=self.platform_mass * mass, platform_inertia=I)

    def record(self) -> Bodies:
        """The mass parameters as the compiled kernels' typed record (:class:`parawrist._core.dynamics.Bodies`)."""
        return Bodies(float(self.cylinder.mass), float(self.cylinder.inertia_transverse), float(self.cylinder_com),
                      float(self.piston.mass), float(self.piston.inertia_transverse), float(self.piston_com_from_b),
                      float(self.platform_mass), np.array(self.platform_com, dtype=np.float64),
                      np.array(self.platform_inertia, dtype=np.float64), np.array(self.gravity, dtype=np.float64))


def bodies_arg(bodies: object, name: str = "bodies") -> MassModel | None:
    """``bodies`` if it is ``None`` or a :class:`MassModel`; else ``TypeError`` naming ``name``."""
    if bodies is not None and not isinstance(bodies, MassModel):
        raise TypeError(f"{name}: expected a parawrist.dynamics.MassModel or None, got {type(bodies).__name__}")
    return bodies


def mass_model(design: Design) -> MassModel:
    """The default bodies of a design (``docs/conventions.md``).

    Parameters
    ----------
    design : Design

    Returns
    -------
    MassModel
    """
    design = as_design(design)
    _check_body_fields(design)
    cyl = _tube(design.cylinder_inner_radius, design.cylinder_outer_radius, design.cylinder_length, design.density)
    pis = _tube(design.piston_inner_radius, design.piston_outer_radius, design.piston_length, design.density)
    r, t = design.rp, design.platform_thickness
    md = design.density * math.pi * r**2 * t
    I_disc = np.diag([md * (3 * r**2 + t**2) / 12.0, md * (3 * r**2 + t**2) / 12.0, 0.5 * md * r**2])
    c = np.array(design.payload_com)
    mc = design.payload_mass
    I_pay = mc * (c @ c * np.eye(3) - np.outer(c, c))
    m_tot = md + mc
    com = mc * c / m_tot
    I = I_disc + I_pay
    return MassModel(
        cylinder=cyl,
        piston=pis,
        cylinder_com=0.5 * design.cylinder_length,
        piston_com_from_b=0.5 * design.piston_length,
        platform_mass=float(m_tot),
        platform_com=tuple(float(v) for v in com),
        platform_inertia=tuple(tuple(float(v) for v in row) for row in I),
        gravity=tuple(float(v) for v in design.gravity),
    )
