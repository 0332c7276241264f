"""Workspace analysis (paper §5): feasibility of orientations, maps and metrics."""

from .feasibility import Feasibility, feasible, joint_angles, segment_distance
from .maps import EulerGrid, WorkspaceMap, angle_ranges, ranges_many, workspace_map

__all__ = [
    "Feasibility", "feasible", "joint_angles", "segment_distance",
    "EulerGrid", "WorkspaceMap", "angle_ranges", "ranges_many", "workspace_map",
]
