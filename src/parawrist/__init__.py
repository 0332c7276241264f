"""parawrist: model, design, simulate and control a 3-SPS-1S parallel wrist.

SI units and radians throughout; angle arrays are ``[roll, pitch, yaw]`` with
``R = Rz(yaw) Ry(pitch) Rx(roll)``.  See ``docs/conventions.md``.
"""

# ruff: noqa: E402 - the Ctrl-C guard of the command is set before any (slow) import
# Only modules Python has loaded before any code runs (``_signal``, not ``signal``, which imports ``enum``):
# the guard is in place within a millisecond.
import _signal
import os as _os
import sys as _sys


def _module_after_m(orig_argv: list[str]) -> str | None:
    """The module that ``python [options] -m MODULE ...`` runs (``sys.orig_argv``), or None."""
    args = iter(orig_argv[1:])
    for a in args:
        if a == "-" or not a.startswith("-"):
            return None  # a script, or stdin: no -m
        if a.startswith("--"):
            if a == "--check-hash-based-pycs":
                next(args, None)
            continue
        for j, c in enumerate(a[1:], 1):
            if c == "c":
                return None
            if c == "m":
                return a[j + 1:] or next(args, None)
            if c in "WX":  # takes a value: the rest of this argument, or the next one
                if j == len(a) - 1:
                    next(args, None)
                break
    return None


def _starting_the_command() -> bool:
    """Whether this import is the ``parawrist`` command starting (the console script ``parawrist``, or
    ``python -m parawrist``): its ``main`` runs once the package is imported."""
    argv = _sys.argv
    if not argv:
        return False
    if argv[0] == "-m":  # python -m MODULE, while MODULE's packages are imported
        return _module_after_m(list(getattr(_sys, "orig_argv", []))) == "parawrist"
    return _os.path.basename(argv[0]) in ("parawrist", "parawrist.exe", "parawrist-script.py", "parawrist-script.pyw")


def _interrupted_while_starting(signum: int, frame: object) -> None:
    """SIGINT (Ctrl-C) while the command imports its modules (numba, NumPy, SciPy: about a second),
    before its ``main`` handles one: exit 130 as ``main`` would, with its one line and no traceback.
    ``os._exit``: nothing is written yet (an interrupted numba cache write leaves a temporary file, as
    any interrupt there would)."""
    line = '{"error": "parawrist: interrupted"}' if "--json" in _sys.argv[1:] else "parawrist: error: interrupted"
    try:
        _os.write(2, (line + "\n").encode())
    except OSError:
        pass
    _os._exit(130)


def _end_startup() -> None:
    """Give Ctrl-C back to Python (a ``KeyboardInterrupt``) once the command's ``main`` handles it."""
    try:
        if _signal.getsignal(_signal.SIGINT) is _interrupted_while_starting:
            _signal.signal(_signal.SIGINT, _signal.default_int_handler)
    except (ValueError, OSError):  # pragma: no cover - not the main thread
        pass


if _starting_the_command():
    try:
        if _signal.getsignal(_signal.SIGINT) is _signal.default_int_handler:  # not an embedding program's
            _signal.signal(_signal.SIGINT, _interrupted_while_starting)
    except (ValueError, OSError):  # pragma: no cover - not the main thread
        pass

from typing import TYPE_CHECKING

# The public names, loaded when first used (PEP 562): ``import parawrist`` costs a few milliseconds, and
# a command loads only the modules it uses (``parawrist --version`` loads no NumPy, no numba).  The
# table maps each name to the module that defines it; ``tests/test_startup.py`` checks it against
# ``__all__`` and that every name resolves to the same object as the module's.
_LAZY: dict[str, str] = {
    "optimize": ".optimize",
    **dict.fromkeys(("aim_angles", "line_of_sight", "pointing_error"), ".aiming"),
    **dict.fromkeys(("FIG2_LEGS", "Design"), ".design"),
    **dict.fromkeys(("MassModel", "euler_lagrange", "forward_dynamics", "forward_dynamics_simplified",
                     "inverse_dynamics", "inverse_dynamics_wrenches", "mass_matrix", "mass_model", "to_mjcf"),
                    ".dynamics"),
    **dict.fromkeys(("ClusterError", "NoAssemblyError", "ParawristError", "SingularPoseError",
                     "UnreachableError"), ".errors"),
    **dict.fromkeys(("AnnFK", "AssemblyModes", "FKResult", "GeometricResult", "NewtonOptions",
                     "find_singularities", "fk", "fk_all", "fk_all_batch", "fk_ann", "fk_geometric", "fk_track",
                     "ik", "inverse_condition", "jacobian", "jacobian_cond", "jacobian_det", "jacobian_euler",
                     "leg_geometry", "singular_curve", "singularity_measure", "train_ann", "validate_ann"),
                    ".kinematics"),
    **dict.fromkeys(("euler_from_matrix", "euler_rate_matrix", "euler_rate_matrix_dot", "rotation"), ".rotations"),
    **dict.fromkeys(("Feasibility", "WorkspaceMap", "angle_ranges", "feasible", "workspace_map",
                     "workspace_metrics"), ".workspace"),
}


from ._lazy import lazy_names  # noqa: E402 - after the Ctrl-C guard

__getattr__, __dir__ = lazy_names(__name__, _LAZY, globals())


if TYPE_CHECKING:  # what the type checker and editors see (the same names, imported eagerly)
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
    from .errors import ClusterError, NoAssemblyError, ParawristError, SingularPoseError, UnreachableError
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
    "ClusterError",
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
