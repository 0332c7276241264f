"""The sentry scenario of paper §9.2: aiming at an intruder on the Tab. 2 path."""

from ..aiming import TAB2_POINTS, aim_angles, line_of_sight, pointing_error

__all__ = ["aim_angles", "line_of_sight", "pointing_error", "TAB2_POINTS"]
