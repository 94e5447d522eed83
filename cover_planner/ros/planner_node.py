"""planner: serves cover/open and cover/close, publishes the planned cover/joint_trajectory.

The planner needs the measured state only when a request comes, so joint_states is
not a callback at 1 kHz: its newest sample is taken from the queue on request
(polling.Polled). The rules that admit a request and the rest watch are
admission.Admission's; this node feeds it joint states and the controller's status, runs
its looks on a timer every SETTLE_PERIOD, and plans the moves from where the cover came to
rest ahead (plan_cache.PlanCache.prepare_resting).
"""
from __future__ import annotations

import math
from collections import Counter
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from cover_planner.admission import DEFERRED_LOOKS, SETTLE_PERIOD, Admission, \
    AdmissionSettings
from cover_planner.codes import Level, Reason, code_of, coded
from cover_planner.ros import messages
from cover_planner.ros.diagnostics import Diagnostics, Report
from cover_planner.ros.node_main import NodeLog, run
from cover_planner.ros.node_params import Settings
from cover_planner.motor import MotorParameters
from cover_planner.parameters import JOINT_NAME, LIMITS, MAX_POSITION, MIN_POSITION, \
    MODE_DAMPING, MODE_FREQUENCY, MODE_LEVER, MOTOR_GAIN, MOTOR_TIME_CONSTANT, Param
from cover_planner.limits import UNITS, Limits
from cover_planner.plan import PAPER_B, PAPER_DURATION, Method, PlanRequest
from cover_planner.plan_cache import PlanCache, plan_points, rest_moves
from cover_planner.plan_worker import PlanWorker
from cover_planner.ros.polling import Polled, ignore, take_one
from cover_planner.travel import CLOSED_POSITION, OPEN_POSITION, Refusal, Travel
from cover_planner.vibration import DEFAULT_FREQUENCY_TOLERANCE, DEFAULT_MAX_RESIDUAL, Mode
from cover_planner.vibration_plan import VibrationSpec

#: the mode frequency (Hz) the other mode parameters are checked at while the plan is rigid
STAND_IN_FREQUENCY = 30.0
#: finer extra points add nothing for a 1 kHz controller and make huge messages
MIN_SAMPLE_PERIOD = 1e-3
#: ends the answer to a request served with a plan made ahead (no planning time in it)
PLANNED_AHEAD = '; planned ahead'
TARGET_NAMES = {'open': 'open_position', 'close': 'closed_position'}

DEFAULT_TRAVEL = Travel()

PARAMS = [
    JOINT_NAME.described('joint the trajectory is for'),
    Param('open_position', OPEN_POSITION, 'open position (rad)', -4 * math.pi, 4 * math.pi),
    Param('closed_position', CLOSED_POSITION, 'closed position (rad)', -4 * math.pi, 4 * math.pi),
    MIN_POSITION.described('lower end of the travel: rest positions and plans must stay '
                           'above it (rad)'),
    MAX_POSITION.described('upper end of the travel: rest positions and plans must stay '
                           'below it (rad)'),
    Param('duration', PAPER_DURATION, 'move duration t3 (s), unless min_time', 0.0, 60.0,
          low_open=True),
    Param('method', Method.OPTIMAL.value, 'how phase boundaries are chosen',
          choices=tuple(m.value for m in Method)),
    Param('b', PAPER_B, 't1/t3 for method paper_b', 0.0, 0.5, low_open=True),
    *LIMITS,
    MOTOR_GAIN.described('K1 of the motor the voltage and torque limits hold for '
                         '(rad/(V s))'),
    MOTOR_TIME_CONSTANT.described('Tm of the motor the voltage and torque limits hold for (s)'),
    Param('min_time', False, 'plan the shortest move within the limits (Table I torque and '
                             '24 V unless given)'),
    Param('sample_period', 0.0, 'extra points every this many s (>= 1 ms); 0 = phase '
                                'boundaries only',
          0.0, 1.0),
    MODE_FREQUENCY.described("the cover's first mode to plan for (Hz, its band within "
                             "1-500 Hz); 0 = rigid"),
    MODE_DAMPING,
    MODE_LEVER,
    Param('max_residual_vibration', DEFAULT_MAX_RESIDUAL, 'bound on the residual vibration '
          'A over the band (m)', 0.0, None, low_open=True),
    Param('frequency_tolerance', DEFAULT_FREQUENCY_TOLERANCE, 'relative half-width of the '
          'band (1 -+ f) mode_frequency the bound holds over', 0.0, 1.0),
    Param('goal_tolerance', 1e-3, 'refuse a request already this close to its target (rad)',
          0.0, 1.0),
    Param('state_timeout', 0.5, 'refuse a request when the newest joint state is older (s)',
          0.0, 3600.0, low_open=True),
    Param('rest_velocity', 0.05, 'refuse a request while the joint moves faster (rad/s)',
          0.0, 100.0, low_open=True),
]


class Planner(Node):
    """Plans from the measured position when asked; one trajectory per accepted request."""

    def __init__(self, worker: bool = False, **kwargs) -> None:
        """worker: plan in a process of its own (plan_worker), as a planner does that shares
        its process with the controller's realtime thread (cover-system)."""
        super().__init__('planner', **kwargs)
        self._log = NodeLog(self.get_logger())
        self._admission = Admission()
        self._worker = PlanWorker() if worker else None
        self._plans = PlanCache(planner=self._worker or plan_points, render=messages.to_message)
        self._plan_ahead = None  # the timer that plans new settings' rest moves ahead
        self._new_settings: tuple = ()  # (values, fixed, looks left) it plans for
        self._rest_watch = None  # the timer that looks for the cover at rest
        self._fixed: dict[str, Any] = {}  # the PlanRequest fields the settings fix
        self._travel = DEFAULT_TRAVEL
        self._served = {True: 0, False: 0}  # accepted requests, by whether planned ahead
        self._refused: Counter[str] = Counter()  # refused requests, by code
        self._last_refusal = ''
        self.settings = Settings(self, PARAMS, self._apply)
        self._publisher = self.create_publisher(JointTrajectory, messages.TRAJECTORY_TOPIC,
                                                messages.LATCHED)
        self._states = self.create_subscription(JointState, messages.JOINT_STATES_TOPIC, ignore,
                                                messages.FRESHEST, callback_group=Polled())
        self.create_subscription(DiagnosticStatus, messages.STATUS_TOPIC, self._on_status,
                                 messages.LATCHED)
        self.create_service(Trigger, messages.OPEN_SERVICE,
                            lambda request, response: self._serve('open', response),
                            qos_profile=messages.SERVICES)
        self.create_service(Trigger, messages.CLOSE_SERVICE,
                            lambda request, response: self._serve('close', response),
                            qos_profile=messages.SERVICES)
        self._diagnostics = Diagnostics(self, self._report, lambda: self.settings['joint_name'])
        self._log.info(f'ready: open {self.settings["open_position"]:.6g} rad, '
                       f'closed {self.settings["closed_position"]:.6g} rad')

    def destroy_node(self) -> None:
        if self._worker is not None:
            self._worker.close()
        super().destroy_node()

    def _apply(self, values: dict[str, Any]) -> None:
        """Check new settings (ValueError refuses them), and have the open and close moves
        planned ahead for them just after the parameter call has returned: planning in
        it held set_parameters for ~30 ms (up to 69 ms) when a mode changed
        (bench/bench_parameters.py)."""
        travel = _travel(values)
        fixed = self._check(values)
        self._admission.settings = AdmissionSettings(values['joint_name'],
                                                     values['goal_tolerance'],
                                                     values['state_timeout'],
                                                     values['rest_velocity'])
        self._new_settings = (values, fixed, DEFERRED_LOOKS)
        self._look_again(0.0)
        self._fixed, self._travel = fixed, travel

    def _look_again(self, delay: float) -> None:
        """_prepare in delay s: one timer whose period changes, none made at every look."""
        if self._plan_ahead is None:
            self._plan_ahead = self.create_timer(delay, self._prepare)
        else:
            self._plan_ahead.timer_period_ns = round(delay * 1e9)
            self._plan_ahead.reset()

    def _prepare(self) -> None:
        """Plan the rest moves ahead (a request before this is planned when it comes), once
        no motion runs: in one process with the controller (cover-system), 20 ms of
        planning beside its 1 kHz thread made 12-18 of a move's 185 periods late
        (bench/bench_plan_system.py); a request during a motion is refused anyway."""
        values, fixed, looks = self._new_settings
        if looks > 0 and self._admission.in_motion(self.get_clock().now().nanoseconds):
            self._new_settings = (values, fixed, looks - 1)
            self._look_again(SETTLE_PERIOD)
            return
        self.destroy_timer(self._plan_ahead)
        self._plan_ahead = None
        self._plans.prepare(rest_moves(values['open_position'], values['closed_position'],
                                       lambda start, target: PlanRequest(start, target,
                                                                         **fixed)),
                            values['sample_period'], values['joint_name'])
        self._watch_rest()

    def _watch_rest(self) -> None:
        """Look for the cover at rest from now on."""
        self._admission.watch()
        self._follow_watch()

    def _follow_watch(self) -> None:
        """The look timer runs while the admission watches for rest."""
        if self._admission.watching and self._rest_watch is None:
            self._rest_watch = self.create_timer(SETTLE_PERIOD, self._look)
        elif not self._admission.watching:
            self._stop_watching()

    def _stop_watching(self) -> None:
        if self._rest_watch is not None:
            self.destroy_timer(self._rest_watch)
            self._rest_watch = None

    def _look(self) -> None:
        """Once the cover is still, plan ahead from where it is what is not planned yet."""
        if self._plan_ahead is not None:
            return  # new settings: their rest moves come first, and start the watch again
        self._take_joint_states()
        position = self._admission.look(self.get_clock().now().nanoseconds)
        if position is not None:
            self._plan_from_rest(position)
        self._follow_watch()

    def _plan_from_rest(self, position: float) -> None:
        values = self.settings.values
        requests = [PlanRequest(position, values[name], **self._fixed)
                    for name in TARGET_NAMES.values()
                    if abs(values[name] - position) > values['goal_tolerance']]
        where = (values['sample_period'], values['joint_name'])
        if not all(self._plans.has_ahead(request, *where) for request in requests):
            self._plans.prepare_resting(requests, *where)
            self._log.info(f'at rest at {position:.6g} rad: the moves from there are planned '
                           f'ahead')

    @staticmethod
    def _check(values: dict[str, Any]) -> dict[str, Any]:
        """Refuse settings that could never plan (ValueError names the value); return the
        PlanRequest fields they fix (all but start and target), built once here rather
        than on every request."""
        limits = _limits(values)
        if values['open_position'] == values['closed_position']:
            raise ValueError(f'open_position and closed_position are both '
                             f'{values["open_position"]!r} rad')
        if 0.0 < values['sample_period'] < MIN_SAMPLE_PERIOD:
            raise ValueError(f'sample_period must be 0 or >= {MIN_SAMPLE_PERIOD:g} s (the control '
                             f'period), got {values["sample_period"]!r}')
        motor = MotorParameters(gain=values['motor_gain'],
                                time_constant=values['motor_time_constant'])
        fixed = dict(duration=values['duration'], method=Method(values['method']), b=values['b'],
                     limits=limits, min_time=values['min_time'], motor=motor,
                     **_vibration(values))
        # PlanRequest refuses what no move could plan (a duration too short for b, ...)
        PlanRequest(values['closed_position'], values['open_position'], **fixed)
        return fixed

    def _take_joint_states(self) -> None:
        """The newest joint state, if one came since the last take (the queue holds one)."""
        taken = take_one(self._states)
        if taken is None:
            return
        sample = messages.joint_sample(taken[0], self.settings['joint_name'])
        if sample is not None:
            self._admission.joint_state(sample.position, sample.velocity, sample.stamp)

    def _on_status(self, message: DiagnosticStatus) -> None:
        values = {kv.key: kv.value for kv in message.values}
        if 'state' in values:
            self._admission.motion_status(values['state'])
            self._follow_watch()

    def _serve(self, request: str, response: Trigger.Response) -> Trigger.Response:
        target_name = TARGET_NAMES[request]
        response.success, response.message = self._plan_and_publish(target_name)
        text = f'cover/{request}: {response.message}'
        if response.success:
            self._log.info(text)
        else:
            self._refused[code_of(response.message)] += 1
            self._last_refusal = text
            self._log.warning(text)
        return response

    def _report(self) -> Report:
        """/diagnostics: the plans made ahead, the requests served and refused; WARN while a
        request would be refused for want of a fresh joint state."""
        refused = sum(self._refused.values())
        values = {'plans_held_ahead': self._plans.held, 'served': sum(self._served.values()),
                  'served_ahead': self._served[True], 'refused': refused,
                  **{f'refused_{code}': count for code, count in sorted(self._refused.items())},
                  'last_refusal': self._last_refusal,
                  'min_position_rad': self._travel.min_position,
                  'max_position_rad': self._travel.max_position}
        if self._worker is not None:
            values['plan_worker_running'] = self._worker.pid is not None
            values['plan_worker_restarts'] = self._worker.restarts
        self._take_joint_states()
        reason, text = self._admission.refusal(self.get_clock().now().nanoseconds)
        if reason in (Reason.NO_FEEDBACK, Reason.STALE_FEEDBACK):
            return Report(Level.WARN, coded(reason, text), values)
        return Report(Level.OK, f'{values["served"]} served, {refused} refused', values)

    def _plan_and_publish(self, target_name: str) -> tuple[bool, str]:
        values = self.settings.values
        target = values[target_name]
        self._take_joint_states()
        reason, text = self._admission.request(target_name, target,
                                               self.get_clock().now().nanoseconds)
        if reason:
            return False, coded(reason, text)
        planned = self._plans.plan(PlanRequest(self._admission.position, target, **self._fixed),
                                   values['sample_period'], values['joint_name'])
        result = planned.result
        if not result.ok:
            return False, coded(result.status, result.message)
        try:
            self._travel.check(planned.points)
        except Refusal as refusal:
            return False, coded(refusal.reason, str(refusal))
        self._publisher.publish(planned.message)
        self._admission.published(self.get_clock().now().nanoseconds, planned.points.duration)
        self._served[planned.ahead] += 1
        self._follow_watch()
        return True, result.message + (PLANNED_AHEAD if planned.ahead else '')


def _travel(values: dict[str, Any]) -> Travel:
    """The travel, with the rest positions inside it (ValueError names the value)."""
    travel = Travel(values['min_position'], values['max_position'])
    for name in TARGET_NAMES.values():
        travel.check_position(name, values[name])
    return travel


def _limits(values: dict[str, Any]) -> Limits:
    return Limits(**{name: values[f'max_{name}'] for name in UNITS
                     if values[f'max_{name}'] > 0.0})


def _vibration(values: dict[str, Any]) -> dict[str, Any]:
    """PlanRequest's mode fields ({} when rigid); a damping, lever, bound or tolerance that
    is not allowed raises ValueError even while rigid (checked at a stand-in frequency)."""
    frequency = values['mode_frequency']
    request = dict(mode=Mode(frequency or STAND_IN_FREQUENCY, values['mode_damping'],
                             values['mode_lever']),
                   max_residual_vibration=values['max_residual_vibration'],
                   frequency_tolerance=values['frequency_tolerance'])
    VibrationSpec(request['mode'], request['max_residual_vibration'],
                  request['frequency_tolerance'])
    return request if frequency > 0.0 else {}


def main(args=None) -> None:
    run(Planner, args)
