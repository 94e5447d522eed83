"""The closed-form peaks the vibration-aware search orders its candidates by."""
import math

import numpy as np
import pytest
from hypothesis import example, given, settings, strategies as st

from cover_planner.phase import cubic_peak_between, taylor_shift
from cover_planner.profile import on_time_grid, peak_abs
from cover_planner.motor import MotorParameters
from cover_planner.shaping import Shaper, convolved_peak, convolved_value
from cover_planner.trajectory import profile_points
from cover_planner.vibration import Mode
from cover_planner.vibration_plan import VibrationSpec, _peak_acceleration, \
    _peak_acceleration_bound, candidates, shaped_optimum

MOVE = math.radians(120.0)
coefficient = st.floats(-100.0, 100.0)
#: roundings in a Taylor shift of degree <= 5 (15 multiply-adds) and the two evaluations
#: (5 each), each of which can err by the least subnormal (math.ulp(0.0)) where its result
#: is subnormal
SUBNORMAL_ROUNDINGS = 25


@given(st.lists(coefficient, min_size=1, max_size=6), st.floats(-2.0, 2.0),
       st.floats(-2.0, 2.0))
@example([0.0, 5e-324], 1.0, 0.5)  # a fresh clone's CI draw: subnormal coefficients
def test_taylor_shift_evaluates_the_shifted_polynomial(coeffs, shift, x):
    growth = (1.0 + abs(x) + abs(shift)) ** len(coeffs)
    # each rounding errs by a relative epsilon, or below the normal range by up to the least
    # subnormal (5e-324) whatever the scale, and either grows as the polynomial does: with
    # subnormal coefficients the relative bound alone underflows to 0 (coefficients
    # [0, 5e-324] gave 5e-324 and 1e-323)
    rounding = (1e-12 * sum(abs(c) for c in coeffs) +
                SUBNORMAL_ROUNDINGS * math.ulp(0.0)) * growth
    assert np.polyval(taylor_shift(coeffs, shift)[::-1], x) == pytest.approx(
        np.polyval(coeffs[::-1], x + shift), abs=rounding)


@given(coefficient, coefficient, coefficient, coefficient, st.floats(-1.0, 1.0),
       st.floats(0.01, 1.0))
def test_cubic_peak_between_is_the_largest_sample(c0, c1, c2, c3, lo, width):
    hi = lo + width
    x = np.linspace(lo, hi, 2001)
    sampled = np.abs(c0 + x * (c1 + x * (c2 + x * c3))).max()
    exact = cubic_peak_between(c0, c1, c2, c3, lo, hi)
    scale = abs(c0) + abs(c1) + abs(c2) + abs(c3)
    assert sampled <= exact + 1e-12 * scale
    assert exact <= sampled * (1 + 1e-5) + 1e-12 * scale


@pytest.mark.parametrize('frequency', [10.0, 30.0, 80.0])
@pytest.mark.parametrize('tolerance', [0.0, 0.1, 0.2])
def test_shaped_peak_acceleration_is_that_of_the_points_and_above_its_bound(frequency,
                                                                            tolerance):
    spec = VibrationSpec(Mode(frequency, 0.02, 0.3), 5e-6, tolerance)
    for shaper in candidates(spec):
        for duration in (0.2, 0.4):
            base = on_time_grid(duration - shaper.length)
            if base < 0.05:
                continue
            motion = shaped_optimum(0.0, MOVE, base, shaper)
            points = profile_points(motion) if shaper.length == 0.0 else motion.points()
            exact = _peak_acceleration(MOVE, base, shaper)
            assert exact == pytest.approx(points.peak_acceleration(), rel=1e-10)
            assert _peak_acceleration_bound(MOVE, base, shaper) <= exact * (1 + 1e-12)


def test_convolved_value_and_peak_of_a_shifted_bump():
    # a(t) = t (1 - t) on [0, 1], impulses 1/2 at 0 and 0.5: peak 3/16 at t = 0.75
    shaper = Shaper('two', (0.0, 0.5), (0.5, 0.5))
    pieces = [(0.0, 1.0, -1.0)]
    assert convolved_value(shaper, (0.0, 1.0), pieces, 0.75) == pytest.approx(3.0 / 16.0)
    assert convolved_peak(shaper, (0.0, 1.0), pieces) == pytest.approx(3.0 / 16.0, rel=1e-14)


@settings(max_examples=30, deadline=None)
@given(st.floats(0.05, 0.5), st.sampled_from([0.0, 0.001, 0.0037, 0.01]))
def test_point_peaks_skip_no_piece_that_holds_a_peak(duration, sample_period):
    spec = VibrationSpec(Mode(30.0, 0.02, 0.3), 5e-6, 0.1)
    for shaper in candidates(spec)[:12]:
        base = on_time_grid(duration + shaper.length)
        motion = shaped_optimum(0.0, MOVE, base, shaper)
        points = profile_points(motion, sample_period) if shaper.length == 0.0 else \
            motion.points()
        vel, acc, jerk = points._derivatives[1:4]
        motor = MotorParameters()
        stacked = np.stack([vel, acc, jerk, motor.voltage(vel, acc), motor.torque(vel, acc)])
        assert tuple(points.peaks(motor)) == pytest.approx(
            tuple(peak_abs(stacked, np.diff(points.times))), rel=1e-15)
