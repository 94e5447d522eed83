"""Vibration-aware plans meet the bound over the band on the points the controller rebuilds."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from cover_planner.ros import messages
from cover_planner.limits import Limits
from cover_planner.plan import Method, PlanRequest, PlanStatus, plan
from cover_planner.shaping import ShapedMotion, points_spectrum, standard_shapers
from cover_planner.vibration import Mode
from cover_planner.vibration_plan import VibrationSpec, _rigid_guess, _sampled_ratio, candidates, \
    minimum_time, settle, shaped_optimum, shortest_base

MOVE = math.radians(120.0)
EXAMPLE = Mode(30.0, 0.02, 0.3)


def rebuilt(result):
    """The points as the controller receives them: through the message, nanosecond times."""
    message = messages.to_message(result.points(), 'cover_joint')
    return messages.from_message(message, 'cover_joint')


def band_of_rebuilt(result, mode=EXAMPLE, tolerance=0.1):
    return points_spectrum(rebuilt(result)).band_residual(mode, tolerance)[0]


@pytest.mark.parametrize('tolerance', [0.0, 0.05, 0.1, 0.2])
def test_min_time_meets_bound_and_limits_on_the_rebuilt_points(tolerance):
    result = plan(PlanRequest(0.0, MOVE, min_time=True, mode=EXAMPLE,
                              frequency_tolerance=tolerance))
    assert result.ok, result.message
    assert band_of_rebuilt(result, tolerance=tolerance) <= 5e-6
    assert result.residual_vibration_band == pytest.approx(
        band_of_rebuilt(result, tolerance=tolerance), rel=1e-6, abs=1e-12)
    peaks = rebuilt(result).peaks()
    assert peaks.torque <= 1.27 and peaks.voltage <= 24.0
    assert result.binding_limit in ('vibration', 'torque', 'voltage')
    assert result.points().positions[-1] == MOVE


def test_min_time_is_no_slower_than_each_standard_shaper_that_meets_the_bound():
    """Each shaper gets its fastest base within Table I; the plan must not lose to any of
    them that reaches 5 um over the band."""
    spec = VibrationSpec(EXAMPLE, 5e-6, 0.1)
    result = plan(PlanRequest(0.0, MOVE, min_time=True, mode=EXAMPLE))
    rigid = plan(PlanRequest(0.0, MOVE, min_time=True))
    for name, shaper in standard_shapers(EXAMPLE).items():
        shaped = ShapedMotion(rigid.profile, shaper)
        band = shaped.band_residual(EXAMPLE, 0.1)[0]
        if band <= 5e-6:
            assert result.duration <= shaped.duration, name
    assert result.duration < rigid.profile.t3 + 1.5 / EXAMPLE.damped_frequency * 2 * math.pi
    assert minimum_time(0.0, MOVE, spec, Limits.table_one(), rigid.request.motor).duration \
        == result.duration


def test_shapers_reproduce_the_issue_figures():
    """Shaping the rigid min-time plan (0.1835 s) at 30 Hz, zeta 0.02, +-10 %."""
    base = plan(PlanRequest(0.0, MOVE, min_time=True)).profile
    figures = {'ZV': (0.2002, 114), 'ZVD': (0.2169, 14.3), 'EI': (0.2169, 69),
               'ZVDD': (0.2335, 2.2)}
    issue_base = 0.183532  # the symmetric min-time plan the figures shaped; ours is shorter
    for name, shaper in standard_shapers(EXAMPLE).items():
        shaped = ShapedMotion(base, shaper)
        duration, micrometres = figures[name]
        assert shaped.duration - base.t3 == pytest.approx(duration - issue_base, abs=6e-5)
        assert shaped.band_residual(EXAMPLE, 0.1)[0] * 1e6 == pytest.approx(
            micrometres, rel=0.05)
        assert shaped.residual(EXAMPLE) < (1e-9 if name != 'EI' else 1e-4)


@pytest.mark.parametrize('duration', [0.2, 0.25, 0.3])
def test_fixed_time_meets_the_bound_with_the_least_peak_acceleration(duration):
    result = plan(PlanRequest(0.0, MOVE, duration, mode=EXAMPLE))
    assert result.ok, result.message
    assert result.duration == result.request.duration == pytest.approx(duration, abs=1e-15)
    assert band_of_rebuilt(result) <= 5e-6
    spec = VibrationSpec(EXAMPLE, 5e-6, 0.1)
    for shaper in candidates(spec):
        if shaper.length < duration:
            other = settle(shaped_optimum(0.0, MOVE, duration - shaper.length, shaper), spec,
                           result.request.motor)
            if other.band_residual <= 5e-6:
                assert result.peaks.acceleration <= other.peaks.acceleration * (1 + 1e-6)


def test_rigid_optimum_is_kept_when_it_already_meets_the_bound():
    result = plan(PlanRequest(0.0, MOVE, 0.2, mode=Mode(80.0, 0.02, 0.3),
                              max_residual_vibration=50e-6, frequency_tolerance=0.0))
    assert result.ok and result.vibration.shaper is None
    assert math.degrees(result.peaks.acceleration) == pytest.approx(17280.0, rel=1e-9)
    assert result.profile is not None and result.profile.t1 == 0.1


def test_refusal_names_the_bound_and_the_shortest_duration_that_meets_it():
    result = plan(PlanRequest(0.0, MOVE, 0.19, mode=EXAMPLE, limits=Limits.table_one()))
    assert result.status is PlanStatus.VIBRATION_INFEASIBLE
    assert result.binding_limit == 'vibration'
    assert '5e-06 m over 27-33 Hz' in result.message
    fastest = plan(PlanRequest(0.0, MOVE, min_time=True, mode=EXAMPLE))
    assert result.shortest_duration == fastest.duration
    assert f'{fastest.duration:.6f} s' in result.message
    assert plan(PlanRequest(0.0, MOVE, result.shortest_duration, mode=EXAMPLE,
                            limits=Limits.table_one())).ok


@pytest.mark.parametrize('frequency, damping, tolerance, angle', [
    (27.0, 0.03125, 0.2, 0.5), (27.187850644235215, 0.012214174043238981, 0.2,
                                0.40473647259719725), (12.0, 0.02, 0.2, 0.5),
    (10.0, 0.05, 0.2, 2.5), (20.0, 0.02, 0.2, 0.6)])
def test_low_modes_over_wide_bands_are_planned(frequency, damping, tolerance, angle):
    """Refused with bases at most BAND_STEPS longer than their shortest (the first two
    since the shortest bases reach their limits, the others before too); planned within the
    bound now (MAX_BAND_STEPS)."""
    mode = Mode(frequency, damping, 0.3)
    result = plan(PlanRequest(0.0, -angle, min_time=True, mode=mode,
                              frequency_tolerance=tolerance))
    assert result.ok, result.message
    assert band_of_rebuilt(result, mode, tolerance) <= 5e-6


@pytest.mark.parametrize('method, duration', [(Method.OPTIMAL, 0.15), (Method.PAPER_B, 0.19)])
def test_limits_that_fail_without_the_mode_are_named_as_the_limit(method, duration):
    """Where the limits cannot be met in the duration even by the rigid plan (Table I's
    torque: 0.183 s at least, 0.19 s too short for paper_b's shape), the refusal is the
    limit's, with the shortest duration that meets the limits and the bound."""
    request = PlanRequest(0.0, MOVE, duration, method, mode=EXAMPLE, limits=Limits.table_one())
    rigid = plan(PlanRequest(0.0, MOVE, duration, method, limits=Limits.table_one()))
    assert rigid.status is PlanStatus.LIMIT_INFEASIBLE
    result = plan(request)
    assert result.status is PlanStatus.LIMIT_INFEASIBLE
    assert result.binding_limit == rigid.binding_limit == 'torque'
    fastest = plan(PlanRequest(0.0, MOVE, min_time=True, mode=EXAMPLE,
                               limits=Limits.table_one()))
    assert result.shortest_duration == fastest.duration
    assert 'torque limit (1.27 N m)' in result.message and '5e-06 m over 27-33 Hz' in \
        result.message and f'{fastest.duration:.6f} s' in result.message
    assert plan(PlanRequest(0.0, MOVE, result.shortest_duration, mode=EXAMPLE,
                            limits=Limits.table_one())).ok


def test_a_min_time_refusal_says_no_duration_meets_the_bound():
    """5 Hz over +-50 %: no candidate meets 5 um at any base tried; its own search is the
    shortest duration's, so the refusal does not run it again."""
    result = plan(PlanRequest(0.0, -2.0, min_time=True, mode=Mode(5.0, 0.01, 0.3),
                              frequency_tolerance=0.5))
    assert result.status is PlanStatus.VIBRATION_INFEASIBLE
    assert result.binding_limit == 'vibration' and result.shortest_duration is None
    assert result.message == ('the residual vibration bound 5e-06 m over 2.5-7.5 Hz (zeta 0.01) '
                              'cannot be met in min-time mode; no duration found that meets it')


def test_paper_method_is_checked_and_refused_when_it_shakes():
    result = plan(PlanRequest(0.0, MOVE, 0.2, Method.PAPER_B, mode=EXAMPLE))
    assert not result.ok and 'paper_b' in result.message and '5e-06 m' in result.message


def test_without_a_mode_nothing_changes():
    result = plan(PlanRequest(0.0, MOVE, 0.2))
    assert result.vibration is None and result.residual_vibration is None
    assert result.residual_vibration_band is None


@pytest.mark.parametrize('kwargs, named', [
    (dict(max_residual_vibration=0.0), '0.0'), (dict(max_residual_vibration=math.nan), 'nan'),
    (dict(frequency_tolerance=1.0), '1.0'), (dict(frequency_tolerance=-0.1), '-0.1')])
def test_bad_vibration_requests_name_the_value(kwargs, named):
    with pytest.raises(ValueError, match=named):
        PlanRequest(0.0, MOVE, mode=EXAMPLE, **kwargs)


def test_sample_period_points_keep_the_reconstruction():
    result = plan(PlanRequest(0.0, MOVE, min_time=True, mode=EXAMPLE))
    dense, sparse = result.points(0.001), result.points()
    t = np.linspace(0.0, sparse.duration, 2001)
    for order in range(3):
        np.testing.assert_allclose(dense.evaluate(t, order), sparse.evaluate(t, order),
                                   rtol=1e-9, atol=1e-9 * 10 ** (2 * order))


@pytest.mark.slow
@settings(max_examples=8, deadline=None)
@given(frequency=st.floats(10.0, 80.0), damping=st.floats(0.01, 0.05),
       tolerance=st.sampled_from([0.0, 0.05, 0.1, 0.2]), angle=st.floats(0.3, 2.5))
def test_every_mode_of_the_range_is_planned_within_the_bound(frequency, damping, tolerance,
                                                             angle):
    """Low modes over wide bands need bases more than BAND_STEPS longer than their
    shortest: with 32 steps in all, 33 of 150 random requests at 10-30 Hz and +-10-20 % were
    refused (band edges to 19.2 Hz), and hypothesis drew 27 Hz +-20 %, 0.5 rad in CI."""
    mode = Mode(frequency, damping, 0.3)
    result = plan(PlanRequest(0.0, -angle, min_time=True, mode=mode,
                              frequency_tolerance=tolerance))
    assert result.ok, result.message
    assert band_of_rebuilt(result, mode, tolerance) <= 5e-6
    assert rebuilt(result).peaks().torque <= 1.27


@pytest.mark.parametrize('limits', [Limits(velocity=10.0), Limits(voltage=9.0, torque=1.27),
                                    Limits(jerk=2e5, voltage=24.0, torque=1.27),
                                    Limits(acceleration=300.0)])
def test_each_candidates_shortest_base_takes_its_limits_to_within_a_percent(limits):
    """Three steps of Tb sqrt(ratio) assume peaks falling as 1/Tb^2: under 9 V or a velocity
    cap they left every base with its peaks at 0.89-0.92 of the limits (min-time plans up to
    19 % slower than their candidates allow), and a jerk limit 12 % off (51,838 steps of
    1e-5 after them: 26 s). Secant steps settle each within 1 % (in log) below its limit
    (above it by the base's rounding to the nanosecond: 1.1e-9 with no shaper)."""
    motor, spec = PlanRequest(0.0, 1.0).motor, VibrationSpec(Mode(30.0, 0.02, 0.3), 5e-6, 0.1)
    for shaper in candidates(spec):
        base = shortest_base(0.0, MOVE, shaper, limits, motor,
                             _rigid_guess(0.0, MOVE, limits, motor))
        assert 0.99 <= _sampled_ratio(MOVE, base, shaper, limits, motor) <= 1.0 + 1e-8


def test_limits_no_base_settles_near_are_bisected_not_stepped_through(monkeypatch):
    """A search-method move under 3.8e-30 rad/s^2 with a mode: its refusal looks for the
    shortest shaped move, whose bases the secant steps do not settle; the 1e-5 steps after
    them ran 65,400 times (23 s). Now at most UP_STEPS, then doubling and bisection."""
    from cover_planner import vibration_plan
    calls = []
    sampled = vibration_plan._sampled_ratios
    monkeypatch.setattr(vibration_plan, '_sampled_ratios',
                        lambda *args: calls.append(1) or sampled(*args))
    result = plan(PlanRequest(0.0, -1.9310497905770595e-05, 226.127160837, Method.SEARCH,
                              limits=Limits(acceleration=3.82e-30, voltage=7.18e28,
                                            torque=5.53e-22),
                              mode=Mode(112.48535414299069, 0.1369, 0.2911)))
    assert not result.ok
    assert 0 < len(calls) <= 6 * (vibration_plan.UP_STEPS + 100)
