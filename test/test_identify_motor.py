"""cover_planner.identify_motor (K1 and Tm of eq. 23) on recordings of the package's own
Plant behind a drive (cover_sim.synthetic_motor), seeded random motors over K1 1.2-2.4
rad/(V s) and Tm 0.01-0.03 s, in simulated and realtime-like timing; cover-identify on bags
of them (motor_bag), with stamped and unstamped commands; unusable and perturbed input. No
ROS."""
import json
import math
import warnings

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cover_planner.bag import TYPESTORE, BagWriter
from cover_planner.identify import ChoiceError, IdentificationError
from cover_planner.identify_cli import main
from cover_planner.identify_motor import MotorRecord, applied_input, identify_motor, \
    receipt_instants, unit_response
from cover_planner.motor import MotorParameters
from cover_planner.plant import motor_step
from motor_bag import EPOCH, JOINT, write
from cover_planner.vibration import Mode
from cover_sim.synthetic_motor import PERIOD, Move, draw_motor, open_loop, record, record_with_tip

POSITION_NOISE = 1e-5
#: K1 and Tm within 0.5 %
BOUND = 0.005
SEEDS = range(8)


def errors(found, motor):
    return found.gain / motor.gain - 1.0, found.time_constant / motor.time_constant - 1.0


@pytest.mark.parametrize('realtime', [False, True], ids=['simulated', 'realtime'])
@pytest.mark.parametrize('seed', SEEDS)
def test_random_motors_within_half_a_percent(seed, realtime):
    rng = np.random.default_rng(seed)
    motor = draw_motor(rng)
    found = identify_motor(record(motor, rng, realtime, POSITION_NOISE))
    gain, time_constant = errors(found, motor)
    detail = f'seed {seed}, {motor}, found K1 {found.gain}, Tm {found.time_constant}'
    assert abs(gain) <= BOUND and abs(time_constant) <= BOUND, detail
    assert found.residual_rms == pytest.approx(POSITION_NOISE, rel=0.2), detail
    assert not found.misfit


def test_noise_free_record_gives_the_plant_to_rounding():
    motor = MotorParameters(2.1, 0.013)
    found = identify_motor(record(motor, np.random.default_rng(1), noise=0.0))
    assert max(abs(e) for e in errors(found, motor)) < 1e-7


def test_unit_response_is_the_plants_exact_step():
    """Against plant.motor_step, interval by interval, with switches between samples."""
    motor = MotorParameters(1.0, 0.02)
    applied = applied_input([0.0, 0.0031, 0.0072, 0.011], [3.0, -2.0, 5.0, 1.0])
    samples = np.array([0.0005, 0.0031, 0.005, 0.009, 0.0105, 0.012])
    expected, state, now = [], (0.0, 0.0), 0.0
    for t in samples:
        while now < t:
            k = np.searchsorted(applied.switch, now, side='right') - 1
            until = min(t, applied.switch[k + 1]) if k + 1 < applied.switch.size else t
            state = motor_step(motor, *state, applied.level[k], until - now)
            now = until
        expected.append(state[0])
    assert unit_response(applied, samples, 0.02) == pytest.approx(expected, rel=1e-12, abs=1e-15)


def test_a_non_finite_command_is_dropped_as_the_drive_drops_it():
    """The voltage before it holds, and the command timeout runs from the last finite one."""
    from cover_sim.drive import Drive
    from cover_planner.plant import Plant
    times, voltages = [0.0, 0.01, 0.02, 0.03], [2.0, math.nan, math.inf, 3.0]
    applied = applied_input(times, voltages, command_timeout=0.015)
    assert applied.switch.tolist() == [0.0, 0.015, 0.03, 0.045]
    assert applied.level.tolist() == [2.0, 0.0, 3.0, 0.0]
    drive = Drive(Plant(MotorParameters()), 0)
    drive.configure(24.0, 0.015, 0.0, 1.0)
    held, modelled = [], []
    for t, u in zip(times, voltages):  # each 1 ms and 6 ms after a command
        drive.submit(u, round(t * 1e9), round(t * 1e9))
        for after in (0.001, 0.006):
            drive.advance_to(round((t + after) * 1e9))
            held.append(drive.voltage)
            modelled.append(float(applied.level[np.searchsorted(applied.switch, t + after) - 1]))
    assert held == modelled == [2.0, 2.0, 2.0, 0.0, 0.0, 0.0, 3.0, 3.0]


@pytest.mark.parametrize('tm', [1e-3, 1e-4])
def test_a_long_record_crosses_blocks_exactly(tm):
    """2 s is 2,000 or 20,000 Tm: blocks of the closed-form recursion (600 Tm each), and
    intervals longer than a block (0.5 s = 5,000 Tm) stepped alone."""
    applied = applied_input([0.0, 1.0], [1.0, -1.0], command_timeout=5.0)
    t = np.array([0.5, 1.0, 1.5, 2.0])
    steady = lambda d: d - tm * (1 - math.exp(-d / tm))  # noqa: E731
    expected = [steady(0.5), steady(1.0), steady(1.5) - 2 * steady(0.5),
                steady(2.0) - 2 * steady(1.0)]
    assert unit_response(applied, t, tm) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize('realtime', [False, True], ids=['simulated', 'realtime'])
def test_a_constant_load_is_fitted_as_its_equivalent_voltage(realtime):
    """Mc 0.02 N m through K2 10 rad/(N m s): 0.1 V equivalent. Left out of the model, it
    takes K1 3-4 % and Tm 9-15 % off (measured) and shows as a misfit."""
    rng = np.random.default_rng(17)
    drawn = draw_motor(rng)
    motor = MotorParameters(drawn.gain, drawn.time_constant, load_gain=10.0)
    recorded = record(motor, rng, realtime, POSITION_NOISE, Move(load_torque=0.02))
    found = identify_motor(recorded)
    assert max(abs(e) for e in errors(found, motor)) < 1e-4
    assert found.load_voltage == pytest.approx(10.0 * 0.02 / motor.gain, rel=1e-3)
    assert not found.misfit
    assert identify_motor(recorded, load=False).misfit


def test_the_clamp_is_what_the_drive_applied():
    """Each record has three +-30 V commands during the hold: applied as +-24 V. Taken as
    sent, the fit is off; --max-voltage 24 (the default) gets it right."""
    rng = np.random.default_rng(11)
    motor = draw_motor(rng)
    recorded = record(motor, rng, noise=POSITION_NOISE)
    right = identify_motor(recorded)
    wrong = identify_motor(recorded, max_voltage=1000.0)
    assert right.clamped == 3 and max(abs(e) for e in errors(right, motor)) < 1e-4
    assert wrong.misfit and wrong.residual_rms > 10 * right.residual_rms


def test_the_watchdog_cuts_to_0_V_after_the_last_command_and_in_gaps():
    applied = applied_input([0.0, 0.01, 0.1, 0.11], [1.0, 2.0, 3.0, 4.0], command_timeout=0.05)
    assert list(applied.switch) == pytest.approx([0.0, 0.01, 0.06, 0.1, 0.11, 0.16])
    assert list(applied.level) == [1.0, 2.0, 0.0, 3.0, 4.0, 0.0]
    motor = MotorParameters(1.5, 0.02)
    # steps held by a command that stops, then a gap of twice the watchdog (0.1 s)
    times = np.concatenate((np.arange(0.0, 0.1, PERIOD), np.arange(0.3, 0.4, PERIOD)))
    voltages = np.where(times < 0.05, 6.0, np.where(times < 0.1, -3.0, 4.0))
    states = np.arange(0.0, 0.8, PERIOD)
    found = identify_motor(open_loop(motor, times, voltages, states, np.random.default_rng(2)))
    assert max(abs(e) for e in errors(found, motor)) < 1e-3
    # taken as held through the gap, the -3 V that the watchdog cut drives Tm to its search
    # bound, with or without a load to absorb it: refused, never a wrong K1 and Tm
    wrong = open_loop(motor, times, voltages, states, np.random.default_rng(2))
    for load in (False, True):
        with pytest.raises(IdentificationError, match='time constant is not resolved'):
            identify_motor(wrong, command_timeout=1.0, load=load)


def test_a_known_drive_latency_is_given_to_the_fit_not_taken_for_tm():
    """Commands applied 0.5 ms after their stamps: unknown, Tm reads about 0.5 ms longer."""
    rng = np.random.default_rng(13)
    motor = MotorParameters(1.9, 0.012)
    applied = record(motor, rng, True, POSITION_NOISE)
    stamped = MotorRecord(applied.command_time - 5e-4, applied.voltage, applied.state_time,
                          applied.position)
    unknown = identify_motor(stamped)
    assert unknown.time_constant - motor.time_constant == pytest.approx(5e-4, rel=0.2)
    known = identify_motor(stamped, command_delay=5e-4)
    assert max(abs(e) for e in errors(known, motor)) < 1e-4


def test_uncertainty_and_error_scale_with_the_noise():
    motor = MotorParameters(1.7, 0.0184)
    quiet = identify_motor(record(motor, np.random.default_rng(3), noise=1e-6))
    noisy = identify_motor(record(motor, np.random.default_rng(3), noise=1e-4))
    assert noisy.gain_std > 50 * quiet.gain_std
    assert noisy.time_constant_std > 50 * quiet.time_constant_std
    assert max(abs(e) for e in errors(noisy, motor)) <= BOUND


def test_receipt_instants_on_one_clock_and_across_a_wall_clock_recorder():
    receipt = np.array([10.0001, 10.0011, 10.0021])
    assert list(receipt_instants(receipt, receipt - 1e-4, receipt - 1e-4)) == list(receipt)
    # simulated time recorded on the wall: a command answers the state received before it
    state_stamp, state_receipt = np.array([0.0, 0.001, 0.002]), np.array([50.0, 50.1, 50.2])
    found = receipt_instants([49.9, 50.05, 50.15, 50.3], state_receipt, state_stamp)
    assert np.isnan(found[0]) and list(found[1:]) == [0.0, 0.001, 0.002]


# cover-identify on bags -------------------------------------------------------------------

def identify_cli(folder, *args, capsys):
    """(exit status, stdout, stderr) of cover-identify in this process."""
    try:
        code = main([str(folder), *args])
    except SystemExit as exit:
        code = exit.code
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize('stamped, realtime', [(True, False), (True, True), (False, False),
                                               (False, True)],
                         ids=['stamped-simulated', 'stamped-realtime', 'float64-simulated',
                              'float64-realtime'])
def test_cover_identify_reads_stamped_and_float64_commands(tmp_path, capsys, stamped, realtime):
    rng = np.random.default_rng(21 + 2 * realtime + stamped)
    motor = draw_motor(rng)
    folder = write(tmp_path / 'bag', record(motor, rng, realtime, POSITION_NOISE), stamped,
                   simulated=not realtime)
    code, out, err = identify_cli(folder, '--json', capsys=capsys)
    assert code == 0 and err == '', err
    found = json.loads(out)
    assert set(found) == {'motor_gain', 'motor_time_constant', 'motor_gain_std',
                          'motor_time_constant_std', 'motor_residual_rms_rad',
                          'motor_fit_start_s', 'motor_fit_end_s', 'motor_samples',
                          'motor_commands', 'motor_clamped_commands', 'motor_load_voltage_v',
                          'motor_load_voltage_std_v'}
    assert abs(found['motor_gain'] / motor.gain - 1) <= BOUND, (motor, found)
    assert abs(found['motor_time_constant'] / motor.time_constant - 1) <= BOUND, (motor, found)
    code, table, _ = identify_cli(folder, capsys=capsys)
    snippet = yaml.safe_load(table.split('parameters: ')[1])
    assert snippet == pytest.approx({'motor_gain': found['motor_gain'],
                                     'motor_time_constant': found['motor_time_constant']},
                                    rel=1e-5)


@pytest.mark.parametrize('case, args, words', [
    ('no commands', ['--only', 'motor'], 'no voltage commands: the bag has no '
                                         '/cover/voltage_command messages'),
    ('no commands', [], 'nothing to identify: no tip deflection'),
    ('zero volts', [], 'no excitation: every cover/voltage_command is 0 V'),
    ('no motion', [], 'no motion: the hub moves 0 rad'),
    ('no states', [], 'no motion: the bag has no /joint_states messages'),
    ('bad voltage', ['--max-voltage', '-1'], 'argument --max-voltage: invalid positive value'),
    ('bad timeout', ['--command-timeout', 'nan'], 'argument --command-timeout: invalid'),
    ('bad delay', ['--command-delay', 'inf'], 'argument --command-delay: invalid finite'),
])
def test_unusable_bags_exit_2_with_one_line_saying_what_is_missing(tmp_path, capsys, case, args,
                                                                   words):
    t = np.arange(0.0, 0.3, PERIOD)
    position = np.full_like(t, 0.3)
    voltage = np.where(t < 0.1, 2.0, 0.0) if case in ('no motion', 'no states') else 0.0 * t
    rec = MotorRecord(t, voltage, t, position)
    if case == 'no states':
        rec = MotorRecord(t, voltage, t[:0], position[:0])
    folder = write(tmp_path / 'bag', rec)
    if case == 'no commands':
        folder = write(tmp_path / 'states', MotorRecord(t[:0], t[:0], t, position))
    code, _, err = identify_cli(folder, *args, capsys=capsys)
    assert code == 2
    assert words in err and len(err.strip().splitlines()) == 1, err


def test_a_motor_only_bag_gives_the_motor_and_a_mode_only_bag_still_the_mode(tmp_path, capsys):
    rng = np.random.default_rng(5)
    folder = write(tmp_path / 'bag', record(draw_motor(rng), rng))
    code, out, _ = identify_cli(folder, '--json', capsys=capsys)
    assert code == 0 and not any(k.startswith('mode_') for k in json.loads(out))
    code, _, err = identify_cli(folder, '--only', 'mode', capsys=capsys)
    assert code == 2 and 'no tip deflection' in err


def test_a_bag_with_both_gives_the_mode_and_the_motor_on_one_yaml_line(tmp_path, capsys):
    rng = np.random.default_rng(31)
    motor, mode = draw_motor(rng), Mode(30.0, 0.02, 0.3)
    recorded, tip = record_with_tip(motor, mode, rng, move=Move(spikes=0))
    folder = write(tmp_path / 'bag', recorded, tip=tip + rng.normal(0.0, 1e-6, tip.size))
    code, table, err = identify_cli(folder, capsys=capsys)
    assert code == 0 and err == '', err
    snippet = yaml.safe_load(table.split('parameters: ')[1])
    assert snippet == pytest.approx({'mode_frequency': 30.0, 'mode_damping': 0.02,
                                     'mode_lever': 0.3, 'motor_gain': motor.gain,
                                     'motor_time_constant': motor.time_constant}, rel=0.01)
    assert abs(snippet['motor_gain'] / motor.gain - 1) <= BOUND
    assert abs(snippet['motor_time_constant'] / motor.time_constant - 1) <= BOUND


def test_voltages_that_did_not_move_the_hub_leave_the_mode_and_a_warning(tmp_path, capsys):
    rng = np.random.default_rng(32)
    # the model's own motor: no correction still settling after the move
    recorded, tip = record_with_tip(MotorParameters(), Mode(30.0, 0.02, 0.3), rng,
                                    move=Move(spikes=0))
    zero = MotorRecord(recorded.command_time, np.zeros_like(recorded.voltage),
                       recorded.state_time, recorded.position)
    folder = write(tmp_path / 'zero', zero, tip=tip)
    code, out, err = identify_cli(folder, '--json', capsys=capsys)
    assert code == 0 and 'mode_frequency_hz' in json.loads(out)
    assert err == ('cover-identify: warning: motor not identified: no excitation: every '
                   'cover/voltage_command is 0 V\n')
    code, _, err = identify_cli(folder, '--only', 'motor', capsys=capsys)
    assert code == 2 and err.count('\n') == 1 and 'no excitation' in err


# perturbed input -------------------------------------------------------------------------

@st.composite
def perturbed(draw):
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    rec = record(draw_motor(rng), rng, draw(st.booleans()),
                 move=Move(hold=0.05, after=0.05, spikes=0))
    t, p, c, u = (np.array(a, float) for a in (rec.state_time, rec.position,
                                               rec.command_time, rec.voltage))
    n = t.size
    kind = draw(st.sampled_from(['drop', 'nan', 'duplicate', 'shuffle', 'still', 'random volts',
                                 'tiny', 'huge volts', 'late start']))
    if kind == 'drop':
        keep = rng.random(n) < draw(st.floats(0.0, 1.0))
        t, p = t[keep], p[keep]
    elif kind == 'nan':
        p[rng.integers(0, n, 5)] = np.nan
        u[rng.integers(0, u.size, 5)] = np.inf
    elif kind == 'duplicate':
        t[1::2] = t[::2][:t[1::2].size]
        c[1::3] = c[::3][:c[1::3].size]
    elif kind == 'shuffle':
        order = rng.permutation(n)
        t, p = t[order], p[order]
    elif kind == 'still':
        p = np.full(n, 1.0) + rng.normal(0.0, 1e-5, n)
    elif kind == 'random volts':
        u = rng.uniform(-30.0, 30.0, u.size)
    elif kind == 'tiny':
        k = draw(st.integers(0, 25))
        t, p, c, u = t[:k], p[:k], c[:k], u[:k]
    elif kind == 'huge volts':
        u = u * 1e6
    elif kind == 'late start':
        k = draw(st.integers(1, 30))
        c, u = c[-k:], u[-k:]
    return kind, MotorRecord(c, u, t, p)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(perturbed())
def test_perturbed_recordings_give_a_fit_or_a_clear_error(case):
    kind, rec = case
    try:
        found = identify_motor(rec)
    except IdentificationError as error:
        assert str(error) and '\n' not in str(error)
        if kind == 'still':
            assert 'no motion' in str(error)
        return
    assert math.isfinite(found.gain) and math.isfinite(found.time_constant)
    assert math.isfinite(found.gain_std) and found.gain > 0.0 and found.time_constant > 0.0


# bad input to cover-identify: one line, exit 2, never a traceback -------------------------

def raw_bag(folder, topics):
    """A bag of (topic, type, [CDR bytes]) as cover-record writes it, messages 1 ms apart."""
    bag = BagWriter(folder)
    for topic, msgtype, messages in topics:
        bag.add_topic(topic, msgtype, [])
        for k, data in enumerate(messages):
            bag.write(topic, int(EPOCH * 1e9) + k * 1_000_000, bytes(data))
    bag.close()
    return folder


def cdr(msgtype, **fields):
    return TYPESTORE.serialize_cdr(TYPESTORE.types[msgtype](**fields), msgtype)


def motor_bag(folder):
    """A small motor recording (its content does not matter where the bag is refused)."""
    rng = np.random.default_rng(40)
    return write(folder, record(draw_motor(rng), rng, move=Move(hold=0.05, after=0.05)))


@pytest.fixture(scope='module')
def both_bag(tmp_path_factory):
    """A recording of the motor and the mode (30 Hz), one move, and the truth."""
    rng = np.random.default_rng(31)
    motor, mode = draw_motor(rng), Mode(30.0, 0.02, 0.3)
    recorded, tip = record_with_tip(motor, mode, rng, move=Move(spikes=0))
    return recorded, tip + rng.normal(0.0, 1e-6, tip.size), motor, mode


def one_line(err):
    return len(err.splitlines()) == 1 and err.endswith('\n')


def test_a_bag_without_the_topics_says_what_it_holds(tmp_path, capsys):
    """rosbags reads every topic for an empty list of connections: a bag of other topics, or
    one recorded in a namespace and read without --namespace, ended in a KeyError."""
    hello = cdr('std_msgs/msg/String', data='hi')
    chatter = raw_bag(tmp_path / 'chatter', [('/chatter', 'std_msgs/msg/String', [hello])])
    code, _, err = identify_cli(chatter, capsys=capsys)
    assert code == 2 and one_line(err), err
    assert err.startswith('cover-identify: nothing to identify: no tip deflection') and \
        err.endswith('in the bag; it holds /chatter\n'), err
    state = cdr('sensor_msgs/msg/JointState', header=TYPESTORE.types['std_msgs/msg/Header'](
        stamp=TYPESTORE.types['builtin_interfaces/msg/Time'](sec=1, nanosec=0), frame_id=''),
        name=[JOINT], position=np.array([0.1]), velocity=np.array([]), effort=np.array([]))
    left = raw_bag(tmp_path / 'left', [('/left/joint_states', 'sensor_msgs/msg/JointState',
                                        [state] * 3)])
    for args in ([], ['--only', 'mode']):
        code, _, err = identify_cli(left, *args, capsys=capsys)
        assert code == 2 and one_line(err), err
        assert err.endswith('; it holds /left/joint_states (--namespace /left?)\n'), err
    code, _, err = identify_cli(motor_bag(tmp_path / 'bag'), '--namespace', 'right', capsys=capsys)
    assert code == 2 and one_line(err), err
    assert 'no right/cover/voltage_command messages' in err
    assert err.endswith('it holds /cover/voltage_command, /joint_states (--namespace /?)\n'), err


def test_non_finite_samples_are_dropped_from_the_mode_fit_as_from_the_motor_fit(
        both_bag, tmp_path, capsys):
    """A NaN deflection made the mode fit's residuals NaN (a scipy traceback), a NaN angle
    took the hub for still ("no motion"); dropped, the gaps are interpolated. --plot writes
    the figure once the mode is found."""
    recorded, tip, motor, mode = both_bag
    position, tip = np.array(recorded.position, float), tip.copy()
    position[50::89] = np.nan
    tip[::97] = np.nan
    folder = write(tmp_path / 'nan', MotorRecord(recorded.command_time, recorded.voltage,
                                                 recorded.state_time, position), tip=tip)
    figure = tmp_path / 'fit.png'
    code, table, err = identify_cli(folder, '--plot', str(figure), capsys=capsys)
    assert code == 0 and err == '', err
    snippet = yaml.safe_load(table.split('parameters: ')[1])
    assert snippet == pytest.approx({'mode_frequency': mode.frequency,
                                     'mode_damping': mode.damping, 'mode_lever': mode.lever,
                                     'motor_gain': motor.gain,
                                     'motor_time_constant': motor.time_constant}, rel=0.01)
    assert figure.stat().st_size > 0


def test_a_stray_stamp_is_named_and_the_motor_still_identified(both_bag, tmp_path, capsys):
    """One joint_states message stamped 0 (an unset header.stamp) in a wall-clock
    recording asked the mode fit for 1.7e12 samples: it ran out of memory (a traceback) or
    hung. The mode is now refused in one line naming the gap; the motor fit, which does not
    resample, still succeeds."""
    recorded, tip, motor, _ = both_bag
    state_time = np.array(recorded.state_time, float)
    state_time[300] = -EPOCH
    folder = write(tmp_path / 'stray', MotorRecord(recorded.command_time, recorded.voltage,
                                                   state_time, recorded.position), tip=tip)
    code, out, err = identify_cli(folder, '--json', capsys=capsys)
    assert code == 0 and one_line(err), err
    assert err.startswith('cover-identify: warning: mode not identified: ') and \
        'more than 10,000,000' in err and 'a gap of 1.7e+09 s after its stamp 0.000000000 s' \
        in err, err
    assert json.loads(out)['motor_gain'] == pytest.approx(motor.gain, rel=1e-3)
    code, _, err = identify_cli(folder, '--only', 'mode', capsys=capsys)
    assert code == 2 and one_line(err) and 'unset header.stamp' in err, err


@pytest.mark.parametrize('case, words', [
    ('bad cdr', 'message 1 of /joint_states is not a valid sensor_msgs/msg/JointState: '),
    ('wrong type', '/joint_states has type std_msgs/msg/Float64, expected '
                   'sensor_msgs/msg/JointState'),
    ('binary yaml', 'metadata.yaml is not UTF-8 text (byte 0x80 at offset 0)'),
    ('bad yaml', 'Could not load YAML from'),  # rosbags' message, its first line
    ('text yaml', 'Invalid bag metadata'),
    ('header only', 'its data is damaged or cut short (TypeError: '),
    ('header only file', 'its data is damaged or cut short (TypeError: '),
    ('no metadata', 'a bag that cover-record (or ros2 bag record) did not close has none'),
])
def test_a_damaged_bag_is_one_line_naming_what_is_wrong(tmp_path, capsys, case, words):
    """Each was a traceback (SerdeError, AttributeError, UnicodeDecodeError, TypeError), a
    seven-line YAML error, a Python TypeError's text or a message naming the folder for the
    missing metadata.yaml."""
    folder = tmp_path / 'bag'
    if case == 'bad cdr':
        raw_bag(folder, [('/joint_states', 'sensor_msgs/msg/JointState', [b'\0\1\0\0\1\2'])])
    elif case == 'wrong type':
        raw_bag(folder, [('/joint_states', 'std_msgs/msg/Float64',
                          [cdr('std_msgs/msg/Float64', data=1.0)])])
    else:
        motor_bag(folder)
    metadata, data = folder / 'metadata.yaml', next(folder.glob('*.mcap'))
    if case == 'binary yaml':
        metadata.write_bytes(bytes(range(128, 256)))
    elif case == 'bad yaml':
        metadata.write_text('a: [1\n')
    elif case == 'text yaml':
        metadata.write_text('hello\n')
    elif case.startswith('header only'):
        data.write_bytes(data.read_bytes()[:8])  # the MCAP magic alone
        folder = data if case.endswith('file') else folder
    elif case == 'no metadata':
        metadata.unlink()
        words = f'no {metadata}: {words}'
    code, _, err = identify_cli(folder, capsys=capsys)
    assert code == 2 and one_line(err), err
    assert err.startswith(f'cover-identify: cannot read the bag {folder}: ') and words in err, err


@pytest.mark.parametrize('plot, args, words', [
    ('/nonexistent/x.png', [], "cannot write '/nonexistent/x.png': No such file or directory"),
    ('{tmp}/d.png', [], '--plot {tmp}/d.png: is a directory'),
    ('{tmp}/x.foo', [], '--plot {tmp}/x.foo: the name must end in a format matplotlib writes'),
    ('{tmp}/x', [], '--plot {tmp}/x: the name must end in a format matplotlib writes'),
    ('', [], '--plot: empty file name'),
    ('{tmp}/x.png', ['--only', 'motor'], '--plot {tmp}/x.png is for the mode: not with --only '
                                         'motor'),
])
def test_a_plot_that_cannot_be_written_is_refused_before_the_bag_is_read(
        tmp_path, capsys, plot, args, words):
    """A missing folder, a directory or an unknown suffix were tracebacks after the whole
    fit; no suffix wrote plot + '.png'; '' and --only motor were ignored without a word. The
    bag does not exist here: the option is refused before it is read."""
    (tmp_path / 'd.png').mkdir()
    plot, words = plot.format(tmp=tmp_path), words.format(tmp=tmp_path)
    code, out, err = identify_cli(tmp_path / 'no bag', '--plot', plot, *args, capsys=capsys)
    assert code == 2 and out == '' and one_line(err), err
    assert err.startswith(f'cover-identify: error: {words}'), err
    assert sorted(p.name for p in tmp_path.iterdir()) == ['d.png']  # the try left nothing


def test_a_plot_without_a_mode_is_named_in_a_warning(tmp_path, capsys):
    figure = tmp_path / 'x.png'
    code, out, err = identify_cli(motor_bag(tmp_path / 'bag'), '--plot', str(figure),
                                  capsys=capsys)
    assert code == 0 and 'motor_gain' in out and not figure.exists()
    assert err.splitlines()[-1] == (f'cover-identify: warning: --plot {figure} not written: '
                                    f'the mode was not identified'), err


@pytest.mark.parametrize('args, message', [
    (['--move', '5'], 'error: --move 5: the record has 1 move (0)'),
    (['--move', '5', '--only', 'mode'], 'error: --move 5: the record has 1 move (0)'),
    (['--move', '-1'], 'error: argument --move: -1: moves are numbered from 0'),
    (['--move', '0', '--only', 'motor'], 'error: --move 0 is for the mode: not with --only motor'),
    (['--command-timeout', '1e-9'], "error: --command-timeout 1e-09: shorter than the commands' "
                                    'spacing (0.001 s median): the watchdog would cut each '
                                    'command to 0 V before the next'),
    (['--command-timeout', '1e-4', '--only', 'motor'], 'error: --command-timeout 0.0001: '
                                                       "shorter than the commands' spacing"),
    (['--max-voltage', '1e-300'], "error: argument --max-voltage: max_voltage 1e-300 V is below "
                                  "0.001 V: no drive's supply"),
])
def test_options_the_bag_rules_out_are_errors_before_any_fit(both_bag, tmp_path, capsys, args,
                                                             message):
    """A missing move was a warning and exit 0 beside the motor; a negative one was taken;
    a 1e-9 s watchdog was a scipy traceback, 1e-4 s a K1 10 times too large; a 1e-300 V
    supply hung the motor fit. Refused before the fits (the mode's takes a second)."""
    recorded, tip, _, _ = both_bag
    folder = write(tmp_path / 'bag', recorded, tip=tip)
    code, out, err = identify_cli(folder, *args, capsys=capsys)
    assert code == 2 and out == '' and one_line(err), err
    assert err.startswith(f'cover-identify: {message}'), err


def test_a_watchdog_shorter_than_the_commands_spacing_is_refused_by_the_fit_too():
    rng = np.random.default_rng(41)
    rec = record(draw_motor(rng), rng, move=Move(hold=0.05, after=0.05))
    with pytest.raises(ChoiceError, match=r"command_timeout 0.0005: shorter than the commands' "
                                          r'spacing \(0.001 s median\)'):
        identify_motor(rec, command_timeout=5e-4)
    assert identify_motor(rec, command_timeout=2e-3).gain > 0.0


def test_a_fit_whose_jacobian_overflows_is_refused_not_left_to_hang(monkeypatch):
    """Below the supply floor (lifted here), a 1e-300 V clamp overflowed J^T J, and pinv's
    SVD of it ran for minutes; now one clear error and no RuntimeWarning."""
    monkeypatch.setattr('cover_planner.identify_motor.MIN_VOLTAGE', 0.0)
    rng = np.random.default_rng(42)
    rec = record(draw_motor(rng), rng)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        with pytest.raises(IdentificationError, match='the motor fit is degenerate: its '
                                                      'Jacobian overflows'):
            identify_motor(rec, max_voltage=1e-300)
    assert not [w for w in caught if issubclass(w.category, RuntimeWarning)], caught
    with pytest.raises(IdentificationError, match='max_voltage 1e-300 V is below 0.001 V'):
        monkeypatch.undo()
        identify_motor(rec, max_voltage=1e-300)
