"""Forward kinematics: local Newton, all assembly modes, the paper's geometric scan and ANN."""

from .local import fk, fk_track
from .polynomial import fk_all, fk_all_batch, mode_polynomial
from .result import AssemblyModes, FKResult, NewtonOptions

__all__ = ["fk", "fk_track", "fk_all", "fk_all_batch", "mode_polynomial", "AssemblyModes", "FKResult", "NewtonOptions"]
