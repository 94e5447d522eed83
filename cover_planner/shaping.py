"""Input shapers and shaped motions: a rest-to-rest profile convolved with positive impulses.

A shaper of impulses A_i at t_i (A_i > 0, sum 1) turns a motion's acceleration a(t) into
sum A_i a(t - t_i). Its residual vibration is the base's times the shaper's factor

    V(w) = |sum A_i e^{s (t_i - t_n)}|,  s = zeta wn + j wd

(Singer & Seering), so a shaped motion's A over a band costs one base transform and a few
exponentials per frequency. The convolution of piecewise quintics is piecewise quintic with
breakpoints at t_i + the base's boundaries: timed points there rebuild it exactly.
Pure Python and numpy; no ROS.
"""
from __future__ import annotations

import cmath
import math
from dataclasses import dataclass
from functools import cached_property
from typing import Callable, Sequence

import numpy as np

from cover_planner.phase import cubic_peak_between, polyval, taylor_shift
from cover_planner.profile import TIME_RESOLUTION, Profile, on_time_grid
from cover_planner.trajectory import PointTrajectory
from cover_planner.vibration import Mode, Spectrum, pole, worst_over_band

#: Klipper's EI: residual vibration allowed at the nominal frequency (1 / 20)
EI_TOLERANCE = 0.05


@dataclass(frozen=True)
class Shaper:
    """Positive impulses (amplitudes summing to 1) at times from 0 (s, on the ns grid)."""

    name: str
    times: tuple[float, ...]
    amplitudes: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.times) != len(self.amplitudes) or not self.times or self.times[0] != 0.0:
            raise ValueError(f'a shaper needs matching times and amplitudes from t = 0, got '
                             f'{self.times!r}, {self.amplitudes!r}')
        if min(self.amplitudes) <= 0.0 or abs(sum(self.amplitudes) - 1.0) > 1e-12:
            raise ValueError(f'shaper amplitudes must be > 0 and sum to 1, got '
                             f'{self.amplitudes!r}')

    @property
    def length(self) -> float:
        """Time from the first impulse to the last (s): what shaping adds to a motion."""
        return self.times[-1]

    def factor(self, mode: Mode) -> float:
        """V = |sum A_i e^{s (t_i - t_n)}|: residual of the shaped motion over the base's."""
        return self.factor_at(mode.frequency, mode.damping)

    @property
    def weight(self) -> float:
        """sum |A_i|: no factor_at() exceeds it."""
        return sum(abs(a) for a in self.amplitudes)

    def factor_at(self, frequency: float, damping: float) -> float:
        """V for a mode given as plain numbers (Hz, zeta)."""
        s, _ = pole(frequency, damping)
        return abs(sum([a * cmath.exp(s * delay) for delay, a in self._terms]))

    @cached_property
    def _terms(self) -> tuple[tuple[float, float], ...]:
        """(t_i - t_n, A_i): what factor_at() loops over at every frequency."""
        end = self.times[-1]
        return tuple((t - end, a) for t, a in zip(self.times, self.amplitudes))

    def then(self, other: 'Shaper') -> 'Shaper':
        """Convolution of two shapers (impulses at equal times merged)."""
        merged: dict[float, float] = {}
        for t, a in zip(self.times, self.amplitudes):
            for u, b in zip(other.times, other.amplitudes):
                key = on_time_grid(t + u)
                merged[key] = merged.get(key, 0.0) + a * b
        times = sorted(merged)
        total = sum(merged.values())
        return Shaper(f'{self.name}*{other.name}', tuple(times),
                      tuple(merged[t] / total for t in times))


IDENTITY = Shaper('none', (0.0,), (1.0,))


def _shaper(name: str, mode: Mode, halves: Sequence[int], weights: Sequence[float]) -> Shaper:
    """Impulses at halves[i] half damped periods with amplitudes proportional to weights."""
    half = math.pi / mode.damped_frequency
    total = sum(weights)
    return Shaper(name, tuple(on_time_grid(k * half) for k in halves),
                  tuple(w / total for w in weights))


def _decay(mode: Mode) -> float:
    """K = exp(-zeta pi / sqrt(1 - zeta^2)): the decay over half a damped period."""
    return math.exp(-mode.damping * math.pi / math.sqrt(1.0 - mode.damping**2))


def zv(mode: Mode) -> Shaper:
    """Zero vibration at the mode (two impulses, half a period)."""
    k = _decay(mode)
    return _shaper('ZV', mode, (0, 1), (1.0, k))


def zvd(mode: Mode) -> Shaper:
    """Zero vibration and derivative (three impulses, one period)."""
    k = _decay(mode)
    return _shaper('ZVD', mode, (0, 1, 2), (1.0, 2.0 * k, k * k))


def zvdd(mode: Mode) -> Shaper:
    """Zero vibration and two derivatives (four impulses, 1.5 periods)."""
    k = _decay(mode)
    return _shaper('ZVDD', mode, (0, 1, 2, 3), (1.0, 3.0 * k, 3.0 * k * k, k**3))


def ei(mode: Mode, tolerance: float = EI_TOLERANCE) -> Shaper:
    """Extra insensitive (Klipper's damping-corrected amplitudes; one period)."""
    k = _decay(mode)
    a1 = 0.25 * (1.0 + tolerance)
    return _shaper('EI', mode, (0, 1, 2), (a1, 0.5 * (1.0 - tolerance) * k, a1 * k * k))


def zv_chain(mode: Mode, factors: Sequence[float]) -> Shaper:
    """ZV shapers at factors x the mode frequency, convolved: a zero at each of them."""
    shaper = IDENTITY
    for factor in factors:
        shaper = shaper.then(zv(mode.scaled(factor)))
    return Shaper('ZV@' + ','.join(f'{f:.3f}' for f in factors), shaper.times,
                  shaper.amplitudes)


def standard_shapers(mode: Mode) -> dict[str, Shaper]:
    """The shapers of doc/vibration.md's comparison, designed at the nominal mode."""
    return {'ZV': zv(mode), 'ZVD': zvd(mode), 'EI': ei(mode), 'ZVDD': zvdd(mode)}


@dataclass(frozen=True)
class ShapedMotion:
    """A base profile convolved with a shaper; duration base.t3 + shaper.length."""

    base: Profile
    shaper: Shaper

    @property
    def duration(self) -> float:
        return on_time_grid(self.base.t3 + self.shaper.length)

    @property
    def theta0(self) -> float:
        return self.base.theta0

    @property
    def theta3(self) -> float:
        return self.base.theta3

    def breakpoints(self) -> np.ndarray:
        """Every time where a shifted base phase starts or ends (ns grid)."""
        shifted = np.add.outer(np.asarray(self.shaper.times), self.base.boundaries).ravel()
        return np.unique(np.round(shifted / TIME_RESOLUTION)) * TIME_RESOLUTION

    def evaluate(self, t, order: int = 0) -> np.ndarray:
        """d^order theta / dt^order at times t, from the base's exact evaluation."""
        shifted = np.asarray(t, dtype=float)[..., None] - np.asarray(self.shaper.times)
        return self.base.evaluate(shifted, order) @ np.asarray(self.shaper.amplitudes)

    def points(self) -> PointTrajectory:
        """Points at every breakpoint: the quintic Hermite between them is the motion."""
        times = self.breakpoints()
        values = [self.evaluate(times, order) for order in range(3)]
        values[0][-1], values[1][-1], values[2][-1] = self.theta3, 0.0, 0.0
        return PointTrajectory(times, *values)

    def residual(self, mode: Mode) -> float:
        """A at the mode: the base's residual times the shaper's factor."""
        return base_spectrum(self.base).residual(mode) * self.shaper.factor(mode)

    def band_residual(self, mode: Mode, tolerance: float) -> tuple[float, float]:
        """Worst A over the band and where (Hz) (worst_over_band: for a long motion, its
        ceiling)."""
        return worst_over_band(self.amplitude(mode), mode, tolerance, self.duration,
                               ceiling=lambda f: self.ceiling(f, mode))

    def ceiling(self, frequency: float, mode: Mode) -> float:
        """An upper bound on A at every frequency from this one (Hz) up, at mode's damping
        and lever: the base's ceiling times sum |A_i|, which the shaper's factor never
        exceeds (every delay <= 0, zeta >= 0)."""
        return base_spectrum(self.base).ceiling(frequency, mode.damping, mode.lever) * \
            self.shaper.weight

    def amplitude(self, mode: Mode) -> Callable[[float], float]:
        """A(f) (f in Hz) at mode's damping and lever: base A times shaper factor."""
        spectrum, shaper = base_spectrum(self.base), self.shaper
        zeta, lever = mode.damping, mode.lever
        return lambda f: spectrum.amplitude(f, zeta, lever) * shaper.factor_at(f, zeta)


def convolved_value(shaper: Shaper, boundaries: Sequence[float],
                    pieces: Sequence[Sequence[float]], t: float) -> float:
    """sum A_i f(t - t_i) of a piecewise polynomial f (ascending coefficients in local time
    from each boundary, zero outside): the shaped signal at one time."""
    total = 0.0
    for time, amplitude in zip(shaper.times, shaper.amplitudes):
        local = t - time
        for k, piece in enumerate(pieces):
            if boundaries[k] <= local <= boundaries[k + 1]:
                total += amplitude * polyval(piece, local - boundaries[k])
                break
    return total


def convolved_peak(shaper: Shaper, boundaries: Sequence[float],
                   pieces: Sequence[Sequence[float]]) -> float:
    """max |sum A_i f(t - t_i)| of a piecewise cubic f (as convolved_value), exactly.

    Between consecutive shifted boundaries the sum is one cubic in global time: kept as a
    running sum (a shifted piece added where it starts and taken off where it ends), its
    peak from the ends and the roots of its derivative.
    """
    events = []
    for time, amplitude in zip(shaper.times, shaper.amplitudes):
        for k, piece in enumerate(pieces):
            start = time + boundaries[k]
            shifted = [amplitude * c for c in taylor_shift(list(piece) + [0.0] * (4 - len(piece)),
                                                           -start)]
            events.append((start, shifted))
            events.append((time + boundaries[k + 1], [-c for c in shifted]))
    events.sort(key=lambda event: event[0])
    running, best = [0.0] * 4, 0.0
    # the last event only takes the last piece off: nothing follows it
    for (start, change), (end, _) in zip(events, events[1:]):
        running = [a + b for a, b in zip(running, change)]
        if end > start:
            best = max(best, cubic_peak_between(*running, start, end))
    return best


def base_spectrum(profile: Profile) -> Spectrum:
    """The profile's acceleration as a Spectrum (three phases; an empty cruise drops out)."""
    return Spectrum.of([float(t) for t in profile.boundaries],
                       [list(map(float, row)) for row in profile.coefficients(2)])


def points_spectrum(points: PointTrajectory) -> Spectrum:
    """The acceleration a controller rebuilds from the points, as a Spectrum."""
    return Spectrum.of([float(t) for t in points.times],
                       [list(map(float, row)) for row in points.coefficients(2)])
