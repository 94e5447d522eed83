"""cover_planner.identify against an independent oracle (scipy lsim of the mode), modes drawn
at random over 10-80 Hz, zeta 0.005-0.1, L 0.1-0.5 m, with position and deflection noise."""
import secrets

import numpy as np
import pytest

from cover_planner.identify import FREE_DECAY, WHOLE_RECORD, ChoiceError, IdentificationError, \
    Record, identify, moves, one_move, resample
from cover_planner.vibration import Mode
from cover_sim.synthetic_motor import Move, draw_motor, record_with_tip
from cover_sim.synthetic_move import BOUNDS, DEFLECTION_NOISE, PERIOD, POSITION_NOISE, \
    draw_mode, move

# exhaustive searches of the pure core: `-m "not ros and not slow"` leaves them out
pytestmark = pytest.mark.slow


def relative_errors(estimate, frequency, damping, lever):
    m = estimate.mode
    return m.frequency / frequency - 1.0, m.damping / damping - 1.0, m.lever / lever - 1.0


def assert_within_bounds(found, truth, detail):
    """found (Hz, zeta, m) within BOUNDS of the truth, each of the three."""
    for name, value, true, bound in zip(('frequency', 'damping', 'lever'), found, truth, BOUNDS):
        assert abs(value / true - 1.0) <= bound, f'{name}: {detail}'


def json_mode(found: dict) -> tuple[float, float, float]:
    """(Hz, zeta, m) from cover-identify's --json (Identification.as_json)."""
    return found['mode_frequency_hz'], found['mode_damping'], found['mode_lever_m']


def assert_within_issue_bounds(seed):
    rng = np.random.default_rng(seed)
    truth = draw_mode(rng)
    estimate = identify(Record(*move(*truth, rng, POSITION_NOISE, DEFLECTION_NOISE)))
    m = estimate.mode
    assert_within_bounds((m.frequency, m.damping, m.lever), truth,
                         f'seed {seed}, mode {truth}, estimate {m}')


@pytest.mark.parametrize('draw', range(12))
def test_random_modes_with_noise_within_issue_bounds(draw):
    assert_within_issue_bounds(secrets.randbits(32))


@pytest.mark.parametrize('seed', [98, 158908314, 188451157, 1105696238])
def test_heavily_damped_high_modes_with_a_short_lever(seed):
    """76.06 Hz, zeta 0.064, L 0.129; 78.03 Hz, zeta 0.075, L 0.152; 77.16 Hz, zeta 0.075,
    L 0.161 (drawn in CI runs of test_record): the joint fit's frequency was 1.15 % and
    1.08 % high and 2.3 % low, its damping 22 % high in the third (theta'' noise in its
    forced response); the free decay gives both, its damping uncertain by just over 5 %.
    72.40 Hz, zeta 0.076, L 0.104 (drawn in CI): the joint fit's damping was 38 % high, 3.2
    sigmas of the free decay's (then from 20 samples later), whose sigma was 7 %."""
    assert_within_issue_bounds(seed)


@pytest.mark.parametrize('seed', [98, 158908314, 188451157, 1105696238])
def test_the_levers_uncertainty_covers_its_error_on_heavily_damped_high_modes(seed):
    """The lever's sigma carries the share of the frequency's and damping's uncertainty; on
    its own linear fit the errors were 3.7-14.5 of it in these draws (78.03 Hz: 0.084 % for
    an error of 1.2 %)."""
    rng = np.random.default_rng(seed)
    truth = draw_mode(rng)
    estimate = identify(Record(*move(*truth, rng, POSITION_NOISE, DEFLECTION_NOISE)))
    error = abs(estimate.mode.lever - truth[2])
    assert error <= 3.0 * estimate.lever_std, (seed, truth, estimate.mode, estimate.lever_std)


def test_noise_free_record_gives_the_mode_to_the_oracle_precision():
    # a second-difference theta'' would be (wn T)^2 / 12 = 1.2 % off in the lever here; the
    # fourth-order one leaves only the jerk steps at the phase boundaries
    rng = np.random.default_rng(3)
    truth = (61.0, 0.01, 0.3)
    errors = relative_errors(identify(Record(*move(*truth, rng))), *truth)
    assert max(abs(e) for e in errors) < 1e-3


def test_uncertainty_scales_with_noise():
    truth = (30.0, 0.03, 0.25)
    quiet = identify(Record(*move(*truth, np.random.default_rng(1), 1e-7, 1e-8)))
    noisy = identify(Record(*move(*truth, np.random.default_rng(1), 1e-6, 1e-7)))
    assert noisy.frequency_std > 5 * quiet.frequency_std
    assert noisy.lever_std > 5 * quiet.lever_std
    assert noisy.residual_rms > 5 * quiet.residual_rms


def test_sensor_offset_is_fitted_not_mistaken_for_the_mode():
    truth = (40.0, 0.02, 0.2)
    t, theta, q = move(*truth, np.random.default_rng(2))
    estimate = identify(Record(t, theta, q + 3e-5))
    assert estimate.offset == pytest.approx(3e-5, rel=1e-3)
    assert max(abs(e) for e in relative_errors(estimate, *truth)) < 1e-3


def test_resample_fills_a_gap_and_keeps_the_mode():
    truth = (25.0, 0.02, 0.3)
    t, theta, q = move(*truth, np.random.default_rng(4))
    keep = np.ones(t.size, bool)
    keep[600:605] = False  # five lost deflection samples during the free vibration
    record = resample(t, theta, t[keep], q[keep])
    assert record.time.size == t.size
    assert np.allclose(np.diff(record.time), PERIOD)
    assert abs(identify(record).mode.frequency / 25.0 - 1.0) < 1e-3


def test_non_finite_samples_are_dropped_and_their_gaps_filled():
    """A NaN deflection made every residual NaN (scipy refused the fit), a NaN angle made
    the hub look still (no motion): dropped as the motor fit drops them."""
    truth = (25.0, 0.02, 0.3)
    t, theta, q = move(*truth, np.random.default_rng(4))
    theta, q = theta.copy(), q.copy()
    theta[50::97], q[40::89] = np.nan, np.inf
    record = resample(t, theta, t, q)
    assert record.time.size == t.size
    assert np.all(np.isfinite(record.position)) and np.all(np.isfinite(record.deflection))
    assert max(abs(e) for e in relative_errors(identify(record), *truth)) < 1e-3


@pytest.mark.parametrize('truth', [(30.0, 0.02, 0.3), (61.0, 0.01, 0.25)])
def test_a_vibration_free_move_is_fitted_whole_and_says_so(truth):
    """A move planned for the mode leaves no free decay to fit alone, and the result says
    that its mode came from the whole record, which carries the position noise in theta''
    (here 0.31 % and 6.1 % off in frequency, 1.1 % and 39 % in damping); a rigid move of the
    same cover is fitted on its free decay, within the bounds."""
    rng = np.random.default_rng(11)
    quiet = identify(Record(*move(*truth, rng, POSITION_NOISE, DEFLECTION_NOISE, aware=True)))
    ringing = identify(Record(*move(*truth, rng, POSITION_NOISE, DEFLECTION_NOISE)))
    assert (quiet.fit, ringing.fit) == (WHOLE_RECORD, FREE_DECAY)
    assert (quiet.as_json()['mode_fit'], ringing.as_json()['mode_fit']) == \
        ('whole_record', 'free_decay')
    m = ringing.mode
    assert_within_bounds((m.frequency, m.damping, m.lever), truth, m)


def test_json_and_yaml_carry_the_estimate_in_si():
    estimate = identify(Record(*move(20.0, 0.05, 0.4, np.random.default_rng(5))))
    data = estimate.as_json()
    assert {'mode_frequency_hz', 'mode_damping', 'mode_lever_m'} <= set(data)
    assert data['mode_frequency_hz'] == estimate.mode.frequency
    import yaml
    assert yaml.safe_load(estimate.yaml_snippet()) == pytest.approx(
        {'mode_frequency': 20.0, 'mode_damping': 0.05, 'mode_lever': 0.4}, rel=1e-3)


@pytest.mark.parametrize('case, words', [
    ('no motion', 'no motion'),
    ('short', 'too short a record after the move'),
    ('moving at start', 'starts during the motion'),
    ('no deflection', 'no tip deflection'),
])
def test_unusable_records_say_what_is_missing(case, words):
    t, theta, q = move(30.0, 0.02, 0.3, np.random.default_rng(6))
    if case == 'no motion':
        theta = np.full_like(theta, 0.5)
    elif case == 'short':
        t, theta, q = t[:300], theta[:300], q[:300]
    elif case == 'moving at start':
        t, theta, q = t[100:], theta[100:], q[100:]
    with pytest.raises(IdentificationError, match=words):
        if case == 'no deflection':
            resample(t, theta, t[:1], q[:1])
        else:
            identify(resample(t, theta, t, q))


def there_and_back(truth, shift=800):
    """Open, then close from 0.8 s on while the cover still rings: by superposition the
    close is the open's response negated and delayed."""
    t, theta, q = move(*truth, np.random.default_rng(9), after=1.5)
    delayed = lambda x: np.concatenate((np.full(shift, x[0]), x[:-shift]))  # noqa: E731
    return Record(t, theta - (delayed(theta) - theta[0]), q - delayed(q))


def test_a_bag_with_two_moves_gives_the_mode_from_either():
    truth = (35.0, 0.01, 0.25)
    record = there_and_back(truth)
    assert len(moves(record)) == 2
    for index in (0, 1):
        part, chosen = one_move(record, index)
        assert chosen == index
        errors = relative_errors(identify(part), *truth)
        assert max(abs(e) for e in errors) < 1e-3, (index, errors)
    with pytest.raises(ChoiceError, match=r'^move 2: the record has 2 moves \(0-1\)$'):
        one_move(record, 2)
    part, _ = one_move(record, 0)
    with pytest.raises(ChoiceError, match=r'^move -1: the record has 1 move \(0\)$') as caught:
        one_move(part, -1)
    assert (caught.value.name, caught.value.value) == ('move', -1)


def test_a_hold_that_creeps_is_rest_between_moves_in_a_noise_free_record():
    """A frozen hold voltage lets the hub creep (3.5e-8 rad/s in the demo's record); with no
    noise to set the threshold, the demo's four moves were read as one, and no mode was
    found. Two moves, each told apart from the creeping rests around them."""
    time = np.arange(0.0, 2.0, 1e-3)

    def quintic(t0):
        s = np.clip((time - t0) / 0.2, 0.0, 1.0)
        return s ** 3 * (10.0 - 15.0 * s + 6.0 * s * s)

    position = quintic(0.2) - quintic(1.2) + 3.5e-8 * time
    spans = moves(Record(time, position, np.zeros_like(time)))
    assert len(spans) == 2, spans
    for (first, last), start in zip(spans, (0.2, 1.2)):
        assert start - 0.02 <= time[first] <= start and start + 0.2 <= time[last] <= start + 0.22


@pytest.mark.parametrize('seed', [0, 12, 13, 14, 20, 28])
def test_a_record_with_stalls_gives_the_mode_within_bounds(seed):
    """A closed-loop record in realtime-like timing (cover_sim.synthetic_motor: 60 us jitter
    and 1-10 stalls of 5-50 ms, a random motor and mode): filled linearly across the stalls,
    the mode came out up to 163 % off in damping and 100 % in lever, 24 of 37 draws out of
    bounds. The samples filled across a gap are not fitted, the angle is filled shape-
    preservingly (PCHIP), and the response after a gap within the move carries a free
    vibration of its own: 1 of 40 draws out of bounds (1.26 % in frequency), these six
    within 3.7 %."""
    rng = np.random.default_rng(seed)
    motor, truth = draw_motor(rng), draw_mode(rng)
    recorded, tip = record_with_tip(motor, Mode(*truth), rng, realtime=True,
                                    move=Move(spikes=0, after=0.6))
    assert np.sum(np.diff(recorded.state_time) > 4e-3) >= 1  # it stalled
    tip = tip + rng.normal(0.0, DEFLECTION_NOISE, tip.size)
    # move 0: the record's end, where commands stop and the hub drifts, counts as a move
    record, _ = one_move(resample(recorded.state_time, recorded.position,
                                  recorded.state_time, tip), 0)
    estimate = identify(record)
    assert_within_bounds((estimate.mode.frequency, estimate.mode.damping, estimate.mode.lever),
                         truth, f'seed {seed}: {estimate.mode} for {truth}')
