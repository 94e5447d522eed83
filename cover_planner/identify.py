"""Identify the cover's mode (frequency, damping, lever) from a recorded move; no ROS.

The model is interface.md's q'' + 2 zeta wn q' + wn^2 q = -L theta''. theta'' comes from
the measured hub angle by a fourth-order difference during the move (zero at rest, where
it would be noise only), and the deflection at the samples is its convolution with the
impulse response -L exp(-sigma t) sin(wd t) / wd: a second-order recursion. q is
linear in L (and a sensor offset), so those are solved by least squares inside every
evaluation (variable projection); wn and zeta are found on a grid fine enough for the
narrowest resonance (zeta 0.005), then all four are polished by nonlinear least squares,
whose covariance gives the uncertainties.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np
from scipy.optimize import least_squares
from scipy.interpolate import PchipInterpolator
from scipy.signal import lfilter

from cover_planner.vibration import Mode

#: a move is where the hub is further from rest than this fraction of the move, or than
#: this many standard deviations of the position noise
MOTION_FRACTION = 1e-4
NOISE_MULTIPLE = 5.0
#: either side of the move, theta'' is still taken from the data for this fraction of the
#: move's duration (its ends leave rest too slowly to be seen in the noise), at least 3 samples
MOTION_PAD = 0.1
#: free vibration needed after the move (two periods of the lowest mode of interest, 10 Hz)
MIN_FREE_S = 0.2
#: the recursion needs rest before the move
MIN_REST_S = 0.005
#: a deflection filled between samples further apart than this many periods is not fitted
#: (a stall of the publisher: a 30 ms gap is 1.5 cycles of a 50 Hz mode)
GAP_PERIODS = 1.5
#: most samples a record is resampled to (5.6 h at 500 Hz, 80 MB an array): a stamp far
#: from the others (one unset header.stamp, at 0) asked for 2e11 and ran out of memory
MAX_RECORD_SAMPLES = 10_000_000
#: moves are told from rest by the angle's change over this window
WINDOW_S = 0.01
#: ... by more than this (rad) at least, whatever the noise: a hold's frozen voltage lets the
#: hub creep (3.5e-8 rad/s in the demo's noise-free record), which a noise floor of 7e-14
#: rad took for one move from the first to the end, leaving no free vibration to fit
MOTION_FLOOR = 1e-6
#: theta_(k-2..k+2) -> theta''_k T^2, error O(T^4)
FOURTH_ORDER = np.array([-1.0, 16.0, -30.0, 16.0, -1.0]) / 12.0
#: search grid: relative frequency step (half the narrowest resonance) and damping levels
GRID_STEP = 0.0025
GRID_DAMPING = (0.005, 0.02, 0.08)
LOWEST_HZ = 1.0
#: the free decay alone decides wn and zeta when it gives zeta to this relative sigma (half
#: the 20 % the identification is held to), or wn to FREE_FREQUENCY_TRUST: the joint fit
#: carries the position noise that theta'' brings into its forced response (errors in
#: variables), which biased zeta by up to 48 % over 300 random draws and 60 % for heavily
#: damped 65-80 Hz modes with a short lever; the free decay has none of it
FREE_DECAY_TRUST = 0.1
FREE_FREQUENCY_TRUST = 0.005
#: the free decay is fitted from this fraction of the move's duration past its last sample
#: away from rest (at least FREE_MIN_OFFSET samples), with the forced response to the
#: theta'' left after that: nearer the end, theta'' is still tens of rad/s^2 (over 30 draws
#: of those modes zeta was up to 54 % off from 0 samples on, 9.5 % from 3, 5.8 % from 4)
FREE_OFFSET = 0.025
FREE_MIN_OFFSET = 4


#: where wn and zeta came from (Identification.fit): the free decay after the move alone, or
#: the whole record where that is too faint (a vibration-free move), with the bias that the
#: position noise in theta'' brings (doc/recording.md, Measured accuracy)
FREE_DECAY, WHOLE_RECORD = 'free_decay', 'whole_record'


class IdentificationError(ValueError):
    """The record cannot give the mode; the message says what is missing."""


class ChoiceError(IdentificationError):
    """A value the caller chose that the record rules out (a move it does not hold, a
    watchdog shorter than its commands' spacing): name is the parameter's, detail says why."""

    def __init__(self, name: str, value: float, detail: str) -> None:
        super().__init__(f'{name} {value:g}: {detail}')
        self.name, self.value, self.detail = name, value, detail


@dataclass(frozen=True)
class Record:
    """Hub angle (rad) and tip deflection (m) on one time base (s), uniformly sampled."""

    time: np.ndarray
    position: np.ndarray
    deflection: np.ndarray
    #: per sample, whether a deflection was measured near it (not filled across a gap);
    #: None: all were
    measured: Optional[np.ndarray] = None
    #: the same for the angle
    position_measured: Optional[np.ndarray] = None

    @property
    def period(self) -> float:
        return float(self.time[1] - self.time[0])

    def weights(self) -> np.ndarray:
        """1.0 where the deflection was measured, 0.0 where it was filled across a gap."""
        if self.measured is None:
            return np.ones(self.time.size)
        return self.measured.astype(float)


@dataclass(frozen=True)
class Identification:
    """The estimated mode, one-sigma uncertainties, and the fit it came from."""

    mode: Mode
    frequency_std: float
    damping_std: float
    lever_std: float
    offset: float
    residual_rms: float
    motion_start: float
    motion_end: float
    record: Record
    fitted: np.ndarray
    fit: str  # FREE_DECAY or WHOLE_RECORD

    def as_json(self) -> dict:
        return {'mode_frequency_hz': self.mode.frequency, 'mode_damping': self.mode.damping,
                'mode_lever_m': self.mode.lever,
                'mode_frequency_std_hz': self.frequency_std,
                'mode_damping_std': self.damping_std, 'mode_lever_std_m': self.lever_std,
                'deflection_offset_m': self.offset, 'residual_rms_m': self.residual_rms,
                'motion_start_s': self.motion_start, 'motion_end_s': self.motion_end,
                'samples': int(self.record.time.size), 'mode_fit': self.fit}

    def yaml_items(self) -> str:
        """The parameter file's mode entries (the planner and the sim take them)."""
        m = self.mode
        return (f'mode_frequency: {m.frequency:.6g}, mode_damping: {m.damping:.4g}, '
                f'mode_lever: {m.lever:.4g}')

    def yaml_snippet(self) -> str:
        """One line of YAML (a flow mapping) for the planner's and the sim's parameters."""
        return f'{{{self.yaml_items()}}}'


def resample(state_time, position, deflection_time, deflection) -> Record:
    """Both series on the deflection's time base made uniform (the sim stamps both alike,
    so this only fills gaps, also those of non-finite samples, which are dropped as the
    motor fit drops them): the deflection linearly, the angle by PCHIP (its theta'' stays
    smooth across a gap, and it does not swing past its neighbours at rest); the samples
    filled across a gap of more than GAP_PERIODS periods are marked as such (Record.measured,
    position_measured). Times from the first deflection sample."""
    state_time, position = _sorted_unique(state_time, position)
    deflection_time, deflection = _sorted_unique(deflection_time, deflection)
    if deflection_time.size < 3:
        raise IdentificationError('no tip deflection: fewer than 3 cover/tip_deflection samples')
    if state_time.size < 3:
        raise IdentificationError('no motion: fewer than 3 joint_states samples')
    begin = max(state_time[0], deflection_time[0])
    end = min(state_time[-1], deflection_time[-1])
    period = float(np.median(np.diff(deflection_time)))
    samples = (end - begin) / period
    if samples >= MAX_RECORD_SAMPLES:
        gap, name, after = max(_largest_gap(state_time, 'joint_states'),
                               _largest_gap(deflection_time, 'cover/tip_deflection'))
        raise IdentificationError(
            f'joint_states and cover/tip_deflection overlap for {end - begin:.6g} s, '
            f'{samples:.3g} samples of {period:.3g} s, more than {MAX_RECORD_SAMPLES:,}: '
            f'{name} has a gap of {gap:.6g} s after its stamp {after:.9f} s (a stamp far from '
            f'the others, such as an unset header.stamp?)')
    count = int(math.floor(samples + 1e-6)) + 1
    if count < 3:
        raise IdentificationError('no overlap between joint_states and cover/tip_deflection')
    t = begin + period * np.arange(count)
    return Record(t - begin, PchipInterpolator(state_time, position)(t),
                  np.interp(t, deflection_time, deflection),
                  _measured(t, deflection_time, GAP_PERIODS * period),
                  _measured(t, state_time, GAP_PERIODS * period))


def _measured(t: np.ndarray, sampled: np.ndarray, gap: float) -> np.ndarray:
    """Whether each instant of t lies between samples at most gap apart (or on one)."""
    after = np.clip(np.searchsorted(sampled, t), 1, sampled.size - 1)
    spacing = sampled[after] - sampled[after - 1]
    return (spacing <= gap) | (sampled[after] == t) | (sampled[after - 1] == t)


def _largest_gap(t: np.ndarray, name: str) -> tuple[float, str, float]:
    """(the longest time between consecutive stamps, name, the stamp it follows)."""
    gaps = np.diff(t)
    k = int(np.argmax(gaps))
    return float(gaps[k]), name, float(t[k])


def _sorted_unique(t, values) -> tuple[np.ndarray, np.ndarray]:
    """The finite samples in time order, one per instant: a NaN among them would make every
    residual NaN (a NaN angle took the hub for still)."""
    t, values = np.asarray(t, dtype=float), np.asarray(values, dtype=float)
    finite = np.isfinite(t) & np.isfinite(values)
    t, index = np.unique(t[finite], return_index=True)
    return t, values[finite][index]


def position_noise(position: np.ndarray) -> float:
    """Standard deviation of white position noise from the median second difference (robust
    to the move, which has far fewer samples than the rest around it)."""
    second = np.diff(position, 2)
    return float(1.4826 * np.median(np.abs(second - np.median(second))) / math.sqrt(6.0))


def motion_span(record: Record) -> tuple[int, int]:
    """Indices of the first and last samples where the hub is away from both rests."""
    tail = record.position[-max(3, record.time.size // 20):]
    start, final = np.median(record.position[:3]), np.median(tail)
    distance = abs(final - start)
    threshold = max(MOTION_FRACTION * distance, NOISE_MULTIPLE * position_noise(record.position))
    if not distance > threshold:
        raise IdentificationError('no motion: the hub does not move in joint_states')
    away_start = np.flatnonzero(np.abs(record.position - start) > threshold)
    away_final = np.flatnonzero(np.abs(record.position - final) > threshold)
    if away_start.size == 0 or away_final.size == 0:
        raise IdentificationError('no motion: the hub does not move in joint_states')
    return int(away_start[0]), int(away_final[-1])


def moves(record: Record) -> list[tuple[int, int]]:
    """Index spans of the moves: runs where the angle changes over WINDOW_S by more than
    the position noise allows, runs closer than that merged."""
    width = max(3, round(WINDOW_S / record.period))
    if record.time.size <= 2 * width:
        return []
    windows = np.lib.stride_tricks.sliding_window_view(record.position, width)
    threshold = max(2.0 * NOISE_MULTIPLE * position_noise(record.position), MOTION_FLOOR)
    changing = np.ptp(windows, axis=1) > threshold
    moving = np.zeros(record.time.size, bool)
    for offset in range(width):
        moving[offset:offset + changing.size] |= changing
    edges = np.flatnonzero(np.diff(np.concatenate(([0], moving.astype(np.int8), [0]))))
    spans: list[list[int]] = []
    for begin, end in zip(edges[::2], edges[1::2] - 1):
        if spans and begin - spans[-1][1] <= width:
            spans[-1][1] = int(end)
        else:
            spans.append([int(begin), int(end)])
    return [(b, e) for b, e in spans]


def one_move(record: Record, index: Optional[int] = None) -> tuple[Record, int]:
    """The part of the record around one move (from the end of the one before to the start
    of the one after) and that move's number: index, or by default the move that leaves the
    largest free vibration."""
    spans = moves(record)
    if not spans:
        raise IdentificationError('no motion: the hub does not move in joint_states')
    if index is None:
        after = [record.deflection[e:(spans[k + 1][0] if k + 1 < len(spans) else None)]
                 for k, (_, e) in enumerate(spans)]
        index = int(np.argmax([np.ptp(a) if a.size else 0.0 for a in after]))
    if not 0 <= index < len(spans):
        numbers = '0' if len(spans) == 1 else f'0-{len(spans) - 1}'
        raise ChoiceError('move', index, f'the record has {len(spans)} '
                                         f'move{"s" if len(spans) > 1 else ""} ({numbers})')
    begin = spans[index - 1][1] + 1 if index > 0 else 0
    end = spans[index + 1][0] if index + 1 < len(spans) else record.time.size
    part = slice(begin, end)
    return Record(record.time[part] - record.time[begin], record.position[part],
                  record.deflection[part],
                  None if record.measured is None else record.measured[part],
                  None if record.position_measured is None else
                  record.position_measured[part]), index


def excitation(record: Record, first: int, last: int) -> tuple[np.ndarray, int]:
    """theta'' (rad/s^2) at the samples by the fourth-order central difference within the
    move (padded), zero at rest, where a difference would be noise only; and the index of
    the first sample at rest after it."""
    acceleration = np.zeros_like(record.position)
    pad = max(3, int(MOTION_PAD * (last - first)))
    begin, end = max(first - pad, 2), min(last + pad, record.time.size - 3)
    window = np.lib.stride_tricks.sliding_window_view(record.position[begin - 2:end + 3], 5)
    acceleration[begin:end + 1] = window @ FOURTH_ORDER / record.period ** 2
    return acceleration, end + 1


def unit_response(acceleration: np.ndarray, period: float, natural: float,
                  damping: float) -> np.ndarray:
    """Deflection per metre of lever at the samples: -integral g(s) theta''(t - s) ds with
    g = exp(-sigma s) sin(wd s) / wd, by the trapezoid rule on the sampled g (a recursion)
    plus its Euler-Maclaurin term T^2/12 g'(0) theta''(t), so the error is O(T^4)."""
    sigma, damped = damping * natural, natural * math.sqrt(1.0 - damping * damping)
    decay, phase = math.exp(-sigma * period), damped * period
    numerator = [0.0, -period * decay * math.sin(phase) / damped]
    trapezoid = lfilter(numerator, [1.0, -2.0 * decay * math.cos(phase), decay * decay],
                        acceleration)
    return trapezoid - (period * period / 12.0) * acceleration


def _free(t: np.ndarray, natural: float, damping: float) -> np.ndarray:
    """exp(-sigma t) (cos wd t, sin wd t) as two columns."""
    envelope = np.exp(-damping * natural * t)
    phase = natural * math.sqrt(1.0 - damping * damping) * t
    return np.column_stack((envelope * np.cos(phase), envelope * np.sin(phase)))


class _Model:
    """q = L y + c during the move, q = L y + c + free vibration of its own after it.

    The free vibration's amplitude and phase after the move are fitted (a, b) rather than
    carried over from the response to a noisy theta'': the decay after the move is then a
    clean free-decay fit for wn and zeta, and the move's forced response fixes L.
    """

    def __init__(self, record: Record, acceleration: np.ndarray, rest_from: int,
                 free_from: int) -> None:
        self.record, self.acceleration, self.rest_from = record, acceleration, rest_from
        self.after = record.time[rest_from:] - record.time[rest_from]
        self.free_rows = slice(free_from, None)
        self.weights = record.weights()
        # where the angle was filled across a gap during the move, theta'' there is a guess:
        # the response after the gap carries a free vibration of its own
        self.gap_ends = _gap_ends(record.position_measured, int(np.flatnonzero(
            acceleration)[0]) if np.any(acceleration) else rest_from, rest_from)

    def measured(self, rows: slice) -> int:
        """How many of the rows were measured."""
        return int(np.count_nonzero(self.weights[rows]))

    def basis(self, natural: float, damping: float) -> np.ndarray:
        """Columns y, 1, the free vibration after the move (2) and before it (2): a record
        may begin with the cover still ringing from an earlier move."""
        n, k = self.record.time.size, self.rest_from
        columns = np.zeros((n, 6 + 2 * len(self.gap_ends)))
        columns[:, 0] = unit_response(self.acceleration, self.record.period, natural, damping)
        columns[:, 1] = 1.0
        columns[k:, 2:4] = _free(self.after, natural, damping)
        columns[:, 4:6] = _free(self.record.time, natural, damping)
        columns[k:, 4:6] = 0.0  # after the move, columns 2-3 carry all free vibration
        for index, end in enumerate(self.gap_ends):
            columns[end:k, 6 + 2 * index:8 + 2 * index] = _free(
                self.record.time[end:k] - self.record.time[end], natural, damping)
        return columns

    def free_basis(self, natural: float, damping: float) -> np.ndarray:
        """Columns for the free decay's rows: the response to the theta'' left in them (from
        rest at their start), 1 and the vibration from their start (2)."""
        k = self.free_rows.start
        columns = np.empty((self.record.time.size - k, 4))
        columns[:, 0] = unit_response(self.acceleration[k:], self.record.period, natural,
                                      damping)
        columns[:, 1] = 1.0
        columns[:, 2:4] = _free(self.record.time[k:] - self.record.time[k], natural, damping)
        return columns

    def residuals(self, natural: float, damping: float, free: bool = False
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Residuals of the least-squares linear coefficients (L, c, a, b) over the whole
        record, or over the free decay's rows, the coefficients and their covariance up to
        the residual variance."""
        rows = self.free_rows if free else slice(None)
        # rows filled across a gap in the samples weigh nothing
        weight = self.weights[rows]
        basis = (self.free_basis if free else self.basis)(natural, damping) * weight[:, None]
        target = self.record.deflection[rows] * weight
        coefficients = np.linalg.lstsq(basis, target, rcond=None)[0]
        return (basis @ coefficients - target, coefficients, np.linalg.pinv(basis.T @ basis))

    def ssr(self, natural: float, damping: float) -> float:
        return float(np.sum(self.residuals(natural, damping)[0] ** 2))


def _gap_ends(measured: Optional[np.ndarray], first: int, rest_from: int) -> list:
    """The first measured samples after each gap in measured within [first, rest_from)."""
    if measured is None:
        return []
    inside = measured[first:rest_from]
    return [first + int(k) + 1 for k in np.flatnonzero(~inside[:-1] & inside[1:])]


def _polish(model: _Model, natural: float, damping: float, free: bool = False
            ) -> tuple[np.ndarray, np.ndarray]:
    """(wn, zeta) and their covariance, by nonlinear least squares over the record (or the
    free decay) with the linear coefficients projected out."""
    rows = model.free_rows if free else slice(None)
    spread = max(float(np.std(model.record.deflection[rows][model.weights[rows] > 0.0])),
                 1e-15)
    fit = least_squares(lambda p: model.residuals(p[0], p[1], free)[0] / spread,
                        [natural, damping], bounds=([0.0, 0.0], [np.inf, 0.999]),
                        x_scale=[natural, max(damping, 1e-3)], method='trf')
    count = model.measured(rows)
    variance = 2.0 * fit.cost / max(count - 2 - (4 if free else 6), 1)
    return fit.x, covariance(fit.jac, variance, 'mode')


def covariance(jacobian: np.ndarray, variance: float, part: str) -> np.ndarray:
    """pinv(J^T J) variance, the parameters' covariance from a least-squares fit; an
    IdentificationError when J^T J overflows: pinv's SVD does not return on an inf or NaN
    (a 1e-300 V supply hung the motor fit there)."""
    with np.errstate(over='ignore', invalid='ignore'):
        product = jacobian.T @ jacobian
    if not np.all(np.isfinite(product)):
        raise IdentificationError(f'the {part} fit is degenerate: its Jacobian overflows '
                                  f'(no finite uncertainty)')
    return np.linalg.pinv(product) * variance


def _lever_slope(model: _Model, natural: float, damping: float) -> np.ndarray:
    """d L / d (wn, zeta) by central differences: L's share of their uncertainty."""
    slope = np.empty(2)
    for k, step in enumerate((1e-6 * natural, 1e-6 * max(damping, 1e-3))):
        shift = np.array([natural, damping])
        shift[k] += step
        above = model.residuals(*shift)[1][0]
        shift[k] -= 2.0 * step
        slope[k] = (above - model.residuals(*shift)[1][0]) / (2.0 * step)
    return slope


def _grid_start(model: _Model) -> tuple[float, float]:
    """(wn, zeta) of the least residual over the grid."""
    highest = 0.2 / model.record.period  # five samples per period at least
    naturals = 2.0 * math.pi * LOWEST_HZ * np.exp(
        np.arange(0.0, math.log(highest / LOWEST_HZ), GRID_STEP))
    return min(((natural, damping) for damping in GRID_DAMPING for natural in naturals),
               key=lambda p: model.ssr(*p))


def _mode_estimate(model: _Model) -> tuple[np.ndarray, np.ndarray, str]:
    """(wn, zeta), their covariance and where they came from: the free decay, which the
    position noise in theta'' does not reach, where it is clear; else (a vibration-free move)
    the joint fit of the whole record."""
    joint, covariance = _polish(model, *_grid_start(model))
    free, free_covariance = _polish(model, *joint, free=True)
    free_std = np.sqrt(np.abs(np.diag(free_covariance)))
    if free_std[1] < FREE_DECAY_TRUST * free[1] or free_std[0] < FREE_FREQUENCY_TRUST * free[0]:
        return free, free_covariance, FREE_DECAY
    return joint, covariance, WHOLE_RECORD


def identify(record: Record) -> Identification:
    """Fit frequency, damping and lever (and a deflection offset) to the whole record."""
    first, last = motion_span(record)
    motion_start, motion_end = float(record.time[first]), float(record.time[last])
    if motion_start < MIN_REST_S:
        raise IdentificationError('the record starts during the motion: joint_states must '
                                  'begin at rest before the move')
    after = record.time[-1] - motion_end
    if after < MIN_FREE_S:
        raise IdentificationError(f'too short a record after the move: {after:.3f} s of '
                                  f'free vibration, at least {MIN_FREE_S} s needed')
    free_from = last + max(FREE_MIN_OFFSET, int(FREE_OFFSET * (last - first)))
    model = _Model(record, *excitation(record, first, last), free_from)
    measured = model.measured(model.free_rows) * record.period
    if measured < 0.5 * MIN_FREE_S:
        raise IdentificationError(f'too few samples of the free vibration: {measured:.3f} s '
                                  f'of it measured outside gaps in cover/tip_deflection, at '
                                  f'least {0.5 * MIN_FREE_S} s needed')
    (natural, damping), covariance, fit = _mode_estimate(model)
    std = np.sqrt(np.abs(np.diag(covariance)))
    misfit, (lever, offset, *_), linear = model.residuals(natural, damping)
    variance = float(misfit @ misfit) / max(model.measured(slice(None)) - 8, 1)
    slope = _lever_slope(model, natural, damping)
    lever_variance = linear[0, 0] * variance + float(slope @ covariance @ slope)
    if lever <= 0.0:
        raise IdentificationError('the deflection does not follow the hub: the fitted lever '
                                  f'is {lever:.3g} m; check the sign of cover/tip_deflection')
    return Identification(Mode(natural / (2.0 * math.pi), damping, lever),
                          std[0] / (2.0 * math.pi), std[1],
                          math.sqrt(lever_variance), offset, math.sqrt(variance),
                          motion_start, motion_end, record, misfit + record.deflection, fit)
