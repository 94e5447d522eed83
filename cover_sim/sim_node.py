"""sim: the motor of eq. 23-26 as a node, stepped by zero-order hold, publishing joint_states.

realtime mode steps on a wall-clock timer, as hardware would. simulated
mode owns /clock: it publishes the state at t_k, waits until the
controller's command for that step arrives (or step_timeout of wall time
passes), then steps to t_k+1, so the closed loop is deterministic and runs
as fast as the machine allows.
"""
from __future__ import annotations

import math
from typing import Any, Optional

import numpy as np
from geometry_msgs.msg import Vector3Stamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rclpy.time import Time
from rosgraph_msgs.msg import Clock as ClockMessage
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from cover_planner import messages
from cover_planner.node_main import WarnOnce, run
from cover_planner.node_params import Param, Settings
from cover_planner.motor import MotorParameters
from cover_planner.plant import Plant
from cover_planner.vibration import DEFAULT_DAMPING, DEFAULT_LEVER, Mode

PARAMS = [
    Param('joint_name', 'cover_joint', 'joint name in joint_states'),
    Param('motor_gain', 1.70, 'K1 (rad/(V s))', 0.0, 1e3, low_open=True),
    Param('motor_time_constant', 0.0184, 'Tm (s)', 0.0, 10.0, low_open=True),
    Param('inertia', 35.442e-4, 'rotor inertia J (kg m^2), for the effort', 0.0, 10.0,
          low_open=True),
    Param('damping', 7.403e-5, 'viscous friction f (N m s/rad), for the effort', 0.0, 10.0),
    Param('load_gain', 0.0, 'K2 of eq. 23 (rad/(N m s))', 0.0, 1e4),
    Param('load_torque', 0.0, 'constant load torque Mc (N m)', -100.0, 100.0),
    Param('initial_position', 0.0, 'position at start (rad)', -4 * math.pi, 4 * math.pi),
    Param('rate_hz', 1000.0, 'integration and publishing rate (Hz)', 1.0, 10000.0),
    Param('max_voltage', 24.0, 'supply: commands are clamped to +- this (V)', 0.0, 1000.0,
          low_open=True),
    Param('command_timeout', 0.05, 'no command for this long -> 0 V (s)', 0.0, 10.0,
          low_open=True),
    Param('position_noise', 0.0, 'standard deviation of measured position noise (rad)',
          0.0, 1.0),
    Param('noise_seed', 1, 'seed of the position noise', 0, 2**31 - 1),
    Param('time_mode', 'realtime', 'realtime or simulated (publishes /clock)',
          choices=('realtime', 'simulated')),
    Param('step_timeout', 0.05, 'simulated mode: wall time to wait for a command (s)',
          0.0, 10.0, low_open=True),
    Param('mode_frequency', 0.0, "cover's first bending mode (Hz), 0 = rigid cover", 0.0, 1e4),
    Param('mode_damping', DEFAULT_DAMPING, "damping ratio zeta of the cover's mode", 0.0, 0.999),
    Param('mode_lever', DEFAULT_LEVER, "effective lever L of the cover's mode (m)", 0.0, 100.0,
          low_open=True),
]


class Sim(Node):
    """Holds the last (clamped, finite) voltage and integrates the plant exactly."""

    def __init__(self, **kwargs) -> None:
        super().__init__('sim', **kwargs)
        self._model: Optional[Plant] = None
        self._tip = None  # cover/tip_deflection, while the cover has a mode
        self._timer = None
        self._voltage = 0.0
        self._command_time = None  # when the held voltage arrived, in the sim's time
        self._awaiting = False
        self._stepped: Optional[Time] = None  # realtime: when the state was last advanced
        self._warn_once = WarnOnce(self.get_logger())
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._last_publish = self._wall.now()
        self.settings = Settings(self, PARAMS, self._apply)
        self._states = self.create_publisher(JointState, messages.JOINT_STATES_TOPIC,
                                             qos_profile_sensor_data)
        self._clock_publisher = self.create_publisher(ClockMessage, '/clock', 10)
        self.create_subscription(Float64, messages.VOLTAGE_TOPIC, self._on_command,
                                 messages.NEWEST)
        self._publish()
        # also warms rclpy's logging (its first call scans every module: tens of ms)
        self.get_logger().info(f'ready: {self._mode} time, {self.settings["rate_hz"]:g} Hz')

    def _apply(self, values: dict[str, Any]) -> None:
        params = MotorParameters(values['motor_gain'], values['motor_time_constant'],
                                 values['inertia'], values['damping'], values['load_gain'])
        mode = Mode(values['mode_frequency'], values['mode_damping'], values['mode_lever']) \
            if values['mode_frequency'] > 0.0 else None
        self._period = 1.0 / values['rate_hz']
        if self._model is None:
            self._model = Plant(params, mode, position=values['initial_position'])
            self._sim_time = 0
            self._rng = np.random.default_rng(values['noise_seed'])
        elif (params, mode) != (self._model.motor, self._model.mode):
            self._model = replant(self._model, params, mode)
        self._offer_tip(mode is not None)
        if self._timer is not None:
            self.destroy_timer(self._timer)
        if values['time_mode'] == 'simulated':
            self._timer = self.create_timer(values['step_timeout'], self._on_step_timeout,
                                            clock=self._wall)
        else:
            self._timer = self.create_timer(self._period, self._step_and_publish)
        self._mode = values['time_mode']

    # time -------------------------------------------------------------------------------
    def _now(self) -> Time:
        if self._mode == 'simulated':
            return Time(nanoseconds=self._sim_time)
        return self.get_clock().now()

    def _on_command(self, message: Float64) -> None:
        voltage = message.data
        limit = self.settings['max_voltage']
        if not math.isfinite(voltage):
            self._warn_once('nan', f'non-finite voltage {voltage!r} treated as 0 V')
            voltage = 0.0
        elif abs(voltage) > limit:
            self._warn_once('clamp', f'voltage {voltage:g} V clamped to +-{limit:g} V')
        if self._mode == 'realtime':
            self._advance_to(self.get_clock().now())  # the old voltage acted until now
        self._voltage = min(max(voltage, -limit), limit)
        self._command_time = self._now()
        if self._mode == 'simulated' and self._awaiting:
            self._step_and_publish()

    def _on_step_timeout(self) -> None:
        waited = (self._wall.now() - self._last_publish).nanoseconds * 1e-9
        if self._awaiting and waited >= 0.99 * self.settings['step_timeout']:
            self._step_and_publish()

    def _step_and_publish(self) -> None:
        model = self._model
        self._awaiting = False
        if self._mode == 'simulated':
            model.step(self._held_voltage(), self._period, self.settings['load_torque'])
            self._sim_time += int(round(self._period * 1e9))
        else:
            self._advance_to(self.get_clock().now())
        self._publish()

    def _advance_to(self, now: Time) -> None:
        """Realtime: integrate exactly the time that passed with the voltage held, so a
        late timer does not slow the plant and each command acts from its arrival."""
        model = self._model
        elapsed = (now - self._stepped).nanoseconds * 1e-9 if self._stepped else 0.0
        self._stepped = now
        if elapsed > 0.0:
            model.step(self._held_voltage(), elapsed, self.settings['load_torque'])

    def _held_voltage(self) -> float:
        timeout = self.settings['command_timeout']
        if self._command_time is None:
            return 0.0
        if (self._now() - self._command_time).nanoseconds * 1e-9 > timeout:
            if self._voltage != 0.0:
                self.get_logger().warning(f'no command for {timeout:g} s: 0 V')
            self._voltage = 0.0
        return self._voltage

    def _publish(self) -> None:
        now = self._now()
        model = self._model
        noise = self.settings['position_noise']
        measured = model.position + (self._rng.normal(0.0, noise) if noise > 0.0 else 0.0)
        state = JointState(name=[self.settings['joint_name']], position=[measured],
                           velocity=[model.velocity], effort=[model.torque()])
        state.header.stamp = now.to_msg()
        self._states.publish(state)
        if self._tip is not None:
            tip = Vector3Stamped()
            tip.header.stamp = state.header.stamp
            tip.header.frame_id = self.settings['joint_name'] + '_tip'
            tip.vector.z = model.deflection
            self._tip.publish(tip)
        if self._mode == 'simulated':
            self._clock_publisher.publish(ClockMessage(clock=now.to_msg()))
            self._awaiting = True
            self._last_publish = self._wall.now()

    def _offer_tip(self, flexible: bool) -> None:
        """cover/tip_deflection exists while the simulated cover has a mode."""
        if flexible and self._tip is None:
            self._tip = self.create_publisher(Vector3Stamped, messages.TIP_DEFLECTION_TOPIC,
                                              messages.SAMPLES)
        elif not flexible and self._tip is not None:
            self.destroy_publisher(self._tip)
            self._tip = None


def replant(old: Plant, motor: MotorParameters, mode: Optional[Mode]) -> Plant:
    """A plant with new constants that carries on from old's state."""
    plant = Plant(motor, mode, old.position, old.velocity)
    if mode is not None:
        plant.deflection, plant.deflection_rate = old.deflection, old.deflection_rate
    return plant


def main(args=None) -> None:
    run(Sim, args)
