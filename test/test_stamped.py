"""The sim's drive across processes (doc/interface.md, Stamped commands): the `sim` executable in
realtime, this process publishing stamped commands as a controller would. A command applies
at its stamp, a late one on arrival and is counted, each kind of bad command is dropped with
one warning and counted on /diagnostics, never applied, and a publisher of the former
std_msgs/Float64 command is named on /diagnostics and moves nothing."""
import time

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from cover_sim.deployment import BIN, Process
from cover_planner.ros import diagnostics, messages
from cover_sim import spin
from cover_sim.drive import DROPPED

DOMAIN = 151
MS = 1_000_000
JOINT = 'cover_joint'


class Commander(Node):
    def __init__(self, **kwargs):
        super().__init__('commander', **kwargs)
        self.commands = self.create_publisher(JointState, messages.VOLTAGE_TOPIC,
                                              messages.NEWEST)
        self.states: list[tuple[int, float, float]] = []
        self.sim_status = None
        self.least_leads: list[float] = []  # each report's least_command_lead_s
        # every sample kept: the test reads the states around a stamp, at 1 kHz
        self.create_subscription(JointState, messages.JOINT_STATES_TOPIC, self._on_state,
                                 QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE))
        self.create_subscription(DiagnosticArray, diagnostics.TOPIC, self._on_diagnostics,
                                 diagnostics.QOS)

    def _on_state(self, message):
        self.states.append((messages.stamp_ns(message.header.stamp), message.position[0],
                            message.velocity[0]))

    def _on_diagnostics(self, message):
        for status in message.status:
            if status.name == '/sim':
                self.sim_status = {kv.key: kv.value for kv in status.values}
                self.sim_status['level'] = status.level[0]
                self.least_leads.append(float(self.sim_status['least_command_lead_s']))

    def now(self):
        return time.time_ns()  # the shared clock: system time, as the sim's

    def send(self, voltage, stamp, name=JOINT):
        message = messages.voltage_command(name, voltage, stamp)
        self.commands.publish(message)


@pytest.fixture(scope='module')
def sim(tmp_path_factory):
    import os
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    process = Process('sim', [str(BIN / 'sim')], env, tmp_path_factory.mktemp('stamped'))
    context = Context()
    rclpy.init(context=context, domain_id=DOMAIN)
    node = Commander(context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    # a bystander with the former type, in a participant of its own (one participant
    # cannot hold two types on one topic)
    old_context = Context()
    rclpy.init(context=old_context, domain_id=DOMAIN)
    bystander = Node('old_commander', context=old_context)
    node.old_type = bystander.create_publisher(Float64, messages.VOLTAGE_TOPIC, messages.NEWEST)

    def spin_until(done, timeout):
        return spin.spin_until(executor, done, timeout)

    node.spin_until = spin_until
    try:
        assert spin_until(lambda: node.commands.get_subscription_count() > 0 and node.states
                          and node.sim_status, 30.0), process.output()

        def applied():  # matched both ways: a 0 V command has reached the sim
            node.send(0.0, node.now() + 3 * MS)
            return int(node.sim_status['commands_applied']) > 0

        assert spin_until(applied, 30.0), process.output()
        yield node, process
    finally:
        executor.shutdown()
        node.destroy_node()
        bystander.destroy_node()
        rclpy.try_shutdown(context=context)
        rclpy.try_shutdown(context=old_context)
        process.stop()


def status_after(node, seconds=1.2):
    """The sim's /diagnostics values from a report published after `seconds` from now."""
    node.sim_status = None
    time.sleep(0.01)
    node.spin_until(lambda: False, seconds)
    assert node.spin_until(lambda: node.sim_status is not None, 3.0)
    return node.sim_status


def counts(status):
    keys = ('commands_applied', 'commands_late', 'commands_dropped',
            *[f'dropped_{fault.value}' for fault in DROPPED])
    return {key: int(status[key]) for key in keys}


def increase(before, after):
    return {key: after[key] - before[key] for key in before}


def test_every_bad_command_is_dropped_with_one_warning_counted_and_never_applied(sim):
    node, process = sim
    before = counts(status_after(node, 0.0))
    start = len(node.states)
    for _ in range(2):  # twice each: one warning per kind, every one counted
        now = node.now()
        node.send(24.0, now + 2_000 * MS)          # more than max_command_lead (0.5 s) ahead
        node.send(24.0, now - 500 * MS)            # older than command_timeout (0.05 s)
        node.send(float('nan'), now + 3 * MS)      # non-finite
        node.send(24.0, now + 3 * MS, 'other_joint')  # another joint
        node.old_type.publish(Float64(data=24.0))  # the former message type
        node.spin_until(lambda: False, 0.05)
    # the sim looks for publishers of other types once a second, after discovery
    node.spin_until(lambda: 'Float64' in (node.sim_status or {}).get(
        'foreign_publisher_types', ''), 10.0)
    status = status_after(node)
    assert increase(before, counts(status)) == {
        'commands_applied': 0, 'commands_late': 0, 'commands_dropped': 8,
        **{f'dropped_{fault.value}': 2 for fault in DROPPED}}, status
    assert status['level'] == diagnostics.Level.WARN
    assert 'std_msgs/msg/Float64' in status['foreign_publisher_types']
    node.spin_until(lambda: False, 0.6)  # past the 2 s stamp too: never applied
    rest = node.states[start][1:]
    moved = [(p, v) for _, p, v in node.states[start:] if (p, v) != rest]
    assert not moved and len(node.states) > start
    log = process.output()
    for fault in DROPPED:
        assert log.count(f'command dropped ({fault.value},') == 1, log


def test_a_command_applies_at_its_stamp_and_a_late_one_on_arrival_counted(sim):
    node, process = sim
    before = counts(status_after(node, 0.0))
    stamp = node.now() + 150 * MS  # well ahead: the sim rests meanwhile, and wakes for it
    node.send(2.0, stamp)
    node.send(0.0, stamp + 20 * MS)
    node.spin_until(lambda: node.states and node.states[-1][0] > stamp + 200 * MS, 5.0)
    # at rest before the stamp, moving from it on, at rest again after the 0 V
    still = [(t, v) for t, _, v in node.states if stamp - 100 * MS <= t <= stamp]
    driven = [(t, v) for t, _, v in node.states if stamp < t <= stamp + 20 * MS]
    assert still and all(v == 0.0 for _, v in still), still
    assert driven and all(v > 0.0 for _, v in driven), (
        process.output()[-3000:], [(t - stamp) * 1e-6 for t, _, _ in node.states[-300:]])
    reports = len(node.least_leads)
    node.send(0.5, node.now() - 10 * MS)  # 10 ms late: applies on arrival
    node.send(0.0, node.now() + 5 * MS)
    change = increase(before, counts(status_after(node)))
    assert (change['commands_applied'], change['commands_late'],
            change['commands_dropped']) == (4, 1, 0), change
    # the report whose second held it says how late it came: 10 ms and its delivery
    assert -0.1 < min(node.least_leads[reports:]) <= -0.01, node.least_leads[reports:]
