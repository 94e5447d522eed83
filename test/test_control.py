"""The control law without ROS or DDS: a pure closed loop with the exact plant, and the
supervision rules the node relies on (feedback age by stamp, refusals, aborts to 0 V)."""
import math

import pytest

from cover_planner.codes import Level, Reason, Refused
from cover_planner.control import ABORTED, IDLE, MOVING, SUCCEEDED, ControlLaw, ControlSettings
from cover_planner.motor import MotorParameters
from cover_planner.plan import PlanRequest, plan
from cover_planner.pid import PidGains
from cover_planner.plant import Plant
from cover_planner.trajectory import profile_points

MS = 1_000_000  # ns
MOVE = math.radians(120.0)


def points(start=0.0, target=MOVE):
    return profile_points(plan(PlanRequest(start, target, 0.2)).profile)


class Loop:
    """The law and the plant, stepped together at 1 kHz; feedback delayed by `lag` ms."""

    def __init__(self, lag=0, **settings):
        self.law = ControlLaw(ControlSettings(**settings), realtime=False)
        self.plant = Plant(MotorParameters())
        self.now, self.lag, self.history, self.commands = 0, lag, [], []

    def start(self):
        self.law.feedback(self.plant.position, self.plant.velocity, self.now)
        self.law.accept(points(), self.now)

    def measure(self):
        self.history.append((self.plant.position, self.plant.velocity, self.now))
        if len(self.history) > self.lag:
            self.law.feedback(*self.history[-1 - self.lag])

    def step(self, deliver=True):
        if deliver:
            self.measure()
        command = self.law.tick(self.now)
        self.commands.append(command)
        self.plant.step(command, 1e-3)
        self.now += MS
        return command

    def run(self, periods, deliver=True):
        for _ in range(periods):
            self.step(deliver)


def test_follows_the_planned_open_within_a_thousandth_of_a_degree():
    loop = Loop()
    loop.start()
    loop.run(400)
    motion = loop.law.motion
    assert loop.law.state == SUCCEEDED
    assert math.degrees(motion.max_error) < 1e-3
    assert abs(loop.plant.position - MOVE) < 1.7e-4
    assert [event.level for event in loop.law.take_events()] == [Level.OK, Level.OK]


def test_prediction_removes_the_lag_of_late_feedback():
    lagging = Loop(lag=3)
    lagging.start()
    lagging.run(400)
    blind = Loop(lag=3, predict_feedback=False)
    blind.start()
    blind.run(400)
    assert lagging.law.state == SUCCEEDED
    assert lagging.law.motion.max_error < 0.2 * blind.law.motion.max_error


def test_feedback_older_than_the_timeout_aborts_to_zero_volts_by_its_stamp():
    loop = Loop()
    loop.start()
    loop.run(50)
    loop.run(35, deliver=False)  # the drive goes silent
    assert loop.law.state == ABORTED
    assert loop.commands[-1] == 0.0
    silent_for = next(i for i, c in enumerate(loop.commands[50:]) if c == 0.0)
    assert silent_for == 30  # the newest stamp (49 ms) is 31 ms old at 80 ms: > 30 ms
    last = loop.law.take_events()[-1]
    assert last.reason == Reason.STALE_FEEDBACK and last.values['reason'] == 'stale_feedback'


def test_a_burst_of_old_samples_after_a_stall_is_never_used():
    loop = Loop()
    loop.start()
    loop.run(50)
    held = []
    for _ in range(500):  # 0.5 s of delivery held back
        held.append((loop.plant.position, loop.plant.velocity, loop.now))
        loop.step(deliver=False)
    for sample in held:  # the burst
        loop.law.feedback(*sample)
    commands = [loop.step(deliver=False) for _ in range(10)]
    assert loop.law.state == ABORTED
    assert max(abs(c) for c in loop.commands[81:]) == 0.0
    assert commands == [0.0] * 10


def test_prediction_never_runs_past_the_feedback_timeout():
    law = ControlLaw(ControlSettings(), realtime=False)
    law.feedback(0.0, 0.0, 0)
    law.accept(points(), 0)
    law.tick(0)
    assert law.tick(30 * MS) != 0.0 or law.state == MOVING
    assert law.tick(31 * MS) == 0.0
    assert law.state == ABORTED


@pytest.mark.parametrize('setup, reason', [
    (lambda law: None, Reason.NO_FEEDBACK),
    (lambda law: law.feedback(0.5, 0.0, 0), Reason.START_TOLERANCE),
])
def test_refusals_name_the_reason_and_nothing_moves(setup, reason):
    law = ControlLaw(ControlSettings(), realtime=False)
    setup(law)
    with pytest.raises(Refused) as refused:
        law.accept(points(), 0)
    assert refused.value.reason == reason
    law.refuse(refused.value.reason, str(refused.value))
    assert law.state == ABORTED and law.tick(0) == 0.0
    assert law.status_values()['reason'] == reason
    assert law.take_events()[-1].reason == reason


def test_a_trajectory_is_refused_when_the_feedback_is_already_too_old():
    law = ControlLaw(ControlSettings(), realtime=False)
    law.feedback(0.0, 0.0, 0)
    with pytest.raises(Refused, match='0.0310 s') as refused:
        law.accept(points(), 31 * MS)
    assert refused.value.reason == Reason.STALE_FEEDBACK
    law.accept(points(), 30 * MS)
    assert law.state == MOVING


def test_feedback_at_the_sims_idle_rate_is_taken_before_rest_dwell_has_passed():
    # start-up: the sim idled (20 Hz) before this controller heard it; one sample alone
    # may be a sim that died, two still ones further apart than feedback_timeout are its
    # idle rate, and a trajectory may start from feedback up to an idle period older
    law = ControlLaw(ControlSettings(), realtime=False)
    law.feedback(0.0, 0.0, 0)
    with pytest.raises(Refused, match='0.0400 s old .feedback_timeout 0.03 s.$'):
        law.accept(points(), 40 * MS)
    law.feedback(0.0, 0.0, 50 * MS)
    assert not law.resting()
    with pytest.raises(Refused, match='0.0810 s old .* plus an idle period at rest'):
        law.accept(points(), 131 * MS)
    law.accept(points(), 130 * MS)
    assert law.state == MOVING


@pytest.mark.parametrize('velocities', [(0.0, 0.01), (0.01, 0.0)])
def test_a_gap_in_feedback_with_the_cover_moving_is_not_the_sims_idle_rate(velocities):
    # 0.01 rad/s > REST_SPEED in the newest sample, or in the one before it
    law = ControlLaw(ControlSettings(), realtime=False)
    law.feedback(0.0, velocities[0], 0)
    law.feedback(0.0, velocities[1], 50 * MS)
    with pytest.raises(Refused) as refused:
        law.accept(points(), 90 * MS)
    assert refused.value.reason == Reason.STALE_FEEDBACK


def test_a_trajectory_published_before_the_controller_started_is_not_replayed():
    law = ControlLaw(ControlSettings(), realtime=False, started=10 * MS)
    law.feedback(0.0, 0.0, 0)
    with pytest.raises(Refused) as refused:
        law.accept(points(), 20 * MS, published=5 * MS)
    assert refused.value.reason == Reason.NOT_REPLAYED


def test_a_second_trajectory_while_moving_is_refused_and_the_first_goes_on():
    loop = Loop()
    loop.start()
    loop.run(10)
    with pytest.raises(Refused) as refused:
        loop.law.accept(points(), loop.now)
    assert refused.value.reason == Reason.BUSY
    loop.law.refuse(Reason.BUSY, str(refused.value))
    assert loop.law.state == MOVING and loop.law.status_values()['reason'] == Reason.NONE
    loop.run(400)
    assert loop.law.state == SUCCEEDED


def test_non_finite_and_backwards_feedback_is_ignored_with_a_reason():
    law = ControlLaw(ControlSettings(), realtime=False)
    assert law.feedback(math.nan, 0.0, 0).reason == Reason.NON_FINITE_FEEDBACK
    assert law.feedback(0.0, 0.0, 5 * MS) is None
    assert law.feedback(1.0, 0.0, 4 * MS).reason == Reason.FEEDBACK_ORDER
    assert law.feedback_sample.position == 0.0
    assert law.state == IDLE and law.tick(6 * MS) == 0.0


def test_late_periods_are_counted_in_realtime():
    law = ControlLaw(ControlSettings(), realtime=True)
    law.feedback(0.0, 0.0, 0)
    law.accept(points(), 0)
    for now in (0, 1, 2, 4, 5, 8):
        law.feedback(0.0, 0.0, now * MS)
        law.tick(now * MS)
    assert law.motion.late_periods == 2


# realtime: the period grid and stamped commands (doc/deployment.md) ------------------------
T0 = 10**15  # stamps on a system-clock-like epoch


def mode_points():
    from cover_planner.vibration import Mode
    return plan(PlanRequest(0.0, MOVE, 0.2, mode=Mode(30.0, 0.02, 0.3))).vibration.points


class StampedLoop:
    """CommandSchedule and Drive on one clock: the controller wakes `jitter` ns after each
    grid instant (or not at all during `stalls`), a command reaches the drive `delivery` ns
    after it is sent, the drive applies it at its stamp; feedback is the drive's state."""

    def __init__(self, lead=0.003, jitter=60_000, delivery=150_000, offset=0.0,
                 motor=MotorParameters(), **settings):
        from cover_planner.control import CommandSchedule
        from cover_planner.vibration import Mode
        from cover_sim.drive import Drive
        self.law = ControlLaw(ControlSettings(command_lead=lead, **settings))
        self.schedule = CommandSchedule(self.law)
        self.drive = Drive(Plant(motor, Mode(30.0, 0.02, 0.3), position=offset), T0)
        self.periods = 0  # the periods the moves so far have run
        self.jitter, self.delivery = jitter, delivery
        self.in_flight, self.tips, self.sent = [], [], []
        self.law.feedback(offset, 0.0, T0)

    def wake(self, now):
        """The sim's step and the controller's wake at now."""
        for item in [i for i in self.in_flight if i[0] <= now]:
            self.in_flight.remove(item)
            self.drive.submit(item[2], item[1], item[0])
        self.drive.advance_to(now)
        self.tips.append((now, self.drive.plant.deflection))
        self.law.feedback(self.drive.plant.position, self.drive.plant.velocity, now)
        commands = self.schedule.wake(now + self.jitter)
        self.sent.append((now + self.jitter, commands))
        self.in_flight += [(now + self.jitter + self.delivery, at, v) for at, v in commands]

    def move(self, periods=1500, stalls=(), points=None):
        """A mode-aware open (or points) from period 100 of the move; the residual (m) over
        its 0.5 s window. A second move follows the first: periods and stalls count from
        its own start."""
        points = points or mode_points()
        start, before = None, self.periods
        self.periods += periods - 1
        for k in range(before + 1, before + periods):
            if any(first <= k - before < first + length for first, length in stalls):
                continue
            now = T0 + k * MS
            if k == before + 100:
                start = self.schedule.first_instant(now)
                self.law.accept(points, now, start)
            self.wake(now)
        end = start + round(points.duration * 1e9)
        return max(abs(q) for t, q in self.tips if end <= t <= end + 500 * MS)


def test_stamped_commands_keep_the_simulated_time_figures_through_jitter_and_delivery():
    loop = StampedLoop(lead=0.003)
    residual = loop.move()
    assert loop.law.state == SUCCEEDED
    assert residual < 0.5e-6  # 0.33 um, as in simulated time
    assert math.degrees(loop.law.motion.max_error) < 1.5e-3
    assert loop.drive.late == 0


def test_a_start_off_the_first_point_is_faded_out_not_stepped_into_the_pid():
    """A hold 1e-5 rad from the plan's first point (sensor noise leaves such offsets, well
    within start_tolerance): the reference starts at the measured position and the offset
    fades out along the move, so the first command is the plan's own and the mode stays
    quiet."""
    exact, offset = StampedLoop(lead=0.003), StampedLoop(lead=0.003, offset=1e-5)
    residuals = exact.move(), offset.move()
    first = [next(v for _, commands in loop.sent for _, v in commands if v) for loop in
             (exact, offset)]
    # the fade's own feedforward moves it by 4e-7 V; a step would add kp * 1e-5 = 3.2 mV
    assert abs(first[1] - first[0]) < 0.01 * PidGains().kp * 1e-5
    assert offset.law.state == SUCCEEDED and residuals[1] < 0.5e-6, residuals


def test_applied_on_arrival_the_same_loop_rings():
    """The control: with no lead every command is late and applies on arrival."""
    loop = StampedLoop(lead=0.0)
    assert loop.move() > 1e-6 and loop.drive.late > 100


def test_the_grid_never_rephases_and_a_stall_shorter_than_the_lead_loses_nothing():
    loop = StampedLoop(lead=0.003, jitter=0)
    residual = loop.move(stalls=[(150, 2), (200, 2)])  # 2 ms stalls mid-move
    assert residual < 0.5e-6
    stats = loop.schedule.stats
    assert stats.missed == 0 and stats.late >= 2
    # after each stall, one wake sends the three periods whose instants are still ahead,
    # every stamp on the grid + lead
    burst = [commands for _, commands in loop.sent if len(commands) == 3]
    assert len(burst) == 2
    stamps = [at for _, commands in loop.sent for at, _ in commands]
    assert all((at - T0 - 3 * MS) % MS == 0 for at in stamps)
    assert len(stamps) == len(set(stamps))


def test_once_the_fit_confirms_the_motor_a_stall_past_command_lead_no_longer_rings():
    """The first move, with the motor 10 % off the model, starts at command_lead (3 ms): a
    longer lead would predict over the wrong model. The fit confirms the motor early in it
    and the lead grows to fitted_command_lead (8 ms), every skipped instant filled, which
    the next move takes from its start: there a 6 ms stall leaves the 0.33 um of an
    undisturbed move; at 3 ms (no fit) the same stall rings it at 100 um."""
    from cover_planner.learning import LearningSettings
    from cover_planner.vibration import Mode
    close = plan(PlanRequest(MOVE, 0.0, 0.2, mode=Mode(30.0, 0.02, 0.3))).vibration.points
    motor = MotorParameters(gain=MotorParameters().gain * 1.1)
    residuals = {}
    for learning in (True, False):
        loop = StampedLoop(motor=motor, jitter=0, learning=LearningSettings(enabled=learning))
        first = loop.move()
        assert loop.schedule.lead_ns == (8 if learning else 3) * MS
        # with the fit, as at 3 ms throughout (4.92 um); without it the model stays wrong
        assert (first < 10e-6) == learning, first
        stamps = [at for _, commands in loop.sent for at, _ in commands]
        assert sorted(stamps) == stamps and len(set(stamps)) == len(stamps)
        # no stamp more than a period after the one before, in the move
        gaps = [b - a for a, b in zip(stamps, stamps[1:]) if T0 + 100 * MS < a < T0 + 400 * MS]
        assert max(gaps) == MS
        residuals[learning] = loop.move(points=close, stalls=[(180, 6)])
        assert loop.law.state == SUCCEEDED
        assert loop.schedule.lead_ns == (8 if learning else 3) * MS
    assert residuals[True] < 0.5e-6 < 50e-6 < residuals[False], residuals


def test_a_lead_at_the_top_of_its_range_predicts_over_every_command_in_flight():
    """command_lead 0.1 s (its parameter's largest value): the prediction runs over 100
    commands in flight, so the law keeps that many; with 64 kept the move aborted."""
    loop = StampedLoop(lead=0.1, jitter=0)
    assert loop.move() < 0.5e-6 and loop.law.state == SUCCEEDED


def test_a_stall_longer_than_the_lead_counts_the_missed_periods():
    loop = StampedLoop(lead=0.003, jitter=0, fitted_command_lead=0.003)
    loop.move(periods=400, stalls=[(150, 10)])
    assert loop.schedule.stats.missed == 10 - 3 + 1


def test_at_rest_at_full_rate_the_periods_are_measured_and_at_the_idle_rate_they_are_not():
    """worst_lateness_s and periods (/diagnostics) cover the periods served at full rate: in
    motion, and at rest where idle_rate_hz is 0, so that a stall at rest shows there too."""
    for idle_rate_hz, rest_periods in ((0.0, 400), (50.0, 0)):
        loop = StampedLoop(lead=0.003, jitter=0, idle_rate_hz=idle_rate_hz)
        loop.move(periods=1100)  # the move ends near period 400, the rest settles by 1000
        assert loop.law.resting()
        stats = loop.schedule.stats
        stats.take_window()
        before = stats.periods
        for k in range(1100, 1500):
            if not 1200 <= k < 1205:  # a 5 ms stall at rest
                loop.wake(T0 + k * MS)
        lateness, _ = stats.take_window()
        assert stats.periods - before == rest_periods
        assert (lateness >= 5 * MS) == (idle_rate_hz == 0.0), lateness


def test_at_rest_the_controller_wakes_at_idle_rate_and_a_trajectory_brings_full_rate_back():
    loop = StampedLoop(lead=0.003, jitter=0, idle_rate_hz=50.0)
    loop.move(periods=1500)
    assert loop.law.resting()
    resting = [commands for t, commands in loop.sent if t >= T0 + 1000 * MS and commands]
    assert len(resting) == 25  # 0.5 s at 50 Hz, one command each
    now = T0 + 1500 * MS
    start = loop.schedule.first_instant(now + 300_000)
    assert start - now <= MS + loop.schedule.lead_ns  # the next grid instant, plus the lead
    loop.law.accept(points(MOVE, 0.0), now + 300_000, start)
    assert loop.schedule.idle_period_ns == 0
