"""The cover's first bending mode (interface.md, "Flexible cover"), excited by the hub:

    q'' + 2 zeta wn q' + wn^2 q = -L theta''

Pure Python; no ROS. The sim integrates it, the planner plans against it.
"""
from __future__ import annotations

import cmath
import math
from dataclasses import dataclass
from functools import cached_property
from typing import Callable, Optional, Sequence

from cover_planner.phase import taylor_shift

#: interface.md's defaults
DEFAULT_DAMPING = 0.02
DEFAULT_LEVER = 0.3
DEFAULT_MAX_RESIDUAL = 5e-6
DEFAULT_FREQUENCY_TOLERANCE = 0.1


@dataclass(frozen=True)
class Mode:
    """Natural frequency (Hz), damping ratio zeta and effective lever L (m) of the mode."""

    frequency: float
    damping: float = DEFAULT_DAMPING
    lever: float = DEFAULT_LEVER

    def __post_init__(self) -> None:
        if not (math.isfinite(self.frequency) and self.frequency > 0.0):
            raise ValueError(f'mode frequency must be finite and > 0 Hz, got {self.frequency!r}')
        if not (math.isfinite(self.damping) and 0.0 <= self.damping < 1.0):
            raise ValueError(f'mode damping must be in [0, 1), got {self.damping!r}')
        if not (math.isfinite(self.lever) and self.lever > 0.0):
            raise ValueError(f'mode lever must be finite and > 0 m, got {self.lever!r}')

    @property
    def natural_frequency(self) -> float:
        """wn (rad/s)."""
        return 2.0 * math.pi * self.frequency

    @property
    def damped_frequency(self) -> float:
        """wd = wn sqrt(1 - zeta^2) (rad/s)."""
        return self.natural_frequency * math.sqrt(1.0 - self.damping**2)

    def scaled(self, factor: float) -> 'Mode':
        """The same mode at factor times the frequency (a point of a tolerance band)."""
        return Mode(self.frequency * factor, self.damping, self.lever)


def check_tolerance(tolerance: float) -> float:
    """A relative band half-width in [0, 1): the band (1 -+ f) mode_frequency stays above 0 Hz."""
    if not (math.isfinite(tolerance) and 0.0 <= tolerance < 1.0):
        raise ValueError(f'frequency tolerance must be in [0, 1) so that the band stays above '
                         f'0 Hz, got {tolerance!r}')
    return tolerance


# --- Residual vibration A of interface.md, in closed form ----------------------------------
#
# On a piece where a(t) is a polynomial P, the integral of P(t) e^{s t} has the closed form
# e^{s t} Q(t) with Q = sum_i (-1)^i P^(i) / s^(i+1). Summed over pieces, only the jumps of
# a and its derivatives at the breakpoints remain (a = 0 outside the motion), so
#
#     int_0^T a(t) e^{s (t - T)} dt = sum_b e^{s (t_b - T)} (-w) sum_i w^i D_bi,  w = -1/s,
#
# with D_bi = a^(i)(t_b-) - a^(i)(t_b+). Referring the exponent to T keeps every factor <= 1.


def _derivatives(taylor: Sequence[float]) -> list[float]:
    """P^(i)(0) = i! c_i."""
    return [c * math.factorial(i) for i, c in enumerate(taylor)]


@dataclass(frozen=True)
class Spectrum:
    """A motion's acceleration as its breakpoints and derivative jumps D_bi, so that
    int a(t) e^{s (t - T)} dt costs one exponential per breakpoint and frequency."""

    times: tuple[float, ...]
    jumps: tuple[tuple[float, ...], ...]

    @classmethod
    def of(cls, breakpoints: Sequence[float],
           coefficients: Sequence[Sequence[float]]) -> 'Spectrum':
        """Acceleration with ascending coefficients per piece, in local time from each
        piece's start breakpoint; len(breakpoints) == len(coefficients) + 1."""
        breakpoints = [float(t) for t in breakpoints]
        if len(breakpoints) != len(coefficients) + 1 or len(coefficients) == 0:
            raise ValueError(f'need one more breakpoint than pieces, got {len(breakpoints)} '
                             f'breakpoints for {len(coefficients)} pieces')
        degree = max(len(c) for c in coefficients)
        zero = [0.0] * degree
        left = zero
        jumps = []
        for k, piece in enumerate(coefficients):
            piece = [float(c) for c in piece] + [0.0] * (degree - len(piece))
            right = _derivatives(piece)
            jumps.append(tuple(a - b for a, b in zip(left, right)))
            left = _derivatives(taylor_shift(piece, breakpoints[k + 1] - breakpoints[k]))
        jumps.append(tuple(left))
        return cls(tuple(breakpoints), tuple(jumps))

    @property
    def duration(self) -> float:
        return self.times[-1]

    def scaled(self, time: float, distance: float) -> 'Spectrum':
        """The same motion stretched time-fold in time and distance-fold in angle:
        a(t) -> distance / time^2 a(t / time), so a^(i) jumps scale by distance / time^(2+i)."""
        return Spectrum(tuple(t * time for t in self.times),
                        tuple(tuple(d * distance / time ** (2 + i) for i, d in enumerate(jump))
                              for jump in self.jumps))

    def transform(self, s: complex) -> complex:
        """int_0^T a(t) e^{s (t - T)} dt, exactly."""
        w = -1.0 / s
        total = 0j
        for delay, jump in self._terms:
            inner = 0j
            for d in jump:
                inner = inner * w + d
            total += cmath.exp(s * delay) * inner
        return -w * total

    @cached_property
    def _terms(self) -> tuple[tuple[float, tuple[float, ...]], ...]:
        """(t_b - T, jumps highest order first) per breakpoint: what transform() loops over
        at every frequency."""
        end = self.times[-1]
        return tuple((t - end, tuple(reversed(jump))) for t, jump in zip(self.times, self.jumps))

    def ceiling(self, frequency: float, damping: float, lever: float) -> float:
        """An upper bound on amplitude() at every frequency from this one (Hz) up: with
        |w| = 1/wn and every |e^{s (t_b - T)}| <= 1, |transform| <= sum_b sum_i |D_bi| / wn^(i+1),
        which falls as wn grows (so does L / wd)."""
        natural = 2.0 * math.pi * frequency
        damped = natural * math.sqrt(1.0 - damping * damping)
        total = sum(abs(d) / natural ** (i + 1) for jump in self.jumps for i, d in enumerate(jump))
        return lever / damped * total

    def residual(self, mode: Mode) -> float:
        """A = (L / wd) e^{-zeta wn T} |int_0^T a e^{(zeta wn + j wd) t} dt| (m)."""
        return self.amplitude(mode.frequency, mode.damping, mode.lever)

    def amplitude(self, frequency: float, damping: float, lever: float) -> float:
        """A for a mode given as plain numbers (Hz, zeta, m): the band searches call this."""
        s, damped = pole(frequency, damping)
        return lever / damped * abs(self.transform(s))

    def band_residual(self, mode: Mode, tolerance: float) -> tuple[float, float]:
        """Worst A over (1 -+ tolerance) mode.frequency and the frequency (Hz) where it is
        (worst_over_band: for a long motion, its ceiling)."""
        return worst_over_band(lambda f: self.amplitude(f, mode.damping, mode.lever), mode,
                               tolerance, self.duration,
                               ceiling=lambda f: self.ceiling(f, mode.damping, mode.lever))


def pole(frequency: float, damping: float) -> tuple[complex, float]:
    """s = zeta wn + j wd of interface.md's integral, and wd (rad/s), for f in Hz."""
    natural = 2.0 * math.pi * frequency
    damped = natural * math.sqrt(1.0 - damping * damping)
    return complex(damping * natural, damped), damped


def residual_vibration(breakpoints: Sequence[float], coefficients: Sequence[Sequence[float]],
                       mode: Mode) -> float:
    """A of interface.md for piecewise polynomial acceleration (ascending, local time)."""
    return Spectrum.of(breakpoints, coefficients).residual(mode)


def band_residual(breakpoints: Sequence[float], coefficients: Sequence[Sequence[float]],
                  mode: Mode, tolerance: float) -> float:
    """Worst A over the band (1 -+ tolerance) mode.frequency."""
    return Spectrum.of(breakpoints, coefficients).band_residual(mode, tolerance)[0]


#: band samples per 1/T Hz, the shortest period of A(w) over frequency for a motion of
#: length T (the transform of a function on [0, T]); |.|^2 varies at most twice as fast
SAMPLES_PER_PERIOD = 8
GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0
REFINE_STEPS = 40
#: the most band samples a check takes: enough for the widest band (1-500 Hz) of the
#: planner's longest fixed-time move (60 s), about 3 s here. A longer motion's A(w) varies
#: too fast over the band to be checked: 1e12 s filled 20 GB with samples, 3e4 s took minutes
MAX_BAND_SAMPLES = 250_000
#: above this many samples a band check takes the closed-form ceiling where one is given
#: and it settles the check: a long motion's A(w) has a local maximum every 1/T Hz, each
#: refined (a 1,456 s move with a 59 Hz mode: 35 s of checks), and is small
CEILING_SAMPLES = 20_000


def band_samples(mode: Mode, tolerance: float, span: float,
                 samples_per_period: int = SAMPLES_PER_PERIOD) -> int:
    """How many samples worst_over_band takes of a motion lasting span s."""
    width = 2.0 * tolerance * mode.frequency
    return max(3, math.ceil(width * span * samples_per_period) + 1)


def worst_over_band(residual: Callable[[float], float], mode: Mode, tolerance: float,
                    span: float, samples_per_period: int = SAMPLES_PER_PERIOD,
                    refine_steps: int = REFINE_STEPS, above: float = math.inf,
                    ceiling: Optional[Callable[[float], float]] = None) -> tuple[float, float]:
    """Largest residual(f) over f in (1 -+ tolerance) mode.frequency (Hz), and that f.

    A(f) of a motion (or shaping) lasting span s varies over no less than 1/span Hz:
    samples that close give every local maximum a bracket, which golden-section refines.
    The first sample above `above` is returned at once: the worst is at least that, which
    is all a caller comparing with `above` needs. refine_steps 0: the largest sample (a
    lower bound on the worst, and never above the refined result).

    ceiling(f) gives an upper bound on residual at every frequency from f up: where the
    samples would be more than CEILING_SAMPLES, its value at the band's lowest frequency is
    returned (with that frequency) if it is at most `above`, or `above` is inf (the bound then
    stands for the worst, which it is not below). Samples beyond MAX_BAND_SAMPLES raise
    ArithmeticError.
    """
    check_tolerance(tolerance)
    low, high = mode.frequency * (1.0 - tolerance), mode.frequency * (1.0 + tolerance)
    if high == low:
        return residual(mode.frequency), mode.frequency
    count = band_samples(mode, tolerance, span, samples_per_period)
    if count > CEILING_SAMPLES and ceiling is not None:
        bound = ceiling(low)
        if bound <= above or above == math.inf:
            return bound, low
    if count > MAX_BAND_SAMPLES:
        raise ArithmeticError(f'A(f) of a motion of {span:g} s varies too fast over '
                              f'{low:g}-{high:g} Hz to check ({count:.3g} samples, more than '
                              f'{MAX_BAND_SAMPLES:g})')
    step = (high - low) / (count - 1)
    grid = [low + k * step for k in range(count)]
    values = [0.0] * count
    # the ends first: a shaper's zeros lie inside the band, so A is largest there
    for k in (0, count - 1, *range(1, count - 1)):
        values[k] = residual(grid[k])
        if values[k] > above:
            return values[k], grid[k]
    best, where = max(zip(values, grid))
    for k in range(count):
        left, right = max(k - 1, 0), min(k + 1, count - 1)
        # a sample at least as high as its neighbours brackets a maximum (an end sample
        # may have it between itself and its one neighbour)
        if refine_steps > 0 and values[k] >= values[left] and values[k] >= values[right] \
                and values[k] >= 0.5 * best:
            value, f = _golden_max(residual, grid[left], grid[right], refine_steps)
            if value > best:
                best, where = value, f
    return best, where


def _golden_max(at: Callable[[float], float], a: float, b: float,
                steps: int) -> tuple[float, float]:
    """Golden-section search for the maximum of at(f) over [a, b] (Hz)."""
    c, d = b - GOLDEN * (b - a), a + GOLDEN * (b - a)
    fc, fd = at(c), at(d)
    for _ in range(steps):
        if fc > fd:
            b, d, fd = d, c, fc
            c = b - GOLDEN * (b - a)
            fc = at(c)
        else:
            a, c, fc = c, d, fd
            d = a + GOLDEN * (b - a)
            fd = at(d)
    return (fc, c) if fc > fd else (fd, d)


def deflection(breakpoints: Sequence[float],
               coefficients: Sequence[Sequence[float]], mode: Mode, t: float) -> float:
    """Tip deflection q(t) (m) from rest at t = 0, during or after the motion.

    q(t) = -(L / wd) Im e^{p t} int_0^t a e^{-p tau} dtau, p = -zeta wn + j wd,
    from the closed form of the motion cut at t.
    """
    if t <= breakpoints[0]:
        return 0.0
    cut_points, cut_coefficients = _cut(breakpoints, coefficients, t)
    s = complex(mode.damping * mode.natural_frequency, -mode.damped_frequency)
    spectrum = Spectrum.of(cut_points, cut_coefficients)
    value = spectrum.transform(s) * cmath.exp(-s * (t - spectrum.duration)) \
        if t > spectrum.duration else spectrum.transform(s)
    return -mode.lever / mode.damped_frequency * value.imag


def _cut(breakpoints: Sequence[float], coefficients: Sequence[Sequence[float]],
         t: float) -> tuple[list[float], list[Sequence[float]]]:
    """The pieces up to time t (all of them when t is past the end)."""
    points, pieces = [float(breakpoints[0])], []
    for k, piece in enumerate(coefficients):
        if breakpoints[k] >= t:
            break
        pieces.append(piece)
        points.append(min(float(breakpoints[k + 1]), t))
    return points, pieces


def peak_deflection(breakpoints: Sequence[float], coefficients: Sequence[Sequence[float]],
                    mode: Mode) -> tuple[float, float]:
    """Largest |q(t)| during the motion, 0 <= t <= T, and its time (s).

    q(t) is smooth; samples a tenth of a damped period apart bracket each extremum,
    which golden-section refines.
    """
    end = float(breakpoints[-1])
    count = max(3, math.ceil(end * mode.frequency * 10.0) + 1)
    grid = [end * k / (count - 1) for k in range(count)]
    magnitude = lambda t: abs(deflection(breakpoints, coefficients, mode, t))  # noqa: E731
    values = [magnitude(t) for t in grid]
    best, where = max(zip(values, grid))
    for k in range(1, count - 1):
        if values[k] >= values[k - 1] and values[k] >= values[k + 1] and \
                values[k] >= 0.5 * best:
            a, b = grid[k - 1], grid[k + 1]
            for _ in range(REFINE_STEPS):
                c, d = b - GOLDEN * (b - a), a + GOLDEN * (b - a)
                if magnitude(c) > magnitude(d):
                    b = d
                else:
                    a = c
            value = magnitude(0.5 * (a + b))
            if value > best:
                best, where = value, 0.5 * (a + b)
    return best, where
