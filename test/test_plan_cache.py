"""Plans made ahead for the rest positions: served when the cover is there, never stale."""
import math

import pytest

from cover_planner.limits import Limits
from cover_planner.plan import PlanRequest, PlanStatus, plan
from cover_planner.plan_cache import MAX_POINTS, REST_TOLERANCE, PlanCache, Settling, \
    plan_points, rest_moves
from cover_planner.vibration import Mode

OPEN = math.radians(120.0)


class Counting:
    """plan_points(), counting its calls."""

    def __init__(self):
        self.calls = 0

    def __call__(self, request, sample_period):
        self.calls += 1
        return plan_points(request, sample_period)


def prepared(limits=Limits(), min_time=False):
    planner = Counting()
    cache = PlanCache(planner=planner)
    cache.prepare(rest_moves(OPEN, 0.0, lambda s, t: PlanRequest(s, t, limits=limits,
                                                                 min_time=min_time)))
    return cache, planner


def test_moves_from_rest_are_served_without_planning():
    cache, planner = prepared(min_time=True)
    assert planner.calls == 2
    opened = cache.plan(PlanRequest(REST_TOLERANCE / 2, OPEN, min_time=True))
    closed = cache.plan(PlanRequest(OPEN - REST_TOLERANCE / 2, 0.0, min_time=True))
    assert planner.calls == 2 and cache.hits == 2
    assert opened.result.profile == plan(PlanRequest(0.0, OPEN, min_time=True)).profile
    assert closed.result.profile.theta3 == 0.0
    assert opened.points.positions[-1] == OPEN and opened.points.velocities[-1] == 0.0


def test_a_cover_elsewhere_is_planned_from_where_it_is():
    cache, planner = prepared()
    start = 2 * REST_TOLERANCE
    planned = cache.plan(PlanRequest(start, OPEN))
    assert planner.calls == 3 and cache.misses == 1
    assert planned.result.profile.theta0 == start
    assert planned.points.positions[0] == start


def test_changed_parameters_never_get_a_stale_plan():
    cache, planner = prepared(limits=Limits(velocity=15.0))
    planned = cache.plan(PlanRequest(0.0, OPEN, limits=Limits(velocity=14.0)))
    assert planner.calls == 3
    assert planned.result.peaks.velocity <= 14.0
    cache.prepare([PlanRequest(0.0, OPEN, duration=0.3)])
    assert cache.plan(PlanRequest(0.0, OPEN, duration=0.3)).result.profile.t3 == \
        pytest.approx(0.3, abs=1e-12)
    assert cache.plan(PlanRequest(0.0, OPEN, limits=Limits(velocity=15.0))).result.ok
    assert planner.calls == 5  # the earlier velocity-15 plan was forgotten: planned again


def test_an_infeasible_move_is_refused_from_the_plan_made_ahead():
    cache, planner = prepared(limits=Limits(torque=1.0))
    planned = cache.plan(PlanRequest(0.0, OPEN, limits=Limits(torque=1.0)))
    assert planner.calls == 2
    assert not planned.result.ok and planned.points is None
    assert 'torque' in planned.result.message


def test_the_rendering_is_made_ahead_and_never_for_another_joint():
    renders = []

    def render(points, joint_name):
        renders.append(joint_name)
        return (joint_name, points.positions[-1])

    cache = PlanCache(render=render)
    cache.prepare(rest_moves(OPEN, 0.0, lambda s, t: PlanRequest(s, t)), joint_name='cover_joint')
    assert renders == ['cover_joint', 'cover_joint']
    assert cache.plan(PlanRequest(0.0, OPEN), joint_name='cover_joint').message == \
        ('cover_joint', OPEN)
    assert renders == ['cover_joint', 'cover_joint'] and cache.hits == 1
    renamed = cache.plan(PlanRequest(0.0, OPEN), joint_name='lid_joint')
    assert renamed.message == ('lid_joint', OPEN) and cache.misses == 1


def test_plans_from_a_resting_place_are_served_beside_the_rest_moves_until_replaced():
    cache, planner = prepared(min_time=True)
    stopped = 0.7
    cache.prepare_resting([PlanRequest(stopped, OPEN, min_time=True),
                           PlanRequest(stopped, 0.0, min_time=True)])
    assert planner.calls == 4
    assert cache.has_ahead(PlanRequest(stopped + REST_TOLERANCE / 2, OPEN, min_time=True))
    opened = cache.plan(PlanRequest(stopped + REST_TOLERANCE / 2, OPEN, min_time=True))
    assert planner.calls == 4 and cache.hits == 1
    assert opened.result.profile.theta0 == stopped and opened.points.positions[-1] == OPEN
    assert cache.has_ahead(PlanRequest(0.0, OPEN, min_time=True))  # the rest moves stay
    assert not cache.has_ahead(PlanRequest(stopped, OPEN))  # other settings: another request
    cache.prepare_resting([PlanRequest(0.9, OPEN, min_time=True)])
    assert not cache.has_ahead(PlanRequest(stopped, OPEN, min_time=True))
    assert cache.has_ahead(PlanRequest(0.9, OPEN, min_time=True))
    cache.prepare(rest_moves(OPEN, 0.0, lambda s, t: PlanRequest(s, t, min_time=True)))
    assert not cache.has_ahead(PlanRequest(0.9, OPEN, min_time=True))


def test_the_cover_is_settled_after_two_still_looks_in_a_row():
    settling = Settling()
    assert not settling.settled(0.5)
    assert not settling.settled(0.5 + 2 * settling.still)  # still moving
    assert settling.settled(0.5 + 2.5 * settling.still)
    assert not settling.settled(None)  # moving, or no fresh state: look again
    assert not settling.settled(0.5)
    assert settling.settled(0.5)


@pytest.mark.parametrize('mode', [None, Mode(30.0, 0.02, 0.3)])
def test_a_move_too_long_for_its_sample_period_is_refused_by_code_not_sampled(mode):
    """Min-time under 1 mV takes hours: at a 1 ms sample period that was millions of points
    (a fuzz of the planner's settings: 1.8e7 points, 0.4 GB, a planner that hung planning
    ahead); now too_many_points, naming the least period that fits, which then plans."""
    request = PlanRequest(0.0, OPEN, min_time=True, mode=mode,
                          limits=Limits(voltage=1e-3, torque=1.27))
    result, points = plan_points(request, 1e-3)
    assert result.status is PlanStatus.TOO_MANY_POINTS and points is None
    duration = plan(request).duration
    assert f'a {duration:.6g} s move sampled every 0.001 s' in result.message
    least = float(result.message.split('at least ')[1].split(' s')[0])
    assert least == pytest.approx(duration / MAX_POINTS, rel=1e-2)
    result, points = plan_points(request, 1.01 * least)
    assert result.ok and MAX_POINTS / 2 < len(points.times) <= MAX_POINTS + 4
