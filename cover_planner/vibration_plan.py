"""Vibration-aware planning: every plan meets A <= bound over the band, or is refused.

Method: the least-peak-acceleration profile (optimal.optimal_profile) of a base duration Tb,
convolved with a positive input shaper. The candidates are the rigid profile itself, the
standard shapers (ZV, ZVD, EI, ZVDD at the nominal mode) and chains of ZV shapers whose zeros
are spread over the band (Chebyshev nodes, a few widths and centres): zeros where the band
needs them, and shorter than ZVDD when the band allows. A shaped motion's residual is the
base's times the shaper's factor (shaping.py), so a band costs a few exponentials per
frequency. Shaping lowers the peaks, so each candidate's base is shortened to the fastest one
whose shaped motion meets the limits; then Tb grows, if need be, until the band bound holds.

- fixed time T: among the candidates that fit into T (Tb = T - shaper length) and meet the
  limits and the bound, the least peak acceleration;
- min time: the shortest Tb + shaper length within every limit and the bound.

The authoritative figures (peaks, A, band A) are those of the points the controller
rebuilds (a quintic Hermite through all breakpoints), computed exactly.
"""
from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Optional, Sequence, Union

import numpy as np

from cover_planner.limits import Limits
from cover_planner.motor import MotorParameters
from cover_planner.optimal import optimal_profile
from cover_planner.phase import quartic_peak, taylor_shift
from cover_planner.profile import TIME_RESOLUTION, Peaks, Profile, horner, on_time_grid
from cover_planner.shaping import IDENTITY, Shaper, ShapedMotion, base_spectrum, \
    convolved_peak, convolved_value, points_spectrum, standard_shapers, zv_chain
from cover_planner.trajectory import PointTrajectory, profile_points
from cover_planner.vibration import Mode, Spectrum, band_samples, check_tolerance, \
    worst_over_band

Motion = Union[Profile, ShapedMotion]

#: Chebyshev nodes of ZV chains: chain lengths, widths (x tolerance) and centre shifts
CHAIN_LENGTHS = (2, 3, 4)
CHAIN_WIDTHS = (0.6, 1.0, 1.4)
CHAIN_CENTRES = (0.0, 0.5)
#: samples of a shaped motion for its peaks while searching (exact peaks settle the result)
PEAK_SAMPLES = 240
#: the band is searched for a bound this much tighter, so exact checks rarely reject
DESIGN_MARGIN = 0.98
#: Tb steps (in damped periods) when the band bound needs a longer base, and how many
BAND_STEP = 1.0 / 16.0
BAND_STEPS = 32
#: min-time tries bases up to this many steps longer where none passes in BAND_STEPS: with
#: bases at their limits, a 27 Hz mode over +-20 % under Table I first passes at 32 steps
#: (0.5 rad; refused with 32 in all, as it had not been when the bases were 10 % longer)
MAX_BAND_STEPS = 128
#: golden-section steps per local maximum while searching (settle() refines fully)
SEARCH_REFINE = 8
NEWTON_STEPS = 3
#: the least factor one of those steps shrinks a base duration by
SHRINK = 0.25
#: secant steps after them, while a ratio is more than this (in log) from 1
SECANT_STEPS = 8
SETTLED_RATIO = 1e-2
#: then up in steps of 1e-5 at most this many (2 %), and beyond that by bisection, within
#: BRACKET_STEPS doublings: with limits of 1e-30 the steps ran 65,400 times (29 s)
UP_STEPS = 2000
BRACKET_STEPS = 200
#: fixed time checks a candidate's band before its limits while the band takes at most
#: this many times the limits' samples (each band sample costs about as much as a limit's)
BAND_FIRST = 40
#: search figures (band, peak acceleration) kept per (move, base, shaper[, spec]): pure
#: functions, and a planner plans the same few moves (open, close) again and again
SEARCH_CACHE = 4096
#: a min-time plan's worst peak / limit at or above this means that limit binds
BINDING_RATIO = 0.999


@dataclass(frozen=True)
class VibrationPlan:
    """A motion (a Profile when no shaping is needed), its points and exact figures."""

    motion: Motion
    points: PointTrajectory
    peaks: Peaks
    residual: float
    band_residual: float

    @property
    def duration(self) -> float:
        return float(self.points.duration)

    @property
    def shaper(self) -> Optional[Shaper]:
        return self.motion.shaper if isinstance(self.motion, ShapedMotion) else None


#: the mode frequencies (Hz) a plan can be shaped for
PLANNABLE_BAND = (1.0, 500.0)


@dataclass(frozen=True)
class VibrationSpec:
    """The mode planned for, the bound on A (m) and the band's relative half-width."""

    mode: Mode
    bound: float
    tolerance: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.bound) and self.bound > 0.0):
            raise ValueError(f'max residual vibration must be finite and > 0 m, got '
                             f'{self.bound!r}')
        check_tolerance(self.tolerance)
        low, high = self.band()
        if low < PLANNABLE_BAND[0] or high > PLANNABLE_BAND[1]:
            raise ValueError(
                f'the band {low:g}-{high:g} Hz (mode_frequency {self.mode.frequency:g} Hz, '
                f'frequency_tolerance {self.tolerance:g}) must lie within {PLANNABLE_BAND[0]:g}-'
                f'{PLANNABLE_BAND[1]:g} Hz: a 1 kHz controller cannot shape a mode above '
                f'500 Hz, and below 1 Hz a shaper lasts longer than a second')

    def band(self) -> tuple[float, float]:
        """The band's ends (Hz)."""
        return (self.mode.frequency * (1.0 - self.tolerance),
                self.mode.frequency * (1.0 + self.tolerance))


@lru_cache(maxsize=64)
def candidates(spec: VibrationSpec) -> tuple[Shaper, ...]:
    """The rigid motion, the standard shapers and ZV chains spread over the band (a pure
    function of the spec, so kept for the next plan with the same mode and band)."""
    found = [IDENTITY, *standard_shapers(spec.mode).values()]
    half_width = max(spec.tolerance, 0.02)
    for count in CHAIN_LENGTHS:
        nodes = [math.cos((2 * k + 1) * math.pi / (2 * count)) for k in range(count)]
        for width in CHAIN_WIDTHS:
            for centre in CHAIN_CENTRES:
                factors = [1.0 + half_width * (centre + width * x) for x in nodes]
                if min(factors) > 0.05:
                    found.append(zv_chain(spec.mode, factors))
    return tuple(found)


def shaped_optimum(theta0: float, theta3: float, base_duration: float, shaper: Shaper) -> Motion:
    """The least-peak-acceleration profile lasting base_duration, shaped (a Profile when
    the shaper is the identity)."""
    base = optimal_profile(theta0, theta3, base_duration)
    return base if shaper is IDENTITY else ShapedMotion(base, shaper)


@lru_cache(maxsize=None)
def _unit_optimum() -> tuple[Spectrum, tuple[np.ndarray, ...]]:
    """The optimum moving 1 rad in 1 s: its acceleration's Spectrum, and its acceleration
    phase's velocity, acceleration and jerk coefficients (ascending, local time).

    The optimum of a move D in Tb is this shape scaled (t1 = t2 = Tb / 2, a11 = 11/6 D / Tb,
    mirror-image phases), so the search never builds a Profile per candidate base.
    """
    unit = optimal_profile(0.0, 1.0, 1.0)
    # trailing zeros dropped: Horner's rule then skips steps that add exactly nothing
    return base_spectrum(unit), tuple(np.trim_zeros(unit.coefficients(k)[0], 'b')
                                      for k in (1, 2, 3))


def _optimum_spectrum(move: float, base_duration: float) -> Spectrum:
    """base_spectrum(optimal_profile(0, move, base_duration)), by scaling."""
    return _unit_optimum()[0].scaled(base_duration, move)


def _sampled_ratio(move: float, base_duration: float, shaper: Shaper, limits: Limits,
                   motor: MotorParameters) -> float:
    """Worst peak / limit of the shaped optimum, from samples (search only; never
    below-true by much). The rigid optimum's peaks are exact."""
    if not limits:
        return 0.0
    if shaper is IDENTITY:
        return limits.worst(optimal_profile(0.0, move, base_duration).peaks(motor))[1]
    return float(_sampled_ratios(move, np.array([base_duration]), (shaper,), limits, motor)[0])


def _sampled_ratios(move: float, base_durations: np.ndarray, shapers: Sequence[Shaper],
                    limits: Limits, motor: MotorParameters) -> np.ndarray:
    """_sampled_ratio of several shapers with as many impulses (none the identity) at
    once, each at its base duration."""
    times = np.array([shaper.times for shaper in shapers])
    amplitudes = np.array([shaper.amplitudes for shaper in shapers])
    ends = np.array([on_time_grid(tb + shaper.length)
                     for tb, shaper in zip(base_durations.tolist(), shapers)])
    t = np.linspace(0.0, ends, PEAK_SAMPLES, axis=-1)
    tb = base_durations[:, None, None]
    x = (t[:, :, None] - times[:, None, :]) / tb
    inside = ((x >= 0.0) & (x <= 1.0)) * amplitudes[:, None, :]
    # the deceleration phase mirrors the acceleration phase: same velocity and jerk,
    # opposite acceleration
    mirrored = x > 0.5
    local = np.where(mirrored, 1.0 - x, x).clip(0.0, 0.5)
    scale = (move / base_durations)[:, None]
    velocity, acceleration, jerk = _unit_optimum()[1]
    # weighted sums over the impulses (einsum: no product array, no strided reduction)
    shaped = lambda values, weights: np.einsum('mki,mki->mk', values, weights)  # noqa: E731
    vel = shaped(horner(velocity, local), inside) * scale
    acc = shaped(horner(acceleration, local), np.where(mirrored, -inside, inside)) * \
        (scale / base_durations[:, None])
    signals = {'velocity': lambda: vel, 'acceleration': lambda: acc,
               'voltage': lambda: motor.voltage(vel, acc),
               'torque': lambda: motor.torque(vel, acc),
               'jerk': lambda: shaped(horner(jerk, local), inside) *
               (scale / base_durations[:, None]**2)}
    # only the limited signals: an unlimited one cannot change the worst ratio
    return np.max([np.abs(signals[name]()).max(axis=-1) / bound
                   for name, bound in limits.items()], axis=0)


def _meets_band(move: float, base_duration: float, shaper: Shaper, spec: VibrationSpec,
                refine_steps: int = SEARCH_REFINE) -> bool:
    """Whether the shaped optimum's worst A over the band (base x shaper) is within the
    bound tightened by DESIGN_MARGIN; stops at the first sample above it. With
    refine_steps 0, whether the band's samples are (necessary for the refined check)."""
    level = DESIGN_MARGIN * spec.bound
    return _band(move, base_duration, shaper, spec, refine_steps, above=level) <= level


@lru_cache(maxsize=SEARCH_CACHE)
def _band(move: float, base_duration: float, shaper: Shaper, spec: VibrationSpec,
          refine_steps: int = SEARCH_REFINE, above: float = math.inf) -> float:
    """Worst A over the band of the shaped optimum as planned (base x shaper)."""
    spectrum, mode = _optimum_spectrum(move, base_duration), spec.mode
    zeta, lever = mode.damping, mode.lever
    if shaper is IDENTITY:
        residual = lambda f: spectrum.amplitude(f, zeta, lever)  # noqa: E731
    else:
        residual = lambda f: spectrum.amplitude(f, zeta, lever) * shaper.factor_at(f, zeta)  # noqa
    return worst_over_band(residual, mode, spec.tolerance,
                           on_time_grid(base_duration + shaper.length),
                           refine_steps=refine_steps, above=above,
                           ceiling=lambda f: spectrum.ceiling(f, zeta, lever) * shaper.weight)[0]


def shortest_base(theta0: float, theta3: float, shaper: Shaper, limits: Limits,
                  motor: MotorParameters, guess: float) -> float:
    """Least Tb (ns grid) at which the shaped motion meets the limits, from samples.

    The binding peaks scale nearly as 1/Tb^2, so Tb sqrt(ratio) converges in a few steps.
    """
    return _shortest_bases(theta3 - theta0, (shaper,), limits, motor, guess)[0]


@lru_cache(maxsize=256)
def _shortest_bases(move: float, shapers: tuple[Shaper, ...], limits: Limits,
                    motor: MotorParameters, guess: float) -> tuple[float, ...]:
    """shortest_base of each shaper, the samples of shapers with as many impulses taken
    together (one array operation per step for each such group); kept per (move, shapers,
    limits, motor, guess): a pure function, and a planner plans the same few moves (open,
    close) again and again."""
    # shapers of one impulse count share arrays of one shape (none padded)
    groups: dict[int, list[int]] = {}
    for k, shaper in enumerate(shapers):
        groups.setdefault(0 if shaper is IDENTITY else len(shaper.times), []).append(k)
    bases = [0.0] * len(shapers)
    for count, rows in groups.items():
        if count == 0:
            ratios = lambda tb, subset: np.array([  # noqa: E731
                _sampled_ratio(move, t, IDENTITY, limits, motor) for t in tb.tolist()])
        else:
            ratios = lambda tb, subset, rows=rows: _sampled_ratios(  # noqa: E731
                move, tb, [shapers[rows[r]] for r in subset], limits, motor)
        for k, tb in zip(rows, _newton_base(ratios, np.full(len(rows), guess))):
            bases[k] = tb
    return tuple(bases)


def _newton_base(ratios, tb: np.ndarray) -> list[float]:
    """Tb sqrt(ratio) NEWTON_STEPS times, secant steps, then up in 1e-5 steps while a
    ratio exceeds 1; ratios(tb, rows) gives the ratios of those rows at those base
    durations."""
    every = list(range(len(tb)))
    for _ in range(NEWTON_STEPS):
        # at most SHRINK a step: a base far shorter than the samples' spacing has no sample
        # inside it, ratio 0, and went to 0 s (then NaN) in one step
        last, ratio = tb, np.maximum(ratios(tb, every), SHRINK ** 2)
        tb = tb * np.sqrt(ratio)
    tb, ratio = _secant_base(ratios, last, ratio, tb)
    over = np.flatnonzero(ratio > 1.0)
    for _ in range(UP_STEPS):
        if not over.size:
            break
        tb[over] *= 1.0 + 1e-5
        over = over[ratios(tb[over], over.tolist()) > 1.0]
    for row in over.tolist():  # limits so extreme that the secant steps did not settle
        tb[row] = _bisected_base(lambda t, row=row: ratios(np.array([t]), [row])[0], tb[row])
    return [on_time_grid(float(t)) for t in tb]


def _bisected_base(ratio, tb: float) -> float:
    """The least base within 1e-5 (relative) above tb whose ratio is at most 1, by doubling
    and then bisection in log Tb; ArithmeticError where doubling finds none."""
    low, high = tb, 2.0 * tb
    for _ in range(BRACKET_STEPS):
        if ratio(high) <= 1.0:
            break
        low, high = high, 2.0 * high
    else:
        raise ArithmeticError(f'no base duration up to {high:g} s meets the limits')
    while high > low * (1.0 + 1e-5):
        middle = math.sqrt(low * high)
        low, high = (middle, high) if ratio(middle) > 1.0 else (low, middle)
    return high


def _secant_base(ratios, last: np.ndarray, last_ratio: np.ndarray, tb: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """tb where the sqrt steps left a ratio more than SETTLED_RATIO from 1, by the secant
    method in log Tb and log ratio, and the ratios there: a jerk limit's peaks scale as
    1/Tb^3, and the steps that assume 1/Tb^2 leave Tb 12 % off (then 51,838 steps of 1e-5
    took 26 s), or too long and never corrected."""
    every = list(range(len(tb)))
    ratio = ratios(tb, every)
    for _ in range(SECANT_STEPS):
        off = np.flatnonzero(np.abs(np.log(np.maximum(ratio, SHRINK ** 2))) > SETTLED_RATIO)
        if not off.size:
            break
        moved = np.log(tb[off] / last[off])
        change = np.log(np.maximum(ratio[off], SHRINK ** 2) / last_ratio[off])
        order = np.clip(np.divide(-change, moved, out=np.full(off.size, 2.0),
                                  where=moved != 0.0), 0.5, 4.0)
        last, last_ratio = tb.copy(), np.maximum(ratio, SHRINK ** 2)
        tb = tb.copy()
        tb[off] *= last_ratio[off] ** (1.0 / order)
        ratio = ratios(tb, every)
    return tb, ratio


def _rigid_guess(theta0: float, theta3: float, limits: Limits, motor: MotorParameters) -> float:
    """Duration at which the rigid optimum meets the limits: the peaks scale as 1/T..1/T^3."""
    ratio = limits.worst(optimal_profile(theta0, theta3, 1.0).peaks(motor))[1]
    return max(ratio, math.sqrt(ratio), ratio ** (1.0 / 3.0), 1e-3)


def settle(motion: Motion, spec: VibrationSpec, motor: MotorParameters) -> VibrationPlan:
    """Points, exact peaks and the residuals of the rebuilt points."""
    points = profile_points(motion) if isinstance(motion, Profile) else motion.points()
    spectrum = points_spectrum(points)
    if isinstance(motion, Profile):
        band = spectrum.band_residual(spec.mode, spec.tolerance)[0]
    else:
        # the points rebuild the motion exactly, so their A(f) is base x shaper: that
        # (a few exponentials per frequency) finds the worst frequency, the points give A
        where = _worst_frequency(motion, spec)
        band = spectrum.amplitude(where, spec.mode.damping, spec.mode.lever)
    return VibrationPlan(motion, points, points.peaks(motor), spectrum.residual(spec.mode),
                         band)


@lru_cache(maxsize=SEARCH_CACHE)
def _worst_frequency(motion: ShapedMotion, spec: VibrationSpec) -> float:
    """Where over the band a shaped motion's A (base x shaper) is largest (Hz): a pure
    function of the motion and the band, kept like the search figures."""
    return motion.band_residual(spec.mode, spec.tolerance)[1]


def _settle_within(motion: Motion, spec: VibrationSpec, limits: Limits,
                   motor: MotorParameters, require_bound: bool = True
                   ) -> Optional[VibrationPlan]:
    """settle(), lengthening the base by the exact peaks' excess (sampling missed it): by
    all of it, as for a velocity's peak (1/Tb), which makes every peak (1/Tb to 1/Tb^3) fit;
    by its square root (right for an acceleration's) a base at the sampled limit, whose
    torque peak fell as 1/Tb^1.1, was still 3e-7 outside after the four tries."""
    for _ in range(4):
        plan = settle(motion, spec, motor)
        excess = limits.worst(plan.peaks)[1]
        if excess <= 1.0:
            return plan if plan.band_residual <= spec.bound or not require_bound else None
        base = motion if isinstance(motion, Profile) else motion.base
        shaper = IDENTITY if isinstance(motion, Profile) else motion.shaper
        motion = shaped_optimum(base.theta0, base.theta3,
                                on_time_grid(base.t3 * excess * (1.0 + 1e-9)) +
                                TIME_RESOLUTION, shaper)
    return None


def fastest_shaped(theta0: float, theta3: float, shaper: Shaper, spec: VibrationSpec,
                   limits: Limits, motor: MotorParameters) -> Optional[VibrationPlan]:
    """The shaper applied to the fastest base whose shaped motion meets the limits, whatever
    its vibration (the fair comparison of item 5)."""
    base = shortest_base(theta0, theta3, shaper, limits, motor,
                         _rigid_guess(theta0, theta3, limits, motor))
    return _settle_within(shaped_optimum(theta0, theta3, base, shaper), spec, limits, motor,
                          require_bound=False)


def shortest_with(theta0: float, theta3: float, shaper: Shaper, spec: VibrationSpec,
                  limits: Limits, motor: MotorParameters) -> Optional[VibrationPlan]:
    """The shaper on the shortest base that meets the limits and the bound (base grown in
    BAND_STEP periods from the fastest limit-meeting one), or None within BAND_STEPS."""
    base = shortest_base(theta0, theta3, shaper, limits, motor,
                         _rigid_guess(theta0, theta3, limits, motor))
    step = BAND_STEP * 2.0 * math.pi / spec.mode.damped_frequency
    for k in range(BAND_STEPS):
        tb = on_time_grid(base + k * step)
        if _meets_band(theta3 - theta0, tb, shaper, spec):
            found = _settle_within(shaped_optimum(theta0, theta3, tb, shaper), spec, limits,
                                   motor)
            if found is not None:
                return found
    return None


def minimum_time(theta0: float, theta3: float, spec: VibrationSpec, limits: Limits,
                 motor: MotorParameters) -> Optional[VibrationPlan]:
    """The shortest candidate within the limits and the bound, or None.

    Candidates go in order of their shortest limit-meeting duration; one whose base must
    grow for the band stops once it can no longer beat the best so far.
    """
    guess = _rigid_guess(theta0, theta3, limits, motor) if limits else \
        0.5 / spec.mode.frequency
    step = BAND_STEP * 2.0 * math.pi / spec.mode.damped_frequency
    shapers = candidates(spec)
    bases = _shortest_bases(theta3 - theta0, shapers, limits, motor, guess) if limits \
        else (on_time_grid(guess),) * len(shapers)
    starts = sorted(((base + shaper.length, base, shaper)
                     for base, shaper in zip(bases, shapers)), key=lambda item: item[0])
    best: Optional[VibrationPlan] = None
    # first each candidate at its shortest base, then longer bases for those still shorter,
    # BAND_STEPS of them, then twice as many again while none has passed
    windows = ((0, 1), (1, BAND_STEPS))
    while True:
        for first, last in windows:
            for total, base, shaper in starts:
                for k in range(first, last):
                    if best is not None and total + k * step >= best.duration:
                        break
                    tb = on_time_grid(base + k * step)
                    if _meets_band(theta3 - theta0, tb, shaper, spec):
                        plan = _settle_within(shaped_optimum(theta0, theta3, tb, shaper),
                                              spec, limits, motor)
                        if plan is not None and (best is None or
                                                 plan.duration < best.duration):
                            best = plan
                        break
        if best is not None or last >= MAX_BAND_STEPS:
            return best
        windows = ((last, 2 * last),)


def fixed_time(theta0: float, theta3: float, duration: float, spec: VibrationSpec,
               limits: Limits, motor: MotorParameters) -> Optional[VibrationPlan]:
    """The candidate of least peak acceleration that lasts duration and meets the limits
    and the bound, or None.

    Candidates go best first: keyed by a lower bound on their peak acceleration until
    the band's samples pass, then by the exact peak; the first exact key to come out that
    also passes the refined band check and the limits wins. That is the order of exact
    peaks without computing a peak for a candidate that fails the band or is beaten before
    its bound comes up, nor refining the band of one that is beaten.
    """
    move, queue = theta3 - theta0, []
    for index, shaper in enumerate(candidates(spec)):
        tb = on_time_grid(duration - shaper.length)
        if tb >= 10 * TIME_RESOLUTION:
            queue.append((_peak_acceleration_bound(move, tb, shaper), index, False, tb, shaper))
    heapq.heapify(queue)
    band_first = _band_first(spec, duration)
    while queue:
        _, index, exact, tb, shaper = heapq.heappop(queue)
        if not exact:
            if band_first:
                passes = _meets_band(move, tb, shaper, spec, refine_steps=0)
            else:
                passes = _within(move, tb, shaper, limits, motor) and \
                    _meets_band(move, tb, shaper, spec, refine_steps=0)
            if passes:
                heapq.heappush(queue, (_peak_acceleration(move, tb, shaper), index, True, tb,
                                       shaper))
            continue
        if not (_meets_band(move, tb, shaper, spec) and
                _within(move, tb, shaper, limits, motor)):
            continue
        plan = settle(shaped_optimum(theta0, theta3, tb, shaper), spec, motor)
        if _acceptable(plan, spec, limits):
            return plan
    return None


def _band_first(spec: VibrationSpec, duration: float) -> bool:
    """Whether a candidate's band costs less than its limits' PEAK_SAMPLES samples, or about:
    a long motion's band takes up to MAX_BAND_SAMPLES (47 candidates of 2,608 s: 20 s of
    bands that met, then limits that did not)."""
    return band_samples(spec.mode, spec.tolerance, duration) <= BAND_FIRST * PEAK_SAMPLES


def _within(move: float, tb: float, shaper: Shaper, limits: Limits,
            motor: MotorParameters) -> bool:
    return _sampled_ratio(move, tb, shaper, limits, motor) <= 1.0


def _acceptable(plan: VibrationPlan, spec: VibrationSpec, limits: Limits) -> bool:
    return plan.band_residual <= spec.bound and limits.worst(plan.peaks)[1] <= 1.0


@lru_cache(maxsize=None)
def _unit_acceleration() -> tuple[tuple[float, ...], tuple[tuple[float, ...], ...], float]:
    """The unit optimum's acceleration as pieces for shaping.convolved_peak (boundaries,
    cubics in local time) and where its acceleration phase peaks (s)."""
    accel = [float(c) for c in _unit_optimum()[1][1][:4]]
    # the deceleration phase mirrors it: a(0.5 + v) = -a(0.5 - v)
    decel = [-c * (-1.0) ** k for k, c in enumerate(taylor_shift(accel, 0.5))]
    _, where, _ = quartic_peak(*(c * 0.5 ** k for k, c in enumerate(accel) if k > 0), 0.0)
    return (0.0, 0.5, 1.0), (tuple(accel), tuple(decel)), 0.5 * where


@lru_cache(maxsize=SEARCH_CACHE)
def _peak_acceleration(move: float, base_duration: float, shaper: Shaper) -> float:
    """Exact peak |acceleration| of the shaped optimum (rad/s^2)."""
    boundaries, pieces, _ = _unit_acceleration()
    unit = _unit_shaper(shaper, base_duration)
    return abs(move) / base_duration**2 * convolved_peak(unit, boundaries, pieces)


@lru_cache(maxsize=SEARCH_CACHE)
def _peak_acceleration_bound(move: float, base_duration: float, shaper: Shaper) -> float:
    """A lower bound on _peak_acceleration: the shaped acceleration where the base's peak
    falls, moved by the shaper's mean delay."""
    boundaries, pieces, where = _unit_acceleration()
    unit = _unit_shaper(shaper, base_duration)
    delay = sum(t * a for t, a in zip(unit.times, unit.amplitudes))
    return abs(move) / base_duration**2 * abs(convolved_value(unit, boundaries, pieces,
                                                              where + delay))


def _unit_shaper(shaper: Shaper, base_duration: float) -> Shaper:
    """The shaper in the time of a base lasting 1 s (times / base_duration)."""
    return Shaper(shaper.name, tuple(t / base_duration for t in shaper.times),
                  shaper.amplitudes)


def band_of(points: PointTrajectory, spec: VibrationSpec) -> tuple[float, float]:
    """A at the nominal mode and the worst A over the band of any timed points."""
    spectrum = points_spectrum(points)
    return spectrum.residual(spec.mode), spectrum.band_residual(spec.mode, spec.tolerance)[0]


def binding_limit(plan: VibrationPlan, limits: Limits) -> Optional[str]:
    """What decides a min-time plan's duration: 'vibration' when shaping or a longer base
    was needed for the bound, else the limit that binds."""
    name, ratio = limits.worst(plan.peaks)
    return name if plan.shaper is None and ratio >= BINDING_RATIO else 'vibration'


def with_samples(points: PointTrajectory, sample_period: float) -> PointTrajectory:
    """The same trajectory with extra points every sample_period (0: unchanged); they lie
    on the quintic Hermite, so the reconstruction does not change."""
    if not (math.isfinite(sample_period) and sample_period >= 0.0):
        raise ValueError(f'sample_period must be finite and >= 0, got {sample_period!r}')
    if sample_period == 0.0:
        return points
    extra = np.arange(1, math.ceil(points.duration / sample_period)) * sample_period
    gap = np.min(np.abs(extra[:, None] - points.times[None, :]), axis=1) if extra.size \
        else extra
    times = np.unique(np.concatenate([points.times, np.round(
        extra[gap >= 0.5 * sample_period] / TIME_RESOLUTION) * TIME_RESOLUTION]))
    position, velocity, acceleration = points.sample(times)
    position[-1], velocity[-1], acceleration[-1] = points.positions[-1], 0.0, 0.0
    return PointTrajectory(times, position, velocity, acceleration)


def summary(plan: VibrationPlan, binding: Optional[str] = None) -> str:
    """One line for people: move, duration, peak acceleration, shaper and residual."""
    moved = math.degrees(plan.points.positions[-1] - plan.points.positions[0])
    shaper = plan.shaper.name if plan.shaper is not None else 'no shaper'
    text = (f'{moved:.2f} deg in {plan.duration:.4f} s, peak acceleration '
            f'{math.degrees(plan.peaks.acceleration):.0f} deg/s^2, peak voltage '
            f'{plan.peaks.voltage:.2f} V, {shaper}, residual vibration '
            f'{plan.band_residual * 1e6:.2f} um over the band')
    return text + (f', {binding} limit binds' if binding else '')
