"""sim: the motor of eq. 23-26 as a node, integrated exactly (zero-order hold), publishing
joint_states.

realtime mode runs on a thread of its own that sleeps until the next period
instant; there it takes the commands that arrived (no executor callback per
message) into the drive's queue, which applies each at its stamp (on arrival
if it came late), integrates exactly up to one clock reading and publishes the
state stamped with that reading. At rest it wakes at idle_rate_hz, and at once on a
command. simulated mode owns /clock: it publishes the state at
t_k, waits until the controller's command for that step arrives (or
step_timeout of wall time passes), then steps to t_k+1, so the closed loop is
deterministic and runs as fast as the machine allows.
"""
from __future__ import annotations

import math
import random
import threading
from typing import Any, Optional

from geometry_msgs.msg import Vector3Stamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMessage
from sensor_msgs.msg import JointState

from cover_planner.ros import messages
from cover_planner.motor import MotorParameters
from cover_planner.ros.node_main import NodeLog, WarnOnce, run
from cover_planner.ros.node_params import Settings
from cover_planner.parameters import COMMAND_TIMEOUT, IDLE_RATE_HZ, JOINT_NAME, MODE_DAMPING, \
    MODE_FREQUENCY, MODE_LEVER, MOTOR, MOTOR_GAIN, MOTOR_TIME_CONSTANT, RATE_HZ, SUPPLY_VOLTAGE, \
    THREAD_PRIORITY, Param
from cover_planner.plant import Plant
from cover_planner.codes import Level
from cover_planner.control import PeriodGrid
from cover_planner.ros.diagnostics import Diagnostics, Report, seconds
from cover_planner.ros.polling import MessageWake, Polled, RealtimeLoop, Wakeup, ignore, \
    take_all
from cover_planner.vibration import Mode
from cover_sim.drive import DROPPED, Drive, Fault

PARAMS = [
    JOINT_NAME.described('joint name in joint_states'),
    MOTOR_GAIN.described('K1 of the simulated motor (rad/(V s))'),
    MOTOR_TIME_CONSTANT.described('Tm of the simulated motor (s)'),
    Param('inertia', MOTOR.inertia, 'rotor inertia J (kg m^2), for the effort', 0.0, 10.0,
          low_open=True),
    Param('damping', MOTOR.damping, 'viscous friction f (N m s/rad), for the effort', 0.0,
          10.0),
    Param('load_gain', MOTOR.load_gain, 'K2 of eq. 23 (rad/(N m s))', 0.0, 1e4),
    Param('load_torque', 0.0, 'constant load torque Mc (N m)', -100.0, 100.0),
    Param('initial_position', 0.0, 'position at start (rad)', -4 * math.pi, 4 * math.pi),
    RATE_HZ.described('integration and publishing rate (Hz)'),
    SUPPLY_VOLTAGE.described('supply: commands are clamped to +- this (V)'),
    COMMAND_TIMEOUT,
    Param('max_command_lead', 0.5, 'a command stamped farther ahead of its arrival is '
                                   'dropped (s)', 0.0, 10.0, low_open=True),
    IDLE_RATE_HZ.described('realtime: steps and joint_states per second while the cover '
                           'rests (0 = rate_hz always)'),
    Param('position_noise', 0.0, 'standard deviation of measured position noise (rad)',
          0.0, 1.0),
    Param('noise_seed', 1, 'seed of the position noise', 0, 2**31 - 1),
    Param('time_mode', 'realtime', 'realtime or simulated (publishes /clock)',
          choices=('realtime', 'simulated')),
    THREAD_PRIORITY,
    Param('step_timeout', 0.05, 'simulated mode: wall time to wait for a command (s)',
          0.0, 10.0, low_open=True),
    MODE_FREQUENCY,
    MODE_DAMPING,
    MODE_LEVER,
]


class Sim(Node):
    """The drive and plant behind joint_states and cover/voltage_command."""

    def __init__(self, **kwargs) -> None:
        super().__init__('sim', **kwargs)
        self._log = NodeLog(self.get_logger())
        self._loop = self._grid = None
        self._lock = threading.Lock()  # the drive is used by the sim thread and callbacks
        self._drive: Optional[Drive] = None
        self._mode: Optional[str] = None
        self._awaiting = False
        self._tip = None  # cover/tip_deflection, while the cover has a mode
        self._warn_once = WarnOnce(self._log)
        self._foreign_types: set[str] = set()
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._last_publish = self._wall.now()
        self.settings = Settings(self, PARAMS, self._apply)
        self._states = self.create_publisher(JointState, messages.JOINT_STATES_TOPIC,
                                             messages.STATES)
        self._state = JointState(name=[self.settings['joint_name']], position=[0.0],
                                 velocity=[0.0], effort=[0.0])
        self._grid = PeriodGrid(self._period_ns)
        self._command_wake = None
        if self._mode == 'simulated':
            self._clock_publisher = self.create_publisher(ClockMessage, '/clock', 10)
            self.create_subscription(JointState, messages.VOLTAGE_TOPIC, self._on_command,
                                     messages.NEWEST)
            self.create_timer(self.settings['step_timeout'], self._on_step_timeout,
                              clock=self._wall)
        else:
            # best effort in realtime: a reliable reader's repair traffic would only delay
            # the commands; depth 16 keeps the commands of several periods sent at once
            self._commands = self.create_subscription(JointState, messages.VOLTAGE_TOPIC, ignore,
                                                      messages.COMMANDS, callback_group=Polled())
        self._diagnostics = Diagnostics(self, self._diagnose,
                                        lambda: self.settings['joint_name'])
        self._publish()
        self._log.info(f'ready: {self._mode} time, {self.settings["rate_hz"]:g} Hz')
        if self._mode == 'realtime':
            wakeup = Wakeup()  # before the loop's thread starts: it arms the wake
            self._command_wake = MessageWake(self._commands, wakeup)
            self._loop = RealtimeLoop('sim', self._step_realtime, self.context,
                                      self.settings['thread_priority'], self._log.warning,
                                      wakeup)

    def _apply(self, values: dict[str, Any]) -> None:
        if self._mode is not None and values['time_mode'] != self._mode:
            raise ValueError(f'time_mode is {self._mode!r} until the sim restarts')
        motor = MotorParameters(values['motor_gain'], values['motor_time_constant'],
                                values['inertia'], values['damping'], values['load_gain'])
        mode = Mode(values['mode_frequency'], values['mode_damping'], values['mode_lever']) \
            if values['mode_frequency'] > 0.0 else None
        with self._lock:
            if self._drive is None:
                self._mode = values['time_mode']
                self._noise = random.Random(values['noise_seed'])
                start = 0 if self._mode == 'simulated' else self.get_clock().now().nanoseconds
                self._drive = Drive(Plant(motor, mode, position=values['initial_position']), start)
            elif (motor, mode) != (self._drive.plant.motor, self._drive.plant.mode):
                self._drive.plant = replant(self._drive.plant, motor, mode)
            self._drive.configure(values['max_voltage'], values['command_timeout'],
                                  values['load_torque'], values['max_command_lead'])
            self._period_ns = round(1e9 / values['rate_hz'])
            self._idle_ns = round(1e9 / values['idle_rate_hz']) if values['idle_rate_hz'] else 0
            if self._grid is not None:
                self._grid = PeriodGrid(self._period_ns)
        self._offer_tip(mode is not None)
        if self._loop is not None:
            self._loop.wake()  # a new load or motor: full rate until the cover rests

    def destroy_node(self) -> None:
        if self._loop is not None:
            self._loop.stop()
            self._command_wake.disarm()
        super().destroy_node()

    # realtime ---------------------------------------------------------------------------
    def _step_realtime(self) -> int:
        """The commands that arrived go into the drive's queue, each for its stamp; the state
        is integrated to the one clock reading it is stamped with. Returns the ns to the
        next step: the next period instant, at rest the next idle one."""
        with self._lock:
            drive, name = self._drive, self.settings['joint_name']
            for message, info in take_all(self._commands):
                self._take(drive, message, info['received_timestamp'], name)
            now = self.get_clock().now().nanoseconds
            due = self._grid.due(now)
            queued = drive.next_stamp()
            if due or (queued is not None and queued <= now):
                self._say(drive.advance_to(now))
            resting = self._at_rest(drive)
            if resting:
                # queued commands change nothing: each applies at its stamp in the next
                # step's exact integration, with no wake of its own (a wake costs 0.1 ms
                # of CPU here)
                if due:
                    self._grid.rest_until(now + self._idle_ns)
            else:
                self._grid.resume(now)
            wake = self._grid.next
        if due:
            self._publish()
        self._command_wake.arm(resting)  # at rest, a command wakes the loop
        return wake - now

    def _at_rest(self, drive: Drive) -> bool:
        """Whether the sim samples at its idle rate: the drive rests, and commands come no
        closer than half an idle period (a controller at rest sends one per idle period of
        its own, no shorter than the sim's)."""
        return bool(self._idle_ns) and drive.resting(self._idle_ns // 2)

    def _take(self, drive: Drive, message: JointState, arrival: int, name: str) -> None:
        command = messages.command_sample(message, name)
        if command.voltage is None:
            self._say([drive.reject(Fault.WRONG_JOINT)],
                      f'names {list(command.names)!r} with {len(message.effort)} efforts, '
                      f'expected [{name!r}] with 1')
            return
        fault = drive.submit(command.voltage, command.stamp, arrival)
        if fault is not None:
            early = (command.stamp - arrival) * 1e-9
            self._say([fault], f'{command.voltage!r} V stamped {early:+.4f} s from its arrival')

    # simulated --------------------------------------------------------------------------
    def _on_command(self, message: JointState) -> None:
        """Simulated time: each command applies at the step it answers (the lockstep)."""
        with self._lock:
            drive = self._drive
            command = messages.command_sample(message, self.settings['joint_name'])
            if command.voltage is None:
                self._say([drive.reject(Fault.WRONG_JOINT)], f'names {list(command.names)!r}')
            else:
                fault = drive.submit(command.voltage, drive.time, drive.time)
                self._say([fault] if fault else drive.advance_to(drive.time),
                          f'{command.voltage!r} V')
        if self._awaiting:  # a dropped command answers its step too: the old voltage holds
            self._step_and_publish()

    def _on_step_timeout(self) -> None:
        waited = (self._wall.now() - self._last_publish).nanoseconds * 1e-9
        if self._awaiting and waited >= 0.99 * self.settings['step_timeout']:
            self._step_and_publish()

    def _step_and_publish(self) -> None:
        self._awaiting = False
        with self._lock:
            self._say(self._drive.advance_to(self._drive.time + self._period_ns))
        self._publish()

    # output -----------------------------------------------------------------------------
    def _say(self, faults: list[Fault], detail: str = '') -> None:
        """Each kind of fault warned once (a timeout every time), counted in /diagnostics."""
        for fault in faults:
            if fault is Fault.TIMEOUT:
                self._log.warning(f'no command for {self._drive.command_timeout:g} s: 0 V')
            elif fault is Fault.CLAMPED:
                self._warn_once(fault.value, f'voltage clamped to +-{self._drive.max_voltage:g} '
                                             'V (max_voltage)')
            else:
                self._warn_once(fault.value, f'command dropped ({fault.value}, never applied; '
                                             f'counted in /diagnostics): {detail}')

    def _diagnose(self) -> Report:
        """/diagnostics: applied, late and dropped commands and the current rate."""
        self._check_command_types()
        with self._lock:
            drive = self._drive
            faults = dict(drive.faults)
            resting = self._mode == 'realtime' and self._at_rest(drive)
            values = {'time_mode': self._mode,
                      'rate_hz': self.settings['idle_rate_hz'] if resting else
                      self.settings['rate_hz'],
                      'commands_applied': drive.applied, 'commands_late': drive.late,
                      'least_command_lead_s': seconds(drive.take_least_lead()),
                      'commands_dropped': sum(faults.get(f, 0) for f in DROPPED),
                      **{f'dropped_{f.value}': faults.get(f, 0) for f in DROPPED},
                      'commands_clamped': faults.get(Fault.CLAMPED, 0),
                      'command_timeouts': faults.get(Fault.TIMEOUT, 0),
                      'voltage_v': drive.voltage,
                      'foreign_publisher_types': ' '.join(sorted(self._foreign_types))}
        level = Level.WARN if values['commands_dropped'] or self._foreign_types else Level.OK
        text = f'{values["commands_applied"]} commands applied, {values["commands_late"]} ' \
               f'late, {values["commands_dropped"]} dropped'
        if self._foreign_types:
            text += f'; ignored publishers of {", ".join(sorted(self._foreign_types))}'
        return Report(level, text, values)

    def _check_command_types(self) -> None:
        """A publisher of another type on cover/voltage_command (the former Float64) never
        matches: say so once, since its commands would otherwise vanish without a word."""
        for info in self.get_publishers_info_by_topic(self._voltage_topic()):
            if info.topic_type != messages.VOLTAGE_TYPE and \
                    info.topic_type not in self._foreign_types:
                self._foreign_types.add(info.topic_type)
                self._log.warning(
                    f'{info.node_namespace.rstrip("/")}/{info.node_name} publishes '
                    f'{info.topic_type} on {self._voltage_topic()}: ignored, the command is '
                    f'{messages.VOLTAGE_TYPE} (effort=[volts], header.stamp = when it applies)')

    def _voltage_topic(self) -> str:
        return self.resolve_topic_name(messages.VOLTAGE_TOPIC)

    def _publish(self) -> None:
        """The state at the instant the drive has integrated to, stamped with that instant."""
        with self._lock:
            drive, noise = self._drive, self.settings['position_noise']
            plant, now = drive.plant, drive.time
            state = self._state
            state.position[0] = plant.position + (self._noise.gauss(0.0, noise) if noise else 0.0)
            state.velocity[0] = plant.velocity
            state.effort[0] = plant.torque()
            deflection = plant.deflection if self._tip is not None else None
        state.name[0] = self.settings['joint_name']
        state.header.stamp.sec, state.header.stamp.nanosec = divmod(now, 1_000_000_000)
        self._states.publish(state)
        if deflection is not None:
            tip = Vector3Stamped()
            tip.header.stamp = state.header.stamp
            tip.header.frame_id = self.settings['joint_name'] + '_tip'
            tip.vector.z = float(deflection)
            self._tip.publish(tip)
        if self._mode == 'simulated':
            clock = ClockMessage()
            clock.clock.sec, clock.clock.nanosec = divmod(now, 1_000_000_000)
            self._clock_publisher.publish(clock)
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
