"""Forward kinematics: local Newton, all assembly modes, the paper's geometric scan and ANN.

The names are loaded from their modules at their first use (PEP 562): ``fk`` does not load the
ANN's modules.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

#: Each public name -> the module of this package that defines it.
_LAZY: dict[str, str] = {
    **dict.fromkeys(("AnnFK", "AnnTrainingSet", "AnnValidation", "ann_training_set", "fk_ann", "joint_octants",
                     "octant", "train_ann", "validate_ann"), ".ann"),
    **dict.fromkeys(("GeometricResult", "fk_geometric"), ".geometric"),
    **dict.fromkeys(("fk", "fk_track"), ".local"),
    **dict.fromkeys(("fk_all", "fk_all_batch", "mode_polynomial"), ".polynomial"),
    **dict.fromkeys(("AssemblyModes", "FKResult", "NewtonOptions"), ".result"),
}


def __getattr__(name: str) -> object:
    """A public name of :data:`_LAZY`, imported from its module at its first use (then kept here)."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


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
