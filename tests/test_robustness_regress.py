"""Regressions of issue 18's changes found by the before/after robustness table (708b319 -> af93e70).

* The scheduled leg servo's task-space blend (:func:`parawrist._core.loop.leg_servo_scheduled`) comes in
  during tracking wherever the pose or the reference is near the singular surface (the roll flip of
  Tab. 2 near 19 s).  Its task-space demand had no integral, and the integrator holds while the blend is
  on, so the integral's share of the command vanished there: with the plant 20 % heavier than the
  controller's model (gravity the integral had taken up) and every realism option, the RMS pointing
  error after acquisition rose (0.0541 -> 0.0592 mrad over 10 seeds, +9 %; seed 0: 0.0616 mrad, 0.0564
  with the fix).  The held integral's part now stays in the task-space demand (``J^+ ki int e``,
  damped as the leg-space demand).
"""

import numpy as np
import pytest

from parawrist.sentry.scenario import Scenario, run_scenario, sentry_design

REAL = "encoders+friction+latency"


@pytest.fixture(scope="module")
def design():
    return sentry_design()


@pytest.fixture(scope="module")
def heavy_runs(design):
    """The kinematic leg servo on Tab. 2 walking, the plant 20 % heavier than its model, every realism
    option, encoder seeds 0 and 1."""
    return [run_scenario("kinematic", Scenario(mass_error=0.2, realism=REAL, seed=s), design=design) for s in (0, 1)]


def test_leg_servo_heavy_plant_keeps_its_integral_through_the_roll_flip(heavy_runs):
    """RMS after acquisition over seeds 0 and 1: 0.0616 / 0.0720 mrad before the fix (af93e70),
    0.0564 / 0.0589 after; the bound 0.060 (the mean of the two) fails on the old law."""
    for run in heavy_runs:
        assert run.status == "ok"
        assert run.metrics["acquisition_time_s"] <= 1.0
    rms = np.array([run.metrics["rms_pointing_error_mrad"] for run in heavy_runs])
    assert float(np.mean(rms)) < 0.060, rms


def test_heavy_plant_seed_6_stays_on_its_branch(design):
    """The kinematic leg servo, Tab. 2 walking, +20 % mass, every realism option, encoder seed 6: on af93e70
    ``branch_error+not_acquired`` (the plant driven onto the mirror mode, yaw +34 deg for -34 deg): the monitor
    switched 20 periods after a reseed next to the fold; without a gyro it now holds the other hypothesis
    ``BRANCH_MIN_HOLD_LEGS`` periods first, and the run must acquire."""
    run = run_scenario("kinematic", Scenario(mass_error=0.2, realism=REAL, seed=6), design=design)
    assert run.status == "ok" and run.metrics["acquisition_time_s"] <= 1.0
