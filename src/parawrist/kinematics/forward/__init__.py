"""Forward kinematics: local Newton, all assembly modes, the paper's geometric scan and ANN.

The names are loaded from their modules at their first use (PEP 562): ``fk`` does not load the
ANN's modules.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..._lazy import lazy_names

#: Each public name -> the module of this package that defines it.
_LAZY: dict[str, str] = {
    **dict.fromkeys(("AnnFK", "AnnTrainingSet", "AnnValidation", "ann_training_set", "fk_ann", "joint_octants",
                     "octant", "train_ann", "validate_ann"), ".ann"),
    **dict.fromkeys(("GeometricResult", "fk_geometric"), ".geometric"),
    **dict.fromkeys(("fk", "fk_track"), ".local"),
    **dict.fromkeys(("fk_all", "fk_all_batch", "mode_polynomial"), ".polynomial"),
    **dict.fromkeys(("AssemblyModes", "FKResult", "NewtonOptions"), ".result"),
}


__getattr__, __dir__ = lazy_names(__name__, _LAZY, globals())


if TYPE_CHECKING:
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
