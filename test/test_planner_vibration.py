"""The planner node's mode parameters: validated, and a declared mode shapes what it publishes."""
import os

import pytest
import rclpy
from rclpy.parameter import Parameter

from cover_planner.ros import messages
from cover_planner.ros.planner_node import Planner
from cover_planner.shaping import points_spectrum
from cover_planner.vibration import Mode

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
DOMAIN = 103


@pytest.fixture
def planner():
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=DOMAIN)
    node = Planner(context=context)
    published = []
    node._publisher.publish = published.append
    node.published = published
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


@pytest.mark.parametrize('name, value, named', [
    ('mode_frequency', -1.0, '-1.0'), ('mode_damping', 1.0, '1.0'),
    ('mode_lever', 0.0, '0.0'), ('max_residual_vibration', 0.0, '0.0'),
    ('frequency_tolerance', 1.0, '1.0'), ('mode_frequency', float('nan'), 'nan')])
def test_bad_mode_parameters_are_refused_by_name(planner, name, value, named):
    result = planner.set_parameters([Parameter(name, value=value)])[0]
    assert not result.successful and named in result.reason
    assert planner.settings[name] != value


def test_declared_mode_is_planned_for_and_published_in_full(planner):
    assert planner.set_parameters([Parameter('mode_frequency', value=30.0)])[0].successful
    planner._admission.joint_state(0.0, 0.0, planner.get_clock().now().nanoseconds)  # fresh
    ok, text = planner._plan_and_publish('open_position')
    assert ok and 'um over the band' in text
    points = messages.from_message(planner.published[-1], 'cover_joint')
    assert len(points.times) > 4  # every breakpoint of the shaped motion
    assert points_spectrum(points).band_residual(Mode(30.0), 0.1)[0] <= 5e-6


def test_parameter_change_returns_before_planning_and_the_rest_moves_are_planned_next(planner):
    """Planning ahead inside the parameter callback held set_parameters for tens of ms; it
    now runs from the executor just after, and a request from a rest position is served by
    it without planning again."""
    calls = []
    plan = planner._plans._planner
    planner._plans._planner = lambda request, period: (calls.append(request) or
                                                       plan(request, period))
    assert planner.set_parameters([Parameter('mode_frequency', value=30.0)])[0].successful
    assert calls == []
    executor = rclpy.executors.SingleThreadedExecutor(context=planner.context)
    executor.add_node(planner)
    for _ in range(5):
        executor.spin_once(timeout_sec=0.05)
    open_position = planner.settings['open_position']
    assert sorted((r.start, r.target) for r in calls) == [(0.0, open_position),
                                                          (open_position, 0.0)]
    assert all(r.mode == Mode(30.0) for r in calls)
    planner._admission.joint_state(0.0, 0.0, planner.get_clock().now().nanoseconds)  # fresh
    ok, _ = planner._plan_and_publish('open_position')
    assert ok and len(calls) == 2 and planner._plans.hits == 1
    executor.remove_node(planner)
