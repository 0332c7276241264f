"""parawrist: model, design, simulate and control a 3-SPS-1S parallel wrist.

SI units and radians throughout; angle arrays are ``[roll, pitch, yaw]`` with
``R = Rz(yaw) Ry(pitch) Rx(roll)``.  See ``docs/conventions.md``.
"""

from . import optimize
from .aiming import aim_angles, line_of_sight, pointing_error
from .design import FIG2_LEGS, Design
from .dynamics import (
    MassModel,
    euler_lagrange,
    forward_dynamics,
    forward_dynamics_simplified,
    inverse_dynamics,
    inverse_dynamics_wrenches,
    mass_matrix,
    mass_model,
    to_mjcf,
)
from .errors import NoAssemblyError, ParawristError, SingularPoseError, UnreachableError
from .kinematics import (
    AnnFK,
    AssemblyModes,
    FKResult,
    GeometricResult,
    NewtonOptions,
    find_singularities,
    fk,
    fk_all,
    fk_all_batch,
    fk_ann,
    fk_geometric,
    fk_track,
    ik,
    inverse_condition,
    jacobian,
    jacobian_cond,
    jacobian_det,
    jacobian_euler,
    leg_geometry,
    singular_curve,
    singularity_measure,
    train_ann,
    validate_ann,
)
from .rotations import euler_from_matrix, euler_rate_matrix, euler_rate_matrix_dot, rotation
from .workspace import Feasibility, WorkspaceMap, angle_ranges, feasible, workspace_map, workspace_metrics

__version__ = "0.1.0"

__all__ = [
    "FIG2_LEGS",
    "Design",
    "NoAssemblyError",
    "ParawristError",
    "SingularPoseError",
    "UnreachableError",
    "AnnFK",
    "GeometricResult",
    "fk_ann",
    "fk_geometric",
    "train_ann",
    "validate_ann",
    "AssemblyModes",
    "FKResult",
    "NewtonOptions",
    "fk",
    "fk_all",
    "fk_all_batch",
    "fk_track",
    "find_singularities",
    "singular_curve",
    "singularity_measure",
    "ik",
    "inverse_condition",
    "jacobian",
    "jacobian_cond",
    "jacobian_det",
    "jacobian_euler",
    "leg_geometry",
    "MassModel",
    "euler_lagrange",
    "forward_dynamics",
    "forward_dynamics_simplified",
    "inverse_dynamics",
    "inverse_dynamics_wrenches",
    "mass_matrix",
    "mass_model",
    "to_mjcf",
    "Feasibility",
    "WorkspaceMap",
    "angle_ranges",
    "feasible",
    "workspace_map",
    "workspace_metrics",
    "aim_angles",
    "line_of_sight",
    "pointing_error",
    "optimize",
    "euler_from_matrix",
    "euler_rate_matrix",
    "euler_rate_matrix_dot",
    "rotation",
    "__version__",
]
