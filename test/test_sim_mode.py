"""The sim node with the cover's mode: q on cover/tip_deflection against scipy, stamps as
joint_states, the three mode parameters validated."""
import math
import time

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import Vector3Stamped
from rclpy.context import Context
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState

from cover_planner.ros import messages
from cover_planner.motor import MotorParameters
from cover_planner.vibration import Mode
from cover_sim.sim_node import Sim
from zoh_oracle import oracle

DOMAIN = 113
PERIOD = 1e-3
MODE = Mode(30.0, 0.02, 0.3)


TIPS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


class Driver(Node):
    """Answers each joint state with the next voltage of a sequence; records the tip."""

    def __init__(self, voltages, realtime=False, **kwargs):
        super().__init__('driver', **kwargs)
        self.voltages, self.realtime = list(voltages), realtime
        self.states, self.tips = [], []
        self.publisher = self.create_publisher(JointState, messages.VOLTAGE_TOPIC, messages.NEWEST)
        self.create_subscription(JointState, messages.JOINT_STATES_TOPIC, self.on_state,
                                 qos_profile_sensor_data)
        # a reader that keeps every tip until this executor takes it (the topic's depth is 10)
        self.create_subscription(Vector3Stamped, messages.TIP_DEFLECTION_TOPIC,
                                 self.tips.append, TIPS)

    def on_state(self, message):
        self.states.append(message)
        index = len(self.states) - 1
        if index < len(self.voltages):
            # in realtime stamped now, as a controller does: a reply to an old state would
            # be older than command_timeout and dropped
            stamp = time.time_ns() if self.realtime else messages.stamp_ns(message.header.stamp)
            self.publisher.publish(messages.voltage_command(
                message.name[0], float(self.voltages[index]), stamp))


def stamp(message):
    return message.header.stamp.sec, message.header.stamp.nanosec


class Session:
    """A sim and a driver in one executor, in a context of their own."""

    def __init__(self, voltages, sim_params):
        self.context = Context()
        rclpy.init(context=self.context, domain_id=DOMAIN)
        self.sim = Sim(context=self.context, parameter_overrides=[
            Parameter('time_mode', value='simulated'), Parameter('step_timeout', value=5.0),
            *[Parameter(k, value=v) for k, v in sim_params.items()]])
        self.driver = Driver(voltages, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.sim)
        self.executor.add_node(self.driver)

    def drive(self):
        """Every voltage answered: the joint states, and the tip deflection of each stamp."""
        driver = self.driver
        while not driver.states:  # the first state was published before the driver matched
            self.sim._publish()
            self.executor.spin_once(timeout_sec=0.05)
        count = len(driver.voltages) + 1
        while len(driver.states) < count or stamp(driver.states[count - 1]) not in self.tips():
            self.executor.spin_once(timeout_sec=1.0)
        return driver.states[:count], self.tips()

    def tips(self):
        return {stamp(tip): tip for tip in self.driver.tips}

    def close(self):
        self.executor.shutdown()
        self.sim.destroy_node()
        self.driver.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def session(request):
    voltages, sim_params = request.param
    made = Session(voltages, sim_params)
    yield made
    made.close()


VOLTAGES = np.random.default_rng(12).uniform(-20.0, 20.0, 400)
FLEXIBLE = {'mode_frequency': MODE.frequency, 'mode_damping': MODE.damping,
            'mode_lever': MODE.lever, 'joint_name': 'lid', 'initial_position': 0.25}


@pytest.mark.parametrize('session', [(VOLTAGES, FLEXIBLE)], indirect=True)
def test_each_joint_state_has_a_tip_deflection_of_its_stamp_matching_scipy_to_1e9(session):
    states, tips = session.drive()
    tips = [tips.get(stamp(state)) for state in states]  # the tip of each joint state
    assert None not in tips
    expected = oracle(MotorParameters(), MODE, [0.25, 0.0, 0.0, 0.0], VOLTAGES,
                      np.full(len(VOLTAGES), PERIOD))
    deflection = np.array([tip.vector.z for tip in tips])
    scale = np.max(np.abs(expected[:, 2]))
    assert scale > 1e-4  # the voltages shake the cover: the comparison means something
    assert np.max(np.abs(deflection - expected[:, 2])) <= 1e-9 * scale
    assert {tip.header.frame_id for tip in tips} == {'lid_tip'}
    assert all(tip.vector.x == 0.0 and tip.vector.y == 0.0 for tip in tips)
    positions = np.array([state.position[0] for state in states])
    assert np.max(np.abs(positions - expected[:, 0])) < 1e-9


@pytest.mark.parametrize('session', [(VOLTAGES[:5], {})], indirect=True)
def test_a_rigid_cover_has_no_tip_topic_until_a_mode_is_set(session):
    topic = messages.TIP_DEFLECTION_TOPIC
    assert session.sim.count_publishers(topic) == 0
    result = session.sim.set_parameters([Parameter('mode_frequency', value=45.0)])[0]
    assert result.successful and session.sim.count_publishers(topic) == 1
    result = session.sim.set_parameters([Parameter('mode_frequency', value=0.0)])[0]
    assert result.successful and session.sim.count_publishers(topic) == 0


@pytest.mark.parametrize('session', [(VOLTAGES[:5], FLEXIBLE)], indirect=True)
@pytest.mark.parametrize('name, value', [('mode_frequency', -1.0), ('mode_frequency', math.nan),
                                         ('mode_damping', 1.0), ('mode_damping', -0.1),
                                         ('mode_lever', 0.0), ('mode_lever', math.inf)])
def test_bad_mode_parameters_are_refused_by_name_and_change_nothing(session, name, value):
    plant = session.sim._drive.plant
    result = session.sim.set_parameters([Parameter(name, value=value)])[0]
    assert not result.successful and name in result.reason
    assert session.sim._drive.plant is plant
    assert session.sim.get_parameter(name).value == FLEXIBLE[name]


def test_a_bad_mode_at_start_is_named():
    context = Context()
    rclpy.init(context=context, domain_id=DOMAIN)
    try:
        with pytest.raises(InvalidParameterValueException, match='mode_damping'):
            Sim(context=context, parameter_overrides=[Parameter('mode_damping', value=1.5)])
    finally:
        rclpy.try_shutdown(context=context)


def test_in_realtime_each_state_has_its_tip_deflection():
    context = Context()
    rclpy.init(context=context, domain_id=DOMAIN)
    sim = Sim(context=context, parameter_overrides=[
        Parameter(k, value=v) for k, v in FLEXIBLE.items()])
    driver = Driver([12.0] * 100, realtime=True, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(sim)
    executor.add_node(driver)
    try:
        while len(driver.states) < 100:
            executor.spin_once(timeout_sec=1.0)
        # the tips of those states: one executor takes one message a spin, and on a slow
        # spell the tips queue behind the states (ten more spins once left 18 of 90 behind)
        wanted = {stamp(state) for state in driver.states[:90]}
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline and \
                not wanted <= {stamp(tip) for tip in driver.tips}:
            executor.spin_once(timeout_sec=0.01)
    finally:
        executor.shutdown()
        sim.destroy_node()
        driver.destroy_node()
        rclpy.try_shutdown(context=context)
    tips = {stamp(tip): tip.vector.z for tip in driver.tips}
    matched = [tips[stamp(state)] for state in driver.states[:90] if stamp(state) in tips]
    assert len(matched) >= 80 and max(abs(q) for q in matched) > 1e-6  # 12 V shakes it
