"""Kinematics of the 3-SPS-1S wrist: inverse (Eq. 1-2), Jacobian (Eq. 4-5), forward (§4)."""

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
