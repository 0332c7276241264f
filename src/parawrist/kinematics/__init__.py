"""Kinematics of the 3-SPS-1S wrist: inverse (Eq. 1-2), Jacobian (Eq. 4-5), forward (§4)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_names

# ik and the Jacobians are loaded with the package (``kinematics.jacobian`` is also a module: bound
# here first, so that the function, not the module, is the package's ``jacobian``); forward kinematics
# and the singularities at their first use (PEP 562).
from .inverse import LegGeometry, ik, leg_geometry
from .jacobian import (
    dexterity,
    inverse_condition,
    jacobian,
    jacobian_cond,
    jacobian_det,
    jacobian_euler,
    jacobian_measures,
    singular_values3,
)

#: Each public name loaded at its first use -> the module of this package that defines it.
_LAZY: dict[str, str] = {
    **dict.fromkeys(("AnnFK", "AnnValidation", "AssemblyModes", "FKResult", "GeometricResult", "NewtonOptions",
                     "fk", "fk_all", "fk_all_batch", "fk_ann", "fk_geometric", "fk_track", "mode_polynomial",
                     "train_ann", "validate_ann"), ".forward"),
    **dict.fromkeys(("SingularCurve", "SingularSet", "find_singularities", "singular_curve", "singular_line",
                     "singular_line_check", "singularity_measure"), ".singularity"),
}


__getattr__, __dir__ = lazy_names(__name__, _LAZY, globals())


if TYPE_CHECKING:
    from .forward import (
        AnnFK,
        AnnValidation,
        AssemblyModes,
        FKResult,
        GeometricResult,
        NewtonOptions,
        fk,
        fk_all,
        fk_all_batch,
        fk_ann,
        fk_geometric,
        fk_track,
        mode_polynomial,
        train_ann,
        validate_ann,
    )
    from .singularity import (
        SingularCurve,
        SingularSet,
        find_singularities,
        singular_curve,
        singular_line,
        singular_line_check,
        singularity_measure,
    )


__all__ = [
    "AnnFK", "GeometricResult", "fk_ann", "fk_geometric", "train_ann", "validate_ann",
    "SingularCurve", "SingularSet", "find_singularities", "singular_curve", "singular_line",
    "singular_line_check", "singularity_measure",
    "ik", "leg_geometry", "LegGeometry",
    "jacobian", "jacobian_euler", "jacobian_det", "jacobian_cond", "inverse_condition",
    "jacobian_measures", "singular_values3", "dexterity", "AnnValidation",
    "fk", "fk_track", "fk_all", "fk_all_batch", "mode_polynomial", "FKResult", "AssemblyModes", "NewtonOptions",
]
