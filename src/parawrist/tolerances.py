"""One home for the package's thresholds and numeric defaults, each with the reason for its value.

A quantity that means the same thing everywhere (a stroke tolerance, "singular", a guess bound)
has one constant here; modules import it rather than typing the number again.
"""

from __future__ import annotations

# --- geometry, kinematics and workspace ------------------------------------------------------

#: Forward kinematics has converged when every leg-length residual is below this, m: about
#: 10^4 machine epsilons of a 0.25 m leg, which resolves the pose to ~1e-11 rad away from a
#: singularity (the default of :class:`parawrist.NewtonOptions`).
LEG_TOL = 1e-12

#: ``|det J| / rp^3`` below which a pose is singular for the purposes of a computation: Newton
#: switches to damped (Levenberg-Marquardt) steps, a workspace-grid node counts as singular
#: outright.  On the paper's singular line it is < 1e-15 (rounding); one degree away it is
#: ~ 3e-7 (``det J(roll, 0, 0)`` is cubic in roll), so 1e-9 separates the two with room to spare.
SINGULAR_DET = 1e-9

#: ``|det J| / rp^3`` at or below which the determinant *is* zero (root finding on the singular
#: surface): rounding of a 3x3 determinant with entries of size ``rp`` is a few ``eps rp^3``
#: (~1e-16); 1e-12 leaves four decades, the margin of :data:`LEG_TOL`.
DET_ZERO = 1e-12

#: Inverse condition number ``sigma_min / sigma_max`` below which the Jacobian is reported
#: singular (and its condition number as null): about 10^7 machine epsilons, far below any
#: pose a controller would use.
SINGULAR_INVERSE_CONDITION = 1e-9

#: Largest |angle| (rad) accepted as a starting guess: beyond it the float64 spacing of an
#: angle exceeds ~1e-10 rad, so a solution cannot be unwrapped towards the guess to LEG_TOL's
#: resolution.
MAX_GUESS = 1e6

#: ``|cos pitch|`` below which roll and yaw are not separable (gimbal lock, pitch = +-90 deg):
#: ``euler_from_matrix`` then puts the whole rotation about z into yaw, and a line of sight
#: this close to the vertical has no yaw.
GIMBAL_LOCK = 1e-12


# --- dynamics, simulation, control and the sentry -------------------------------------------

