"""Exceptions raised by parawrist.

Every failure that a caller can act on has its own class, so a user can tell
"this orientation cannot be reached" from "these leg lengths do not assemble"
from "this pose is singular".  All derive from :class:`ParawristError`; the ones
that are bad input also derive from :class:`ValueError`.
"""

from __future__ import annotations


class ParawristError(Exception):
    """Base class of every parawrist error."""


class NoAssemblyError(ParawristError, ValueError):
    """Leg lengths for which the wrist cannot be assembled (no real orientation)."""


class UnreachableError(ParawristError, ValueError):
    """An orientation or target the wrist cannot reach."""


class SingularPoseError(ParawristError, ValueError):
    """A pose at (or numerically at) a singularity where a requested quantity is undefined."""



class DesignFileError(ParawristError, ValueError):
    """A design file (``docs/conventions.md``, "Design files") that cannot be read: not JSON, not an
    object, an unknown key, a field of the wrong kind, or values that make no valid design."""


class ClusterError(ParawristError, RuntimeError):
    """The Dask cluster failed under a running map: every worker lost, the scheduler gone, or a task
    that killed every worker that ran it.  The message says which and how many tasks were done."""
