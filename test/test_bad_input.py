"""Refusals: bad trajectories reach the controller, bad parameters reach every node.

Each gives a clear reason, moves nothing and leaves the nodes running.
"""
import math

import pytest
from builtin_interfaces.msg import Duration
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from cover_planner.ros import messages
from cover_planner.limits import Limits
from cover_planner.plan import PlanRequest, PlanStatus, plan
from cover_sim.closed_loop import ClosedLoop
from cover_planner.codes import code_of

DOMAIN = 73


@pytest.fixture(scope='module')
def loop():
    loop = ClosedLoop(domain_id=DOMAIN)
    loop.publisher = loop.client.create_publisher(JointTrajectory, messages.TRAJECTORY_TOPIC,
                                                  messages.LATCHED)
    loop.run_for(0.05)
    # the controller's latched startup status ('waiting for a trajectory', idle) reached the
    # client after the first refusal had been counted once in CI: the tests count after it
    assert loop.spin_until(lambda: loop.client.recording.statuses, 10.0)
    yield loop
    loop.close()


def point(t, p, v=0.0, a=0.0):
    return JointTrajectoryPoint(positions=[p], velocities=[v], accelerations=[a],
                                time_from_start=Duration(sec=int(t), nanosec=int(round(
                                    (t - int(t)) * 1e9))))


def trajectory(*points, names=('cover_joint',)):
    return JointTrajectory(joint_names=list(names), points=list(points))


BAD = {
    'wrong joint': (trajectory(point(0, 0), point(0.2, 0.5), names=('elbow',)), 'bad_trajectory'),
    'no joint names': (trajectory(point(0, 0), point(0.2, 0.5), names=()), 'bad_trajectory'),
    'two joints': (trajectory(point(0, 0), names=('cover_joint', 'other')), 'bad_trajectory'),
    'empty': (trajectory(), 'bad_trajectory'),
    'times not increasing': (trajectory(point(0, 0), point(0.2, 0.3), point(0.1, 0.5)),
                             'bad_trajectory'),
    'size mismatch': (trajectory(point(0, 0), JointTrajectoryPoint(
        positions=[0.5], velocities=[], accelerations=[0.0],
        time_from_start=Duration(sec=1))), 'bad_trajectory'),
    'nan position': (trajectory(point(0, 0), point(0.2, math.nan)), 'bad_trajectory'),
    'inf acceleration': (trajectory(point(0, 0), point(0.1, 0.2, 1.0, math.inf),
                                    point(0.2, 0.5)), 'bad_trajectory'),
    'last point moving': (trajectory(point(0, 0), point(0.2, 0.5, 0.1)), 'bad_trajectory'),
    'far start': (trajectory(point(0, 1.0), point(0.2, 1.5)), 'start_tolerance'),
    # doc/safety.md, Travel limits: smooth and feasible, to 200 deg (the travel ends at
    # 120 deg + MARGIN)
    'beyond the travel': (trajectory(point(0, 0), point(1.0, math.radians(100.0), 1.75),
                                     point(2.0, math.radians(200.0))), 'travel_limit'),
    'between points outside': (trajectory(point(0, 0, -3.0), point(0.2, 0.5)),
                               'travel_limit'),
    '3 rad in 1 ms': (trajectory(point(0, 0), point(0.001, 3.0)), 'travel_limit'),
    'shorter than a period': (trajectory(point(0, 0), point(0.0005, 0.01)), 'too_short'),
}


@pytest.mark.parametrize('case', BAD)
def test_controller_refuses_bad_trajectories_without_moving(loop, case):
    message, reason = BAD[case]
    recording = loop.client.recording
    statuses, voltages = len(recording.statuses), len(recording.voltages)
    before = recording.states[-1][1]
    loop.publisher.publish(message)
    assert loop.spin_until(lambda: len(recording.statuses) > statuses, 10.0)
    status = recording.statuses[statuses]
    assert status['state'] == 'aborted'
    assert status['reason'] == reason, status['message']
    loop.run_for(0.05)
    assert recording.states[-1][1] == before
    assert all(v == 0.0 for _, v in recording.voltages[voltages:])


def test_a_trajectory_that_ended_before_it_was_received_is_refused(loop):
    """Stamped to start 50 ms in the past and lasting 20 ms: over before the controller's
    first period, so it would be a step to its goal (doc/safety.md)."""
    recording = loop.client.recording
    statuses, before = len(recording.statuses), recording.states[-1][1]
    message = trajectory(point(0, before), point(0.02, 1.0))
    now = loop.client.get_clock().now().nanoseconds - 50_000_000
    message.header.stamp.sec, message.header.stamp.nanosec = divmod(now, 1_000_000_000)
    loop.publisher.publish(message)
    assert loop.spin_until(lambda: len(recording.statuses) > statuses, 10.0)
    assert recording.statuses[statuses]['reason'] == 'ended_before_start'
    loop.run_for(0.05)
    assert recording.states[-1][1] == before


def test_a_good_request_still_works_after_the_refusals(loop):
    assert loop.move('open').status['state'] == 'succeeded'
    assert loop.move('close').status['state'] == 'succeeded'


NODE_CASES = [
    ('planner', 'duration', 0.0, '> 0'),
    ('planner', 'duration', -1.0, '> 0'),
    ('planner', 'duration', math.nan, 'finite'),
    ('planner', 'duration', 'fast', None),
    ('planner', 'method', 'fastest', 'one of'),
    ('planner', 'b', 0.7, '<= 0.5'),
    ('planner', 'max_torque', -1.0, '>= 0'),
    ('planner', 'max_velocity', math.inf, 'finite'),
    ('planner', 'open_position', 0.0, 'both'),
    ('planner', 'open_position', 2.5, 'outside the travel'),
    ('planner', 'closed_position', -0.1, 'outside the travel'),
    ('planner', 'max_position', 2.0, 'outside the travel'),
    ('planner', 'min_position', 2.2, 'below max_position'),
    ('planner', 'min_position', math.nan, 'finite'),
    ('controller', 'max_position', -0.1, 'below max_position'),
    ('controller', 'min_position', 'low', None),
    ('controller', 'max_position', 20.0, '<= 12.5664'),
    ('planner', 'joint_name', 3, None),
    ('planner', 'sample_period', 1e-6, '>= 0.001 s'),
    ('planner', 'mode_frequency', 800.0, 'mode_frequency 800 Hz'),  # outside 1-500 Hz
    ('planner', 'frequency_tolerance', 0.99, 'within 1-500 Hz'),
    ('controller', 'thread_priority', 100, '<= 99'),
    ('controller', 'rate_hz', 0.0, '>= 1'),
    ('controller', 'kp', -5.0, '>= 0'),
    ('controller', 'max_voltage', 0.0, '> 0'),
    ('controller', 'feedforward', 'yes', None),
    ('controller', 'feedback_timeout', math.nan, 'finite'),
    ('sim', 'motor_time_constant', 0.0, '> 0'),
    ('sim', 'time_mode', 'fast', 'one of'),
    ('sim', 'rate_hz', 1e9, '<= 10000'),
    ('sim', 'position_noise', -0.1, '>= 0'),
    ('sim', 'noise_seed', 1.5, None),
]


@pytest.mark.parametrize('node_name, name, value, reason', NODE_CASES)
def test_bad_parameters_are_refused_and_the_old_value_kept(loop, node_name, name, value, reason):
    node = getattr(loop, node_name)
    old = node.get_parameter(name).value
    result = node.set_parameters([Parameter(name, value=value)])[0]
    assert not result.successful
    assert result.reason
    if reason:  # ours, or rclpy's own range check from the descriptor
        assert name in result.reason
        assert reason in result.reason or 'out of range' in result.reason
    assert node.get_parameter(name).value == old
    assert node.settings[name] == old


def test_a_combined_change_is_refused_whole(loop):
    planner = loop.planner
    results = planner.set_parameters_atomically([Parameter('duration', value=0.5),
                                                 Parameter('method', value='nope')])
    assert not results.successful
    assert planner.get_parameter('duration').value == 0.2


def test_a_b_too_small_for_the_duration_is_refused_when_set_not_when_planned(loop):
    """t1 = b t3 of 2e-11 s rounds to no nanosecond: the planner planned its rest moves
    ahead with it and died ("need 0 < t1 <= t2 < t3"); now the change is refused whole."""
    planner = loop.planner
    result = planner.set_parameters_atomically([Parameter('method', value='paper_b'),
                                                Parameter('b', value=1e-10)])
    assert not result.successful
    assert 'too short for method paper_b at b = 1e-10' in result.reason
    assert 'the shortest is 5.000000001 s' in result.reason
    assert planner.get_parameter('method').value == 'optimal'
    loop.run_for(0.2)


def test_limits_looser_than_the_nanosecond_grid_plan_ahead_and_serve(loop):
    """A min-time move under 1e30 V and N m takes a nanosecond: the planner plans it ahead
    (where it died) and keeps running, and takes its old settings back after."""
    planner = loop.planner
    loose = [Parameter('min_time', value=True), Parameter('max_voltage', value=1e30),
             Parameter('max_torque', value=1e30)]
    assert planner.set_parameters_atomically(loose).successful
    loop.run_for(0.3)
    assert planner.set_parameters_atomically(
        [Parameter(p.name, value=v) for p, v in zip(loose, (False, 0.0, 0.0))]).successful
    loop.run_for(0.3)
    assert planner.get_parameter('min_time').value is False


def test_good_parameter_changes_take_effect(loop):
    planner = loop.planner
    assert planner.set_parameters([Parameter('duration', value=0.25)])[0].successful
    report = loop.move('open')
    assert report.response.message.startswith('120.00 deg in 0.2500 s')
    assert planner.set_parameters([Parameter('duration', value=0.2)])[0].successful
    assert loop.move('close').status['state'] == 'succeeded'


def test_infeasible_limits_refuse_the_request_with_the_shortest_duration(loop):
    planner = loop.planner
    assert planner.set_parameters([Parameter('max_torque', value=1.0)])[0].successful
    try:
        response = loop.call('open')
    finally:
        planner.set_parameters([Parameter('max_torque', value=0.0)])
    assert not response.success
    shortest = plan(PlanRequest(0.0, math.radians(120.0), limits=Limits(torque=1.0),
                                min_time=True)).profile.t3
    assert code_of(response.message) == PlanStatus.LIMIT_INFEASIBLE
    assert 'torque' in response.message and f'{shortest:.6f} s' in response.message


@pytest.mark.parametrize('names, positions, velocities, expected', [
    (['cover_joint'], [0.5], [0.1], (0.5, 0.1)),
    (['elbow', 'cover_joint'], [9.0, 0.5], [9.0, 0.1], (0.5, 0.1)),
    (['cover_joint'], [0.5], [], (0.5, None)),       # JointState allows empty arrays
    (['elbow', 'cover_joint'], [9.0], [9.0], (None, None)),  # arrays shorter than names
    (['cover_joint'], [math.nan], [0.1], (math.nan, 0.1)),    # as sent: policy is the node's
    (['elbow'], [0.5], [0.1], None),
])
def test_one_joint_state_parser_for_planner_and_controller(names, positions, velocities,
                                                           expected):
    message = JointState(name=names, position=positions, velocity=velocities)
    message.header.stamp.sec, message.header.stamp.nanosec = 3, 250
    sample = messages.joint_sample(message, 'cover_joint')
    if expected is None:
        assert sample is None
        return
    for got, want in zip((sample.position, sample.velocity), expected):
        assert got == want or (got is not None and math.isnan(got) and math.isnan(want))
    assert sample.stamp == 3_000_000_250
