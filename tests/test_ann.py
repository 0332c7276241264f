"""ANN + Newton-Raphson local forward kinematics (paper §4.2)."""

from __future__ import annotations

import numpy as np
import pytest

from parawrist import Design, NewtonOptions
from parawrist.kinematics.forward.ann import (
    RECOVERED_TOL,
    AnnFK,
    ann_training_set,
    fk_ann,
    joint_octants,
    octant,
    train_ann,
    validate_ann,
)
from parawrist.kinematics.forward.local import fk
from parawrist.kinematics.inverse import ik, leg_geometry
from parawrist.rotations import rotation, rotation_angle

# A box centred away from the singular line roll = yaw = 0 (delta = 0): there the
# legs determine the pose inside the box.
OFFSET = (0.1, -0.05, 0.2)
DEG = np.radians(1.0)


@pytest.fixture(scope="module")
def design():
    return Design.preset("paper-optimized")


@pytest.fixture(scope="module")
def model_offset(design):
    return train_ann(design, centre=OFFSET, seed=0)


@pytest.fixture(scope="module")
def model_home(design):
    return train_ann(design, seed=0)


def _box_poses(model: AnnFK, n: int, seed: int) -> np.ndarray:
    lo, hi = model.box
    return np.random.default_rng(seed).uniform(lo, hi, size=(n, 3))


# ---------------------------------------------------------------------- octants
def test_octant_hand_cases():
    v = [
        (1, 2, 3), (-1, 2, 3), (1, -2, 3), (-1, -2, 3),
        (1, 2, -3), (-1, 2, -3), (1, -2, -3), (-1, -2, -3),
    ]
    assert octant(v).tolist() == list(range(8))
    # Tie rule: a zero component (either sign of zero) counts as positive.
    assert octant([(0.0, 0.0, 0.0), (-0.0, -0.0, -0.0), (0.0, -1e-300, 0.0)]).tolist() == [0, 0, 2]
    assert octant(np.ones((2, 4, 3))).shape == (2, 4)


def test_joint_octants_hand_cases(design):
    # Home (delta = 0): B1 = rp (1, 0, 0), B2 = rp (-1/2, +, 0), B3 = rp (-1/2, -, 0).
    assert joint_octants(design, (0.0, 0.0, 0.0)).tolist() == [0, 1, 3]
    # Negative yaw turns B1 towards -y; its y bit is the sign of yaw.
    assert joint_octants(design, (0.0, 0.0, -0.01))[0] == 2
    # Positive pitch tips B1 down: z of R b1 = -rp sin(pitch) < 0.
    assert joint_octants(design, (0.0, 0.01, 0.0))[0] == 4
    # Agrees with the vectors themselves, batched.
    q = np.random.default_rng(3).uniform(-0.3, 0.3, size=(4, 5, 3))
    assert np.array_equal(joint_octants(design, q), octant(leg_geometry(design, q).b))


# ---------------------------------------------------------------------- training set
def test_training_set_is_a_1deg_grid_and_ik_consistent(design):
    ts = ann_training_set(design, centre=OFFSET)
    assert ts.q.shape == ts.legs.shape == ts.octants.shape == (1000, 3)
    assert len(np.unique(np.round(ts.q / DEG, 6), axis=0)) == 1000
    np.testing.assert_allclose(ts.q.mean(axis=0), OFFSET, atol=1e-15)
    np.testing.assert_allclose(ts.q.max(axis=0) - ts.q.min(axis=0), 9 * DEG, rtol=1e-12)
    # Nested loops: roll varies fastest, by one step, then pitch, then yaw.
    np.testing.assert_allclose(ts.q[1] - ts.q[0], (DEG, 0, 0), atol=1e-15)
    np.testing.assert_allclose(ts.q[10] - ts.q[0], (0, DEG, 0), atol=1e-15)
    np.testing.assert_allclose(ts.q[100] - ts.q[0], (0, 0, DEG), atol=1e-15)
    # Legs by IK: the compiled kernel against the NumPy leg vectors of Eq. 1, and
    # FK from the sample itself stays there.
    np.testing.assert_allclose(ts.legs, leg_geometry(design, ts.q).d, rtol=0, atol=1e-15)
    res = fk(design, ts.legs, ts.q)
    assert res.converged.all() and res.iterations.max() <= 1
    assert np.array_equal(ts.octants, joint_octants(design, ts.q))


def test_training_set_random_sampling_is_seeded_and_in_the_box(design):
    a = ann_training_set(design, centre=OFFSET, sampling="random", seed=5)
    b = ann_training_set(design, centre=OFFSET, sampling="random", seed=5)
    c = ann_training_set(design, centre=OFFSET, sampling="random", seed=6)
    assert a.q.shape == (1000, 3)
    assert np.array_equal(a.q, b.q) and not np.array_equal(a.q, c.q)
    assert np.all(np.abs(a.q - OFFSET) <= 4.5 * DEG)
    np.testing.assert_allclose(a.legs, ik(design, a.q), atol=0)


# ---------------------------------------------------------------------- ANN + Newton
def test_ann_newton_recovers_validation_poses_offset_box(design, model_offset):
    q = _box_poses(model_offset, 100, seed=11)
    legs = ik(design, q)
    res = fk_ann(model_offset, legs, model_offset.centre)  # cold start: octants of the box centre
    assert res.converged.all() and not res.fallback.any()
    assert rotation_angle(rotation(res.q), rotation(q)).max() < 1e-9
    np.testing.assert_allclose(res.q, q, atol=1e-9)

    v = validate_ann(model_offset, n=100, seed=1)
    assert v["ann_newton_converged"] == 1.0 and v["ann_newton_recovered"] == 1.0
    assert v["ann_newton_err_max_rad"] < RECOVERED_TOL
    v = validate_ann(model_offset, n=100, seed=1, initial="centre")
    assert v["ann_newton_recovered"] == 1.0


def test_ann_newton_home_box_recovers_poses_on_the_initial_branch(design, model_home):
    """The default box straddles the fold yaw ~ 0 (singular line roll = yaw = 0)."""
    rng = np.random.default_rng(1)
    q = _box_poses(model_home, 100, seed=12)
    q0 = q + rng.uniform(-DEG, DEG, size=q.shape)  # previous pose of a tracked motion
    legs = ik(design, q)
    # Near the fold the pose error is the leg residual over the smallest singular
    # value of J (down to 7e-5 m/rad here): ask Newton for 1e-14 m, not the
    # default 1e-12 m, to resolve the pose to 1e-9 rad.
    res = fk_ann(model_home, legs, q0, options=NewtonOptions(tol=1e-14))
    assert res.converged.all()
    np.testing.assert_allclose(ik(design, res.q), legs, atol=1e-14)  # an assembly mode, always
    err = rotation_angle(rotation(res.q), rotation(q))
    same = np.all(joint_octants(design, q0) == joint_octants(design, q), axis=-1)
    assert same.sum() >= 70
    assert err[same].max() < 1e-9  # the initial pose's octants are right: recovered
    # The others land on the mirror mode only when the initial pose is on the other
    # side of yaw = 0, i.e. its B1 octant has the wrong y bit.
    lost = err >= 1e-9
    assert lost.sum() <= 15
    assert np.all(np.sign(q0[lost, 2]) != np.sign(q[lost, 2]))
    assert np.all(np.abs(q[lost, 2]) < 1.5 * DEG)

    v = validate_ann(model_home, n=100, seed=1)
    assert v["ann_newton_converged"] == 1.0 and v["ann_newton_recovered"] >= 0.85
    # From home itself the octants carry no yaw sign (tie rule): the branch is a coin toss.
    cold = validate_ann(model_home, n=100, seed=1, initial="centre")
    assert cold["ann_newton_converged"] == 1.0
    assert 0.2 < cold["ann_newton_recovered"] < 0.8


def test_ann_alone_is_finite_and_beats_the_box_centre(model_offset, model_home):
    for model in (model_offset, model_home):
        v = validate_ann(model, n=100, seed=1)
        assert all(np.isfinite(x) for x in v.values())
        assert v["ann_err_rms_rad"] < 0.2 * v["centre_err_rms_rad"]
        assert v["ann_err_max_rad"] < v["centre_err_max_rad"]
        np.testing.assert_allclose(v["ann_err_max_deg"], np.degrees(v["ann_err_max_rad"]))
        # ... and a better start than the box centre for Newton.
        assert v["ann_newton_iterations_mean"] < v["newton_centre_iterations_mean"]
    v = validate_ann(model_offset, n=100, seed=1)
    assert v["ann_err_max_deg"] < 0.5  # measured 0.13 deg; the box is +-4.5 deg
    assert model_offset.train_rms < np.radians(0.2)


def test_predict_batches_and_matches_sklearn(design, model_offset):
    from parawrist.kinematics.forward.ann import _encode

    q = _box_poses(model_offset, 10, seed=4).reshape(2, 5, 3)
    legs = ik(design, q)
    est = model_offset.predict(legs, model_offset.centre)
    assert est.shape == (2, 5, 3)
    one = np.stack([model_offset.predict(legs[i, j], model_offset.centre) for i in range(2) for j in range(5)])
    np.testing.assert_allclose(est.reshape(-1, 3), one, rtol=0, atol=1e-15)
    X = _encode(legs.reshape(-1, 3), joint_octants(design, np.broadcast_to(model_offset.centre, (10, 3))), "scaled")
    assert X.shape == (10, 6)  # the paper's six inputs
    np.testing.assert_allclose(est.reshape(-1, 3), model_offset.estimator.predict(X), rtol=0, atol=1e-12)
    assert np.array_equal(model_offset.predict(legs), est)  # default guess: the box centre
    res = fk_ann(model_offset, legs[0], q[0])
    assert res.q.shape == (5, 3) and res.converged.shape == (5,)


def test_training_metadata_and_range(design, model_offset):
    m = model_offset
    assert m.n_samples == 1000 and m.hidden == (4, 8) and m.octant_encoding == "scaled"
    assert m.design == design and m.centre == OFFSET
    ts = ann_training_set(design, centre=OFFSET)
    assert m.in_range(ts.legs, margin=0.0).all()
    assert not m.in_range([design.stroke[1]] * 3).any()
    assert m.in_range(np.broadcast_to(ts.legs[0], (2, 3, 3))).shape == (2, 3)


def test_other_options_train_and_recover(design):
    for kw in ({"octant_encoding": "onehot"}, {"sampling": "random"}):
        m = train_ann(design, centre=OFFSET, seed=0, **kw)
        v = validate_ann(m, n=50, seed=2)
        assert v["ann_newton_recovered"] == 1.0, kw
        assert v["ann_err_rms_rad"] < 0.2 * v["centre_err_rms_rad"], kw


def test_same_seed_same_predictions(design, model_offset):
    legs = ik(design, _box_poses(model_offset, 20, seed=7))
    again = train_ann(design, centre=OFFSET, seed=0)
    assert np.array_equal(again.predict(legs, OFFSET), model_offset.predict(legs, OFFSET))
    assert again.train_rms == model_offset.train_rms and again.n_iter == model_offset.n_iter
    assert validate_ann(again) == validate_ann(model_offset)
    other = train_ann(design, centre=OFFSET, seed=1)
    assert not np.array_equal(other.predict(legs, OFFSET), model_offset.predict(legs, OFFSET))


# ---------------------------------------------------------------------- bad input
def test_bad_inputs_raise_value_error_naming_the_argument(design, model_offset):
    good = ik(design, OFFSET)
    with pytest.raises(ValueError, match="legs"):
        model_offset.predict([np.nan, 0.25, 0.25], OFFSET)
    with pytest.raises(ValueError, match="legs"):
        fk_ann(model_offset, [0.25, 0.25], OFFSET)
    with pytest.raises(ValueError, match="legs"):
        fk_ann(model_offset, [0.25, -0.25, 0.25], OFFSET)
    with pytest.raises(ValueError, match="guess"):
        fk_ann(model_offset, good, [0.0, np.inf, 0.0])
    with pytest.raises(ValueError, match="model"):
        fk_ann(design, good, OFFSET)
    with pytest.raises(ValueError, match="n_per_axis"):
        train_ann(design, n_per_axis=1)
    with pytest.raises(ValueError, match="n_per_axis"):
        ann_training_set(design, n_per_axis=2.5)
    with pytest.raises(ValueError, match="step"):
        train_ann(design, step=-np.radians(1.0))
    with pytest.raises(ValueError, match="step"):
        ann_training_set(design, step=0.0)
    with pytest.raises(ValueError, match="centre"):
        train_ann(design, centre=(0.0, 0.0))
    with pytest.raises(ValueError, match="sampling"):
        ann_training_set(design, sampling="sobol")
    with pytest.raises(ValueError, match="octant_encoding"):
        train_ann(design, octant_encoding="binary")
    with pytest.raises(ValueError, match="hidden"):
        train_ann(design, hidden=(4, 0))
    with pytest.raises(ValueError, match="n"):
        validate_ann(model_offset, n=0)
    with pytest.raises(ValueError, match="margin"):
        model_offset.in_range(good, margin=-1.0)


def test_validation_record(model_offset):
    import json

    from parawrist.kinematics.forward.ann import AnnValidation

    v = validate_ann(model_offset, n=20, seed=3)
    assert isinstance(v, AnnValidation)
    d = v.to_dict()
    assert list(d) == list(v) and d == v and v["n"] == v.n == 20.0
    assert list(d)[:6] == ["n", "perturb_rad", "centre_err_max_rad", "centre_err_rms_rad", "centre_err_max_deg",
                           "centre_err_rms_deg"]
    assert list(d)[-7:] == [f"newton_initial_{k}" for k in ("err_max_rad", "err_rms_rad", "iterations_mean",
                                                            "iterations_max", "converged", "fallback", "recovered")]
    assert json.loads(json.dumps(v)) == d
    with pytest.raises(TypeError):
        v["n"] = 1.0
