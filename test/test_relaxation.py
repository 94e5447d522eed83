"""Min-time decided by one limit alone (relaxation.py, optimal.decided_by_one) against the
search it skips (optimal.physical_minimum_time) and the wider shape search (81 starts)."""
import math

import numpy as np
import pytest

from cover_sim.random_limits import torque_cases
from cover_planner import optimal, physical, relaxation
from cover_planner.limits import Limits
from cover_planner.motor import MotorParameters
from cover_planner.optimal import OPTIMAL_PEAK_FACTOR, OPTIMAL_SHAPE, WIDER_STARTS, \
    decided_by_one, fits, minimum_time, physical_minimum_time, search_minimum_time

MOVE = math.radians(120.0)
MOTOR = MotorParameters()
#: the nanosecond grid moves a shape's exact shortest time by up to a nanosecond or two
GRID = 2e-9


def test_table_one_is_decided_by_the_torque_as_the_search_decides_it():
    decided = decided_by_one(0.0, MOVE, Limits.table_one(), MOTOR)
    searched = physical_minimum_time(0.0, MOVE, Limits.table_one(), MOTOR)
    assert decided is not None and fits(decided, Limits.table_one(), MOTOR)
    assert abs(decided.t3 - searched.t3) <= GRID
    assert Limits.table_one().worst(decided.peaks(MOTOR))[0] == 'torque'


def test_the_torques_newton_finds_the_searchs_shape_under_torque_alone():
    t3 = math.sqrt(OPTIMAL_PEAK_FACTOR * MOVE * MOTOR.inertia / 1.27)
    shape, duration = relaxation.torque_limited_shape(MOVE, 1.27, MOTOR, OPTIMAL_SHAPE, t3)
    theirs, their_duration = physical.fastest(
        physical.problem(MOVE, Limits(torque=1.27), MOTOR), optimal.MIN_TIME_STARTS)
    assert duration == pytest.approx(their_duration, rel=1e-12)
    assert shape == pytest.approx(theirs, abs=1e-7)
    assert shape.accel_width > shape.decel_width  # the damping helps the deceleration


@pytest.mark.parametrize('seed', [1, 2])
def test_a_decided_plan_is_never_longer_than_the_search_and_meets_every_limit(seed):
    decided = 0
    for theta0, move, limits, motor in torque_cases(40, seed):
        profile = minimum_time(theta0, theta0 + move, limits, motor)
        searched = physical_minimum_time(theta0, theta0 + move, limits, motor)
        assert fits(profile, limits, motor)
        assert profile.t3 <= searched.t3 + GRID, (theta0, move, limits, motor)
        decided += decided_by_one(theta0, theta0 + move, limits, motor) is not None
    assert decided >= 10  # both ways are taken: the test checks the decided ones


def test_a_decided_plan_is_never_longer_than_the_wider_search():
    cases = [(0.0, MOVE, Limits.table_one(), MOTOR),
             (0.0, math.radians(300.0), Limits(torque=0.5, voltage=48.0), MOTOR),
             (0.0, math.radians(20.0), Limits(acceleration=400.0, voltage=24.0), MOTOR),
             (0.0, MOVE, Limits(velocity=12.0, torque=1.27, voltage=24.0), MOTOR),
             (0.3, -math.radians(250.0), Limits(velocity=5.0, torque=0.5), MOTOR)]
    for theta0, move, limits, motor in cases:
        assert decided_by_one(theta0, theta0 + move, limits, motor) is not None
        wider = search_minimum_time(theta0, theta0 + move, limits, motor, WIDER_STARTS)
        assert minimum_time(theta0, theta0 + move, limits, motor).t3 <= wider.t3 + GRID


def test_a_velocity_cap_with_the_torque_is_decided_with_a_cruise_at_the_cap():
    limits = Limits(velocity=12.0, torque=1.27)
    decided = decided_by_one(0.0, MOVE, limits, MOTOR)
    assert decided is not None and decided.t2 - decided.t1 > 0.01
    assert decided.peaks(MOTOR).velocity == pytest.approx(12.0, rel=1e-9)
    assert decided.peaks(MOTOR).torque == pytest.approx(1.27, rel=1e-8)
    assert abs(decided.t3 - physical_minimum_time(0.0, MOVE, limits, MOTOR).t3) <= GRID


def test_a_limit_at_the_decided_plans_own_peak_perturbed_by_ulps_still_plans_it():
    """A voltage limit at the Table I plan's own voltage peak, a few ulps either side: just
    above, the torque still decides; just below, the search does; the durations agree."""
    peak = decided_by_one(0.0, MOVE, Limits.table_one(), MOTOR).peaks(MOTOR).voltage
    for ulps in (-4, -1, 0, 1, 4):
        limits = Limits(voltage=peak * (1.0 + ulps * np.finfo(float).eps), torque=1.27)
        profile = minimum_time(0.0, MOVE, limits, MOTOR)
        assert fits(profile, limits, MOTOR)
        assert abs(profile.t3 - physical_minimum_time(0.0, MOVE, limits, MOTOR).t3) <= \
            1e-6 * profile.t3


def test_no_decision_where_another_limit_binds_or_the_damping_is_large():
    assert decided_by_one(0.0, MOVE, Limits(voltage=9.0, torque=1.27), MOTOR) is None
    assert decided_by_one(0.0, MOVE, Limits(voltage=24.0), MOTOR) is None
    heavy = MotorParameters(damping=0.2)  # f t3 / J about 10: not a small perturbation
    t3 = math.sqrt(OPTIMAL_PEAK_FACTOR * MOVE * heavy.inertia / 1.27)
    assert heavy.damping * t3 / heavy.inertia > relaxation.DAMPING_REACH
    assert relaxation.torque_limited_shape(MOVE, 1.27, heavy, OPTIMAL_SHAPE, t3) is None
