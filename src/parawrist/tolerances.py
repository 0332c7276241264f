"""One home for the package's thresholds and numeric defaults, each with the reason for its value.

A quantity that means the same thing everywhere (a stroke tolerance, "singular", a guess bound)
has one constant here; modules import it rather than typing the number again.
"""

from __future__ import annotations

import math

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

#: Largest |angle| (rad) of an orientation ``q`` accepted anywhere (poses, starting guesses, the
#: start of a track, an unwrapping target): float64 angles are spaced ``2^-33 = 1.2e-10`` rad at
#: 1e6 rad, which moves a 0.25 m leg by ~3e-11 m; at 1e15 rad they are 0.125 rad apart and the
#: pose is meaningless (trig of such a number is exact for the float, but the float is not the
#: angle meant).  Far beyond any wrist's motion (a few rad), and the bound starting guesses
#: already had, so every angle FK returns (unwrapped towards its guess) is accepted back.
MAX_POSE_ANGLE = 1e6

#: Largest |angle| (rad) accepted as a starting guess: the same bound as every orientation
#: (beyond it a solution cannot be unwrapped towards the guess to LEG_TOL's resolution).
MAX_GUESS = MAX_POSE_ANGLE

#: ``fk_track`` flags a step *ambiguous* when another assembly mode may lie within this many
#: step lengths of the solution (the step length: the larger of this and the previous step's
#: rotation, rad).  The predictor errs by a small fraction of a step on a smooth path, so a mode
#: farther than a few steps cannot capture the solve; far from singular poses
#: (``|det J| / rp^3 >= 0.1``, the nearest other mode >= 0.18 rad away) 4 steps of 1e-2 rad stay
#: below the bound on the separation, so the flag stays quiet there.  Measured on the 1,106
#: paths of ``tests/test_fk_track_branches.py`` (each with and without ``q_prev``): every switch
#: is flagged for any value from 0.5 up, the first false alarm comes at 8 (a factor 2 of margin).
TRACK_REACH = 4.0

#: ... plus this absolute margin (rad), so a step that does not move (a start at rest) on the
#: singular set itself, where the modes coincide, is flagged too: far above the ~1e-15 rad the
#: separation bound gives there, far below any step a sensor resolves.
TRACK_REACH_FLOOR = 1e-9

#: ``|cos pitch|`` below which roll and yaw are not separable (gimbal lock, pitch = +-90 deg):
#: ``euler_from_matrix`` then puts the whole rotation about z into yaw, and a line of sight
#: this close to the vertical has no yaw.
GIMBAL_LOCK = 1e-12

#: Range of every length of a :class:`parawrist.Design` (h, rb, rp, tube lengths and radii, mast
#: radius, platform thickness; |payload_com| per component), m.  The wrist is a hand-sized mechanism
#: (the paper's is 0.25 m); 0.1 mm to 100 m covers any real build with decades to spare, keeps
#: squares and cubes of lengths (leg lengths, masses ``density * L^3``, inertias ``m L^2``) far
#: from float64 overflow, and refuses a radius of 1e-308 m whose geometry is degenerate.
DESIGN_LENGTH = (1e-4, 100.0)

#: Largest tube material density, kg/m^3: osmium, the densest element, is 22,600; 1e5 leaves room.
MAX_DENSITY = 1e5

#: Largest payload mass, kg (a tonne on a hand-sized wrist is already absurd; 1e4 leaves room).
MAX_PAYLOAD_MASS = 1e4

#: Largest |gravity| component, m/s^2: 100 g covers any test rig or centrifuge of interest.
MAX_GRAVITY = 1e3

#: Largest actuator force (N) and speed (m/s) of a design: far beyond any linear actuator of this
#: size (a 100 N / 0.5 m/s default), small enough that powers and forces stay finite in the dynamics.
MAX_FORCE = 1e7
MAX_SPEED = 1e3

#: What one pose costs (a feasibility check, a step of a D-range walk, a node of a map), s: ~0.8-1 us
#: on one core of the reference 2-core machine for the compiled paths (a 2 deg map of 2.9e6 nodes in
#: 2.3 s, a 1e-4 rad D-range walk of 7e4 poses in 0.07 s), ~2.5 us for the NumPy ones (the singular
#: curve).  Only used to say how long a refused call would have run.
POSE_SECONDS = 1e-6

#: Most poses one call may evaluate in all (maps x nodes, designs x D-range walks, population x
#: generations x one evaluation): 5e8 poses are ~8 min on one core of that machine for the compiled
#: paths (~20 min for the NumPy ones), half that on two; a call set up for more would run for hours.
#: The paper-sized runs are far below (the GA's 3 x 200 evaluations: ~6e5 poses; NSGA-II's 24 x 25
#: designs on an 8 deg map: ~3e7; the 42-cell stroke sweep at 2 deg: ~2.5e8).
MAX_POSE_CHECKS = 500_000_000

#: Most nodes of one workspace map (an Euler grid held in memory): a map needs ~14 bytes a node at its
#: peak (the feasible and reachable masks, the int32 component labels and their int64 roots) and its
#: metrics ~22 more (the det J grid, the distance transform): 1e8 nodes are ~1.4 GB (+ 2.2 GB) and ~2
#: min on one core, the whole box at a 0.62 deg step.  (It was 1e9: a 0.29 deg map of 14 GB and ~15
#: min, with 22 GB more for its metrics, beyond the memory of the reference machine.)
MAX_MAP_NODES = 100_000_000
MAP_BYTES_PER_NODE = 14
METRICS_BYTES_PER_NODE = 22

#: Smallest and largest angular step of a workspace walk or a scan, rad: below 1e-6 rad (0.2 arc
#: seconds) a D-range walk or a grid has more than 10^6 nodes per axis (the work is unbounded in
#: practice); above 1 rad it no longer samples anything.
MIN_ANGLE_STEP = 1e-6
MAX_ANGLE_STEP = 1.0

#: Largest number of poses one scan evaluates at a time or in all (a singular-curve slice, an
#: integer count of directions or samples): 2e7 poses are ~0.5 GB of work arrays and a few seconds.
MAX_SCAN_POINTS = 20_000_000

#: Smallest step of the geometric FK scan (``fk_geometric``), rad: its work grows as ``step^-2``
#: (``(2 pi / step)^2`` distance checks); at 1e-3 rad that is 4e7 checks, a few seconds (the tests
#: use 0.1 deg = 1.7e-3 rad, a tenth of the paper's 1 deg step).
FK_SCAN_MIN_STEP = 1e-3

#: Smallest bisection tolerance of the D-range refinement, rad: 1e-12 rad is ~ 2000 ulp of pi, the
#: resolution float64 angles near pi support; a smaller tolerance never terminates.
MIN_REFINE_TOL = 1e-12

#: Largest angle accepted where a real angle is a parameter (a pitch, a range end), rad: a few
#: turns suffice for every range; 1e3 rad keeps the spacing of float64 angles below 1e-13 rad.
MAX_ANGLE = 1e3

#: Bound on the standardised inputs of the ANN's first layer (training-set standard deviations):
#: valid inputs lie within a few; an absurd leg (1e308 m) is clipped so the tanh layer saturates
#: instead of the products overflowing into inf - inf = NaN.
ANN_INPUT_CLIP = 1e6

#: Largest ANN training grid per axis (200^3 = 8e6 samples) and hidden layer.
ANN_MAX_SAMPLES_PER_AXIS = 200
ANN_MAX_LAYER = 10_000

#: Most training work of one ANN fit, samples x network weights x ``max_iter``: scikit-learn's MLP
#: costs ~2.5-10 ns per unit on one core here (1000 samples x 80 weights x 2000 L-BFGS iterations in
#: 1.7 s; 8000 x 1248 x 200 in 5.3 s), so 1e11 is ~4-17 min.  (The per-axis bound alone let 8e6
#: samples x 1e4-wide layers x 1e5 iterations through: years.)
ANN_MAX_WORK = 1e11
#: ... and at most this many activations, samples x hidden units: the fit keeps the activations and
#: their gradients (~4 float64 each), so 1e8 is ~3 GB.
ANN_MAX_ACTIVATIONS = 1e8

#: Largest iteration count accepted by an iterative solver option (training, Newton): far above any
#: convergent run, small enough that a call ends.
MAX_ITERATIONS = 100_000

#: Largest worker (thread or process) count accepted: far above any machine this runs on, small
#: enough that a pool of them can be created.
MAX_WORKERS = 4096

#: Largest leg length the assembly-mode polynomial takes, m (its coefficients are quartic in the
#: legs): 1e6 m is ten thousand times the largest design, and keeps every coefficient finite.
MAX_LEG = 1e6

#: Largest local Dask cluster (worker processes) an optimiser starts: a process per core is the
#: point of it; 256 covers the largest single machine, and a pool of 2^62 would never start.
MAX_LOCAL_WORKERS = 256

#: Largest population and generation count of the optimisers (GA, NSGA-II): 1e4 x 1e5 evaluations
#: bound the work; the paper's GA uses 3 x 200.
MAX_POPULATION = 10_000
MAX_GENERATIONS = 100_000

#: Magnitude beyond which (or below whose inverse) a closed form that squares its inputs
#: (``singular_values3``, ``segment_distance``, ``pointing_error``) first rescales them by a power of
#: two: squares of 1e100 are 1e200, still finite; the usual magnitudes take the path untouched.
RESCALE_MAGNITUDE = 1e100

#: Largest mount or target height of the aiming geometry, m: 10 km; beyond it a ground target a
#: few metres away is straight below the mount to float64 precision.
MAX_AIM_HEIGHT = 1e4

#: ``max |R^T R - I|`` above which a 3x3 matrix is not taken as a rotation by ``euler_from_matrix``:
#: products of a few float64 rotations stay within ~1e-15; 1e-6 accepts matrices rounded to
#: single precision and refuses a scaled matrix, a reflection or zeros.
ROTATION_ORTHO_TOL = 1e-6

#: Stroke margin of the safe set, m (``../shared/CONVENTIONS.md``, "Reachability and the safe
#: set"): an aim orientation keeps every leg 2 mm inside its stroke at both ends.
REACH_MARGIN = 0.002

#: Roll step of the reachability scan, rad (1 deg): the feasible roll arcs of a reachable line of
#: sight are tens of degrees wide except within ~0.02 deg of the reach boundary (an arc's width
#: grows like the square root of the distance to the boundary), and the exact stroke boundaries
#: catch the thinner stroke-limited arcs.
REACH_ROLL_STEP = 0.017453292519943295

#: Ring spacing of the nearest-feasible search, rad (1 deg): the rings around the line of sight are
#: scanned at this step, then the boundary is bisected and the azimuth refined (the result is
#: within 0.1 deg of a brute-force minimum, tests/test_reach.py).
REACH_SEARCH_STEP = 0.017453292519943295

#: Smallest roll step accepted, rad (0.01 deg): the scan costs up to ``2 pi / step`` checks per
#: line of sight (36,000 at the bound, ~10 ms).
REACH_MIN_STEP = 1.7453292519943295e-4

#: Smallest ring spacing of the nearest-feasible search accepted, rad (0.1 deg): the search scans
#: about ``pi (rho / step)^2`` directions out to the nearest reachable one at ``rho``, so a line of
#: sight 90 deg out of reach costs ~3e6 scans (seconds) at the bound, 25,000 (0.1 s) at 1 deg.
REACH_MIN_SEARCH_STEP = 1.7453292519943295e-3


# --- dynamics, simulation, control and the sentry -------------------------------------------

#: Rounding allowance on a leg length against the stroke (m): a state on the stroke's end, rebuilt
#: from angles by IK or reached by the integrator, may land a few ulp (~1e-15 m) past it; 1 nm is far
#: above that and far below any mechanical meaning.  (It was 1e-12 m for input states and 1e-9 m in
#: the simulators; one value now.)
STROKE_TOL = 1e-9
#: ``control_dt / physics_dt`` counts as a whole number when within this relative distance of one:
#: a ratio of two decimal periods (1e-3 / 2.5e-4) is off an integer by a few ulp, never by 1e-9.
SUBSTEP_RATIO_TOL = 1e-9
#: Below this |cos(pitch)| the Euler-rate map E(q) is singular (gimbal lock at pitch = +-90 deg); its
#: inverse's entries reach 1e6, still far from overflow, so states up to there are accepted.
EULER_LOCK = 1e-6
#: Below this inverse condition number (sigma_min / sigma_max) the leg Jacobian counts as singular in
#: inverse dynamics: the leg forces J^-T F would exceed the load by 1e9, no actuator holds that.
JACOBIAN_SINGULAR = SINGULAR_INVERSE_CONDITION
#: The controllers' speed guard acts above this fraction of ``design.max_speed``: 30 % headroom lets
#: the guard slow a leg before the actuator envelope (zero force at max_speed) takes its authority away.
GUARD = 0.7
#: ... and brakes with the full ``max_force`` from this fraction on: at max_speed the envelope leaves
#: no driving force, so braking must be complete there.
BRAKE_FULL = 1.0
#: Default white-acceleration density of the sentry's target Kalman filter (m^2/s^3): a walker
#: changing pace and direction (about 0.3 m/s^2 over a second); the value the scenario has always used.
KALMAN_ACCEL_PSD = 0.1
#: Rounding allowance when the sentry metrics check that a run respected the force (N) and speed
#: (m/s) limits: the saturation clips exactly, the RK4 mean of clipped forces can exceed by an ulp.
LIMIT_TOL = 1e-9
#: Default damping of the controllers' least-squares force map J_q^T tau = u (m/rad): negligible
#: against the Jacobian's smallest singular value (~0.02 m/rad) away from singularities, and it
#: bounds the leg forces near them.
DEFAULT_DAMPING = 2e-3
#: Largest |Euler-angle rate| (rad/s) the dynamics, simulators and controllers accept: 1e6 rad/s is
#: 1.6e5 turns a second, far beyond any wrist whose legs move at most ``max_speed`` (0.5 m/s); the
#: velocity terms (~ m r w^2 <= 1e12 m r) then stay finite for every design, while 1e160 rad/s
#: squares to an overflow (NaN forces).
MAX_RATE = 1e6
#: Largest |Euler-angle acceleration| (rad/s^2) inverse dynamics accepts: MAX_RATE squared, the
#: scale of the velocity terms; inertial forces stay below ~1e14 N for every design.
MAX_ACCEL = 1e12
#: Largest |leg force| (N) forward dynamics and the simulators accept as a command: 1e5 times
#: the largest ``Design.max_force`` (1e7 N); accelerations stay finite for every design.
MAX_LEG_FORCE = 1e12
#: Largest tube radius or length (m) and material density (kg/m^3) :func:`parawrist.dynamics.tube`
#: accepts: the Design ranges of the fields a tube is built from (100 m; 1e5 kg/m^3, four times
#: osmium), so mass ``rho pi r^2 L`` and inertia ``m L^2`` stay finite.
TUBE_MAX_SIZE = DESIGN_LENGTH[1]
TUBE_MAX_DENSITY = MAX_DENSITY
#: Longest simulated horizon, s, and most control periods or physics steps per run: a run's trace
#: holds (n + 1) x 13 floats, so 1e8 periods (~10 GB) bound the memory and time of one call
#: (the sentry scenario is 55 s = 5.5e4 periods at 1 ms).
MAX_SIM_TIME = 1e6
MAX_SIM_STEPS = 100_000_000
#: Largest controller gain or scale accepted at construction (SI units of each gain): a gain above
#: 1e12 times its error unit turns a micro-radian error into more force than any actuator has, and
#: products of gains and states stay finite.
MAX_GAIN = 1e12
#: Smallest input scale of a fuzzy controller (rad, rad/s): below it the normalised input
#: ``x / scale`` of any meaningful error overflows the universe by more than 1e300.
MIN_FUZZY_SCALE = 1e-12
#: Range of the MJCF export's physics step, s: below 1 ns a second of simulation is 1e9 steps
#: (unbounded work); above 1 s the RK4 step cannot resolve the wrist's dynamics (periods of ms).
MJCF_MIN_TIMESTEP = 1e-9
MJCF_MAX_TIMESTEP = 1.0
#: Tolerances of the ``solve_ivp`` reference path: a relative tolerance below 1e-14 (~50 ulp) cannot
#: be met in float64 and makes DOP853 take steps without end; above 1 (100 %) nothing is controlled.
IVP_MIN_RTOL = 1e-14
IVP_MAX_TOL = 1.0
#: Smallest absolute tolerance of the ``solve_ivp`` path (rad, rad/s): below 1e-20 the error
#: norm's scale underflows towards the subnormals and the step-size control divides by ~0.
IVP_MIN_ATOL = 1e-20
#: Largest damping of the controllers' least-squares force map, m/rad: above the leg Jacobian's
#: largest singular value (~0.3 m/rad) the map no longer tracks the generalised force at all.
MAX_DAMPING = 1.0
#: Largest closed-loop bandwidth :func:`parawrist.control.tuned` designs for, rad/s: 1e4 rad/s is
#: ten times the 1 kHz control rate; the gains ``omega^3`` stay within MAX_GAIN.
MAX_BANDWIDTH = 1e4
#: Most output samples of a fuzzy system: one evaluation costs O(n_sets n_out); 1e5 samples resolve
#: the centroid far below 1e-8 of the universe (the paper's systems use 201).
FUZZY_MAX_GRID = 100_001
#: Ranges of the sentry scenario's options (:class:`parawrist.sentry.scenario.Scenario`): an intruder
#: faster than 100 m/s (360 km/h) crosses the 77.5 m site in under a second; position-fix noise
#: above 100 m is larger than the site; fixes above 10 kHz are ten per 1 ms control period; a
#: control period above 1 s cannot aim at anything that moves; mount and target heights up to
#: 10 km (the aiming geometry's range).
SCENARIO_MAX_SPEED = 100.0
SCENARIO_MAX_NOISE = 100.0
SCENARIO_MAX_FIX_RATE = 1e4
SCENARIO_MAX_CONTROL_DT = 1.0
SCENARIO_MAX_HEIGHT = MAX_AIM_HEIGHT
#: Largest white-acceleration density (m^2/s^3) and prediction lead (s) of the target filter: 1e4
#: m^2/s^3 is a 100 m/s^2 change of pace each second, far beyond a person; a lead above 10 s
#: predicts past the next two corners of the path.
KALMAN_MAX_ACCEL_PSD = 1e4
KALMAN_MAX_LEAD = 10.0

#: A commanded leg force chatters at a control step when its change reverses sign against the
#: previous step's change by more than this, N (docs/conventions.md, "Sensing and actuation"):
#: 5 N is 5 % of the actuator's force limit, well above the quantisation of a sampled command.
CHATTER_FORCE = 5.0
#: A controller chatters when the fraction of such steps after acquisition exceeds this (1 %).
CHATTER_LIMIT = 0.01
#: A target counts as acquired once the pointing error has stayed inside the field of view this
#: long, s: half a second of steady tracking separates a lock from a pass through the view.
ACQUISITION_HOLD = 0.5

# ---------------------------------------------------------------------------- robustness study (issue 10, part 6)
#: A battery track is a sprint (the 0.5 deg RMS target of 5-7 m/s) when its fastest segment is faster
#: than this, m/s; else walking pace (the 0.1 deg target).  3 m/s lies between a brisk walk (2 m/s)
#: and the running variant's 5 m/s.
ROBUSTNESS_SPRINT_SPEED = 3.0
#: The seeded random walks: speeds (m/s), durations (s) and the time between heading changes (s) are
#: drawn uniformly from these ranges; the heading changes by a normal angle of this RMS (deg).  The
#: walks keep to the ground region in front of and beside the mount where the wrist reaches (ground
#: distance ``RANDOM_WALK_RHO`` m, bearing within ``RANDOM_WALK_BEARING_DEG`` of the X axis): they test
#: the controllers, not the reach (the beside/behind tracks do that).
RANDOM_WALK_SPEED = (1.0, 1.8)
RANDOM_WALK_DURATION = (20.0, 30.0)
RANDOM_WALK_LEG_TIME = (2.0, 5.0)
RANDOM_WALK_TURN_DEG = 45.0
RANDOM_WALK_RHO = (6.0, 35.0)
RANDOM_WALK_BEARING_DEG = 70.0
#: Random walks of the battery by default (a few), and the most a study takes (a user's study of
#: thousands goes to a cluster, but each walk is a track object in memory).
ROBUSTNESS_RANDOM_WALKS = 3
ROBUSTNESS_MAX_RANDOM_WALKS = 100_000
#: ``--quick`` (a smoke run): every track cut to its first this many seconds, one random walk.
ROBUSTNESS_QUICK_DURATION = 6.0


# --- reachability-aware aim reference (issue 10, part 2) ---------------------------------------
#: Samples between the azimuth refinements of the warm nearest-feasible search
#: (:func:`parawrist.workspace.reach.reach_track`): 50 ms at 1 kHz.  Between them the boundary point
#: moves with the line of sight along the transported azimuth, which errs only to second order; on a
#: 60 s track (18,000 samples out of reach) every 10 samples gave errors within 0.001 deg of these at
#: 2.7 times the cost (a refinement is a golden-section search, ~0.5 ms).
REACH_REFINE_EVERY = 50
#: Samples between the cold checks of the warm search (1 s at 1 kHz): a cold search costs 1-5 ms
#: (more the farther out of reach), so this adds ~5 us a sample; a farther part of the boundary
#: becoming the nearest (a target passing behind the mount) is caught within 1 s.
REACH_GLOBAL_EVERY = 1000
#: The control period those two sample counts are set for, s (1 kHz); the aim reference scales them
#: to its own period (50 ms and 1 s whatever the rate).
REACH_TRACK_DT = 1e-3
#: Settling window after the target leaves the reach, and after the nearest boundary point jumps,
#: excluded from ``out_of_reach_error_gap_deg``, s: at the exit the aim's rate along the line of
#: sight must drop to the boundary's at once (a kink of the reference the rate- and acceleration-
#: limited shaping and then the controller take ~0.1-0.3 s to absorb); the same 0.5 s as the
#: acquisition hold.
REACH_SETTLE = 0.5
#: After a jump of the nearest boundary point the shaped reference has arrived at the new point when
#: every Euler angle is within this of the safe target ``aim_q``, rad (0.06 deg; it lags a moving
#: target by one control period, ~1e-4 rad at walking speeds).
REACH_ARRIVED = 1e-3

# --- the safety layer (stroke guard) and the scheduled leg servo (issue 10, parts 3 and 5) ------

#: The paper's PID and fuzzy laws act on Euler-angle errors with fixed gains; their sampled loop
#: limit-cycles where ``dt * lambda_max(M(q)^-1 K_d)`` nears 2 (``M`` the Euler-angle mass matrix of
#: Eq. 18, whose smallest eigenvalue falls with |pitch|: measured unstable at 2.03, 2.25 and 6.2, stable
#: at 1.25 and 1.32 on ``paper-initial``).  Above this value the law's output is scaled down so the
#: product stays at it (``_core.loop.stability_scale``); the battery's poses stay below 0.61 (the
#: laws there unchanged, bit for bit).
STABILITY_LIMIT = 1.0
#: The scale is recomputed every this many control steps (the pose moves little in 10 ms) ...
STABILITY_EVERY = 10
#: ... and never goes below this (at gimbal lock the Euler-angle mass matrix is singular).
STABILITY_FLOOR = 0.02
#: Half-step of the central difference that gives a normalised fuzzy system's slope at zero (the
#: fuzzy laws' equivalent derivative gain for that schedule; their sets are 1/3-1/2 wide).
FIS_SLOPE_STEP = 0.02

#: The stroke guard keeps every leg this far inside each end of its stroke, m: 0.5 mm, a quarter of
#: the 2 mm stroke margin of the safe set (CONVENTIONS.md "Reachability"), so the guard never meets a
#: feasible reference's legs at rest, yet leaves 0.5 mm for the model's error while it brakes.
GUARD_MARGIN = 5e-4
#: The guard plans its braking with this fraction of a leg's own force authority (``Lambda_ii fmax``):
#: the other half is left for what the other legs and the model's error (20 % mass error in the
#: scenario variants) take; the free acceleration (gravity, velocity terms) is subtracted as well.
GUARD_BRAKE_FRACTION = 0.5
#: Passes of the guard's projected Gauss-Seidel over the watched legs: the leg-space inverse inertia
#: is diagonally dominant on the feasible set, four passes settle the forces to far below 1 N.
GUARD_SWEEPS = 4
#: A leg beyond the guard's margin is sent back at the speed that closes the gap in this many control
#: periods (a gentle retreat; at the margin itself it is held).
GUARD_RETREAT_PERIODS = 20.0
#: The cheap test of the guard assumes at most this fraction of the design's worst braking acceleration
#: (the smallest ``Lambda_ii fmax`` over a grid of feasible poses): a leg farther from its end than the
#: stopping distance at that deceleration is left alone without computing the pose's dynamics.
GUARD_TRIGGER_FRACTION = 0.25
#: Grid of the Euler box on which that worst braking is taken (points per angle over +-90 deg, its
#: feasible poses only): 13^3 poses, a few ms once per design.
GUARD_TRIGGER_GRID = 13
#: A leg faster than ``GUARD * max_speed`` may not exceed this fraction of ``max_speed`` at the next
#: sample (the stroke guard's speed bound, from the pose's leg-space dynamics): 5 % below the limit
#: leaves room for the model's error, where the force-speed envelope alone lets the other legs and
#: the platform's inertia carry a leg past the limit.
SPEED_CAP = 0.95
#: The scheduled leg servo maps its leg-acceleration demand to the platform by damped least squares
#: with this fraction of the controller's ``damping`` (the force map keeps the full one): a tenth
#: halves the pointing error where the sentry's path crosses the singular surface (yaw ~ 0, the
#: roll flip at t = 18-21 s: 0.115 against 0.25 mrad RMS at the full damping) and still bounds the
#: platform's acceleration at a singular pose.
LEG_ACCEL_DAMPING = 0.1
#: The scheduled leg servo slews a leg at no more than this fraction of ``max_speed``: below the speed
#: guard's ``GUARD`` (0.7), so a large error (the first slew) is a smooth speed-limited approach, not
#: a fight between a high-gain servo and the guard (bursts of Nyquist-rate force reversals).
LEG_SERVO_SPEED = 0.68
#: The stroke guard counts on the coupling of the legs that brake with a leg (``Lambda_ii + sum Lambda_ik
#: sgn``) for its braking; where that outweighs the leg's own authority (near singular poses, where
#: the legs move together) it assumes this fraction of its own authority: a tenth, so that it
#: brakes early there.
GUARD_COUPLING_FLOOR = 0.1
#: The guard's braking plan subtracts this share of a leg's free acceleration towards its end: that
#: acceleration is mostly the velocity terms (quadratic in the speed, a third of their initial value
#: on average over a stop at constant deceleration), the rest gravity; one half covers both.
GUARD_BIAS_WEIGHT = 0.5
#: The guard watches the speed limit of every leg faster than this fraction of ``max_speed`` (the
#: speed guard's ``GUARD``): a full leg force can add ~0.15 m/s in one 1 ms period near singular poses
#: (``Lambda_ii fmax`` up to 170 m/s^2 on the sentry), so a lower watch would catch more of the worst
#: references (0.6: 27 instead of 36 of 270 random beyond-the-stroke runs over the speed limit), but it
#: then also trims the default run's first slew (acquisition 0.577 -> 0.576 s for computed torque).
GUARD_WATCH_SPEED = 0.7
#: The scheduled leg servo blends in its task-space demand (computed torque on the Euler-angle error,
#: ``_core.loop.task_accel``) at the acceleration level once some Euler-angle error exceeds MODE_BLEND_TO (rad, 2 deg), by the exact leg error below
#: MODE_BLEND_FROM (1 deg), blended in between: it also drives the weakly actuated direction near the singular surface, which the leg error does
#: not see (issue 18: first slews that stalled or hunted),
#: but far from the reference the leg lengths do not identify the assembly mode (the sentry's first
#: slew from the singular home pose ended in a mirror mode with the same legs, 23 s lost); tracking
#: after acquisition (errors below 0.1 deg) is by the legs alone.
MODE_BLEND_FROM = 0.017453292519943295
MODE_BLEND_TO = 0.03490658503988659
#: ... and near the singular surface, where the assembly modes meet: fully once the Jacobian's
#: orthogonality ``|det J| / prod |j_i|`` of the pose or of the reference is below MODE_SINGULAR_FROM,
#: not at all above MODE_SINGULAR_TO.  The sentry's path has 0.58 at the start (off the home pose),
#: 0.06-0.2 around the roll flip at 18-21 s and 0 on it; with noisy fixes the leg lengths alone
#: let the platform swing across the surface there (13 deg pointing error, 0.8 s).
MODE_SINGULAR_FROM = 0.025
MODE_SINGULAR_TO = 0.05
# --- sensing and actuation realism (parawrist.sim.realism, parawrist._core.realism) ------------
#: Speed scale of the regularised Coulomb friction, m/s (``tanh(v / v_eps)``, a smooth sign): the
#: slope 5 N / v_eps acts on the smallest reflected leg inertia of the sentry design (0.58 kg on the
#: Tab. 2 path) as h 5 / (v_eps 0.58) = 0.86 at h = 1 ms, inside RK4's real-axis stability limit
#: (2.78) and its accurate range (< 1); a sign() would chatter at the step rate.
FRICTION_V_EPS = 0.01
#: Bandwidth of the estimator's alpha-beta correction, rad/s (double pole at exp(-w dt)): three
#: times the controllers' 100-120 rad/s; the model's prediction carries the motion, the correction
#: its errors. Measured with all realism options (docs/realism.md): 200-400 rad/s give the
#: smallest pointing errors, but at 200 a plant 20 % lighter than the estimator's model lets the
#: prediction drift onto the other assembly mode across the sentry's singular start (computed
#: torque never acquires); 300 holds on pid, fuzzy_smc and computed torque at 1.4 and 5 m/s with
#: mass errors of 0 and +-20 %; 800 lets the encoder noise into the rates (chatter up to 0.8 %).
ESTIMATOR_BANDWIDTH = 300.0
#: An FK solution of the estimator farther than this from its prediction is rejected, rad (the
#: filter coasts): the model's prediction is good to ~1e-5 rad per period, the encoders' FK noise
#: ~4e-6 rad away from singular poses, so 0.05 rad (50 rad/s of error in one 1 ms period, over ten
#: times the fastest reference rate) is only ever another assembly mode or a failed solve.
ESTIMATOR_MAX_JUMP = 0.05
#: Singular value of the Euler-rate Jacobian J_q below which the estimator trusts a reading less
#: than its model's prediction, m/rad (weight sigma^2 / (sigma^2 + mu^2)): the sentry path's
#: J_q has sigma ~0.05-0.17 m/rad away from singular poses (weight > 0.96); near the fold at home
#: (sigma ~1e-3) a 0.4 um leg error is a 4e-4 rad FK error, which the weight cuts 100-fold.
ESTIMATOR_TRUST_SV = 0.01
#: Leg-length tolerance of the estimator's FK solves, m: 1e-9 m is 0.25 % of the readings' own
#: error (1 um quantisation and 0.3 um noise: 0.42 um RMS), so a tighter solve (LEG_TOL, 1e-12 m)
#: buys nothing but Newton iterations; started from the model's prediction (~1e-6 rad off) one
#: iteration usually reaches it.
ESTIMATOR_FK_TOL = 1e-9
# --- issue 10, the last failures (sentry/reference.py, _core/loop.py) ----------------------------
#: Half-width of the triangular moving average of the aim targets' rates along the reach boundary, s
#: (``parawrist.sentry.reference._boundary_rate``): the warm nearest-feasible search refines the
#: target in steps of a few 1e-5 rad every 50 samples (REACH_REFINE_EVERY); averaged over 50 ms a
#: step's rate spike of 0.015 rad/s for 2 ms becomes 6e-4 rad/s, an acceleration step below 1 rad/s^2.
REACH_RATE_SMOOTH = 0.025
#: Rate at which the aim's roll returns to the schedule after the target comes back into reach, rad/s
#: (at most the shaping's roll rate, 3 rad/s): every roll on the way aims the barrel exactly, so the
#: return need not be fast; at 3 rad/s the close pass's return (0.75 rad of roll in 0.3 s, across the
#: singular line roll = yaw = 0) asked the legs for 0.3 m/s and left the leg servo saturated for 5.7 s.
REACH_ROLL_RETURN_RATE = 0.5
# --- issue 17, the work a call may ask for and the inputs it refuses ---------------------------
# (design.py: design files; sentry/reference.py, scenario.py, study.py: sentry runs and studies)
#: The largest design file :meth:`Design.from_json` reads, bytes.  A design file is about 700 bytes (every
#: field written by :meth:`Design.to_json`); 1 MiB leaves room for any formatting and bounds the memory and
#: time spent on a wrong file (``--design /dev/zero``).
MAX_DESIGN_FILE_BYTES = 1 << 20
#: How deep arrays and objects may nest in a design file.  One needs 2 (arrays in an object); beyond 32
#: the file is refused before it is parsed, so the recursion of the JSON parser is never the limit
#: (Python's is 1000 by default, and a raised one could exhaust the C stack).
MAX_DESIGN_NESTING = 32
#: Most control samples of one aim reference (and so of one run), 1e7: 2.8 h at 1 kHz (a 1-hour track at 1 kHz
#: is 3.6e6).  Measured (tracemalloc, 20-60 s tracks, 2 shared cores): building a reference peaks at 750 B a
#: sample (930 B with noisy fixes) and takes 8 us a sample (0.22 ms with noisy fixes: the Kalman loop), a
#: closed-loop run and its metrics peak at 690 B and 6-12 us a sample; at the cap that is about 10 GB and
#: 1.5-40 min, finishable on the 23 GB, 2-core machine of the benchmarks; beyond it the work is refused.
MAX_CONTROL_SAMPLES = 10_000_000
#: Peak memory of one control sample of a reference or of a run, bytes (the measured 930 B, rounded up):
#: the estimate the refusals of :data:`MAX_CONTROL_SAMPLES` quote.
CONTROL_SAMPLE_BYTES = 1000
#: Fewest control periods a scenario's track spans: with fewer there are
#: no rates to difference and nothing to measure; the track must also last the acquisition hold
#: (``ACQUISITION_HOLD``, 0.5 s), without which no run can acquire and every tracking metric is None.
MIN_TRACK_PERIODS = 2
#: Relative difference of a run's first time step from its mean step beyond which the metrics take the mean
#: as the control period: times k dt from a start near 0 differ by
#: ~1e-13 (kept as they were, bit for bit), epoch times (t ~ 1.7e9 s, rounded to 2.4e-7 s) by ~1e-4.
TIME_STEP_ROUNDING = 1e-9
#: Memory a study keeps per control sample of a variant, bytes: each run
#: keeps 153 B (q, qd, command, tau, legs, leg_speed, saturated, pointing_error), each reference 146 B, rounded up.
STUDY_RUN_BYTES = 160
#: The same for each reference a study keeps, bytes (146 B measured, rounded up).
STUDY_REFERENCE_BYTES = 150
#: Most memory a study may keep, bytes: 16 GB of the benchmarks' 23 GB
#: machine, with the peak of the run being made (CONTROL_SAMPLE_BYTES a sample).  A 1-hour track at 1 kHz
#: (3.6e6 samples) fits with three variants of the five controllers (14 GB), not with five (20 GB).
MAX_STUDY_BYTES = 16e9
# --- issue 18, honest status, gated fixes, anticipation (sentry/scenario.py, sentry/reference.py) ----
#: The innovation gate of :func:`kalman_track`: a fix whose normalised innovation squared
#: ``y^T S^-1 y`` (chi-square, 2 dof) exceeds this is refused as an outlier.  13.8 is the 99.9 %
#: quantile (``-2 ln(1e-3)``): one good fix in a thousand refused, which costs nothing (the next fix
#: comes 40-100 ms later), while a 1 m glitch of 0.2 m fixes scores ~400 and a 20 m one ~1e4.
KALMAN_GATE = 13.8
#: After this many consecutive refused fixes the filter re-initialises on the newest two (a track reset:
#: the target really jumped or turned harder than the filter's model): 3 fixes are 0.12 s at 25 Hz,
#: 0.3 s at 10 Hz, so a sudden turn is followed again within a third of a second.
KALMAN_GATE_RESET = 3
#: The longest a predicted re-entry may be anticipated, s (``CONVENTIONS.md``, "Reachability and the safe
#: set": "at most 2 s"); also the horizon of the constant-velocity prediction.
ANTICIPATION_HORIZON = 2.0
#: Spacing of the predicted path's points along the prediction, s (20 ms: the target moves 0.14 m at 7 m/s);
#: the first reachable one is bisected in ``ANTICIPATION_BISECT`` steps (20 ms / 2^8 = 0.08 ms).
ANTICIPATION_STEP = 0.02
ANTICIPATION_BISECT = 8
#: The prediction is made every this many s out of reach (10 ms), linearly interpolated between (the
#: re-entry point moves smoothly with the target's state).
ANTICIPATION_EVERY = 0.01
#: The aim anticipates only a re-entry whose slew from the boundary takes longer than this, s (0.1 s: a
#: shorter one is made within the first 0.1 s of the re-acquisition; it leaves the boundary alone where
#: the target comes back next to the aim, as on the battery's walks, 4-19 ms of anticipation otherwise).
ANTICIPATION_MIN_SLEW = 0.1
#: Standard deviation of the Gaussian average of the anticipation's successive re-entry predictions, in
#: predictions (ANTICIPATION_EVERY, 10 ms, each: 20 ms, as the boundary's 2 x 25 ms moving average); source:
#: issue 18 item 8, the 6 m/s circle, whose predictions step at each 20 ms row of the track.
ANTICIPATION_SMOOTH = 2.0
#: The shaped reference has departed from the boundary out of reach when its pointing error exceeds the
#: distance to the boundary by this much, rad (0.05 deg: half the conventions' 0.1 deg, the rest for the
#: controller; measured on the battery's tracks out of reach the reference stays within 0.02 deg, its
#: barrel within 0.09 deg of the boundary point, the warm search's refinement steps, along the boundary).
REACH_DEPART = math.radians(0.05)
#: Bisection steps towards the average of the boundary targets where the average itself leaves the safe set
#: (a target on the edge of its arc of rolls: the average of the roll steps is outside the arc); 1/256 of
#: the way.
SMOOTH_BISECT = 8
#: The acquisition target, s (``assessment.targets.ACQUIRE_WITHIN``, the project's 1 s requirement): an
#: acquisition (or a re-acquisition after a return into reach) later than this is a failure of the run.
ACQUIRE_WITHIN = 1.0
#: Lost lock (``lost_lock_s``) up to this is not a failure, s: 40 ms, one frame of a 25 fps camera; a glitch of
#: the aim that short is invisible in the video (a run with an exact track loses none).
LOST_LOCK_TOLERANCE = 0.04
#: A track whose aim point comes closer than this to the rotation centre P is refused, m: there the line of
#: sight has no direction (exactly at P) or one set by rounding; a nanometre is far below any position fix.
CENTRE_CLEARANCE = 1e-9
