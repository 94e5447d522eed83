"""controller: follows cover/joint_trajectory with the paper's PID (eq. 29) at a fixed rate.

Feedback is predicted forward over its age with the motor model and the
voltage last sent, so a sample that is one period old (sim and controller in
one executor, or transport delay) does not cost a period of phase lag.
"""
from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass
from typing import Any, Optional

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.time import Time
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from trajectory_msgs.msg import JointTrajectory

from cover_planner import messages
from cover_planner.node_main import WarnOnce, run
from cover_planner.node_params import Param, Settings
from cover_planner.pid import IncrementalPid, PidGains
from cover_planner.trajectory import PointTrajectory
from cover_planner.motor import MotorParameters
from cover_planner.plant import motor_step

DEFAULT_GAINS = PidGains()
SENT_HISTORY = 64  # voltages remembered for the prediction: 64 periods cover the timeout

PARAMS = [
    Param('joint_name', 'cover_joint', 'joint to control'),
    Param('rate_hz', 1000.0, 'control rate (Hz)', 1.0, 10000.0),
    Param('kp', DEFAULT_GAINS.kp, 'proportional gain Kp of eq. 28 (V/rad)', 0.0, 1e6),
    Param('ki', DEFAULT_GAINS.ki, 'integral gain Ki of eq. 28 (V/(rad s))', 0.0, 1e8),
    Param('kd', DEFAULT_GAINS.kd, 'derivative gain Kd of eq. 28 (V s/rad)', 0.0, 1e4),
    Param('max_voltage', 24.0, 'output clamp (V)', 0.0, 1000.0, low_open=True),
    Param('feedforward', True, 'add u_ff = (omega_ref + Tm alpha_ref)/K1; false = pure PID'),
    Param('motor_gain', 1.70, 'K1 of the model for feedforward and prediction (rad/(V s))',
          0.0, 1e3, low_open=True),
    Param('motor_time_constant', 0.0184, 'Tm of the model (s)', 0.0, 10.0, low_open=True),
    Param('derivative', 'velocity', 'D term from the velocity error (robust to timing jitter), '
                                    "or from eq. 29's second difference of the error",
          choices=('difference', 'velocity')),
    Param('predict_feedback', True, 'propagate feedback over its age with the model'),
    Param('feedback_timeout', 0.02, 'abort and command 0 V when feedback is older (s)',
          0.0, 10.0, low_open=True),
    Param('path_tolerance', 0.1, 'abort when |planned - measured| exceeds this (rad)',
          0.0, 10.0, low_open=True),
    Param('goal_tolerance', 1.7e-4, 'succeed within this of the last point (rad)',
          0.0, 1.0, low_open=True),
    Param('goal_time', 0.5, 'time after the end to reach goal_tolerance (s)', 0.0, 60.0),
    Param('start_tolerance', 0.02, 'refuse a trajectory starting farther from the measured '
                                   'position (rad)', 0.0, 10.0, low_open=True),
]

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


@dataclass
class _Feedback:
    position: float
    velocity: float
    stamp: Time
    received: Time


@dataclass
class _Motion:
    points: PointTrajectory
    start: Time
    max_error: float = 0.0
    final_error: float = math.nan
    periods: int = 0
    late_periods: int = 0


class Controller(Node):
    """idle -> moving -> succeeded | aborted, publishing a voltage every period."""

    def __init__(self, **kwargs) -> None:
        super().__init__('controller', **kwargs)
        self._started_ns = time.time_ns()
        self._feedback: Optional[_Feedback] = None
        self._motion: Optional[_Motion] = None
        self._state = 'idle'
        self._command = 0.0
        self._hold: Optional[float] = None  # position held after success
        self._timer = None
        self._ticked: Optional[Time] = None
        self._sent: deque[tuple[Time, float]] = deque(maxlen=SENT_HISTORY)
        self._elapsed = 0.0
        self._warn_once = WarnOnce(self.get_logger())
        self.settings = Settings(self, PARAMS, self._apply)
        self._voltage = self.create_publisher(Float64, messages.VOLTAGE_TOPIC, messages.NEWEST)
        self._status = self.create_publisher(DiagnosticStatus, messages.STATUS_TOPIC,
                                             messages.LATCHED)
        self.create_subscription(JointState, messages.JOINT_STATES_TOPIC, self._on_joint_state,
                                 messages.FRESHEST)
        self.create_subscription(JointTrajectory, messages.TRAJECTORY_TOPIC,
                                 self._on_trajectory, messages.LATCHED)
        self._publish_status(OK, 'waiting for a trajectory')
        # also warms rclpy's logging, whose first call per process scans every module
        # (inspect.getmodule): tens of ms that must not land inside the first motion
        values = self.settings.values
        self.get_logger().info(f'ready: {values["rate_hz"]:g} Hz, kp {values["kp"]:.4g}, '
                               f'ki {values["ki"]:.4g}, kd {values["kd"]:.4g}, '
                               f'feedforward {values["feedforward"]}')

    # settings -------------------------------------------------------------------------
    def _apply(self, values: dict[str, Any]) -> None:
        gains = PidGains(values['kp'], values['ki'], values['kd'], values['max_voltage'])
        period = 1.0 / values['rate_hz']
        self._model = MotorParameters(gain=values['motor_gain'],
                                      time_constant=values['motor_time_constant'])
        self._pid = IncrementalPid(gains, period)
        self._period = period
        if self._timer is None or self._timer.timer_period_ns != int(period * 1e9):
            if self._timer is not None:
                self.destroy_timer(self._timer)
            self._timer = self.create_timer(period, self._on_tick)

    # inputs ---------------------------------------------------------------------------
    def _on_joint_state(self, message: JointState) -> None:
        name = self.settings['joint_name']
        if name not in message.name:
            return
        index = list(message.name).index(name)
        if index >= len(message.position) or index >= len(message.velocity):
            self._warn_once('feedback', f'joint_states without position/velocity for {name!r}')
            return
        position, velocity = float(message.position[index]), float(message.velocity[index])
        if not (math.isfinite(position) and math.isfinite(velocity)):
            self._warn_once('feedback', f'non-finite feedback ignored: {position}, {velocity}')
            return
        stamp = Time.from_msg(message.header.stamp, clock_type=self.get_clock().clock_type)
        if self._feedback is not None and stamp < self._feedback.stamp:
            self._warn_once('order', 'feedback stamped earlier than the last one ignored')
            return
        self._feedback = _Feedback(position, velocity, stamp, self.get_clock().now())
        if self._motion is not None and self._state == 'moving':
            t = (stamp - self._motion.start).nanoseconds * 1e-9
            if 0.0 <= t <= self._motion.points.duration:
                error = abs(float(self._motion.points.sample(t)[0]) - position)
                self._motion.max_error = max(self._motion.max_error, error)

    def _on_trajectory(self, message: JointTrajectory, info) -> None:
        try:
            points = messages.from_message(message, self.settings['joint_name'])
            self._check_start(points, info)
        except ValueError as error:
            self._refuse(str(error))
            return
        start = self._next_tick()
        if message.header.stamp.sec or message.header.stamp.nanosec:
            start = Time.from_msg(message.header.stamp, clock_type=self.get_clock().clock_type)
        self._motion = _Motion(points, start)
        self._hold = None
        self._pid.reset()
        self._state = 'moving'
        self._publish_status(OK, f'following {len(points.times)} points over '
                                 f'{points.duration:.4f} s')

    def _next_tick(self) -> Time:
        """When the next command goes out: a trajectory starting now would run up to a
        period with nothing commanded, and its first period's feedforward would be lost."""
        now = self.get_clock().now()
        if self._ticked is None:
            return now
        return max(now, self._ticked + Duration(nanoseconds=round(self._period * 1e9)))

    def _check_start(self, points: PointTrajectory, info) -> None:
        source = info.get('source_timestamp', 0) if isinstance(info, dict) else 0
        if source and source < self._started_ns:
            raise ValueError('trajectory was published before this controller started: '
                             'not replayed')
        if self._feedback is None:
            raise ValueError('no feedback on joint_states yet')
        if self._state == 'moving':
            raise ValueError('a motion is running: wait for it to end')
        distance = abs(points.positions[0] - self._feedback.position)
        if distance > self.settings['start_tolerance']:
            raise ValueError(f'first point {points.positions[0]:.6g} rad is {distance:.3g} rad '
                             f'from the measured position {self._feedback.position:.6g} rad')

    def _refuse(self, reason: str) -> None:
        self.get_logger().error(f'trajectory refused: {reason}')
        if self._state != 'moving':
            self._state = 'aborted'
            self._hold = None
        self._publish_status(ERROR, f'trajectory refused: {reason}')

    # the control period ----------------------------------------------------------------
    def _on_tick(self) -> None:
        now = self.get_clock().now()
        elapsed = (now - self._ticked).nanoseconds * 1e-9 if self._ticked else self._period
        self._count_lateness(elapsed)
        if elapsed < 0.5 * self._period:
            # a timer catching up after a late period: eq. 29's derivative over so short
            # a step would amplify noise, so repeat the last command instead
            self._voltage.publish(Float64(data=float(self._command)))
            return
        self._ticked = now
        # a late timer: eq. 29 with the period that really passed, within reason
        self._elapsed = min(elapsed, 5.0 * self._period)
        command = self._control(now)
        if not math.isfinite(command):
            self._abort(f'non-finite command {command!r}')
            command = 0.0
        self._command = command
        self._sent.append((now, command))
        self._voltage.publish(Float64(data=float(command)))

    def _control(self, now: Time) -> float:
        feedback = self._feedback
        active = self._state == 'moving' or self._hold is not None
        if not active:
            return 0.0
        timeout = self.settings['feedback_timeout']
        age = math.inf if feedback is None else (now - feedback.received).nanoseconds * 1e-9
        if age > timeout:
            if self._state == 'moving':
                self._abort(f'feedback older than feedback_timeout {timeout:g} s '
                            f'(last received {age:.4f} s ago)')
            return 0.0
        position, velocity = self._predicted_state(feedback, now)
        rate = -velocity if self.settings['derivative'] == 'velocity' else None
        if self._hold is not None:
            return self._pid.update(self._hold - position, period=self._elapsed, error_rate=rate)
        return self._follow(self._motion, now, position, velocity)

    def _follow(self, motion: _Motion, now: Time, position: float, velocity: float) -> float:
        settings = self.settings.values
        t = (now - motion.start).nanoseconds * 1e-9
        motion.periods += 1
        # now for the error, mid-period for the feedforward: one evaluation for both
        positions, velocities, accelerations = motion.points.sample([t, t + 0.5 * self._period])
        reference, reference_velocity = float(positions[0]), float(velocities[0])
        error = reference - position
        rate = reference_velocity - velocity if settings['derivative'] == 'velocity' else None
        if abs(error) > settings['path_tolerance'] and t <= motion.points.duration:
            self._abort(f'path error {error:.4g} rad above path_tolerance')
            return 0.0
        feedforward = 0.0
        if settings['feedforward']:
            feedforward = float(self._model.voltage(velocities[1], accelerations[1]))
        command = self._pid.update(error, feedforward, self._elapsed, rate)
        if t >= motion.points.duration:
            goal = float(motion.points.positions[-1])
            if abs(goal - position) <= settings['goal_tolerance']:
                motion.final_error = goal - position
                self._hold = goal
                self._set_state('succeeded', OK, f'within {settings["goal_tolerance"]:g} rad '
                                                 f'of the goal')
            elif t > motion.points.duration + settings['goal_time']:
                motion.final_error = goal - position
                self._abort(f'goal not reached within goal_time: error {goal - position:.4g} rad')
                return 0.0
        return command

    def _predicted_state(self, feedback: _Feedback, now: Time) -> tuple[float, float]:
        """The position now, from feedback stamped earlier and the voltages sent since.

        feedback_timeout bounds the age; the prediction keeps the error signal
        smooth when a sample arrives late or twice, which the derivative term
        of eq. 29 would otherwise turn into a kick of Kd / T per radian. Each
        voltage is taken to act from when it was sent until the next one.
        """
        if not self.settings['predict_feedback'] or now <= feedback.stamp:
            return feedback.position, feedback.velocity
        state = (feedback.position, feedback.velocity)
        since = feedback.stamp
        voltage = 0.0
        for sent, command in self._sent:
            if sent <= since:
                voltage = command
                continue
            if sent >= now:
                break
            state = self._advance(state, voltage, (sent - since).nanoseconds * 1e-9)
            since, voltage = sent, command
        state = self._advance(state, voltage, (now - since).nanoseconds * 1e-9)
        return state

    def _advance(self, state: tuple[float, float], voltage: float,
                 duration: float) -> tuple[float, float]:
        if duration <= 0.0:
            return state
        return motor_step(self._model, *state, voltage, duration)

    def _count_lateness(self, elapsed: float) -> None:
        """Periods over 1.5x nominal while moving (realtime only: simulated time is exact)."""
        if self.get_clock().ros_time_is_active or self._state != 'moving':
            return
        if elapsed > 1.5 * self._period:
            self._motion.late_periods += 1

    # status -----------------------------------------------------------------------------
    def _abort(self, reason: str) -> None:
        self.get_logger().error(f'motion aborted: {reason}')
        self._hold = None
        self._pid.reset()
        self._set_state('aborted', ERROR, reason)

    def _set_state(self, state: str, level: bytes, message: str) -> None:
        self._state = state
        self._publish_status(level, message)

    def _publish_status(self, level: bytes, message: str) -> None:
        motion = self._motion
        values = {'state': self._state,
                  'goal_position_rad': repr(float(motion.points.positions[-1])) if motion else 'nan',
                  'final_error_rad': repr(motion.final_error) if motion else 'nan',
                  'max_tracking_error_rad': repr(motion.max_error) if motion else 'nan',
                  'trajectory_start_s': repr(motion.start.nanoseconds * 1e-9) if motion else 'nan',
                  'late_periods': motion.late_periods if motion else 0,
                  'control_periods': motion.periods if motion else 0}
        self._status.publish(messages.status_message(level, self.get_name(), message, values))


def main(args=None) -> None:
    run(Controller, args)
