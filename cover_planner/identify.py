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

import numpy as np
from scipy.optimize import least_squares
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
#: theta_(k-2..k+2) -> theta''_k T^2, error O(T^4)
FOURTH_ORDER = np.array([-1.0, 16.0, -30.0, 16.0, -1.0]) / 12.0
#: search grid: relative frequency step (half the narrowest resonance) and damping levels
GRID_STEP = 0.0025
GRID_DAMPING = (0.005, 0.02, 0.08)
LOWEST_HZ = 1.0


class IdentificationError(ValueError):
    """The record cannot give the mode; the message says what is missing."""


@dataclass(frozen=True)
class Record:
    """Hub angle (rad) and tip deflection (m) on one time base (s), uniformly sampled."""

    time: np.ndarray
    position: np.ndarray
    deflection: np.ndarray

    @property
    def period(self) -> float:
        return float(self.time[1] - self.time[0])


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

    def as_json(self) -> dict:
        return {'mode_frequency_hz': self.mode.frequency, 'mode_damping': self.mode.damping,
                'mode_lever_m': self.mode.lever,
                'mode_frequency_std_hz': self.frequency_std,
                'mode_damping_std': self.damping_std, 'mode_lever_std_m': self.lever_std,
                'deflection_offset_m': self.offset, 'residual_rms_m': self.residual_rms,
                'motion_start_s': self.motion_start, 'motion_end_s': self.motion_end,
                'samples': int(self.record.time.size)}

    def yaml_snippet(self) -> str:
        """One line of YAML (a flow mapping) for the planner's and the sim's parameters."""
        m = self.mode
        return (f'{{mode_frequency: {m.frequency:.6g}, mode_damping: {m.damping:.4g}, '
                f'mode_lever: {m.lever:.4g}}}')


def resample(state_time, position, deflection_time, deflection) -> Record:
    """Both series on the deflection's time base made uniform (the sim stamps both alike,
    so this only fills gaps); times from the first deflection sample."""
    state_time, position = _sorted_unique(state_time, position)
    deflection_time, deflection = _sorted_unique(deflection_time, deflection)
    if deflection_time.size < 3:
        raise IdentificationError('no tip deflection: fewer than 3 cover/tip_deflection samples')
    if state_time.size < 3:
        raise IdentificationError('no motion: fewer than 3 joint_states samples')
    begin = max(state_time[0], deflection_time[0])
    end = min(state_time[-1], deflection_time[-1])
    period = float(np.median(np.diff(deflection_time)))
    count = int(math.floor((end - begin) / period + 1e-6)) + 1
    if count < 3:
        raise IdentificationError('no overlap between joint_states and cover/tip_deflection')
    t = begin + period * np.arange(count)
    return Record(t - begin, np.interp(t, state_time, position),
                  np.interp(t, deflection_time, deflection))


def _sorted_unique(t, values) -> tuple[np.ndarray, np.ndarray]:
    t, index = np.unique(np.asarray(t, dtype=float), return_index=True)
    return t, np.asarray(values, dtype=float)[index]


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


def excitation(record: Record, first: int, last: int) -> np.ndarray:
    """theta'' (rad/s^2) at the samples by the fourth-order central difference within the
    move (padded), zero at rest, where a difference would be noise only."""
    acceleration = np.zeros_like(record.position)
    pad = max(3, int(MOTION_PAD * (last - first)))
    begin, end = max(first - pad, 2), min(last + pad, record.time.size - 3)
    window = np.lib.stride_tricks.sliding_window_view(record.position[begin - 2:end + 3], 5)
    acceleration[begin:end + 1] = window @ FOURTH_ORDER / record.period ** 2
    return acceleration


def unit_response(acceleration: np.ndarray, period: float, natural: float,
                  damping: float) -> np.ndarray:
    """Deflection per metre of lever at the samples: -integral g(s) theta''(t - s) ds with
    g = exp(-sigma s) sin(wd s) / wd, by the trapezoid rule on the sampled g (a recursion)
    plus its Euler-Maclaurin term T^2/12 g'(0) theta''(t), so the error is O(T^4)."""
    sigma = damping * natural
    damped = natural * math.sqrt(1.0 - damping * damping)
    decay = math.exp(-sigma * period)
    phase = damped * period
    numerator = [0.0, -period * decay * math.sin(phase) / damped]
    trapezoid = lfilter(numerator, [1.0, -2.0 * decay * math.cos(phase), decay * decay],
                        acceleration)
    return trapezoid - (period * period / 12.0) * acceleration


def _linear_fit(response: np.ndarray, deflection: np.ndarray) -> tuple[tuple[float, float],
                                                                        float]:
    """(lever, offset) and the sum of squared residuals of q = L y + c (normal equations)."""
    n = response.size
    sy, sq = response.sum(), deflection.sum()
    syy, syq, sqq = response @ response, response @ deflection, deflection @ deflection
    det = n * syy - sy * sy
    if not det > 0.0:
        return (0.0, sq / n), sqq - sq * sq / n
    lever = (n * syq - sy * sq) / det
    offset = (sq - lever * sy) / n
    ssr = sqq - lever * syq - offset * sq
    return (lever, offset), float(ssr)


def _grid_start(record: Record, impulses: np.ndarray) -> tuple[float, float]:
    """(wn, zeta) of the least residual over the grid."""
    highest = 0.2 / record.period  # five samples per period at least
    naturals = 2.0 * math.pi * LOWEST_HZ * np.exp(
        np.arange(0.0, math.log(highest / LOWEST_HZ), GRID_STEP))
    best = (math.inf, 0.0, 0.0)
    for damping in GRID_DAMPING:
        for natural in naturals:
            ssr = _linear_fit(unit_response(impulses, record.period, natural, damping),
                              record.deflection)[1]
            if ssr < best[0]:
                best = (ssr, natural, damping)
    return best[1], best[2]


def identify(record: Record) -> Identification:
    """Fit frequency, damping and lever (and a deflection offset) to the whole record."""
    first, last = motion_span(record)
    motion_start, motion_end = float(record.time[first]), float(record.time[last])
    if motion_start < MIN_REST_S:
        raise IdentificationError('the record starts during the motion: joint_states must '
                                  'begin at rest before the move')
    free = record.time[-1] - motion_end
    if free < MIN_FREE_S:
        raise IdentificationError(f'too short a record after the move: {free:.3f} s of '
                                  f'free vibration, at least {MIN_FREE_S} s needed')
    impulses = excitation(record, first, last)
    natural, damping = _grid_start(record, impulses)
    lever, offset = _linear_fit(unit_response(impulses, record.period, natural, damping),
                                record.deflection)[0]
    # residuals in units of the deflection's spread, parameters near 1: the solver's
    # tolerances then mean the same for a 1 um and a 1 mm record
    scale = max(abs(lever), 1e-12)
    spread = max(float(np.std(record.deflection)), 1e-15)

    def residuals(p: np.ndarray) -> np.ndarray:
        y = unit_response(impulses, record.period, p[0], p[1])
        return (p[2] * scale * y + p[3] * scale - record.deflection) / spread

    fit = least_squares(residuals, [natural, damping, lever / scale, offset / scale],
                        bounds=([0.0, 0.0, -np.inf, -np.inf], [np.inf, 0.999, np.inf, np.inf]),
                        x_scale=[natural, max(damping, 1e-3), 1.0, 1.0], method='trf')
    natural, damping, lever, offset = fit.x * [1.0, 1.0, scale, scale]
    dof = max(record.time.size - 4, 1)
    variance = 2.0 * fit.cost / dof
    covariance = np.linalg.pinv(fit.jac.T @ fit.jac) * variance
    std = np.sqrt(np.abs(np.diag(covariance))) * [1.0, 1.0, scale, scale]
    variance *= spread ** 2
    if lever < 0.0:
        raise IdentificationError('the deflection does not follow the hub: the fitted lever '
                                  f'is negative ({lever:.3g} m); check the sign of '
                                  'cover/tip_deflection')
    fitted = residuals(fit.x) * spread + record.deflection
    return Identification(Mode(natural / (2.0 * math.pi), damping, lever),
                          std[0] / (2.0 * math.pi), std[1], std[2], offset,
                          math.sqrt(variance), motion_start, motion_end, record, fitted)
