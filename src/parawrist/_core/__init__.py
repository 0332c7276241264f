"""The compiled core (numba): every kernel of the package, each primitive written once (internal).

Modules, lowest first (each imports only the ones above it):

- :mod:`.jit`       the one set of JIT options
- :mod:`.so3`       ZYX rotation, its inverse, the Cayley retraction, Euler-rate maps, 3x3 solve
- :mod:`.legs`      leg vectors, lengths and the Eq. 5 Jacobian rows

The public, validated functions live in the domain packages (kinematics, workspace, dynamics,
sim, control); they call these kernels with arrays laid out as documented here.
"""
