"""Local forward kinematics by a neural network and Newton-Raphson (paper §4.2).

The paper trains "an ANN [with] six inputs, three outputs and two hidden layers,
one with four neurons and the other with eight neurons (Fig. 3)": the inputs are
the three leg lengths and the octants of the platform joints B_1, B_2, B_3, the
outputs the three angles of the platform rotation.  It is trained by
back-propagation on "1000 samples ... obtained by varying the angles (one at a
time) with a small resolution (1 deg)" and computing the legs by inverse
kinematics.  Its estimate starts a Newton-Raphson solve of Eq. 2 written for the
three legs, and the method was checked on a validation set of 100 poses.

Interpretation (the paper gives no more detail):

* **Training set.**  1000 = 10^3: a 10 x 10 x 10 grid of ``[roll, pitch, yaw]``
  at 1 deg spacing, visited by nested loops (roll fastest, then pitch, then yaw:
  "one angle at a time").  The grid is centred on a configurable ``centre``
  pose: offsets ``(k - (n - 1) / 2) * step``, ``k = 0 .. n - 1``, so with
  ``n = 10`` the box is ``centre +- 4.5 deg`` and the centre itself is not a
  sample.  ``sampling="random"`` draws the same number of poses uniformly (and
  seeded) in the same box instead.
* **Octant input.**  The octant of ``B_i - P`` in the base frame, i.e. of
  ``b_i = R b_i^P``: ``o = [x < 0] + 2 [y < 0] + 4 [z < 0]`` in ``0 .. 7``
  (0 = all components positive).  Tie rule: a component ``>= 0`` (signed zero
  included) counts as positive.  During training the octant is that of the
  sample pose itself; at inference the true pose is unknown, so it is the octant
  of the *current / initial* pose ``guess`` ("for any given length of the limbs
  and initial position of the platform").
* **Encoding.**  The faithful default is six inputs: the three legs (m) and the
  three octants scaled to ``[0, 1]`` (``o / 7``).  ``octant_encoding="onehot"``
  feeds 3 + 24 inputs instead.  Inputs and outputs are standardised
  (``StandardScaler``); the network is scikit-learn's ``MLPRegressor`` with tanh
  hidden units and a linear output layer.
* **Refinement.**  The ANN estimate starts :func:`parawrist.kinematics.forward.local.fk`,
  the project's Newton-Raphson on SO(3) (with its damped steps and all-modes
  fallback).

Why the octants matter, and the home pose.  With ``delta = 0`` the Jacobian is
singular on the line ``roll = yaw = 0`` (home included; paper §6).  Near it the
legs fold: a pose and its near-mirror (``yaw -> ~ -yaw``) have the same leg
lengths, so the legs alone cannot tell them apart.  The sign of ``yaw`` is the
sign of the y component of ``b_1``, i.e. bit 1 of the octant of B_1: the octant
input is what selects the branch.  A box centred on home (the default) is thus
fine as training data, but at inference the branch is only as right as the
octant of the initial pose: from home itself (all ties, octants of the ``+``
branch) about half the poses of the box go to the mirror mode, from a previous
pose 1 deg away only those within about 1 deg of the fold do (the mechanism
cannot tell either: it is a singularity).  Away from the singular line (e.g. a
box centred on ``(0.1, -0.05, 0.2)`` rad) the legs determine the pose in the box
and the method recovers every pose.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field
from typing import NamedTuple, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..._validate import (
    MetricsRecord,
    as_angles,
    as_legs,
    as_vectors,
    bounded,
    instance_of,
    integer,
    readonly,
    seed_value,
    work_limit,
)
from ...design import Design, as_design
from ...rotations import rotation_angle, rotation_unchecked
from ...tolerances import (
    ANN_INPUT_CLIP,
    ANN_MAX_ACTIVATIONS,
    ANN_MAX_LAYER,
    ANN_MAX_SAMPLES_PER_AXIS,
    ANN_MAX_WORK,
    MAX_ANGLE_STEP,
    MAX_ITERATIONS,
    MIN_ANGLE_STEP,
)
from ..inverse import ik
from .local import fk
from .result import FKResult, NewtonOptions

__all__ = [
    "AnnFK",
    "AnnValidation",
    "AnnTrainingSet",
    "ann_training_set",
    "fk_ann",
    "joint_octants",
    "octant",
    "train_ann",
    "validate_ann",
]

_DEFAULT = NewtonOptions()
_SAMPLINGS = ("grid", "random")
_ENCODINGS = ("scaled", "onehot")
_SOLVERS = ("lbfgs", "adam", "sgd")
#: rad: a validation pose counts as recovered when FK lands within this of it
#: (the figure the project asks of FK after IK; Newton's 1e-12 m leg tolerance
#: gives ~1e-11 rad away from singularities).
RECOVERED_TOL = 1e-9


# ---------------------------------------------------------------------- octants
def octant(v: ArrayLike) -> NDArray[np.int64]:
    """Octant of vectors by the signs of their components.

    Parameters
    ----------
    v : array_like, shape (..., 3)
        Vectors (any unit).

    Returns
    -------
    o : ndarray, shape (...,), int64
        ``[x < 0] + 2 [y < 0] + 4 [z < 0]``, in ``0 .. 7``; 0 is the octant with
        all components positive.  Tie rule: a component ``>= 0`` (``-0.0``
        included) counts as positive.
    """
    return _octant(as_vectors(v, "v"))


def _octant(v: np.ndarray) -> np.ndarray:
    neg = v < 0.0
    return neg[..., 0].astype(np.int64) + 2 * neg[..., 1] + 4 * neg[..., 2]


def joint_octants(design: Design, q: ArrayLike) -> NDArray[np.int64]:
    """Octants of the platform joints seen from P, ``octant(R(q) b_i^P)``.

    Parameters
    ----------
    design : Design
    q : array_like, shape (..., 3)
        ``[roll, pitch, yaw]``, rad.

    Returns
    -------
    o : ndarray, shape (..., 3), int64
        Column i is the octant (0 .. 7, see :func:`octant`) of ``B_i - P`` in the
        base frame.
    """
    q = as_angles(q, "q")
    b = np.swapaxes(rotation_unchecked(q) @ design.b.T, -1, -2)  # row i: R b_i^P
    return _octant(b)


def _encode(legs: np.ndarray, octs: np.ndarray, encoding: str) -> np.ndarray:
    """Network input rows: legs (m) then the octants, ``(N, 3) x (N, 3) -> (N, 6 | 27)``."""
    if encoding == "scaled":
        return np.concatenate([legs, octs / 7.0], axis=-1)
    onehot = (octs[..., None] == np.arange(8)).reshape(octs.shape[:-1] + (24,))
    return np.concatenate([legs, onehot.astype(np.float64)], axis=-1)


# ---------------------------------------------------------------------- training data
class AnnTrainingSet(NamedTuple):
    """Samples of the ANN training set.

    Attributes
    ----------
    q : ndarray (N, 3), rad
        Poses ``[roll, pitch, yaw]``.
    legs : ndarray (N, 3), m
        ``ik(design, q)``.
    octants : ndarray (N, 3), int64
        ``joint_octants(design, q)``: the octants of the sample pose itself.
    """

    q: np.ndarray
    legs: np.ndarray
    octants: np.ndarray


def _check_box(centre, step, n_per_axis) -> tuple[np.ndarray, float, int]:
    centre = as_angles(centre, "centre")
    if centre.shape != (3,):
        raise ValueError(f"centre: expected one pose of shape (3,), got shape {centre.shape}")
    if np.any(np.abs(centre) > 2.0 * np.pi):
        raise ValueError(f"centre: angles must lie in [-2 pi, 2 pi] rad, got {centre.tolist()}")
    step = bounded("step", step, MIN_ANGLE_STEP, MAX_ANGLE_STEP, unit="rad")
    n_per_axis = integer("n_per_axis", n_per_axis, 2, ANN_MAX_SAMPLES_PER_AXIS)
    return centre, step, n_per_axis


def _box(centre: np.ndarray, step: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    half = 0.5 * (n - 1) * step
    return centre - half, centre + half


def ann_training_set(
    design: Design,
    *,
    centre: ArrayLike = (0.0, 0.0, 0.0),
    step: float = np.radians(1.0),
    n_per_axis: int = 10,
    sampling: str = "grid",
    seed: int = 0,
) -> AnnTrainingSet:
    """The training poses, their legs (IK) and octants.

    Parameters
    ----------
    design : Design
    centre : array_like, shape (3,), rad
        Centre of the box of poses (default home, which is singular for
        ``delta = 0``; see the module notes).
    step : float, rad
        Grid spacing (default 1 deg); the box is ``centre +- (n_per_axis - 1) / 2 * step``.
    n_per_axis : int
        Grid points per angle (>= 2); ``n_per_axis**3`` samples (default 1000).
    sampling : {"grid", "random"}
        ``"grid"``: nested loops, roll varied fastest, then pitch, then yaw.
        ``"random"``: the same number of poses uniform in the same box, drawn
        with ``np.random.default_rng(seed)``.
    seed : int
        Seed of the random sampling (unused for the grid).

    Returns
    -------
    AnnTrainingSet
        Arrays of ``N = n_per_axis**3`` rows.
    """
    centre, step, n = _check_box(centre, step, n_per_axis)
    if sampling not in _SAMPLINGS:
        raise ValueError(f"sampling: expected one of {_SAMPLINGS}, got {sampling!r}")
    if sampling == "grid":
        off = (np.arange(n) - 0.5 * (n - 1)) * step
        yaw, pitch, roll = np.meshgrid(off, off, off, indexing="ij")  # roll fastest
        q = centre + np.stack([roll.ravel(), pitch.ravel(), yaw.ravel()], axis=-1)
    else:
        lo, hi = _box(centre, step, n)
        q = np.random.default_rng(seed).uniform(lo, hi, size=(n**3, 3))
    return AnnTrainingSet(q=q, legs=ik(design, q), octants=joint_octants(design, q))


# ---------------------------------------------------------------------- the model
@dataclass(frozen=True, eq=False)
class AnnFK:
    """A trained ANN forward-kinematics estimator for one design (build it with :func:`train_ann`).

    Attributes
    ----------
    design : Design
        The wrist it was trained for (the legs it is given must be of this design).
    estimator : sklearn.compose.TransformedTargetRegressor
        The fitted scikit-learn model (input scaler + ``MLPRegressor``, output
        scaler).  Kept for reference; :meth:`predict` evaluates the same network
        from the frozen weights below.  Do not refit it.
    centre : (3,) rad ; step : rad ; n_per_axis : int ; sampling : str
        The training box (see :func:`ann_training_set`).
    hidden : tuple of int
        Hidden-layer sizes.
    octant_encoding : str
        ``"scaled"`` (six inputs) or ``"onehot"`` (27 inputs).
    solver : str
        The ``MLPRegressor`` solver used.
    seed : int
        Seed of the weights' initialisation (and of random sampling).
    n_samples : int
        Training-set size.
    leg_min, leg_max : (3,) m
        Range of each leg over the training set.
    train_rms : float, rad
        RMS over the training set of the geodesic angle between the ANN's
        rotation and the sample's.
    n_iter : int ; fit_converged : bool
        Optimiser iterations and whether it stopped before ``max_iter``.
    fit_time : float, s
        Wall time of the fit (not compared, not deterministic).
    """

    design: Design
    estimator: object = field(repr=False)
    centre: tuple[float, float, float]
    step: float
    n_per_axis: int
    sampling: str
    hidden: tuple[int, ...]
    octant_encoding: str
    solver: str
    seed: int
    n_samples: int
    leg_min: tuple[float, float, float]
    leg_max: tuple[float, float, float]
    train_rms: float
    n_iter: int
    fit_converged: bool
    fit_time: float = field(default=0.0, compare=False)
    _weights: tuple = field(default=(), repr=False)

    @property
    def box(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper corners of the training box, two ``(3,)`` arrays, rad."""
        return _box(np.asarray(self.centre), self.step, self.n_per_axis)

    def in_range(self, legs: ArrayLike, *, margin: float = 0.1) -> NDArray[np.bool_]:
        """Whether leg sets lie in the training range of the legs.

        Parameters
        ----------
        legs : array_like, shape (..., 3), m
        margin : float
            Allowed excess beyond ``[leg_min, leg_max]``, as a fraction of each
            leg's training span (default 0.1).

        Returns
        -------
        ok : ndarray, shape (...,), bool
            True where all three legs are within range.  Outside it the ANN
            extrapolates; :func:`fk_ann` still answers (Newton corrects a fair
            estimate) but the estimate may be poor.
        """
        legs = as_legs(legs)
        if not (np.isfinite(margin) and margin >= 0.0):
            raise ValueError(f"margin: must be a non-negative fraction, got {margin!r}")
        lo, hi = np.asarray(self.leg_min), np.asarray(self.leg_max)
        pad = margin * (hi - lo)
        return np.all((legs >= lo - pad) & (legs <= hi + pad), axis=-1)

    def predict(self, legs: ArrayLike, guess: ArrayLike | None = None) -> NDArray[np.float64]:
        """The raw ANN estimate of the orientation (no Newton refinement).

        Parameters
        ----------
        legs : array_like, shape (..., 3), m
            Leg lengths.
        guess : array_like, shape (..., 3), rad, optional
            Current / initial orientation ``[roll, pitch, yaw]``, used only for
            the octant inputs; broadcast against ``legs``.  Default: the centre
            of the training box.

        Returns
        -------
        q : ndarray, shape (..., 3), rad
            Estimated ``[roll, pitch, yaw]`` (broadcast shape of the inputs).
        """
        legs = as_legs(legs)
        guess = np.asarray(self.centre) if guess is None else as_angles(guess, "guess")
        try:
            shape = np.broadcast_shapes(legs.shape, guess.shape)
        except ValueError:
            raise ValueError(f"guess: shape {guess.shape} does not broadcast against legs {legs.shape}") from None
        octs = joint_octants(self.design, guess)  # on the guess's own shape: once for a single pose
        L = np.broadcast_to(legs, shape).reshape(-1, 3)
        O = np.broadcast_to(octs, shape).reshape(-1, 3)
        return self._forward(_encode(L, O, self.octant_encoding)).reshape(shape)

    def _forward(self, X: np.ndarray) -> np.ndarray:
        """The network on encoded inputs (N, n_in) -> (N, 3) rad (scalers included)."""
        x_mean, x_scale, coefs, intercepts, y_mean, y_scale = self._weights
        # Clipped far outside the training data (many standard deviations; valid inputs are
        # untouched): an absurd input (1e308 m) saturates the tanh layer instead of giving inf - inf.
        h = np.clip((X - x_mean) / x_scale, -ANN_INPUT_CLIP, ANN_INPUT_CLIP)
        for W, c in zip(coefs[:-1], intercepts[:-1]):
            h = np.tanh(h @ W + c)
        return (h @ coefs[-1] + intercepts[-1]) * y_scale + y_mean


def train_ann(
    design: Design,
    *,
    centre: ArrayLike = (0.0, 0.0, 0.0),
    step: float = np.radians(1.0),
    n_per_axis: int = 10,
    sampling: str = "grid",
    hidden: tuple[int, ...] = (4, 8),
    octant_encoding: str = "scaled",
    solver: str = "lbfgs",
    seed: int = 0,
    max_iter: int = 2000,
    tol: float = 1e-8,
    alpha: float = 1e-4,
) -> AnnFK:
    """Train the forward-kinematics network of paper §4.2 for one design.

    Six inputs (legs ``d_1, d_2, d_3`` and the octants of B_1, B_2, B_3), hidden
    layers of 4 and 8 tanh neurons, three outputs ``[roll, pitch, yaw]``,
    trained by back-propagation on 1000 IK-generated samples (the gradient is
    back-propagated; the steps are L-BFGS by default, ``"adam"`` / ``"sgd"``
    being the gradient-descent variants).  The interpretation of the
    training set and of the octants is in the module notes.

    Parameters
    ----------
    design : Design
    centre : array_like, shape (3,), rad
        Centre of the training box (default home; singular for ``delta = 0``,
        see the module notes).
    step : float, rad
        Grid spacing, default 1 deg.
    n_per_axis : int
        Samples per angle (>= 2): ``n_per_axis**3`` samples, default 1000.
    sampling : {"grid", "random"}
        See :func:`ann_training_set`.
    hidden : tuple of int
        Hidden-layer sizes, default the paper's ``(4, 8)``.
    octant_encoding : {"scaled", "onehot"}
        ``"scaled"`` (default, the paper's six inputs): octant / 7.
        ``"onehot"``: 8 indicator inputs per joint.
    solver : {"lbfgs", "adam", "sgd"}
        ``MLPRegressor`` solver; L-BFGS is the fastest and most accurate on
        1000 samples.
    seed : int
        ``random_state`` of the weights (and seed of ``sampling="random"``).
    max_iter : int
        Optimiser iteration limit.  The fit's work, ``n_per_axis**3`` samples x the network's weights
        x ``max_iter``, is at most ``ANN_MAX_WORK`` (1e11, ~4-17 min), and samples x hidden units at
        most ``ANN_MAX_ACTIVATIONS`` (1e8, ~3 GB).
    tol : float
        Optimiser tolerance (for L-BFGS, the gradient tolerance of the loss on
        standardised outputs).
    alpha : float
        L2 penalty of ``MLPRegressor``.

    Returns
    -------
    AnnFK
        The fitted model with its training metadata.  Training takes well under
        a second for the defaults.
    """
    as_design(design)
    centre, step, n = _check_box(centre, step, n_per_axis)
    try:
        if isinstance(hidden, (str, bytes)):
            raise TypeError
        hidden = tuple(integer("hidden", h, 1, ANN_MAX_LAYER) for h in hidden)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"hidden: expected a non-empty sequence of integers in [1, {ANN_MAX_LAYER}], "
                         f"got {hidden!r}") from exc
    if not hidden:
        raise ValueError(f"hidden: expected a non-empty sequence of positive integers, got {hidden!r}")
    if octant_encoding not in _ENCODINGS:
        raise ValueError(f"octant_encoding: expected one of {_ENCODINGS}, got {octant_encoding!r}")
    if solver not in _SOLVERS:
        raise ValueError(f"solver: expected one of {_SOLVERS}, got {solver!r}")
    seed = seed_value(seed)
    max_iter = integer("max_iter", max_iter, 1, MAX_ITERATIONS)
    tol = bounded("tol", tol, 0.0, 1.0)
    alpha = bounded("alpha", alpha, 0.0, 1e6)
    samples = n**3
    widths = (6 if octant_encoding == "scaled" else 27, *hidden, 3)
    n_weights = sum(a * b + b for a, b in zip(widths, widths[1:]))
    work_limit("n_per_axis", f"training {samples} samples x {n_weights} weights (hidden {hidden}) x {max_iter} "
               "iterations", float(samples) * n_weights * max_iter, ANN_MAX_WORK, unit="weight updates",
               seconds=5e-9 * samples * n_weights * max_iter, hint="fewer samples, smaller layers or a lower max_iter")
    work_limit("hidden", f"{samples} samples x {sum(hidden)} hidden units", float(samples) * sum(hidden),
               ANN_MAX_ACTIVATIONS, unit="activations", nbytes=32.0 * samples * sum(hidden),
               hint="fewer samples or smaller layers")

    from sklearn.compose import TransformedTargetRegressor  # after the checks: a refusal is immediate
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.neural_network import MLPRegressor
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import StandardScaler
    from threadpoolctl import threadpool_limits

    data = ann_training_set(design, centre=centre, step=step, n_per_axis=n, sampling=sampling, seed=int(seed))
    X = _encode(data.legs, data.octants, octant_encoding)
    mlp = MLPRegressor(
        hidden_layer_sizes=hidden,
        activation="tanh",
        solver=solver,
        alpha=alpha,
        max_iter=int(max_iter),
        tol=tol,
        random_state=int(seed),
    )
    est = TransformedTargetRegressor(
        regressor=Pipeline([("scale", StandardScaler()), ("mlp", mlp)]),
        transformer=StandardScaler(),
    )
    t0 = time.perf_counter()
    # One BLAS thread: the matrices are tiny (1000 x 8), and extra threads only
    # contend for the cores.
    with warnings.catch_warnings(), threadpool_limits(limits=1, user_api="blas"):
        warnings.simplefilter("ignore", ConvergenceWarning)  # reported as fit_converged instead
        est.fit(X, data.q)
    fit_time = time.perf_counter() - t0

    xs = est.regressor_.named_steps["scale"]
    net = est.regressor_.named_steps["mlp"]
    ys = est.transformer_
    weights = (
        readonly(xs.mean_),
        readonly(xs.scale_),
        tuple(readonly(W) for W in net.coefs_),
        tuple(readonly(c) for c in net.intercepts_),
        readonly(ys.mean_),
        readonly(ys.scale_),
    )
    model = AnnFK(
        design=design,
        estimator=est,
        centre=cast("tuple[float, float, float]", tuple(float(c) for c in centre)),  # _check_box: shape (3,)
        step=step,
        n_per_axis=n,
        sampling=sampling,
        hidden=hidden,
        octant_encoding=octant_encoding,
        solver=solver,
        seed=int(seed),
        n_samples=int(data.q.shape[0]),
        leg_min=cast("tuple[float, float, float]", tuple(float(v) for v in data.legs.min(axis=0))),  # legs: (N, 3)
        leg_max=cast("tuple[float, float, float]", tuple(float(v) for v in data.legs.max(axis=0))),
        train_rms=0.0,
        n_iter=int(net.n_iter_),
        fit_converged=bool(net.n_iter_ < max_iter),
        fit_time=fit_time,
        _weights=weights,
    )
    err = rotation_angle(rotation_unchecked(model._forward(X)), rotation_unchecked(data.q))
    object.__setattr__(model, "train_rms", float(np.sqrt(np.mean(err**2))))
    return model


# ---------------------------------------------------------------------- solving
def fk_ann(model: AnnFK, legs: ArrayLike, guess: ArrayLike | None = None, *,
           options: NewtonOptions = _DEFAULT) -> FKResult:
    """Forward kinematics by the ANN estimate refined by Newton-Raphson (paper §4.2).

    Parameters
    ----------
    model : AnnFK
        From :func:`train_ann`; its design is the wrist solved for.
    legs : array_like, shape (..., 3), m
        Leg lengths.
    guess : array_like, shape (..., 3), rad, optional
        Current / initial orientation (its octants are the ANN's octant inputs);
        broadcast against ``legs``.  Default: the centre of the training box.
    options : NewtonOptions
        Settings of the Newton refinement (:func:`parawrist.fk`).

    Returns
    -------
    FKResult
        ``q`` (broadcast shape, rad) and the Newton status; ``iterations`` counts
        the Newton trials after the ANN estimate.  ``model.predict`` gives the
        raw estimate.

    Raises
    ------
    ValueError
        Non-finite, non-positive or wrongly shaped input.
    NoAssemblyError
        Some leg set cannot be assembled.
    """
    if not isinstance(model, AnnFK):
        raise ValueError(f"model: expected an AnnFK (see train_ann), got {type(model).__name__}")
    instance_of("options", options, NewtonOptions)
    estimate = model.predict(legs, guess)
    legs = np.broadcast_to(as_legs(legs), estimate.shape)
    return fk(model.design, legs, estimate, options=options)


def _random_direction(rng: np.random.Generator, n: int) -> np.ndarray:
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


@dataclass(frozen=True, eq=False)
class AnnValidation(MetricsRecord):
    """What :func:`validate_ann` measures (all floats); also a read-only dict of the same keys.

    ``n`` poses, ``perturb_rad`` the perturbation of the initial poses (0 for a cold start);
    ``centre_err_*`` answering the box centre (the trivial baseline); ``ann_err_*`` the raw ANN
    fed the initial pose's octants and ``ann_true_octants_err_*`` fed the true pose's (a
    diagnostic only); for each solver ``ann_newton``, ``newton_centre`` (Newton from the box
    centre) and ``newton_initial`` (Newton from the initial pose): ``*_err_max_rad``,
    ``*_err_rms_rad``, ``*_iterations_mean``, ``*_iterations_max``, ``*_converged`` (fraction),
    ``*_fallback`` (fraction) and ``*_recovered`` (fraction within :data:`RECOVERED_TOL` rad of
    the true pose).  Errors are geodesic angles, rad, and also degrees (``_deg``) for the
    estimates.  :meth:`to_dict` gives the JSON form.
    """

    n: float
    perturb_rad: float
    centre_err_max_rad: float
    centre_err_rms_rad: float
    centre_err_max_deg: float
    centre_err_rms_deg: float
    ann_err_max_rad: float
    ann_err_rms_rad: float
    ann_err_max_deg: float
    ann_err_rms_deg: float
    ann_true_octants_err_max_rad: float
    ann_true_octants_err_rms_rad: float
    ann_true_octants_err_max_deg: float
    ann_true_octants_err_rms_deg: float
    ann_newton_err_max_rad: float
    ann_newton_err_rms_rad: float
    ann_newton_iterations_mean: float
    ann_newton_iterations_max: float
    ann_newton_converged: float
    ann_newton_fallback: float
    ann_newton_recovered: float
    newton_centre_err_max_rad: float
    newton_centre_err_rms_rad: float
    newton_centre_iterations_mean: float
    newton_centre_iterations_max: float
    newton_centre_converged: float
    newton_centre_fallback: float
    newton_centre_recovered: float
    newton_initial_err_max_rad: float
    newton_initial_err_rms_rad: float
    newton_initial_iterations_mean: float
    newton_initial_iterations_max: float
    newton_initial_converged: float
    newton_initial_fallback: float
    newton_initial_recovered: float


def _stats(prefix: str, err: np.ndarray, out: dict, *, degrees: bool = False) -> None:
    out[f"{prefix}_err_max_rad"] = float(err.max())
    out[f"{prefix}_err_rms_rad"] = float(np.sqrt(np.mean(err**2)))
    if degrees:
        out[f"{prefix}_err_max_deg"] = float(np.degrees(err.max()))
        out[f"{prefix}_err_rms_deg"] = float(np.degrees(np.sqrt(np.mean(err**2))))


def validate_ann(
    model: AnnFK,
    *,
    n: int = 100,
    seed: int = 1,
    initial: str = "perturbed",
    perturb: float = np.radians(1.0),
    options: NewtonOptions = _DEFAULT,
) -> AnnValidation:
    """Check the method on random poses of the training box (the paper's 100-pose validation).

    ``n`` poses are drawn uniformly in the training box with
    ``np.random.default_rng(seed)``, their legs computed by IK and solved
    forward.  Errors are geodesic angles between the solved and true rotations.

    Parameters
    ----------
    model : AnnFK
    n : int
        Number of validation poses (default 100, as the paper).
    seed : int
        Seed of the poses (and of the perturbations).
    initial : {"perturbed", "centre"}
        The "initial position of the platform" whose octants feed the ANN:
        ``"perturbed"`` (default; tracking) the true pose moved by ``perturb``
        rad in a random direction of angle space, ``"centre"`` the box centre
        (a cold start).
    perturb : float, rad
        Size of the perturbation (default 1 deg, the training resolution).
    options : NewtonOptions

    Returns
    -------
    AnnValidation
        Every measured figure (see :class:`AnnValidation`); a read-only mapping of the same
        keys as well, ``to_dict()`` for JSON.
    """
    if not isinstance(model, AnnFK):
        raise ValueError(f"model: expected an AnnFK (see train_ann), got {type(model).__name__}")
    n = integer("n", n, 1, ANN_MAX_SAMPLES_PER_AXIS**3)
    seed = seed_value(seed)
    if not isinstance(initial, str) or initial not in ("perturbed", "centre"):
        raise ValueError(f"initial: expected 'perturbed' or 'centre', got {initial!r}")
    perturb = bounded("perturb", perturb, 0.0, MAX_ANGLE_STEP, unit="rad")
    instance_of("options", options, NewtonOptions)
    design = model.design
    rng = np.random.default_rng(seed)
    lo, hi = model.box
    q = rng.uniform(lo, hi, size=(n, 3))
    legs = ik(design, q)
    centre = np.broadcast_to(np.asarray(model.centre), q.shape)
    if initial == "perturbed":
        q0 = q + perturb * _random_direction(rng, n)
    else:
        q0 = centre
    Rt = rotation_unchecked(q)

    def err(qs):
        return rotation_angle(rotation_unchecked(qs), Rt)

    out: dict = {"n": float(n), "perturb_rad": float(perturb) if initial == "perturbed" else 0.0}
    _stats("centre", err(centre), out, degrees=True)
    est = model.predict(legs, q0)
    _stats("ann", err(est), out, degrees=True)
    est_true = model._forward(_encode(legs, joint_octants(design, q), model.octant_encoding))
    _stats("ann_true_octants", err(est_true), out, degrees=True)
    for name, start in (("ann_newton", est), ("newton_centre", centre), ("newton_initial", q0)):
        res = fk(design, legs, start, options=options)
        e = err(res.q)
        _stats(name, e, out)
        out[f"{name}_iterations_mean"] = float(res.iterations.mean())
        out[f"{name}_iterations_max"] = float(res.iterations.max())
        out[f"{name}_converged"] = float(res.converged.mean())
        out[f"{name}_fallback"] = float(res.fallback.mean())
        out[f"{name}_recovered"] = float(np.mean(e < RECOVERED_TOL))
    return AnnValidation(**out)
