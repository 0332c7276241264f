"""Workspace analysis (paper §5): feasibility of orientations, maps and metrics.

``dexterity``, ``jacobian_measures`` and ``singular_values3`` live in
:mod:`parawrist.kinematics.jacobian`; they are re-exported here only until the sentry and report
packages import them from there.
"""

from .feasibility import Feasibility, feasible, joint_angles, segment_distance
from .maps import EulerGrid, WorkspaceMap, angle_ranges, ranges_many, workspace_map
from .metrics import WorkspaceMetrics, dexterity, jacobian_measures, singular_values3, workspace_metrics
from .reach import Reach, nearest_feasible, reachable
from .study import compare_designs, finding_text, paper_designs, stroke_sensitivity

__all__ = [
    "Feasibility", "feasible", "joint_angles", "segment_distance",
    "workspace_metrics", "WorkspaceMetrics", "dexterity", "jacobian_measures", "singular_values3",
    "compare_designs", "finding_text", "paper_designs", "stroke_sensitivity",
    "Reach", "reachable", "nearest_feasible",
    "EulerGrid", "WorkspaceMap", "angle_ranges", "ranges_many", "workspace_map",
]
