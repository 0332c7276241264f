"""Forward kinematics: local Newton, all assembly modes, the paper's geometric scan and ANN."""

from .ann import (
    AnnFK,
    AnnTrainingSet,
    AnnValidation,
    ann_training_set,
    fk_ann,
    joint_octants,
    octant,
    train_ann,
    validate_ann,
)
from .geometric import GeometricResult, fk_geometric
from .local import fk, fk_track
from .polynomial import fk_all, fk_all_batch, mode_polynomial
from .result import AssemblyModes, FKResult, NewtonOptions

__all__ = [
    "AnnFK", "AnnValidation", "AnnTrainingSet", "ann_training_set", "fk_ann", "joint_octants", "octant", "train_ann", "validate_ann",
    "GeometricResult", "fk_geometric",
    "fk", "fk_track", "fk_all", "fk_all_batch", "mode_polynomial", "AssemblyModes", "FKResult", "NewtonOptions"]
