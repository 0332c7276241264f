"""The sentry scenario of paper §9.2: aiming at a target on a track (by default the intruder of Tab. 2;
any track: :mod:`parawrist.sentry.track`)."""

from ..aiming import TAB2_POINTS, aim_angles, line_of_sight, pointing_error

__all__ = ["aim_angles", "line_of_sight", "pointing_error", "TAB2_POINTS"]
