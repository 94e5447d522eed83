"""The planner plans ahead from where the cover came to rest, so that a request from there
(after an aborted move, a drive that stops short of its target, a cover found half open)
costs no planning time; while the cover moves, it plans nothing."""
import math
import os
import time

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from cover_planner.ros import messages
from cover_planner.admission import SETTLE_PERIOD
from cover_planner.ros import planner_node
from cover_planner.ros.planner_node import PLANNED_AHEAD, Planner

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
DOMAIN = 104
STOPPED = 0.7  # rad: neither rest position


class Drive(Node):
    """joint_states at `position` (moving at `velocity`) every 10 ms, and a latched status."""

    def __init__(self, position: float, velocity: float = 0.0, **kwargs) -> None:
        super().__init__('test_drive', **kwargs)
        self.position, self.velocity = position, velocity
        self._states = self.create_publisher(JointState, messages.JOINT_STATES_TOPIC, 10)
        self._status = self.create_publisher(DiagnosticStatus, messages.STATUS_TOPIC,
                                             messages.LATCHED)
        self.create_timer(0.01, self._publish)

    def _publish(self) -> None:
        self.position += self.velocity * 0.01
        state = JointState(name=['cover_joint'], position=[self.position],
                           velocity=[self.velocity])
        state.header.stamp = self.get_clock().now().to_msg()
        self._states.publish(state)

    def report(self, state: str) -> None:
        self._status.publish(DiagnosticStatus(name='test', values=[
            KeyValue(key='state', value=state)]))


@pytest.fixture
def system():
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=DOMAIN)
    planner = Planner(context=context,
                      parameter_overrides=[Parameter('min_time', value=True)])
    calls = []
    plan = planner._plans._planner
    planner._plans._planner = lambda request, period: (calls.append(request) or
                                                       plan(request, period))
    planner._publisher.publish = lambda message: None
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(planner)
    nodes = [planner]

    def drive(*args) -> Drive:
        nodes.append(Drive(*args, context=context))
        executor.add_node(nodes[-1])
        return nodes[-1]

    def spin(seconds: float) -> None:
        for _ in range(int(seconds / 0.01)):
            executor.spin_once(timeout_sec=0.01)

    try:
        yield planner, calls, drive, spin
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_a_cover_at_rest_elsewhere_is_planned_for_ahead_and_served_from_there(system):
    planner, calls, drive, spin = system
    drive(STOPPED).report('aborted')
    spin(1.0)
    open_position = planner.settings['open_position']
    assert sorted((r.start, r.target) for r in calls) == [
        (0.0, open_position), (STOPPED, 0.0), (STOPPED, open_position),
        (open_position, 0.0)]
    ok, text = planner._plan_and_publish('open_position')
    assert ok and text.endswith(PLANNED_AHEAD) and len(calls) == 4
    assert planner._plans.hits == 1 and planner._plans.misses == 0


def test_nothing_is_planned_ahead_while_the_cover_moves_and_a_request_is_planned_then(system):
    planner, calls, drive, spin = system
    moving = drive(STOPPED, 0.01)  # below rest_velocity, but it moves: not settled
    moving.report('succeeded')
    spin(1.0)
    assert sorted((r.start, r.target) for r in calls) == [
        (0.0, planner.settings['open_position']), (planner.settings['open_position'], 0.0)]
    moving.velocity = 0.0
    planner._take_joint_states()
    ok, text = planner._plan_and_publish('open_position')
    assert ok and not text.endswith(PLANNED_AHEAD) and len(calls) == 3


def test_a_cover_at_a_rest_position_needs_no_more_plans_and_the_watch_ends(system):
    planner, calls, drive, spin = system
    drive(0.0).report('succeeded')
    spin(1.0)
    assert len(calls) == 2 and planner._rest_watch is None
    ok, text = planner._plan_and_publish('open_position')
    assert ok and text.endswith(PLANNED_AHEAD)


def test_the_watch_gives_up_on_a_cover_that_never_rests(system):
    planner, calls, drive, spin = system
    drive(STOPPED, 1.0).report('aborted')  # faster than rest_velocity
    spin(0.5)
    assert planner._rest_watch is not None and len(calls) == 2
    planner._admission.looks = math.inf  # as if SETTLE_LOOKS looks had passed
    spin(2 * SETTLE_PERIOD)
    assert planner._rest_watch is None and len(calls) == 2


def test_new_settings_plan_their_rest_moves_first_and_nothing_from_a_rest_position(system):
    """Between a parameter change and its rest moves being planned, the cache holds the old
    settings' plans: the watch must not take the cover at a rest position for one elsewhere."""
    planner, calls, drive, spin = system
    drive(0.0).report('succeeded')
    spin(1.0)
    assert len(calls) == 2 and planner._rest_watch is None
    assert planner.set_parameters([Parameter('duration', value=0.3)])[0].successful
    planner._watch_rest()
    for _ in range(3):
        planner._look()  # still, fresh, at rest: before the fix it planned from 0 rad here
    assert len(calls) == 2
    spin(1.0)
    assert [(r.start, r.duration) for r in calls[2:]] == [
        (0.0, 0.3), (planner.settings['open_position'], 0.3)]


def test_new_settings_are_planned_for_once_the_motion_has_ended(system):
    """In one process with the controller (cover-system), planning beside its 1 kHz thread
    made periods late: new settings made during a motion are planned for after it."""
    planner, calls, drive, spin = system
    drive_node = drive(0.0)
    drive_node.report('succeeded')
    spin(1.0)
    assert len(calls) == 2
    drive_node.report('moving')
    spin(0.2)
    assert planner.set_parameters([Parameter('duration', value=0.3)])[0].successful
    spin_for(spin, 0.5)
    assert len(calls) == 2 and planner._plan_ahead is not None
    drive_node.report('succeeded')
    assert spin_until(spin, lambda: len(calls) == 4, 5.0)
    assert [(r.start, r.duration) for r in calls[2:]] == [
        (0.0, 0.3), (planner.settings['open_position'], 0.3)]


def test_settings_made_during_a_motion_that_never_ends_are_planned_for_at_last(
        system, monkeypatch):
    """A controller that died mid-motion says nothing more: the wait has an end."""
    planner, calls, drive, spin = system
    monkeypatch.setattr(planner_node, 'DEFERRED_LOOKS', 3)
    drive(0.0).report('moving')
    spin(0.3)
    assert planner.set_parameters([Parameter('duration', value=0.3)])[0].successful
    started = time.monotonic()
    assert spin_until(spin, lambda: sum(r.duration == 0.3 for r in calls) == 2, 5.0)
    # three looks SETTLE_PERIOD apart came first
    assert time.monotonic() - started >= 3 * SETTLE_PERIOD * 0.9


def spin_for(spin, seconds: float) -> None:
    """Spin for seconds of wall time (spin's count of 10 ms waits ends early when busy)."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        spin(0.01)


def spin_until(spin, done, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while not done() and time.monotonic() < deadline:
        spin(0.01)
    return done()
