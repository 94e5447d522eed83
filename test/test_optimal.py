"""The true optimum (closed form), the optimum under limits, and min-time mode."""
import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy import optimize

from cover_planner.family import shortest_time
from cover_planner.limits import Limits
from cover_planner.optimal import (ACCELERATION_LIMITED_RATIO, OPTIMAL_PEAK_FACTOR,
                                   OPTIMAL_SHAPE, OPTIMAL_VELOCITY_RATIO, SHORTEST_MEMBER,
                                   WIDER_STARTS, best_within_limits, fits, limited_optimum,
                                   minimum_time, optimal_profile, physical_minimum_time)
from cover_planner.plan import Method, PlanRequest, PlanStatus, plan
from cover_planner.profile import TIME_RESOLUTION, Profile, on_time_grid, paper_duration_floor, \
    paper_profile
from cover_planner.search import subsection_search
from cover_planner.motor import MotorParameters
from cover_planner.vibration import Mode

MOVE = math.radians(120.0)
MOTOR = MotorParameters()
angles = st.floats(-2 * math.pi, 2 * math.pi)
durations = st.floats(0.01, 10.0)
moves = st.tuples(angles, angles).filter(lambda m: abs(m[1] - m[0]) > 1e-3)


def grid_slack(profile):
    """How far below a limit nanosecond rounding may leave the binding peak.

    t3 rounds up to whole nanoseconds and so does t1 with a cruise phase; a peak
    scales at most as t3^-3 and moves with t1 as (t1 +- 1 ns)^-3, so it may sit up
    to 3 ns / t3 + 3 ns / t1 (relative) below the limit.
    """
    return 3.0 * 1e-9 / profile.t3 + 3.0 * 1e-9 / profile.t1 + 1e-12


def free_profile(x, theta0, theta3, t3):
    """Any member of the four-parameter family: t1, t3 - t2, theta1 and a11, normalised."""
    t1, tail, theta1, rho = x
    if not (0 < t1 and 0 < tail and t1 + tail <= 1):
        return None
    move = theta3 - theta0
    return Profile(theta0, theta3, t1 * t3, theta0 + theta1 * move, (1 - tail) * t3,
                   rho * move / t3, t3)


def free_minimum(theta0, theta3, t3, starts):
    """Nelder-Mead over the free family from fixed starts: an oracle, not the product."""
    def peak(x):
        p = free_profile(x, theta0, theta3, t3)
        return math.inf if p is None else p.peaks().acceleration
    return min(optimize.minimize(peak, s, method='Nelder-Mead',
                                 options={'xatol': 1e-10, 'fatol': 1e-6, 'maxiter': 4000}).fun
               for s in starts)


def test_closed_form_optimum_for_the_paper_case():
    profile = optimal_profile(0.0, MOVE, 0.2)
    peak = math.degrees(profile.peaks().acceleration)
    assert peak == pytest.approx(17280.0, rel=1e-12)
    assert peak <= 17400.0
    assert math.degrees(paper_profile(0, MOVE, 0.2, 0.302).peaks().acceleration) / peak \
        == pytest.approx(1.2354, abs=1e-4)
    assert profile.t1 == profile.t2 == 0.1
    assert math.degrees(profile.cruise_velocity) == pytest.approx(1100.0, rel=1e-12)


def test_the_optimums_closed_form_peaks_are_its_profiles_to_rounding():
    """OptimalProfile's peaks (closed form) against Profile's own computation of the same
    fields, over moves, durations and motors: they differ by the rounding of the angles
    (theta1 - theta0 cancels where the start is far from zero), and nothing more."""
    rng = np.random.default_rng(3)
    for _ in range(3000):
        theta0, move = rng.uniform(-7.0, 7.0), rng.choice((-1.0, 1.0)) * 10 ** rng.uniform(-4, 1)
        motor = MotorParameters(10 ** rng.uniform(-1, 1), 10 ** rng.uniform(-4, 0),
                                10 ** rng.uniform(-5, -1), 10 ** rng.uniform(-7, -1))
        optimum = optimal_profile(theta0, theta0 + move, 10 ** rng.uniform(-3, 1))
        general = Profile(*(getattr(optimum, name) for name in (
            'theta0', 'theta3', 't1', 'theta1', 't2', 'cruise_velocity', 't3')))
        rounding = 64.0 * np.finfo(float).eps * (1.0 + abs(theta0 / move))
        for mine, theirs in zip(optimum.peaks(motor), general.peaks(motor)):
            assert abs(mine - theirs) <= rounding * theirs, (theta0, move, motor)


def test_no_asymmetric_profile_beats_the_closed_form():
    """Multi-start local search over all four free parameters, asymmetric starts included."""
    starts = [(0.3, 0.3, 0.2, 1.4), (0.1, 0.4, 0.05, 1.3), (0.45, 0.2, 0.4, 1.6),
              (0.2, 0.45, 0.1, 1.7), (0.49, 0.49, 0.5, 1.8)]
    found = free_minimum(0.0, MOVE, 0.2, starts)
    assert found >= optimal_profile(0.0, MOVE, 0.2).peaks().acceleration * (1 - 1e-9)
    assert math.degrees(found) == pytest.approx(17280.0, rel=1e-4)


@settings(max_examples=200, deadline=None)
@given(moves, durations)
def test_optimum_beats_the_paper_and_respects_the_physical_bound(move, t3):
    theta0, theta3 = move
    d = abs(theta3 - theta0)
    best = optimal_profile(theta0, theta3, t3).peaks().acceleration
    assert best == pytest.approx(OPTIMAL_PEAK_FACTOR * d / t3**2, rel=1e-9)
    assert best <= paper_profile(theta0, theta3, t3, 0.302).peaks().acceleration
    assert best >= 4.0 * d / t3**2
    velocity = optimal_profile(theta0, theta3, t3).evaluate(np.linspace(0, t3, 501), 1)
    assert np.all(velocity * np.sign(theta3 - theta0) >= -1e-12 * d / t3)


@settings(max_examples=15, deadline=None)
@given(moves, durations)
def test_optimum_never_worse_than_the_subsection_search(move, t3):
    theta0, theta3 = move
    found = subsection_search(theta0, theta3, t3, max_rounds=3).profile.peaks().acceleration
    assert optimal_profile(theta0, theta3, t3).peaks().acceleration <= found


def test_velocity_cap_forces_a_cruise_phase_and_holds_exactly():
    cap = 15.0
    profile = best_within_limits(0.0, MOVE, 0.2, Limits(velocity=cap), MOTOR)
    peaks = profile.peaks(MOTOR)
    assert profile.t2 - profile.t1 > 0.01
    assert peaks.velocity <= cap
    assert peaks.velocity == pytest.approx(cap, rel=1e-8)
    assert math.degrees(peaks.acceleration) < math.degrees(
        paper_profile(0, MOVE, 0.2, 0.302).peaks().acceleration)


def velocity_capped_cases(count, seed):
    """(theta0, move, t3, cap) over both of velocity_capped's cases: caps from just above
    |move| / t3 to just below the optimum's 11/6 |move| / t3, the boundary between a cruise
    and none (|move| / (r t3)) among them, each perturbed by a few ulps."""
    rng = np.random.default_rng(seed)
    boundary = 1.0 / ACCELERATION_LIMITED_RATIO
    for index in range(count):
        theta0 = rng.uniform(-3.0, 3.0)
        move = rng.choice((-1.0, 1.0)) * math.radians(rng.uniform(5.0, 360.0))
        t3 = rng.uniform(0.05, 2.0)
        ratio = (1.0 + 1e-6, boundary, OPTIMAL_VELOCITY_RATIO * (1.0 - 1e-9))[index % 4] \
            if index % 4 < 3 else rng.uniform(1.001, OPTIMAL_VELOCITY_RATIO)
        cap = ratio * abs(move) / t3 * (1.0 + rng.integers(-4, 5) * np.finfo(float).eps)
        yield theta0, move, t3, cap


def test_a_velocity_cap_alone_is_planned_in_closed_form_no_worse_than_the_search():
    """plan() under a velocity cap alone (optimal.velocity_capped) against the shape search
    that served it before, which a second, unreachable limit still sends it to: within the
    cap, the move's own t3 and target, and no more acceleration than the search's."""
    for theta0, move, t3, cap in velocity_capped_cases(40, 11):
        result = plan(PlanRequest(theta0, theta0 + move, t3, limits=Limits(velocity=cap)))
        searched = best_within_limits(theta0, theta0 + move, result.request.duration,
                                      Limits(velocity=cap, torque=1e9), MOTOR)
        assert result.ok, (theta0, move, t3, cap)
        assert result.profile.t3 == result.request.duration == on_time_grid(t3)
        assert result.profile.theta3 == theta0 + move
        assert result.peaks.velocity <= cap
        if searched is not None:  # the search finds nothing at 1 + 1e-6 x the mean velocity
            found, theirs = result.peaks.acceleration, searched.peaks(MOTOR).acceleration
            assert found <= theirs * (1.0 + 1e-12), (theta0, move, t3, cap, found / theirs)


def test_numpy_scalars_plan_as_floats_do():
    """A move, duration and limits given as numpy's float64 (which pass as floats) plan the
    same profile; the search's ratio boxes once took numpy's bool for an index and raised."""
    theta0, move, t3, cap = -2.228578783384802, 3.8141014715821187, 0.10594356632529187, \
        36.001292178258964
    for limits in ({'velocity': cap}, {'velocity': cap, 'torque': 1e9}):
        floats = plan(PlanRequest(theta0, theta0 + move, t3, limits=Limits(**limits)))
        scalar_limits = Limits(**{name: np.float64(value) for name, value in limits.items()})
        scalars = plan(PlanRequest(np.float64(theta0), np.float64(theta0) + np.float64(move),
                                   np.float64(t3), limits=scalar_limits))
        assert floats.ok and scalars.profile == floats.profile


def test_a_velocity_cap_alone_is_never_worse_than_the_wider_search():
    for theta0, move, t3, cap in velocity_capped_cases(8, 12):
        if cap < 1.01 * abs(move) / t3:
            continue  # the wider search's starts find no member this close to the mean
        mine = best_within_limits(theta0, theta0 + move, t3, Limits(velocity=cap), MOTOR)
        wider = limited_optimum(theta0, theta0 + move, t3, Limits(velocity=cap), MOTOR,
                                WIDER_STARTS)[0]
        assert mine.peaks(MOTOR).acceleration <= \
            wider.peaks(MOTOR).acceleration * (1.0 + 1e-12)


def test_a_velocity_cap_at_or_below_the_mean_velocity_is_refused_with_the_shortest_time():
    cap = MOVE / 0.2
    for limit in (cap, cap * (1.0 - 1e-12)):
        result = plan(PlanRequest(0.0, MOVE, 0.2, limits=Limits(velocity=limit)))
        assert result.status is PlanStatus.LIMIT_INFEASIBLE
        assert result.shortest_duration >= 0.2


def test_limited_optimum_is_a_local_optimum_of_the_free_family():
    """No nearby member of the four-parameter family within the limit has a lower peak."""
    limits = Limits(voltage=10.0)
    profile = best_within_limits(0.0, MOVE, 0.2, limits, MOTOR)
    x0 = np.array([profile.t1 / 0.2, 1 - profile.t2 / 0.2, profile.theta1 / MOVE,
                   profile.cruise_velocity * 0.2 / MOVE])
    best = profile.peaks(MOTOR).acceleration
    rng = np.random.default_rng(7)
    for _ in range(300):
        candidate = free_profile(x0 + rng.normal(scale=2e-3, size=4), 0.0, MOVE, 0.2)
        if candidate is not None and candidate.peaks(MOTOR).voltage <= 10.0:
            assert candidate.peaks(MOTOR).acceleration >= best * (1 - 2e-3)


def test_infeasible_limit_is_named_with_the_shortest_feasible_duration():
    result = plan(PlanRequest(0.0, MOVE, 0.2, limits=Limits(torque=1.0)))
    assert result.status is PlanStatus.LIMIT_INFEASIBLE
    assert result.binding_limit == 'torque'
    assert 'torque' in result.message and f'{result.shortest_duration:.6f}' in result.message
    assert result.shortest_duration == minimum_time(0.0, MOVE, Limits(torque=1.0), MOTOR).t3
    # the symmetric family needs 0.206837 s; damping lets the deceleration be shorter
    assert 0.2067 < result.shortest_duration < 0.206837
    fast = plan(PlanRequest(0.0, MOVE, result.shortest_duration, limits=Limits(torque=1.0)))
    assert fast.ok and fast.peaks.torque <= 1.0


def test_acceleration_limit_below_the_optimum_is_infeasible():
    limit = math.radians(17000.0)
    result = plan(PlanRequest(0.0, MOVE, 0.2, limits=Limits(acceleration=limit)))
    assert result.status is PlanStatus.LIMIT_INFEASIBLE and result.binding_limit == 'acceleration'
    # min-time locates the shape on sampled peaks: its documented precision is 1e-6
    assert result.shortest_duration == pytest.approx(
        math.sqrt(OPTIMAL_PEAK_FACTOR * MOVE / limit), rel=1e-6)
    assert result.shortest_duration >= math.sqrt(OPTIMAL_PEAK_FACTOR * MOVE / limit)


def test_min_time_with_table_one_defaults_beats_the_paper():
    result = plan(PlanRequest(0.0, MOVE, min_time=True))
    assert result.ok and result.binding_limit == 'torque'
    assert result.profile.t3 < 0.2
    # the closed-form optimum's shape scaled to its torque limit: 0.183532 s; damping makes
    # deceleration need less torque, so an asymmetric profile is a little faster
    symmetric = shortest_time(OPTIMAL_SHAPE, MOVE, Limits.table_one(), MOTOR)
    assert symmetric * (1 - 1e-3) < result.profile.t3 < symmetric
    assert result.peaks.torque <= 1.27
    assert 1.0 - result.peaks.torque / 1.27 <= grid_slack(result.profile)
    assert result.peaks.voltage <= 24.0


def test_min_time_paper_b_is_slower_than_optimal():
    paper = plan(PlanRequest(0.0, MOVE, method=Method.PAPER_B, min_time=True))
    best = plan(PlanRequest(0.0, MOVE, min_time=True))
    assert paper.ok and 1.0 - paper.peaks.torque / 1.27 <= grid_slack(paper.profile)
    assert best.profile.t3 < paper.profile.t3


limit_values = st.fixed_dictionaries({}, optional={
    'velocity': st.floats(2.0, 60.0), 'acceleration': st.floats(50.0, 2000.0),
    'jerk': st.floats(1e3, 1e6), 'voltage': st.floats(5.0, 48.0),
    'torque': st.floats(0.2, 3.0)})


@settings(max_examples=40, deadline=None)
@given(moves, limit_values)
def test_min_time_results_meet_every_limit_with_one_active(move, limits):
    limits = Limits(**limits) if limits else Limits.table_one()
    profile = minimum_time(move[0], move[1], limits, MOTOR)
    ratios = limits.ratios(profile.peaks(MOTOR))
    assert max(ratios.values()) <= 1.0
    assert 1.0 - max(ratios.values()) <= grid_slack(profile)


@settings(max_examples=40, deadline=None)
@given(moves, durations, limit_values)
def test_fixed_time_with_limits_meets_them_or_says_why(move, t3, limits):
    limits = Limits(**limits)
    result = plan(PlanRequest(move[0], move[1], t3, limits=limits))
    if result.ok:
        assert max(limits.ratios(result.peaks).values(), default=0.0) <= 1.0
        # the planned duration is the requested one on the nanosecond grid
        assert result.profile.t3 == pytest.approx(t3, abs=0.5e-9)
        assert result.peaks.acceleration <= optimal_profile(
            move[0], move[1], result.profile.t3).peaks().acceleration * (1 + 1e-9) or \
            bool(limits.without('acceleration'))
    else:
        assert result.binding_limit in dict(limits.items())
        assert result.shortest_duration > 0
        assert plan(PlanRequest(move[0], move[1], result.shortest_duration * (1 + 1e-6),
                                limits=limits)).ok


@pytest.mark.parametrize('name', ['velocity', 'torque'])
def test_limits_too_small_to_compute_are_refused_by_name_not_raised(name):
    result = plan(PlanRequest(0.0, math.radians(120.0), 0.2, limits=Limits(**{name: 1e-300})))
    assert result.status is PlanStatus.OVERFLOW
    assert f'{name} 1e-300' in result.message


@pytest.mark.parametrize('angle, duration', [(math.radians(1e306), 0.2), (1e298, 1e-9),
                                             (1e300, 1e-9)])
def test_a_move_whose_points_overflow_is_refused_not_planned(angle, duration):
    """Its peaks are finite, or nearly, but its points are not: overflow, not an ok plan
    whose points() raises, and said by the code alone, not by numpy's warnings too."""
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        result = plan(PlanRequest(0.0, angle, duration))
    assert result.status is PlanStatus.OVERFLOW
    assert f'{angle:g} rad in {duration:g} s' in result.message


def test_a_min_time_move_beyond_what_floats_compute_is_refused_as_overflow():
    """1e300 rad under 1e300 rad/s^2: the search's peaks are not finite there (it raised
    "max() arg is an empty sequence"), so the request is refused with overflow's code."""
    result = plan(PlanRequest(0.0, 1e300, min_time=True, limits=Limits(acceleration=1e300)))
    assert result.status is PlanStatus.OVERFLOW
    assert 'as fast as possible' in result.message


@pytest.mark.parametrize('duration', [2.0 ** 31, 1e300])
def test_a_duration_no_trajectory_message_holds_is_refused(duration):
    with pytest.raises(ValueError, match='2147483647 s'):
        PlanRequest(0.0, MOVE, duration)
    longest = plan(PlanRequest(0.0, MOVE, 2.0 ** 31 - 1.0)).points().duration
    assert longest == pytest.approx(2.0 ** 31 - 1.0, rel=1e-15)


def test_an_acceleration_limit_of_1e_300_is_refused_with_its_shortest_duration():
    """Its shortest time has a closed form (optimal.decided_by_one), so it is no overflow:
    sqrt(5.76 |d| / A), 3.47e150 s, named in the refusal."""
    result = plan(PlanRequest(0.0, MOVE, 0.2, limits=Limits(acceleration=1e-300)))
    assert result.status is PlanStatus.LIMIT_INFEASIBLE
    assert result.shortest_duration == pytest.approx(math.sqrt(5.76 * MOVE / 1e-300), rel=1e-9)
    assert 'acceleration limit (1e-300 rad/s^2)' in result.message
    assert 'duration is 3.47329e+150 s' in result.message


def test_a_duration_just_above_the_shortest_feasible_one_is_planned():
    """A case where the fixed-time search alone missed the feasible region (found by
    hypothesis in CI): the shortest profile, slowed down, is planned instead of a refusal."""
    limits = Limits(velocity=3.0, acceleration=50.0, voltage=5.0)
    refused = plan(PlanRequest(0.0, 3.0, 1.0, limits=limits))
    assert refused.status is PlanStatus.LIMIT_INFEASIBLE
    result = plan(PlanRequest(0.0, 3.0, refused.shortest_duration * (1 + 1e-6), limits=limits))
    assert result.ok, result.message
    assert limits.worst(result.peaks)[1] <= 1.0


NANOSECONDS = [n * 1e-9 for n in (1, 2, 3, 4, 5, 7)]
GRID_EDGE_METHODS = [dict(), dict(method=Method.SEARCH)] + \
    [dict(method=Method.PAPER_B, b=b) for b in (0.5, 0.302, 0.21, 1e-3)]
GRID_EDGE_LIMITS = [Limits(), Limits(velocity=1e9), Limits(voltage=1e9), Limits(torque=1e6)]


def on_the_grid(profile):
    """t3 and t1, t2 whole nanoseconds to rounding (t2 = t3 - t1 of a paper profile is 2 ns
    + 5e-25), or t1 = t2 = t3 / 2 (no cruise: no grid)."""
    meeting = profile.t1 == profile.t2 == 0.5 * profile.t3
    times = (profile.t3,) if meeting else (profile.t1, profile.t2, profile.t3)
    return all(abs(t - on_time_grid(t)) <= 4.0 * np.finfo(float).eps * t for t in times)


@pytest.mark.parametrize('method', GRID_EDGE_METHODS)
@pytest.mark.parametrize('limits', GRID_EDGE_LIMITS)
def test_durations_of_a_few_nanoseconds_plan_or_are_refused_by_code_never_raise(method,
                                                                                limits):
    """Phases that round to no nanosecond raised "need 0 < t1 <= t2 < t3" from plan()
    (and killed the planner node that planned ahead with them): a request too short for
    the paper's b is refused when it is made, naming the shortest; the others plan, or are
    refused as infeasible with a shortest duration that plans."""
    for duration in NANOSECONDS:
        b = method.get('b', 0.21)
        if method and duration < paper_duration_floor(b):
            with pytest.raises(ValueError, match=f'duration {duration!r} s is too short'):
                PlanRequest(0.0, MOVE, duration, limits=limits, **method)
            continue
        result = plan(PlanRequest(0.0, MOVE, duration, limits=limits, **method))
        if result.ok:
            assert on_the_grid(result.profile) and result.profile.t3 == duration
            assert fits(result.profile, limits, MOTOR)
        elif method.get('method') is Method.SEARCH:  # it does not aim at limits
            assert result.status is PlanStatus.LIMIT_INFEASIBLE, result.message
            assert 'shortest feasible duration (method optimal)' in result.message
            assert plan(PlanRequest(0.0, MOVE, result.shortest_duration, limits=limits)).ok
        else:
            assert result.status is PlanStatus.LIMIT_INFEASIBLE, result.message
            assert result.shortest_duration > duration
            assert plan(PlanRequest(0.0, MOVE, result.shortest_duration, limits=limits,
                                    **method)).ok


@pytest.mark.parametrize('method', [dict(), dict(method=Method.PAPER_B, b=0.5),
                                    dict(method=Method.PAPER_B, b=0.302)])
@pytest.mark.parametrize('limits', [dict(), dict(velocity=1e30), dict(jerk=1e60)])
def test_min_time_faster_than_the_nanosecond_grid_takes_2_ns(method, limits):
    """Limits so loose that the shortest move takes under a nanosecond (it raised): 2 ns,
    the fewest whole nanoseconds whose phases are whole nanoseconds (the optimum's t1 in
    1 ns is 0.5 ns, which the points round away), within every limit."""
    limits = Limits(voltage=1e30, torque=1e30, **limits)
    result = plan(PlanRequest(0.0, MOVE, min_time=True, limits=limits, **method))
    assert result.ok, result.message
    assert on_the_grid(result.profile) and fits(result.profile, limits, MOTOR)
    assert result.profile.t3 == SHORTEST_MEMBER == 2 * TIME_RESOLUTION
    assert len(result.points().times) == 3  # 0, t1 = t2 and t3: no phase rounded away


@pytest.mark.parametrize('limits', [Limits(voltage=1e30, torque=1e30),
                                    Limits(jerk=1e60, voltage=1e30, torque=1e30)])
def test_the_search_rounds_a_shortest_time_under_the_grid_up_to_its_shortest_member(limits):
    """physical_minimum_time alone (no optimum in 1 ns): 2 ns, t1 and t3 - t2 of 1 ns."""
    profile = physical_minimum_time(0.0, MOVE, limits, MOTOR)
    assert profile.t3 == SHORTEST_MEMBER and on_the_grid(profile)
    assert fits(profile, limits, MOTOR)


def test_min_time_of_a_b_too_small_for_a_short_move_is_as_long_as_its_t1_needs():
    """b = 1e-10: t1 = b t3 reaches a nanosecond only after 5 s, so the shortest move of
    that shape is longer than Table I's limits alone would need, and plans."""
    assert paper_duration_floor(1e-10) == pytest.approx(5.000000001, abs=1e-15)
    result = plan(PlanRequest(0.0, MOVE, method=Method.PAPER_B, b=1e-10, min_time=True))
    assert result.ok and on_the_grid(result.profile)
    assert result.profile.t1 >= 1e-9 and result.profile.t3 >= paper_duration_floor(1e-10)


def test_a_min_time_move_longer_than_a_message_holds_is_refused_with_its_duration():
    """A velocity limit of 1e-10 rad/s: the shortest move takes 1e12 s, which no Duration
    carries (2^31 - 1 s); it raised "need 0 < t1 <= t2 < t3" (t3 - 1 ns rounds to t3)."""
    result = plan(PlanRequest(0.0, 100.0, min_time=True,
                              limits=Limits(velocity=1e-10, acceleration=1e-11)))
    assert result.status is PlanStatus.LIMIT_INFEASIBLE
    assert result.shortest_duration > 1e12
    assert 'cannot be met in the 2147483647 s a trajectory message holds' in result.message


@pytest.mark.parametrize('limits, bound, status', [
    (Limits(velocity=1e-10, acceleration=1e-11), 5e-6, PlanStatus.LIMIT_INFEASIBLE),
    (Limits(velocity=1e-6), 5e-6, PlanStatus.OK),
    (Limits(velocity=1e-6), 1e-30, PlanStatus.OVERFLOW)])
def test_a_shaped_move_of_weeks_is_checked_in_closed_form_not_sampled_out_of_memory(
        limits, bound, status):
    """With a mode, min-time under 1e-10 rad/s (1e12 s) filled 20 GB with band samples, and
    under 1e-6 rad/s (3.7e6 s) took 8.6e7 of them, hours. The band's closed-form ceiling
    settles such a check: the first is longer than a message holds, the second plans; where
    the ceiling cannot settle it (a bound of 1e-30 m) and the samples would be too many,
    overflow's code names them."""
    result = plan(PlanRequest(0.0, 2.0, min_time=True, mode=Mode(14.7, 0.02, 0.3),
                              limits=limits, max_residual_vibration=bound))
    assert result.status is status, result.message
    if status is PlanStatus.OK:
        assert result.residual_vibration_band <= bound and result.duration > 3.6e6
    if status is PlanStatus.OVERFLOW:
        assert 'varies too fast over 13.23-16.17 Hz to check' in result.message


def test_a_shaped_min_time_move_shorter_than_its_samples_plans():
    """3e-7 rad under 3277 rad/s with a 14.7 Hz mode: the base duration's first step went
    below the samples' spacing, the samples saw no motion (ratio 0) and the next step
    divided by 0 s ("cannot convert float NaN to integer")."""
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        result = plan(PlanRequest(-6.40867147204146, -6.408671154930118, min_time=True,
                                  limits=Limits(velocity=3276.735743529953),
                                  mode=Mode(14.712178564306962, 0.0789, 0.2689)))
    assert result.ok, result.message
    assert result.request.effective_limits().worst(result.peaks)[1] <= 1.0


def test_a_phase_its_points_would_round_into_the_cruise_is_told_apart():
    """Past 2^53 ns (104 days) t3's floats are coarser than a nanosecond: a 1 ns phase's end
    t2 = the float before t3 rounds to t3's nanosecond, and the points would lose the phase
    (plan() refuses such a plan as overflow); the phases of ordinary moves are kept."""
    from cover_planner.plan import phases_kept
    t3 = 1.5 * 2.0 ** 53 * 1e-9
    assert not phases_kept(Profile(0.0, 1.0, 1e-9, 0.0, math.nextafter(t3, 0.0), 1e-8, t3))
    assert phases_kept(Profile(0.0, 1.0, 1e-9, 0.0, t3 - 4e-9, 1e-8, t3))
    assert phases_kept(plan(PlanRequest(0.0, MOVE, 0.2, limits=Limits(velocity=15.0))).profile)
    assert phases_kept(optimal_profile(0.0, MOVE, 1e-9))  # its phases meet


@pytest.mark.parametrize('min_time', [False, True])
def test_a_b_below_what_floats_resolve_is_refused_for_every_duration(min_time):
    """b = 1.3e-17: t1 = b t3 reaches a nanosecond only where t3's floats are coarser than
    one, and t3 - t1 rounds to t3 ("need 0 < t1 <= t2 < t3" from the planner planning
    ahead, with the b a fuzz of its settings drew)."""
    assert paper_duration_floor(1.3e-17) == math.inf
    with pytest.raises(ValueError, match='b = 1.3e-17 is too small for method paper_b'):
        PlanRequest(0.0, MOVE, 0.2, Method.PAPER_B, 1.3e-17, min_time=min_time)


def test_a_shaped_move_longer_than_a_message_holds_names_the_vibration_bound_that_binds():
    """Its binding limit is the vibration bound, which is no Limits field: the refusal raised
    AttributeError (a fuzz of plan() drew it: a torque of 1.4e-24 N m, a 1.27 Hz mode)."""
    result = plan(PlanRequest(0.000124614, 0.001997833, min_time=True,
                              limits=Limits(torque=1.3596e-24),
                              motor=MotorParameters(gain=0.0651194, time_constant=0.000665),
                              mode=Mode(1.2692152715205949, 0.353159, 0.649719)))
    assert result.status is PlanStatus.LIMIT_INFEASIBLE
    assert result.message.startswith('the residual vibration bound (5e-06 m) cannot be met '
                                     'in the 2147483647 s a trajectory message holds')


def test_a_shortest_duration_near_2_to_the_53_ns_is_stepped_to_by_floats_not_for_ever():
    """Min-time under a jerk limit of 2.8e-19 rad/s^3 takes 7.1e6 s, near 2^53 ns, where
    t3 + 1 ns put on the grid rounds back to t3's float: shortest_duration's step up to the
    first duration on the grid that fits looped for ever (a fuzz of the planner's settings)."""
    result = plan(PlanRequest(0.0, MOVE, min_time=True, motor=MotorParameters(
        gain=1.7, time_constant=5.1052e-07), limits=Limits(
            velocity=7.6994e-05, acceleration=4849465.8, jerk=2.768e-19, voltage=167759.5,
            torque=0.0081826)))
    assert result.ok and result.duration > 2.0 ** 53 * 1e-9 * 0.7
    assert result.request.effective_limits().worst(result.peaks)[1] <= 1.0
