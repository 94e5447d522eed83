"""Feedback that stops, arrives late, goes backwards, jumps or turns NaN: the controller
notices, never commands NaN, and aborts to 0 V where it cannot go on safely."""
import math
import threading
import time
from collections import deque
from functools import cached_property

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from diagnostic_msgs.msg import DiagnosticStatus
from trajectory_msgs.msg import JointTrajectory

from cover_planner.ros import messages
from cover_planner.ros.controller_node import Controller
from cover_planner.plan import PlanRequest, plan
from cover_planner.trajectory import PointTrajectory, profile_points
from cover_planner.motor import MotorParameters
from cover_planner.plant import Plant

DOMAIN = 79
MOVE = math.radians(120.0)


class FaultyDrive(Node):
    """The motor on the wall clock, sampled at 1 kHz, with a fault from fault_at (s)."""

    def __init__(self, fault, fault_at, **kwargs):
        super().__init__('faulty_drive', **kwargs)
        self.fault, self.fault_at = fault, fault_at
        self.model = Plant(MotorParameters())
        self.voltage, self.commands, self.statuses, self.count = 0.0, [], [], 0
        self.started = self.integrated = None
        self.history = deque(maxlen=20)
        self.lag = 4
        self.states = self.create_publisher(JointState, messages.JOINT_STATES_TOPIC,
                                            messages.FRESHEST)
        self.trajectories = self.create_publisher(JointTrajectory, messages.TRAJECTORY_TOPIC,
                                                  messages.LATCHED)
        self.create_subscription(JointState, messages.VOLTAGE_TOPIC, self.on_command,
                                 messages.NEWEST)
        self.create_subscription(DiagnosticStatus, messages.STATUS_TOPIC,
                                 lambda m: self.statuses.append(
                                     ({kv.key: kv.value for kv in m.values}, m.message)),
                                 messages.LATCHED)
        self.create_timer(1e-3, self.tick)

    def on_command(self, message):
        self.advance()
        self.commands.append(message.effort[0])  # applied on arrival: feedback faults here
        self.voltage = message.effort[0]

    def advance(self):
        """Integrate the held voltage up to now: the motor runs on the wall clock, even
        when this executor is late (a plant stepped 1 ms per tick slowed down with it)."""
        now = self.get_clock().now()
        if self.integrated is not None and now > self.integrated:
            voltage = self.voltage if math.isfinite(self.voltage) else 0.0
            self.model.step(voltage, (now - self.integrated).nanoseconds * 1e-9)
        self.integrated = now
        return now

    def elapsed(self):
        return 0.0 if self.started is None else \
            (self.get_clock().now() - self.started).nanoseconds * 1e-9

    def tick(self):
        now = self.advance()
        self.count += 1
        # every sample keeps its true measurement time: late and out-of-order deliveries
        # resend old samples, they do not lie about when they were taken
        self.history.append((now, self.model.position, self.model.velocity))
        faulty = self.started is not None and self.elapsed() >= self.fault_at
        stamp, position, velocity = self.history[-1]
        if faulty:
            if self.fault == 'stop':
                return
            if self.fault == 'late':  # delivered lag ms after it was measured
                stamp, position, velocity = self.history[-1 - self.lag]
            if self.fault == 'backwards' and self.count % 5 == 0:  # a 10 ms old one again
                stamp, position, velocity = self.history[-11]
            if self.fault == 'jump':
                position += 0.5
            if self.fault == 'nan':
                position = math.nan
        message = JointState(name=['cover_joint'], position=[position],
                             velocity=[velocity], effort=[0.0])
        message.header.stamp = stamp.to_msg()
        self.states.publish(message)


def run_move(fault, fault_at, domain_id, overrides=(), held=None):
    """A FaultyDrive and a Controller in one executor: 300 spins to settle, then the paper's
    move; the drive after 0.6 s of it. held(controller) may replace a part of it first."""
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    drive = FaultyDrive(fault, fault_at, context=context)
    controller = Controller(context=context, parameter_overrides=list(overrides))
    if held is not None:
        held(controller)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(drive)
    executor.add_node(controller)
    # built before spinning: the executor runs in this thread and must not stall
    message = messages.to_message(profile_points(plan(PlanRequest(0.0, MOVE, 0.2)).profile),
                                  'cover_joint')
    try:
        for _ in range(300):
            executor.spin_once(timeout_sec=0.01)
        drive.trajectories.publish(message)
        drive.started = drive.get_clock().now()
        while drive.elapsed() < 0.6:
            executor.spin_once(timeout_sec=0.01)
    finally:
        executor.shutdown()
        drive.destroy_node()
        controller.destroy_node()
        rclpy.try_shutdown(context=context)
    return drive


@pytest.mark.parametrize('fault, fault_at, outcome, reason', [
    ('stop', 0.05, 'aborted', 'stale_feedback'),
    ('nan', 0.05, 'aborted', 'stale_feedback'),
    ('jump', 0.05, 'aborted', 'path_tolerance'),
    ('late', 0.0, 'succeeded', ''),  # a transport delay of 4 ms throughout the move
    ('backwards', 0.05, 'succeeded', ''),
])
def test_bad_feedback(fault, fault_at, outcome, reason):
    drive = run_move(fault, fault_at, DOMAIN)
    ends = [(values, text) for values, text in drive.statuses
            if values['state'] in ('succeeded', 'aborted')]
    assert ends, drive.statuses
    values, text = ends[0]
    assert values['state'] == outcome, text
    assert values['reason'] == reason, text
    assert all(math.isfinite(c) for c in drive.commands)
    if outcome == 'aborted':
        assert drive.commands[-1] == 0.0


def test_the_latched_status_ends_with_the_abort_when_the_executor_was_preempted():
    """The executor takes a trajectory's `moving`, then is held up (here 0.1 s in the loop's
    wake) while the control thread, at full rate, aborts the motion on feedback that stopped:
    the latched status must still end `aborted`, or every reader takes the cover as moving
    for good (it did: the planner then refused every request busy)."""
    def preempted(controller):
        wake = controller._loop.wake

        def preempted_wake():
            time.sleep(0.1)  # past feedback_timeout: the control thread aborts meanwhile
            wake()
        controller._loop.wake = preempted_wake
    drive = run_move('stop', 0.0, DOMAIN + 1, [Parameter('idle_rate_hz', value=0.0)],
                     preempted)
    states = [values['state'] for values, _ in drive.statuses]
    assert 'aborted' in states, drive.statuses
    assert states[-1] == 'aborted', states


class OwnedLock:
    """A lock that knows which thread holds it."""

    def __init__(self):
        self._lock, self.owner = threading.Lock(), None

    def __enter__(self):
        self._lock.acquire()
        self.owner = threading.get_ident()

    def __exit__(self, *exc):
        self.owner = None
        self._lock.release()


def test_a_trajectorys_travel_extremes_are_found_outside_the_controllers_lock(monkeypatch):
    """The interpolant's extremes that the travel check needs (100,000 points: 32 ms) are
    found on receipt, before the lock the control period takes every period: a long
    trajectory never holds the period up."""
    locks, inside = [], []
    found = PointTrajectory.extremes.func

    def recorded(points):
        inside.append(locks[0].owner == threading.get_ident())
        return found(points)
    extremes = cached_property(recorded)
    extremes.__set_name__(PointTrajectory, 'extremes')
    monkeypatch.setattr(PointTrajectory, 'extremes', extremes)

    def owned(controller):
        controller._lock = OwnedLock()
        locks.append(controller._lock)
    drive = run_move('none', math.inf, DOMAIN + 2, held=owned)
    assert [values['state'] for values, _ in drive.statuses][-1] == 'succeeded'
    assert inside == [False]
