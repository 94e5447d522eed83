"""controller: follows cover/joint_trajectory with the paper's PID (eq. 29) at a fixed rate.

A thin adapter around control.ControlLaw. In realtime the control period
runs on a thread of its own that sleeps until the next instant of a fixed
grid (control.CommandSchedule), and joint_states is read from its queue once
per period (polling.Polled), so no executor callback runs at 1 kHz; each
period's voltage is computed for grid + the lead (command_lead, or
fitted_command_lead once motor_learning has confirmed the motor) and published
stamped with that instant. At rest it wakes at idle_rate_hz, at once on a
trajectory, and on each joint_states message: one that shows the cover moving
brings full rate back within a period of its arrival. Services, parameters
and trajectories go through the executor as usual. With use_sim_time the
period is a ROS timer on /clock, which the simulated-time sim advances one step
per command (stamped now).
"""
from __future__ import annotations

import threading
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from cover_planner.ros import messages
from cover_planner.codes import Event, Level, Reason, Refused
from cover_planner.control import DERIVATIVES, NS, CommandSchedule, ControlLaw, \
    ControlSettings
from cover_planner.learning import LearningSettings
from cover_planner.motor import MotorParameters
from cover_planner.ros.node_main import NodeLog, WarnOnce, run
from cover_planner.ros.node_params import Settings
from cover_planner.parameters import IDLE_RATE_HZ, JOINT_NAME, MAX_POSITION, MIN_POSITION, \
    MOTOR_GAIN, MOTOR_TIME_CONSTANT, RATE_HZ, SUPPLY_VOLTAGE, THREAD_PRIORITY, Param
from cover_planner.pid import PidGains
from cover_planner.travel import Travel
from cover_planner.ros.diagnostics import Diagnostics, Report, seconds
from cover_planner.ros.outbox import Outbox
from cover_planner.ros.polling import MessageWake, Polled, RealtimeLoop, Wakeup, ignore, \
    take_all

DEFAULT_GAINS = PidGains()
DEFAULTS = ControlSettings()

PARAMS = [
    JOINT_NAME.described('joint to control'),
    RATE_HZ.described('control rate (Hz)'),
    Param('kp', DEFAULT_GAINS.kp, 'proportional gain Kp of eq. 28 (V/rad)', 0.0, 1e6),
    Param('ki', DEFAULT_GAINS.ki, 'integral gain Ki of eq. 28 (V/(rad s))', 0.0, 1e8),
    Param('kd', DEFAULT_GAINS.kd, 'derivative gain Kd of eq. 28 (V s/rad)', 0.0, 1e4),
    SUPPLY_VOLTAGE.described('output clamp (V)'),
    Param('feedforward', DEFAULTS.feedforward, 'add u_ff = (omega_ref + Tm alpha_ref)/K1; '
                                               'false = pure PID'),
    MOTOR_GAIN.described('K1 of the model for feedforward and prediction (rad/(V s))'),
    MOTOR_TIME_CONSTANT.described('Tm of the model (s)'),
    Param('motor_learning', DEFAULTS.learning.enabled, 'fit K1 and Tm to the moves (from '
          'joint_states and the commands sent) and use the fit instead of motor_gain/'
          'motor_time_constant; reset when those change'),
    Param('motor_learning_bound', DEFAULTS.learning.bound, 'the fit stays within this '
          'relative distance of motor_gain/motor_time_constant', 0.0, 0.9, low_open=True),
    Param('motor_learning_precision', DEFAULTS.learning.precision, 'the fit is used once its '
          'relative standard errors are below this', 0.0, 0.5, low_open=True),
    Param('motor_learning_takeover', DEFAULTS.learning.takeover, 'the fit takes over within a '
          'move only in this first fraction of it (later it would ring the cover): from the '
          'next move otherwise', 0.0, 1.0),
    Param('derivative', DEFAULTS.derivative, 'D term from the velocity error (robust to timing '
          "jitter), or from eq. 29's second difference of the error", choices=DERIVATIVES),
    Param('predict_feedback', DEFAULTS.predict_feedback, 'propagate feedback over its age with '
                                                         'the model'),
    Param('feedback_timeout', DEFAULTS.feedback_timeout, 'abort and command 0 V when feedback '
                                                         'is older (s)', 0.0, 10.0, low_open=True),
    Param('path_tolerance', DEFAULTS.path_tolerance, 'abort when |planned - measured| exceeds '
                                                     'this (rad)', 0.0, 10.0, low_open=True),
    Param('goal_tolerance', DEFAULTS.goal_tolerance, 'succeed within this of the last point '
                                                     '(rad)', 0.0, 1.0, low_open=True),
    Param('goal_time', DEFAULTS.goal_time, 'time after the end to reach goal_tolerance (s)',
          0.0, 60.0),
    THREAD_PRIORITY,
    Param('start_tolerance', DEFAULTS.start_tolerance, 'refuse a trajectory starting farther '
                                                       'from the measured position (rad)',
          0.0, 10.0, low_open=True),
    MIN_POSITION.described('lower end of the travel: a trajectory that reaches below it '
                           'is refused (rad)'),
    MAX_POSITION.described('upper end of the travel: a trajectory that reaches above it '
                           'is refused (rad)'),
    Param('command_lead', DEFAULTS.command_lead, 'realtime: each period\'s voltage is stamped '
          'to apply this long after its grid instant, until motor_learning has confirmed the '
          'motor (s)', 0.0, 0.1),
    Param('fitted_command_lead', DEFAULTS.fitted_command_lead, 'realtime: the lead once '
          'motor_learning\'s fit has confirmed the motor the motion follows (s)', 0.0, 0.1),
    IDLE_RATE_HZ.described('realtime: wakes and commands per second while the cover rests '
                           '(0 = full rate always)'),
]


def control_settings(values: dict[str, Any]) -> ControlSettings:
    """The parameters as the control law takes them."""
    gains = PidGains(values['kp'], values['ki'], values['kd'], values['max_voltage'])
    model = MotorParameters(gain=values['motor_gain'], time_constant=values['motor_time_constant'])
    return ControlSettings(values['rate_hz'], gains, values['feedforward'], values['derivative'],
                           values['predict_feedback'], values['feedback_timeout'],
                           values['path_tolerance'], values['goal_tolerance'],
                           values['goal_time'], values['start_tolerance'], model,
                           Travel(values['min_position'], values['max_position']),
                           values['command_lead'], values['idle_rate_hz'],
                           LearningSettings(values['motor_learning'],
                                            values['motor_learning_bound'],
                                            values['motor_learning_precision'],
                                            values['motor_learning_takeover']),
                           fitted_command_lead=values['fitted_command_lead'])


class Controller(Node):
    """idle -> moving -> succeeded | aborted, publishing a voltage every period."""

    def __init__(self, **kwargs) -> None:
        super().__init__('controller', **kwargs)
        self._log = NodeLog(self.get_logger())
        self._lock = threading.Lock()  # the law is used by the control thread and callbacks
        self._simulated = bool(self.get_parameter('use_sim_time').value)
        self._law = ControlLaw(realtime=not self._simulated, started=time.time_ns())
        self._schedule = CommandSchedule(self._law)
        self._timer = self._loop = self._feedback_wake = None
        self._warn_once = WarnOnce(self._log)
        self._events = Outbox(self._report)  # put under self._lock: sent in the law's order
        self.settings = Settings(self, PARAMS, self._apply)
        self._voltage = self.create_publisher(JointState, messages.VOLTAGE_TOPIC, messages.NEWEST)
        self._status = self.create_publisher(DiagnosticStatus, messages.STATUS_TOPIC,
                                             messages.LATCHED)
        self._feedback = self.create_subscription(
            JointState, messages.JOINT_STATES_TOPIC, ignore, messages.FRESHEST,
            callback_group=Polled())
        self.create_subscription(JointTrajectory, messages.TRAJECTORY_TOPIC,
                                 self._on_trajectory, messages.LATCHED)
        self._publish_status(Event(Level.OK, Reason.NONE, 'waiting for a trajectory',
                                   self._law.status_values()))
        values = self.settings.values
        self._log.info(f'ready: {values["rate_hz"]:g} Hz, kp {values["kp"]:.4g}, '
                       f'ki {values["ki"]:.4g}, kd {values["kd"]:.4g}, '
                       f'feedforward {values["feedforward"]}, '
                       f'{"simulated" if self._simulated else "realtime"} time')
        self._diagnostics = Diagnostics(self, self._diagnose,
                                        lambda: self.settings['joint_name'])
        if not self._simulated:
            wakeup = Wakeup()  # before the loop's thread starts: it arms the wake
            self._feedback_wake = MessageWake(self._feedback, wakeup)
            self._loop = RealtimeLoop('control', self._tick_realtime, self.context,
                                      self.settings['thread_priority'], self._log.warning,
                                      wakeup)

    def _apply(self, values: dict[str, Any]) -> None:
        settings = control_settings(values)
        with self._lock:
            self._schedule.configure(settings)
        if self._loop is not None:
            self._loop.wake()
        period_ns = round(settings.period * 1e9)
        if self._simulated and (self._timer is None or self._timer.timer_period_ns != period_ns):
            if self._timer is not None:
                self.destroy_timer(self._timer)
            self._timer = self.create_timer(settings.period, self._tick)

    def destroy_node(self) -> None:
        if self._loop is not None:
            self._loop.stop()
            self._feedback_wake.disarm()
        super().destroy_node()

    # the control period -----------------------------------------------------------------
    def _tick(self) -> None:
        """Simulated time: the voltage for now, on /clock."""
        now = self.get_clock().now().nanoseconds
        with self._lock:
            self._take_feedback()
            command = self._law.tick(now)
            self._events.put(self._law.take_events())
        self._voltage.publish(messages.voltage_command(self.settings['joint_name'], command, now))
        self._events.flush()

    def _tick_realtime(self) -> int:
        """Every grid instant that has come: its voltage, stamped grid + command_lead; the ns
        until the next instant (an idle period at rest)."""
        with self._lock:
            self._take_feedback()
            now = self.get_clock().now().nanoseconds
            commands = self._schedule.wake(now)
            self._events.put(self._law.take_events())
            delay = self._schedule.grid.next - now
            at_idle_rate = self._schedule.idle_period_ns > 0
        name = self.settings['joint_name']
        for stamp, command in commands:
            self._voltage.publish(messages.voltage_command(name, command, stamp))
        self._events.flush()
        # at rest a joint state wakes the loop: one that shows the cover moving brings full
        # rate back within a period of its arrival (the shared contract), not an idle period
        self._feedback_wake.arm(at_idle_rate)
        return delay

    def _take_feedback(self) -> None:
        name = self.settings['joint_name']
        for message, _ in take_all(self._feedback):
            sample = messages.joint_sample(message, name)
            if sample is None:
                continue
            if sample.position is None or sample.velocity is None:
                # the law needs both: prediction and the derivative run on the velocity
                self._warn_once(Reason.INCOMPLETE_FEEDBACK,
                                f'joint_states without position/velocity for {name!r}')
                continue
            problem = self._law.feedback(sample.position, sample.velocity, sample.stamp)
            if problem:
                self._warn_once(problem.reason, problem.text)

    # trajectories ---------------------------------------------------------------------
    def _on_trajectory(self, message: JointTrajectory, info) -> None:
        published = info.get('source_timestamp', 0) if isinstance(info, dict) else 0
        start = messages.stamp_ns(message.header.stamp) or None  # zero: start now
        try:
            # outside the lock: 20,000 points took 0.35 s, which held the control period up
            points, problem = messages.from_message(message, self.settings['joint_name']), ''
            # and the extremes the travel check needs (100,000 points: 32 ms), found once
            points.extremes
        except ValueError as error:
            points, problem = None, str(error)
        with self._lock:
            self._take_feedback()
            now = self.get_clock().now().nanoseconds
            if start is None and not self._simulated:
                start = self._schedule.first_instant(now)
            try:
                if problem:
                    raise ValueError(problem)
                self._law.accept(points, now, start, published)
            except Refused as error:
                self._law.refuse(error.reason, str(error))
            except ValueError as error:  # the message itself: joint names, sizes, times
                self._law.refuse(Reason.BAD_TRAJECTORY, str(error))
            self._events.put(self._law.take_events())
        if self._loop is not None:
            self._loop.wake()
        self._events.flush()

    # status -----------------------------------------------------------------------------
    def _report(self, event: Event) -> None:
        if event.level == Level.OK:
            self._log.info(event.text)
        else:
            self._log.error(event.text)
        self._publish_status(event)

    def _diagnose(self) -> Report:
        """/diagnostics: the period statistics (interface.md); times in s."""
        with self._lock:
            stats, law = self._schedule.stats, self._law
            lateness, age = stats.take_window()
            settings = law.settings
            values = {
                'state': law.state,
                'rate_hz': settings.idle_rate_hz if self._schedule.idle_period_ns else
                settings.rate_hz,
                'command_lead_s': self._schedule.lead_ns * NS,
                'periods': stats.periods, 'late_periods': stats.late,
                'missed_periods': stats.missed,
                'worst_lateness_s': lateness * NS, 'worst_feedback_age_s': age * NS,
                'feedback_age_s': seconds(stats.feedback_age),
            }
        if self._simulated:
            return Report(Level.OK, f'simulated time, {law.state}', {'state': law.state})
        late = lateness * NS > values['command_lead_s']  # a command missed its instant
        text = f'{law.state}, {values["late_periods"]} late and {values["missed_periods"]} ' \
               f'missed of {values["periods"]} periods'
        return Report(Level.WARN if late else Level.OK, text, values)

    def _publish_status(self, event: Event) -> None:
        self._status.publish(messages.status_message(bytes([event.level]), self.get_name(),
                                                     event.text, event.values))


def main(args=None) -> None:
    run(Controller, args)
