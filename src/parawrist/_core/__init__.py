"""The compiled core (numba): every kernel of the package, each primitive written once (internal).

Modules, lowest first (each imports only the ones above it):

- :mod:`.jit`          the one set of JIT options
- :mod:`.so3`          ZYX rotation, its inverse, the Cayley retraction, Euler-rate maps, 3x3 solve
- :mod:`.legs`         leg vectors, lengths and the Eq. 5 Jacobian rows
- :mod:`.layout`       the packed design geometry, Newton options and feasibility limits (named
                       indices and one builder each)
- :mod:`.newton`       batched IK and the damped Newton solver on SO(3) (local FK, polish, tracking)
- :mod:`.feasibility`  stroke, joint-angle and segment-collision checks of one pose; D-range walks
- :mod:`.measures`     closed-form singular values of 3x3 Jacobians, det J grids
- :mod:`.grids`        the exact Euclidean distance transform used by the workspace metrics
- :mod:`.fuzzy`        Mamdani inference on a packed fuzzy system
- :mod:`.dynamics`     records ``Geometry``, ``Bodies``, ``Plant``, ``DynWork``; full-model dynamics,
                       actuator envelope, the one RK4 step
- :mod:`.sim`          the sampled ``Trace`` record, status codes, the open-loop horizon
- :mod:`.loop`         records ``Law``, ``CtrlWork``; every controller's step and the closed loop
- :mod:`.single`       the single-state kernels of the public functions' fast paths, their packs

Thresholds come from :mod:`parawrist.tolerances` (the only import from outside the core).

The public, validated functions live in the domain packages (kinematics, workspace, dynamics,
sim, control); they call these kernels with arrays laid out as documented here.
"""
