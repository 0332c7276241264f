"""One home for the package's thresholds and numeric defaults, each with the reason for its value.

A quantity that means the same thing everywhere (a stroke tolerance, "singular", a guess bound)
has one constant here; modules import it rather than typing the number again.
"""

from __future__ import annotations

# --- geometry, kinematics and workspace ------------------------------------------------------


# --- dynamics, simulation, control and the sentry -------------------------------------------

