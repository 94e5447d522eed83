"""The controller's control law, with no ROS in it: sampling, PID, feedforward,
feedback prediction and supervision, one call per control period.

Times are integer nanoseconds on the controller's clock; feedback stamps are
on the same clock (system time in realtime, /clock in simulated time), so the
age of a sample is judged by its stamp, not by when it happened to arrive.
Everything per period is pure-Python scalar arithmetic: this runs at 1 kHz in
a Python process that shares two cores with the sim.

In realtime the controller wakes on a fixed grid of period instants (PeriodGrid)
and computes each period's voltage for the instant grid + command_lead, at which
the drive applies it (CommandSchedule): late wakes, delivery delay and short
stalls of the machine then no longer reach the plant's input. Once the on-line fit
has confirmed the motor, motions take the longer fitted_command_lead.

States: idle -> moving -> succeeded | aborted (codes.MotionState). Each state
change is queued as a codes.Event (level, reason, text, status values at that
moment) that the node turns into a motion status.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Optional

from cover_planner.codes import Event, Level, MotionState, Reason, Refused
from cover_planner.learning import Fade, LearningSettings, MotorFit, voltage_integral
from cover_planner.motor import MotorParameters
from cover_planner.pid import IncrementalPid, PidGains
from cover_planner.plant import motor_step
from cover_planner.trajectory import PointTrajectory
from cover_planner.travel import Travel, check_timing

IDLE, MOVING, SUCCEEDED, ABORTED = MotionState
DERIVATIVES = ('velocity', 'difference')
#: voltages remembered for the prediction beyond the periods from the oldest feedback it
#: may start from (feedback_timeout) to the instant it predicts (the longer lead)
SENT_MARGIN = 8
#: a late period counts as at most this many nominal periods in eq. 29
MAX_PERIODS_PER_TICK = 5.0
NS = 1e-9
#: a cover slower than this (rad/s) for REST_DWELL is at rest (Rest, interface.md): it
#: crosses goal_tolerance in no less than 0.17 s
REST_SPEED = 1e-3
REST_DWELL_NS = 100_000_000


#: the slowest rest rate (Hz) a node takes, besides 0 (= full rate always): a period of
#: 1e-300 Hz would overflow, and a drive holding the cover needs a command well within its
#: command_timeout (the sim's 0.1 s: 10 Hz) anyway
MIN_IDLE_RATE_HZ = 1.0


@dataclass(frozen=True)
class ControlSettings:
    """What the control law needs to know; SI units."""

    rate_hz: float = 1000.0
    gains: PidGains = PidGains()
    feedforward: bool = True
    derivative: str = 'velocity'  # velocity error (robust to jitter) or eq. 29's difference
    predict_feedback: bool = True
    # 30 ms: delivery gaps of 20-30 ms occur across processes on a loaded 2-core machine,
    # and a dead drive is still noticed well within 50 ms
    feedback_timeout: float = 0.03
    path_tolerance: float = 0.1
    goal_tolerance: float = 1.7e-4
    goal_time: float = 0.5
    start_tolerance: float = 0.02
    model: MotorParameters = MotorParameters()
    travel: Travel = Travel()
    # the voltage of each period applies at its grid instant + command_lead (realtime)
    command_lead: float = 0.003
    # wakes per second at rest; 0 = full rate always. 20 Hz: each idle wake costs the
    # three processes about 1.8 ms of CPU here (0.09 core at 50 Hz), and a command every
    # 50 ms leaves the sim's 0.1 s command_timeout half of it as margin for a stall
    idle_rate_hz: float = 20.0
    learning: LearningSettings = LearningSettings()
    # the lead once the on-line fit has confirmed the motor the motion follows: the
    # prediction over the commands in flight is then right, and a stall up to the lead
    # (less the wake jitter) no longer reaches the plant; with the motor 10 % off, a lead
    # of 8 ms from the start rang the move at 28 um instead of 5 (bench_lead.py)
    fitted_command_lead: float = 0.008

    def __post_init__(self) -> None:
        if self.derivative not in DERIVATIVES:
            raise ValueError(f'derivative must be one of {", ".join(DERIVATIVES)}, '
                             f'got {self.derivative!r}')
        for name in ('rate_hz', 'feedback_timeout', 'path_tolerance', 'goal_tolerance',
                     'start_tolerance'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'{name} must be finite and > 0, got {value!r}')
        for name in ('command_lead', 'fitted_command_lead', 'idle_rate_hz'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'{name} must be finite and >= 0, got {value!r}')
        if 0.0 < self.idle_rate_hz < MIN_IDLE_RATE_HZ:
            raise ValueError(f'idle_rate_hz must be 0 or at least {MIN_IDLE_RATE_HZ:g} Hz, '
                             f'got {self.idle_rate_hz!r}')

    @property
    def period(self) -> float:
        return 1.0 / self.rate_hz

    @property
    def period_ns(self) -> int:
        return round(1e9 / self.rate_hz)

    @property
    def idle_period_ns(self) -> int:
        """The period at rest (ns); 0 when the rest rate is off."""
        return round(1e9 / self.idle_rate_hz) if self.idle_rate_hz > 0.0 else 0

    @property
    def feedback_timeout_ns(self) -> int:
        """feedback_timeout in whole ns: ages are compared exactly, as integers."""
        return round(self.feedback_timeout * 1e9)


def sent_history(settings: ControlSettings) -> int:
    """The voltages the prediction may need: one per period from a sample feedback_timeout
    old to the instant the longer lead puts its command at."""
    lead = max(settings.command_lead, settings.fitted_command_lead)
    return math.ceil((settings.feedback_timeout + lead) * settings.rate_hz) + SENT_MARGIN


@dataclass
class Feedback:
    """The newest measured state and the instant it holds (ns)."""

    position: float
    velocity: float
    stamp: int


def start_fade(points: PointTrajectory, measured: float) -> Optional[Fade]:
    """The first point's offset from the measured position (within start_tolerance), faded
    out along the reference over the move as the fit's error is (Fade): taken as a step in
    the PID's error, 9.4 urad left by a hold under sensor noise rang the mode at 0.8 um."""
    offset = measured - float(points.positions[0])
    return Fade(0.0, points.duration, offset, 0.0) if offset else None


@dataclass
class Motion:
    """The trajectory being followed, from start (ns), and what was measured on it."""

    points: PointTrajectory
    start: int
    model: MotorParameters  # the feedforward's model in the last period
    fixed: bool = False  # the model is the motion's for the rest of the move
    fade: Optional[Fade] = None  # the start's offset and the fit's error, faded out
    max_error: float = 0.0
    final_error: float = math.nan
    periods: int = 0
    late_periods: int = 0


@dataclass
class ControlLaw:
    """One trajectory at a time; a voltage for every period."""

    settings: ControlSettings = field(default_factory=ControlSettings)
    realtime: bool = True  # count late periods (simulated time has none)
    started: int = 0  # when the controller started (ns): older trajectories are not replayed

    def __post_init__(self) -> None:
        self.state = IDLE
        self.motion: Optional[Motion] = None
        self.feedback_sample: Optional[Feedback] = None
        self.command = 0.0
        self.reason = Reason.NONE  # why the current state was entered (aborted)
        self.events: list[Event] = []
        self._late = False  # this period started more than 1.5 periods after the last
        self._hold: Optional[float] = None  # position held after success
        self._ticked: Optional[int] = None
        self._still_since: Optional[int] = None  # stamp from which feedback shows rest
        self._idle_gap = False  # the newest sample came at the sim's idle rate (_watch_rest)
        self._rested = False  # the last tick found the cover at rest
        self._sent: deque[tuple[int, float]] = deque()
        self.configure(self.settings)

    def configure(self, settings: ControlSettings) -> None:
        """New settings; the motion in progress goes on (the PID restarts if its gains or
        period change)."""
        if not hasattr(self, '_pid') or (settings.gains, settings.period) != \
                (self.settings.gains, self.settings.period):
            self._pid = IncrementalPid(settings.gains, settings.period)
        if not hasattr(self, '_fit') or (settings.model, settings.learning) != \
                (self.settings.model, self.settings.learning):
            self._fit = MotorFit(settings.model, settings.learning)
        self.settings = settings
        self._sent = deque(self._sent, maxlen=sent_history(settings))
        self._keep_within(settings.travel)

    def _keep_within(self, travel: Travel) -> None:
        """A motion or a hold that leaves a new travel stops: nothing is commanded outside."""
        if self.state == MOVING:
            try:
                travel.check(self.motion.points)
            except Refused as error:
                self._abort(error.reason, str(error))
        elif self._hold is not None and not travel.contains(self._hold):
            self._abort(Reason.TRAVEL_LIMIT, f'held position {self._hold:.6g} rad is outside '
                                             f'the travel {travel.describe()}')

    @property
    def model(self) -> MotorParameters:
        """The motor the feedforward and the prediction use: the configured one, or the fit
        of it to this cover's moves (learning.py)."""
        return self._fit.model if self.settings.learning.enabled else self.settings.model

    @property
    def command_lead(self) -> float:
        """The lead to predict over now (s): fitted_command_lead once the on-line fit has
        confirmed the motor and, in a motion, the motion follows that motor (its model
        changes only early in a move: one that started on another keeps it), else
        command_lead."""
        settings, fit = self.settings, self._fit
        confirmed = settings.learning.enabled and fit.confirmed and \
            (self.state != MOVING or self.motion.model == fit.model)
        return settings.fitted_command_lead if confirmed else settings.command_lead

    # inputs -----------------------------------------------------------------------------
    def feedback(self, position: float, velocity: float, stamp: int) -> Optional[Event]:
        """Take a measured state; returns a warning when it is ignored."""
        if not (math.isfinite(position) and math.isfinite(velocity)):
            return Event(Level.WARN, Reason.NON_FINITE_FEEDBACK,
                         f'non-finite feedback ignored: {position}, {velocity}', {})
        last = self.feedback_sample
        if last is not None and stamp < last.stamp:
            return Event(Level.WARN, Reason.FEEDBACK_ORDER,
                         'feedback stamped earlier than the last one ignored', {})
        self.feedback_sample = Feedback(position, velocity, stamp)
        self._watch_rest(position, velocity, stamp, last)
        if self.state == MOVING and self.settings.learning.enabled and last is not None:
            self._learn(last, self.feedback_sample)
        motion = self.motion
        if motion is not None and self.state == MOVING:
            t = (stamp - motion.start) * NS
            if 0.0 <= t <= motion.points.duration:
                error = abs(motion.points.state_at(t)[0] - position)
                motion.max_error = max(motion.max_error, error)
        return None

    def _learn(self, last: Feedback, sample: Feedback) -> None:
        """Fit the motor to the interval between two samples while it moves (learning.py)."""
        if sample.stamp == last.stamp:
            return
        integral = voltage_integral(self._sent, last.stamp, sample.stamp)
        if integral is not None:
            self._fit.add(sample.position - last.position, sample.velocity - last.velocity,
                          integral, (sample.stamp - last.stamp) * NS)

    def accept(self, points: PointTrajectory, now: int, start: Optional[int] = None,
               published: Optional[int] = None) -> None:
        """Follow points from start (ns; the next period if None), or codes.Refused saying
        why not.

        published is the message's source timestamp (ns), when known.
        """
        if published and published < self.started:
            raise Refused(Reason.NOT_REPLAYED, 'trajectory was published before this '
                                               'controller started: not replayed')
        if self.feedback_sample is None:
            raise Refused(Reason.NO_FEEDBACK, 'no feedback on joint_states yet')
        if self.state == MOVING:
            raise Refused(Reason.BUSY, 'a motion is running: wait for it to end')
        age_ns, allowed = now - self.feedback_sample.stamp, self._accepted_age_ns()
        if age_ns > allowed:
            rest = ', plus an idle period at rest' if \
                allowed > self.settings.feedback_timeout_ns else ''
            raise Refused(Reason.STALE_FEEDBACK, f'the newest feedback is {age_ns * NS:.4f} s old '
                                                 f'(feedback_timeout '
                                                 f'{self.settings.feedback_timeout:g} s{rest})')
        measured = self.feedback_sample.position
        distance = abs(float(points.positions[0]) - measured)
        if distance > self.settings.start_tolerance:
            raise Refused(Reason.START_TOLERANCE, f'first point {points.positions[0]:.6g} rad '
                                                  f'is {distance:.3g} rad from the measured '
                                                  f'position {measured:.6g} rad')
        start = self._next_tick(now) if start is None else start
        self.settings.travel.check(points)
        check_timing(points.duration, start, now, self.settings.period)
        self.motion = Motion(points, start, self.model, fade=start_fade(points, measured))
        self._hold = None
        self._still_since, self._idle_gap = None, False
        self._pid.reset()
        self._set(MOVING, Level.OK, Reason.NONE, f'following {len(points.times)} points '
                                                 f'over {points.duration:.4f} s')

    def _accepted_age_ns(self) -> int:
        """The oldest feedback a trajectory starts from: at rest the sim samples the cover at
        its idle_rate_hz (interface.md, Rest), no lower than the controller's."""
        rest = self.settings.idle_period_ns if self._sampled_at_rest() else 0
        return self.settings.feedback_timeout_ns + rest

    def _sampled_at_rest(self) -> bool:
        """Whether the feedback may come at the sim's idle rate: the controller has seen the
        cover rest, or the sim's samples already come that seldom with the cover still."""
        return self.resting() or (self.state != MOVING and self._idle_gap)

    def _aged_from(self, sample: Feedback) -> int:
        """When feedback starts to age: its stamp, or the motion's start if later (a sample of
        the cover at rest holds until the sim, back at full rate on the move's first
        command, sends new ones)."""
        return max(sample.stamp, self.motion.start) if self.state == MOVING else sample.stamp

    def _next_tick(self, now: int) -> int:
        """When the next command goes out: a trajectory starting now would run up to a
        period with nothing commanded, and its first period's feedforward would be lost."""
        if self._ticked is None:
            return now
        return max(now, self._ticked + round(self.settings.period * 1e9))

    def refuse(self, reason: Reason, text: str) -> None:
        """A trajectory could not be taken: a running motion goes on, otherwise aborted."""
        if self.state != MOVING:
            self.state, self.reason = ABORTED, reason
            self._hold = None
        self.events.append(Event(Level.ERROR, reason, f'trajectory refused: {text}',
                                 {**self.status_values(), 'reason': reason}))

    def _watch_rest(self, position: float, velocity: float, stamp: int,
                    last: Optional[Feedback]) -> None:
        held = self._hold is None or abs(self._hold - position) <= self.settings.goal_tolerance
        if abs(velocity) > REST_SPEED or not held:
            self._still_since = None
        elif self._still_since is None:
            self._still_since = stamp
        # a sim samples seldom only at rest (interface.md, Rest): still since the sample
        # before, and further from it than feedback_timeout, the cover rests, though this
        # controller may have heard the sim for less than REST_DWELL (at start-up)
        self._idle_gap = (self._still_since is not None and last is not None
                          and self._still_since <= last.stamp
                          and stamp - last.stamp > self.settings.feedback_timeout_ns)

    def resting(self) -> bool:
        """No motion runs and the cover has held still (within goal_tolerance of a held
        position) for REST_DWELL: the voltage is held as it is, and may be sent seldom."""
        return (self.state != MOVING and self._still_since is not None
                and self.feedback_sample.stamp - self._still_since >= REST_DWELL_NS)

    # the control period -----------------------------------------------------------------
    def tick(self, now: int, wall: Optional[int] = None, late: Optional[bool] = None) -> float:
        """The voltage for the period that starts at now (ns), computed at wall (the clock
        reading, which the feedback's age is judged by; now if None). late: whether this
        period's computation came late (None: judged by the time since the last tick)."""
        period = self.settings.period
        elapsed = (now - self._ticked) * NS if self._ticked is not None else period
        resting, rested = self.resting(), self._rested
        self._rested = resting
        if rested:
            elapsed = period  # the PID was frozen at rest: resume from a nominal period
        self._late = self.realtime and (elapsed > 1.5 * period if late is None else late)
        if elapsed < 0.5 * period or resting:
            # a timer catching up after a late period: eq. 29's derivative over so short
            # a step would amplify noise, so repeat the last command instead; at rest the
            # command that holds the cover still is kept as it is
            if resting:
                self._ticked = now
                if self._hold is None:  # aborted or refused: nothing held, 0 V
                    self.command = 0.0
                self._sent.append((now, self.command))
            return self.command
        self._ticked = now
        command = self._control(now, min(elapsed, MAX_PERIODS_PER_TICK * period),
                                now if wall is None else wall)
        if not math.isfinite(command):
            self._abort(Reason.NON_FINITE_COMMAND, f'non-finite command {command!r}')
            command = 0.0
        self.command = command
        self._sent.append((now, command))
        return command

    def _control(self, now: int, elapsed: float, wall: int) -> float:
        if self.state != MOVING and self._hold is None:
            return 0.0
        sample = self.feedback_sample
        timeout = self.settings.feedback_timeout
        age = math.inf if sample is None else (wall - sample.stamp) * NS
        if sample is None or wall - self._aged_from(sample) > self.settings.feedback_timeout_ns:
            if self.state == MOVING:
                # to the nanosecond the stamps count in: 0.1 ms would print an age just
                # over the timeout as the timeout itself
                self._abort(Reason.STALE_FEEDBACK, f'feedback older than feedback_timeout '
                                                   f'{timeout:g} s (newest sample stamped '
                                                   f'{age:.9f} s ago)')
            return 0.0
        position, velocity = self._predicted(sample, now)
        if self._hold is not None:
            rate = -velocity if self.settings.derivative == 'velocity' else None
            return self._pid.update(self._hold - position, period=elapsed, error_rate=rate)
        return self._follow(now, elapsed, position, velocity)

    def _follow(self, now: int, elapsed: float, position: float, velocity: float) -> float:
        settings, motion = self.settings, self.motion
        points = motion.points
        t = (now - motion.start) * NS
        motion.periods += 1
        motion.late_periods += self._late
        reference, reference_velocity, _ = points.state_at(t)
        if motion.fade is not None:
            offset, offset_velocity, _ = motion.fade.state_at(t)
            reference, reference_velocity = reference + offset, reference_velocity + \
                offset_velocity
        error = reference - position
        # after the end too: a trajectory whose end passed before its first period must
        # not become a step to its goal at full voltage
        if abs(error) > settings.path_tolerance:
            self._abort(Reason.PATH_TOLERANCE, f'path error {error:.4g} rad above path_tolerance')
            return 0.0
        feedforward = 0.0
        if settings.feedforward:
            # at mid-period: the voltage is held for the whole period (zero-order hold)
            _, velocity_mid, acceleration_mid = points.state_at(t + 0.5 * settings.period)
            if settings.learning.enabled and self.model is not motion.model and \
                    not motion.fixed:
                self._refitted(motion, t, error, reference_velocity - velocity)
            if motion.fade is not None:
                _, offset_velocity, offset_acceleration = \
                    motion.fade.state_at(t + 0.5 * settings.period)
                velocity_mid += offset_velocity
                acceleration_mid += offset_acceleration
            model = motion.model if settings.learning.enabled else settings.model
            feedforward = model.voltage(velocity_mid, acceleration_mid)
        rate = reference_velocity - velocity if settings.derivative == 'velocity' else None
        command = self._pid.update(error, feedforward, elapsed, rate)
        if t >= points.duration:
            command = self._supervise_goal(t, position, command)
        return command

    def _refitted(self, motion: Motion, t: float, error: float, error_rate: float) -> None:
        """The fit moved on. It takes over from the configured model only while the move
        has hardly begun, and the motion's model changes at most once: later, or sample by
        sample as a noisy fit refines, a step in the feedforward and in the predicted state
        would ring the cover; the next move starts with the newest fit. When it takes over,
        the error the configured model left is faded out along the reference (Fade) and the
        PID, whose output made up for that model, starts afresh."""
        if motion.model == self.settings.model and \
                t <= self.settings.learning.takeover * motion.points.duration:
            carried, carried_rate, _ = motion.fade.state_at(t) if motion.fade else (0.0, 0.0, 0.0)
            motion.fade = Fade(t, motion.points.duration, carried - error,
                               carried_rate - error_rate)
            self._pid.reset()
            motion.model = self.model
        motion.fixed = True

    def _supervise_goal(self, t: float, position: float, command: float) -> float:
        settings, motion = self.settings, self.motion
        goal = float(motion.points.positions[-1])
        if abs(goal - position) <= settings.goal_tolerance:
            motion.final_error = goal - position
            self._hold = goal
            self._still_since = None
            self._set(SUCCEEDED, Level.OK, Reason.NONE,
                      f'within {settings.goal_tolerance:g} rad of the goal')
        elif t > motion.points.duration + settings.goal_time:
            motion.final_error = goal - position
            self._abort(Reason.GOAL_TIME, f'goal not reached within goal_time: error '
                                          f'{goal - position:.4g} rad')
            return 0.0
        return command

    def _predicted(self, sample: Feedback, now: int) -> tuple[float, float]:
        """The state now, from a sample stamped earlier and the voltages sent since.

        The age is at most feedback_timeout (checked before). Each voltage acts
        from when it was sent until the next one, as the zero-order hold does;
        this keeps the error smooth when a sample is late, which eq. 29's
        derivative would otherwise turn into a kick of Kd / T per radian.
        """
        position, velocity = sample.position, sample.velocity
        if not self.settings.predict_feedback or now <= sample.stamp:
            return position, velocity
        # the motion's model, as the feedforward's: a prediction that changed model mid-move
        # would step the error the PID sees
        learning = self.settings.learning.enabled and self.state == MOVING
        model = self.motion.model if learning else self.model
        since, voltage = sample.stamp, 0.0
        for sent, command in self._sent:
            if sent <= since:
                voltage = command
                continue
            if sent >= now:
                break
            position, velocity = motor_step(model, position, velocity, voltage,
                                            (sent - since) * NS)
            since, voltage = sent, command
        return motor_step(model, position, velocity, voltage, (now - since) * NS)

    # status -----------------------------------------------------------------------------
    def _abort(self, reason: Reason, text: str) -> None:
        self._hold = None
        self._pid.reset()
        self._set(ABORTED, Level.ERROR, reason, f'motion aborted: {text}')

    def _set(self, state: MotionState, level: Level, reason: Reason, text: str) -> None:
        self.state, self.reason = state, reason
        self.events.append(Event(level, reason, text, self.status_values()))

    def take_events(self) -> list[Event]:
        """The state changes since the last call, oldest first."""
        events, self.events = self.events, []
        return events

    def status_values(self) -> dict[str, object]:
        """The motion status' key/values (interface.md), SI units."""
        motion = self.motion
        model = self.model
        fitted = {'model_motor_gain': repr(model.gain),
                  'model_motor_time_constant': repr(model.time_constant)}
        if motion is None:
            return {'state': self.state, 'reason': self.reason, 'goal_position_rad': 'nan',
                    'final_error_rad': 'nan', 'max_tracking_error_rad': 'nan',
                    'trajectory_start_s': 'nan', 'late_periods': 0, 'control_periods': 0,
                    **fitted}
        return {**fitted, 'state': self.state, 'reason': self.reason,
                'goal_position_rad': repr(float(motion.points.positions[-1])),
                'final_error_rad': repr(motion.final_error),
                'max_tracking_error_rad': repr(motion.max_error),
                'trajectory_start_s': repr(motion.start * NS),
                'late_periods': motion.late_periods, 'control_periods': motion.periods}


# realtime: the period grid and the stamped command schedule ---------------------------------
class PeriodGrid:
    """The instants k * period_ns of the shared clock (ns): a late wake never re-phases it."""

    def __init__(self, period_ns: int) -> None:
        self.period_ns = period_ns
        self.next: Optional[int] = None  # the first instant not yet due

    def ceil(self, now: int) -> int:
        """The first instant at or after now."""
        return -(-now // self.period_ns) * self.period_ns

    def due(self, now: int) -> list[int]:
        """The instants that have come since the last call, oldest first."""
        if self.next is None:
            self.next = self.ceil(now)
        if now < self.next:
            return []
        count = (now - self.next) // self.period_ns + 1
        instants = [self.next + k * self.period_ns for k in range(count)]
        self.next += count * self.period_ns
        return instants

    def resume(self, now: int) -> None:
        """Full rate again: the next instant is the first at or after now."""
        first = self.ceil(now)
        self.next = first if self.next is None else min(self.next, first)

    def rest_until(self, until: int) -> None:
        """Skip the instants before until."""
        self.next = max(self.next or 0, self.ceil(until))


@dataclass
class PeriodStats:
    """The controller's period statistics (/diagnostics); times in ns."""

    # at full rate: in motion, and at rest where idle_rate_hz is 0
    periods: int = 0  # grid periods whose voltage was computed before its instant
    late: int = 0  # computed more than a period after its grid instant (the next had come)
    missed: int = 0  # its instant had passed when the controller woke: not sent
    worst_lateness: int = 0  # wake after the grid instant, since the last take_window()
    worst_feedback_age: int = 0  # at a wake, since the last take_window()
    feedback_age: Optional[int] = None  # at the last wake

    def take_window(self) -> tuple[int, int]:
        """The worst lateness and feedback age since the last call; starts a new window."""
        window = self.worst_lateness, self.worst_feedback_age
        self.worst_lateness = self.worst_feedback_age = 0
        return window


class CommandSchedule:
    """The controller's realtime wakes: for every grid instant g that has come, the law's
    voltage for g + lead, sent stamped with that instant while it is still ahead
    (interface.md, cover/voltage_command); after a stall, every missed period whose instant
    is still ahead. At rest, one command per idle period. The lead (lead_ns) is the law's
    command_lead as a motion starts; in a motion it only grows, when the law's does."""

    def __init__(self, law: ControlLaw) -> None:
        self.law = law
        self.stats = PeriodStats()
        self.grid = PeriodGrid(law.settings.period_ns)
        self.lead_ns = self._law_lead_ns()

    def configure(self, settings: ControlSettings) -> None:
        self.law.configure(settings)
        if settings.period_ns != self.grid.period_ns:
            self.grid = PeriodGrid(settings.period_ns)
        if self.law.state != MOVING:
            self.lead_ns = self._law_lead_ns()

    def _law_lead_ns(self) -> int:
        # taken as a motion starts; in it the lead only grows (_grown), with every instant
        # it skips filled: a shorter one would not reach the commands already sent
        return round(self.law.command_lead * 1e9)

    @property
    def idle_period_ns(self) -> int:
        """0 while the cover must be served at full rate."""
        return self.law.settings.idle_period_ns if self.law.resting() else 0

    def first_instant(self, now: int) -> int:
        """When a trajectory accepted now starts: the first command instant to come."""
        self.grid.resume(now)
        lead = self.lead_ns = self._law_lead_ns()
        return max(self.grid.next, self.grid.ceil(now - lead + 1)) + lead

    def wake(self, now: int) -> list[tuple[int, float]]:
        """(instant, voltage) to send now, oldest first."""
        law = self.law
        resting = law.resting()
        if not resting:
            self.grid.resume(now)
        instants = self.grid.due(now)
        if not instants:
            return []
        idle = self.idle_period_ns
        self._measure(now, instants, idle > 0)
        lead, period, commands = self.lead_ns, self.grid.period_ns, []
        if resting:
            instants = instants[-1:]
        for instant in instants:
            at = instant + lead
            if at > now:
                commands.append((at, law.tick(at, now, now - instant > period)))
        if not commands:  # every instant passed: the newest period's voltage, from now
            commands.append((now, law.tick(now, now, True)))
        if not resting:
            self.stats.missed += len(instants) - len(commands)
            if commands[-1][0] == instants[-1] + lead:
                commands += self._grown(instants[-1], now)
        if idle:
            self.grid.rest_until(now + idle)
        return commands

    def _grown(self, instant: int, now: int) -> list[tuple[int, float]]:
        """Where the law's lead has grown mid-motion (its fit confirmed the motor early in
        the move), the commands from the newest one sent to instant + the new lead, one per
        period, so that the drive holds none longer than a period."""
        grown, lead, period = self._law_lead_ns(), self.lead_ns, self.grid.period_ns
        if grown <= lead:
            return []
        stamps = list(range(instant + lead + period, instant + grown, period)) + \
            [instant + grown]
        self.lead_ns = grown
        return [(at, self.law.tick(at, now, False)) for at in stamps]

    def _measure(self, now: int, instants: list[int], at_idle_rate: bool) -> None:
        stats, sample = self.stats, self.law.feedback_sample
        if sample is not None:
            stats.feedback_age = now - sample.stamp
            stats.worst_feedback_age = max(stats.worst_feedback_age, stats.feedback_age)
        if at_idle_rate:  # the grid's instants between idle wakes are skipped on purpose
            return
        period = self.grid.period_ns
        stats.periods += len(instants)
        stats.late += sum(now - instant > period for instant in instants)
        stats.worst_lateness = max(stats.worst_lateness, now - instants[0])
