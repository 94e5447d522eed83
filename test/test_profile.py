"""The profile of eq. 10-17: boundary conditions, continuity, exact peaks, the paper's figures."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from cover_planner.optimal import optimal_profile, symmetric_profile
from cover_planner.profile import Profile, paper_profile, peak_abs, quintic_hermite
from cover_planner.motor import MotorParameters

MOVE = math.radians(120.0)

angles = st.floats(-2 * math.pi, 2 * math.pi)
durations = st.floats(0.01, 10.0)


def moves():
    return st.tuples(angles, angles).filter(lambda m: abs(m[1] - m[0]) > 1e-3)


def dense_peaks(profile, samples=400001):
    # jerk jumps at t1 and t2: sample both one-sided limits there
    knots = profile.boundaries
    t = np.concatenate([np.linspace(0.0, profile.t3, samples),
                        np.nextafter(knots, -np.inf)[1:], knots])
    motion = profile.sample(t)
    motor = MotorParameters()
    return (np.abs(motion.velocity).max(), np.abs(motion.acceleration).max(),
            np.abs(motion.jerk).max(),
            np.abs(motor.voltage(motion.velocity, motion.acceleration)).max(),
            np.abs(motor.torque(motion.velocity, motion.acceleration)).max())


def close(a, b, scale, rel=1e-9):
    assert abs(a - b) <= rel * scale, (a, b)


@pytest.mark.parametrize('b, expected', [(0.21, 27124.77396021), (0.302, 21347.65365567)])
def test_paper_family_peaks_match_section_v(b, expected):
    """Fig. 4 reports 2.8e4 and Fig. 6 2.1e4 deg/s^2; the family's closed form is
    1.5 theta3 / (t1 (t3 - t1))."""
    peak = math.degrees(paper_profile(0.0, MOVE, 0.2, b).peaks().acceleration)
    t1 = b * 0.2
    assert peak == pytest.approx(1.5 * 120.0 / (t1 * (0.2 - t1)), rel=1e-12)
    assert peak == pytest.approx(expected, rel=1e-10)
    assert round(peak, -3) / 1e4 == {0.21: 2.7, 0.302: 2.1}[b]


def test_paper_family_reaches_18000_at_half():
    assert math.degrees(paper_profile(0, MOVE, 0.2, 0.5).peaks().acceleration) == \
        pytest.approx(18000.0, rel=1e-12)


@pytest.mark.parametrize('b', [0.0, -0.1, 0.51, math.nan])
def test_paper_family_rejects_bad_b(b):
    with pytest.raises(ValueError, match='b must be'):
        paper_profile(0, MOVE, 0.2, b)


def test_quintic_hermite_meets_its_end_states():
    coeffs = quintic_hermite(0.3, -1.0, 2.0, 1.5, 4.0, -3.0, 0.7)
    h = 0.7
    powers = h ** np.arange(6)
    assert coeffs @ powers == pytest.approx(1.5, abs=1e-12)
    assert (coeffs[1:] * np.arange(1, 6)) @ powers[:5] == pytest.approx(4.0, abs=1e-12)
    assert (coeffs[2:] * [2, 6, 12, 20]) @ powers[:4] == pytest.approx(-3.0, abs=1e-11)
    assert coeffs[:3] == pytest.approx([0.3, -1.0, 1.0])


@settings(max_examples=300, deadline=None)
@given(moves(), durations, st.floats(0.01, 0.5), st.floats(1.0, 3.0))
def test_boundary_conditions_and_c2_continuity(move, t3, eta, rho):
    """Eq. 13-14 generalised to theta0, and C2 at t1, t2: to 1e-9 relative."""
    theta0, theta3 = move
    highest = 1.0 / (1.0 - 2.0 * eta) if eta < 0.5 else 3.0
    profile = symmetric_profile(theta0, theta3, t3, eta, min(rho, highest))
    d = abs(theta3 - theta0)
    scales = (max(d, abs(theta0), abs(theta3)), d / t3, d / t3**2, d / t3**3)
    for order, (start, end) in enumerate([(theta0, theta3), (0, 0), (0, 0)]):
        close(float(profile.evaluate(0.0, order)), start, scales[order])
        close(float(profile.evaluate(t3, order)), end, scales[order])
    for knot in (profile.t1, profile.t2):
        left, right = np.nextafter(knot, -np.inf), np.nextafter(knot, np.inf)
        for order in range(3):
            close(float(profile.evaluate(left, order)), float(profile.evaluate(right, order)),
                  scales[order], rel=1e-8)
    close(float(profile.evaluate(profile.t1, 1)), profile.cruise_velocity, scales[1])
    close(float(profile.evaluate(profile.t2)), profile.theta2, scales[0])
    for knot in (profile.t1, profile.t2):
        close(float(profile.evaluate(knot, 2)), 0.0, scales[2])


def test_no_cruise_phase_is_well_defined():
    profile = optimal_profile(0.2, 0.2 + MOVE, 0.2)
    assert profile.t1 == profile.t2 == 0.1
    assert profile.theta2 == profile.theta1
    assert float(profile.evaluate(0.1, 1)) == pytest.approx(profile.cruise_velocity, rel=1e-12)


def test_evaluate_holds_rest_outside_the_motion_and_vectorises():
    profile = optimal_profile(-0.5, 1.0, 0.3)
    t = np.array([[-1.0, 0.0], [0.3, 5.0]])
    motion = profile.sample(t)
    assert motion.position.shape == (2, 2)
    assert np.allclose(motion.position, [[-0.5, -0.5], [1.0, 1.0]], rtol=0, atol=1e-12)
    assert motion.velocity[0, 0] == motion.velocity[1, 1] == 0.0
    assert motion.jerk[0, 0] == motion.jerk[1, 1] == 0.0


@pytest.mark.parametrize('make', [
    lambda: paper_profile(0, MOVE, 0.2, 0.21),
    lambda: paper_profile(0, MOVE, 0.2, 0.302),
    lambda: optimal_profile(1.0, -0.5, 0.7),
    lambda: symmetric_profile(0, MOVE, 0.2, 0.2, 1.1),
    lambda: symmetric_profile(0, -MOVE, 0.2, 0.45, 2.9),
    lambda: Profile(0.0, 1.0, 0.1, 0.02, 0.5, 1.4, 0.9),
])
def test_analytic_peaks_match_dense_sampling(make):
    """Peaks from the roots of each piece's derivative: never below the sampled
    maximum, and above it by no more than the sampling grid can miss."""
    profile = make()
    for exact, sampled in zip(profile.peaks(), dense_peaks(profile)):
        assert exact >= sampled * (1 - 1e-12)
        assert exact == pytest.approx(sampled, rel=1e-8)


def test_peak_abs_of_polynomials_with_known_maxima():
    # s - s^2 on [0, 1] peaks at 1/4 inside; -1 + 4t - t^2 on [0, 4] peaks at 3 (t = 2)
    coeffs = np.array([[0.0, 1.0, -1.0, 0, 0, 0], [-1.0, 4.0, -1.0, 0, 0, 0]])
    assert peak_abs(coeffs, np.array([1.0, 4.0])) == pytest.approx(3.0)
    assert peak_abs(coeffs[:1], np.array([1.0])) == pytest.approx(0.25)
    assert peak_abs(np.zeros((2, 6)), np.array([1.0, 1.0])) == 0.0


def test_voltage_and_torque_follow_eq_24_and_21():
    motor = MotorParameters()
    profile = optimal_profile(0, MOVE, 0.2)
    t = np.linspace(0, 0.2, 2001)
    motion = profile.sample(t)
    u = (motion.velocity + 0.0184 * motion.acceleration) / 1.70
    torque = 35.442e-4 * motion.acceleration + 7.403e-5 * motion.velocity
    assert profile.peaks(motor).voltage == pytest.approx(np.abs(u).max(), rel=1e-6)
    assert profile.peaks(motor).torque == pytest.approx(np.abs(torque).max(), rel=1e-6)


@pytest.mark.parametrize('kwargs, match', [
    (dict(t1=0.0), 't1'), (dict(t2=0.05), 't1 <= t2'), (dict(t2=0.2), 't2'),
    (dict(theta1=math.nan), 'finite'), (dict(t3=math.inf), 'finite'),
])
def test_profile_rejects_bad_parameters(kwargs, match):
    args = dict(theta0=0.0, theta3=1.0, t1=0.1, theta1=0.3, t2=0.1, cruise_velocity=5.0, t3=0.2)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        Profile(**args)
