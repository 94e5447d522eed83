"""A cover at rest that starts to move brings the controller back to full rate within a
period of the joint state that shows it (the shared interface's Rest), not at its next idle
wake: the realtime controller at its default 20 Hz rest rate, fed joint states at 20 Hz as
a resting sim sends them."""
import math
import statistics
import threading
import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState

from cover_planner.ros import messages
from cover_planner.ros.controller_node import Controller

DOMAIN = 193
IDLE_PERIOD = 0.05  # s: the controller's default idle_rate_hz, 20 Hz


class RestingDrive(Node):
    """Publishes the cover's state at the sim's rest rate and records when each voltage
    command arrives (monotonic s)."""

    def __init__(self, **kwargs):
        super().__init__('resting_drive', **kwargs)
        self.velocity = 0.0
        self.arrivals, self.arrived = [], threading.Event()
        self.states = self.create_publisher(JointState, messages.JOINT_STATES_TOPIC,
                                            messages.STATES)
        self.create_subscription(JointState, messages.VOLTAGE_TOPIC, self.on_command,
                                 messages.NEWEST)
        self.create_timer(IDLE_PERIOD, self.publish_state)

    def on_command(self, _message):
        self.arrivals.append(time.monotonic())
        self.arrived.set()

    def publish_state(self, velocity=0.0):
        message = JointState(name=['cover_joint'], position=[0.0], velocity=[velocity],
                             effort=[0.0])
        message.header.stamp = self.get_clock().now().to_msg()
        self.states.publish(message)


def resting_gap(drive):
    """The gap between the last two commands (s)."""
    return drive.arrivals[-1] - drive.arrivals[-2]


@pytest.fixture
def nodes():
    context = Context()
    rclpy.init(context=context, domain_id=DOMAIN)
    drive, controller = RestingDrive(context=context), Controller(context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(drive)
    executor.add_node(controller)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        yield drive
    finally:
        executor.shutdown()
        spinner.join(timeout=2.0)
        drive.destroy_node()
        controller.destroy_node()
        rclpy.try_shutdown(context=context)


def test_a_joint_state_that_shows_motion_brings_full_rate_back_within_a_period(nodes):
    drive = nodes
    latencies, gaps = [], []
    for _ in range(3):
        deadline = time.monotonic() + 5.0
        while not (len(drive.arrivals) >= 3 and resting_gap(drive) > 0.8 * IDLE_PERIOD):
            assert time.monotonic() < deadline, 'the controller never rested'
            time.sleep(0.01)
        # just after a command at rest: its next idle wake is ~50 ms away
        drive.arrived.clear()
        assert drive.arrived.wait(1.0)
        time.sleep(0.002)
        count, moved = len(drive.arrivals), time.monotonic()
        drive.publish_state(velocity=0.5)  # above control.REST_SPEED: the cover moves
        while len(drive.arrivals) < count + 3 and time.monotonic() < moved + 1.0:
            time.sleep(0.0005)
        assert len(drive.arrivals) >= count + 3, drive.arrivals[count:]
        first, second, third = drive.arrivals[count:count + 3]
        latencies.append(first - moved)
        gaps.append(max(second - first, third - second))
        time.sleep(0.3)  # still again: it rests 0.1 s later
    print(f'full rate back {", ".join(f"{t * 1e3:.2f}" for t in latencies)} ms after the '
          f'motion; then commands {", ".join(f"{g * 1e3:.2f}" for g in gaps)} ms apart at most')
    # the old controller answered at its next idle wake, ~48 ms after the motion
    assert statistics.median(latencies) < 0.015, latencies
    assert statistics.median(gaps) < 0.01, gaps  # and then at full rate (1 kHz)
    assert all(math.isfinite(t) for t in latencies)
