"""Aiming at a ground target: re-exported from :mod:`parawrist.aiming` (the sentry modules import it from here)."""

from ..aiming import TAB2_POINTS, aim_angles, line_of_sight, pointing_error

__all__ = ["TAB2_POINTS", "line_of_sight", "aim_angles", "pointing_error"]
