"""One quintic phase of the profile in closed form, in pure-Python scalars.

A phase of width h that moves by D and ends (or, time-reversed, starts) at the
cruise velocity v is D P(s) + W Q(s) in the normalised time s = t / h, with
W = v h, P the rest-to-rest unit quintic 10 s^3 - 15 s^4 + 6 s^5 and Q the unit
quintic -4 s^3 + 7 s^4 - 3 s^5 that ends with unit velocity (eq. 13-16). Every
derivative is then a polynomial in s of degree <= 4 whose extrema are roots of
a polynomial of degree <= 3, solved here in closed form: a handful of floats
per peak, no arrays. The deceleration phase is the acceleration phase run
backwards, so it has the same velocity and the opposite acceleration
(sign = -1 below).
"""
from __future__ import annotations

import math
from typing import NamedTuple, Optional

#: trailing coefficients below this fraction of the largest count as zero
NEGLIGIBLE = 1e-12
#: a cubic's roots come from its closed form when its leading coefficient is at least
#: this fraction of the largest, and are bracketed below it
WELL_CONDITIONED = 1e-4
#: below this fraction the closed form's roots are off by up to ~2e-7 (at WELL_CONDITIONED)
#: and get two Newton steps on the cubic itself, which put them at rounding level (one left
#: 4e-12 where the slope was small)
POLISHED = 1e-1
#: a polishing step longer than this is not a correction of rounding (near a double root the
#: slope vanishes) and is not taken
POLISH_REACH = 1e-5
#: Newton-bisection steps per bracketed root: 2-6 in practice, ~60 bisections at worst
MAX_ROOT_STEPS = 64


class PhasePeaks(NamedTuple):
    """Peak |velocity|, |acceleration|, |jerk|, |voltage| and |torque| of one phase."""

    velocity: float
    acceleration: float
    jerk: float
    voltage: float
    torque: float


def motion_coefficients(distance: float, w: float, h: float):
    """Ascending coefficients in s of velocity, acceleration and jerk (SI, time t = s h)."""
    a, b, c = distance / h, distance / h**2, distance / h**3
    wv, wa, wj = w / h, w / h**2, w / h**3
    velocity = (0.0, 0.0, 30.0 * a - 12.0 * wv, -60.0 * a + 28.0 * wv, 30.0 * a - 15.0 * wv)
    acceleration = (0.0, 60.0 * b - 24.0 * wa, -180.0 * b + 84.0 * wa, 120.0 * b - 60.0 * wa)
    jerk = (60.0 * c - 24.0 * wj, -360.0 * c + 168.0 * wj, 360.0 * c - 180.0 * wj)
    return velocity, acceleration, jerk


def polyval(coeffs, s: float) -> float:
    """Horner's rule, ascending coefficients."""
    value = 0.0
    for c in reversed(coeffs):
        value = value * s + c
    return value


def unit_roots(c0: float, c1: float = 0.0, c2: float = 0.0, c3: float = 0.0) -> list:
    """Real roots in (0, 1) of c0 + c1 s + c2 s^2 + c3 s^3.

    Coefficients below NEGLIGIBLE times the largest lower the degree. Closed
    forms (trigonometric or Cardano for the cubic); the smaller c3, the more of
    the roots' digits dividing by it loses (a relative 1e-7 put one 1.5e-3 off,
    1e-4 puts them 2e-7 off): below POLISHED times the largest they get two
    Newton steps, and where those do not settle, or below WELL_CONDITIONED, the
    roots are bracketed between the cubic's extrema instead (_bracketed_roots).
    """
    lead = abs(c3)
    scale = max(abs(c0), abs(c1), abs(c2), lead)
    tiny = NEGLIGIBLE * scale
    if lead > tiny:
        if lead < WELL_CONDITIONED * scale:
            return _bracketed_roots(c0, c1, c2, c3)
        roots = _cubic(c0 / c3, c1 / c3, c2 / c3)
        if lead >= POLISHED * scale:
            return [r for r in roots if 0.0 < r < 1.0]
        inside = []
        for root in roots:
            # only roots that may lie in (0, 1) matter
            if -0.01 < root < 1.01:
                root = _polished(root, c0, c1, c2, c3)
                if root is None:
                    return _bracketed_roots(c0, c1, c2, c3)
                if 0.0 < root < 1.0:
                    inside.append(root)
        return inside
    if abs(c2) > tiny:
        return [r for r in _quadratic(c0, c1, c2) if 0.0 < r < 1.0]
    if abs(c1) > tiny and 0.0 < -c0 / c1 < 1.0:
        return [-c0 / c1]
    return []


def _polished(s: float, c0: float, c1: float, c2: float, c3: float) -> Optional[float]:
    """s after two Newton steps on the cubic, or None if they do not settle: a step longer
    than POLISH_REACH, or a second step not far shorter than the first (the closed form
    loses ~sqrt(eps) of its radius on roots that cluster, 10 % of a root of 7e-5)."""
    previous = math.inf
    for _ in range(2):
        slope = c1 + s * (2.0 * c2 + s * 3.0 * c3)
        if slope == 0.0:
            return s
        step = (c0 + s * (c1 + s * (c2 + s * c3))) / slope
        if abs(step) > POLISH_REACH or \
                abs(step) > 1e-3 * previous + 4.0 * _EPSILON * max(abs(s), 1.0):
            return None
        previous = abs(step)
        s -= step
    return s


def _bracketed_roots(c0: float, c1: float, c2: float, c3: float) -> list:
    """Roots in (0, 1) of the cubic, one per monotone piece between its extrema
    that changes sign, each by Newton's method kept inside its bracket, from the
    root of the quadratic part there if it has one (two steps then, not six)."""
    value = lambda s: c0 + s * (c1 + s * (c2 + s * c3))  # noqa: E731
    turns = sorted(r for r in _quadratic(c1, 2.0 * c2, 3.0 * c3) if 0.0 < r < 1.0)
    guesses = _quadratic(c0, c1, c2) if c2 != 0.0 else []
    knots = [0.0, *turns, 1.0]
    roots = []
    for low, high in zip(knots, knots[1:]):
        f_low, f_high = value(low), value(high)
        if f_low == 0.0 and low > 0.0:
            roots.append(low)
        elif f_low * f_high < 0.0:
            start = next((g for g in guesses if low < g < high), 0.5 * (low + high))
            roots.append(_root_in(value, c1, c2, c3, low, high, f_low, start))
    return roots


def _root_in(value, c1: float, c2: float, c3: float, low: float, high: float,
             f_low: float, s: float) -> float:
    """The one root of a monotone cubic piece with a sign change on [low, high], by
    Newton's method from s, bisecting whenever a step would leave the bracket."""
    for _ in range(MAX_ROOT_STEPS):
        f = value(s)
        if f == 0.0:
            return s
        if (f < 0.0) == (f_low < 0.0):
            low = s
        else:
            high = s
        slope = c1 + s * (2.0 * c2 + s * 3.0 * c3)
        step = s - f / slope if slope != 0.0 else low - 1.0
        if abs(step - s) <= 4.0 * _EPSILON * max(abs(s), _EPSILON):
            return s
        s = step if low < step < high else 0.5 * (low + high)
        if high - low <= 4.0 * _EPSILON:
            return s
    return s


_EPSILON = 2.0 ** -52


def _quadratic(c0: float, c1: float, c2: float) -> list:
    disc = c1 * c1 - 4.0 * c2 * c0
    if disc < 0.0:
        return []
    # the stable pair: no cancellation in either root
    q = -0.5 * (c1 + math.copysign(math.sqrt(disc), c1))
    if q == 0.0:
        return [0.0]
    return [q / c2, c0 / q]


def _cubic(a0: float, a1: float, a2: float) -> tuple:
    """Real roots of s^3 + a2 s^2 + a1 s + a0."""
    shift = a2 / 3.0
    p = a1 - a2 * shift
    q = 2.0 * shift * shift * shift - a1 * shift + a0
    if p == 0.0:
        return (-math.copysign(abs(q) ** (1.0 / 3.0), q) - shift,)
    third = p / 3.0
    disc = 0.25 * q * q + third * third * third
    if disc > 0.0:
        u = -0.5 * q + math.copysign(math.sqrt(disc), -q)
        u = math.copysign(abs(u) ** (1.0 / 3.0), u)
        return (u - third / u - shift,)
    radius = 2.0 * math.sqrt(-third)
    angle = math.acos(max(-1.0, min(1.0, 3.0 * q / (p * radius)))) / 3.0
    return (radius * math.cos(angle) - shift, radius * math.cos(angle - _THIRD_TURN) - shift,
            radius * math.cos(angle - 2.0 * _THIRD_TURN) - shift)


_THIRD_TURN = 2.0 * math.pi / 3.0


def _derivative(coeffs) -> tuple:
    return tuple(k * c for k, c in enumerate(coeffs) if k > 0)


def peak_of(coeffs) -> float:
    """Largest |p(s)| over 0 <= s <= 1 (degree <= 4), from the ends and the roots of p'."""
    best = max(abs(coeffs[0]), abs(sum(coeffs)))
    derivative = _derivative(coeffs)
    if len(derivative) > 4 and any(derivative[4:]):
        raise ValueError(f'degree {len(derivative)} > 4: {coeffs!r}')
    if any(derivative):
        for s in unit_roots(*derivative[:4]):
            best = max(best, abs(polyval(coeffs, s)))
    return best


def quartic_peak(e1: float, e2: float, e3: float, e4: float) -> tuple[float, float, float]:
    """Largest |p(s)| of p = e1 s + e2 s^2 + e3 s^3 + e4 s^4 over 0 <= s <= 1, the
    argmax s and the sign of p there."""
    value = e1 + e2 + e3 + e4
    best, where, sign = abs(value), 1.0, math.copysign(1.0, value)
    for s in unit_roots(e1, 2.0 * e2, 3.0 * e3, 4.0 * e4):
        value = s * (e1 + s * (e2 + s * (e3 + s * e4)))
        if abs(value) > best:
            best, where, sign = abs(value), s, math.copysign(1.0, value)
    return best, where, sign


def quadratic_peak(j0: float, j1: float, j2: float) -> tuple[float, float, float]:
    """The same for j0 + j1 s + j2 s^2: the ends and the vertex."""
    end = j0 + j1 + j2
    best, where, value = (abs(j0), 0.0, j0) if abs(j0) >= abs(end) else (abs(end), 1.0, end)
    if j2 != 0.0:
        s = -j1 / (2.0 * j2)
        if 0.0 < s < 1.0 and abs(j0 + s * (j1 + s * j2)) > best:
            value = j0 + s * (j1 + s * j2)
            best, where = abs(value), s
    return best, where, math.copysign(1.0, value)


def phase_peaks(distance: float, w: float, h: float, sign: float, gain: float,
                time_constant: float, inertia: float, damping: float,
                mirror: Optional[PhasePeaks] = None, motion: Optional[tuple] = None
                ) -> PhasePeaks:
    """Exact peaks of one phase; sign is +1 for acceleration, -1 for deceleration.

    Voltage (eq. 24 solved for u) and torque (eq. 21) are the motor's linear
    combinations of velocity and the phase's signed acceleration, quartics in s.
    Velocity and acceleration vanish together at s = 0; acceleration
    s (1 - s)(alpha + beta s) has its one inner velocity extremum at -alpha/beta.
    mirror: the peaks of a phase with the same distance, w and h and the other
    sign, whose velocity, acceleration and jerk peaks are this one's; motion: its
    motion_coefficients(distance, w, h), if they are at hand.
    """
    (_, _, v2, v3, v4), (_, a1, a2, a3), (j0, j1, j2) = \
        motion or motion_coefficients(distance, w, h)
    kv, ka = 1.0 / gain, sign * time_constant / gain
    voltage = quartic_peak(ka * a1, kv * v2 + ka * a2, kv * v3 + ka * a3, kv * v4)[0]
    kv, ka = damping, sign * inertia
    torque = quartic_peak(ka * a1, kv * v2 + ka * a2, kv * v3 + ka * a3, kv * v4)[0]
    if mirror is not None:
        return PhasePeaks(mirror.velocity, mirror.acceleration, mirror.jerk, voltage, torque)
    end_velocity = v2 + v3 + v4
    velocity = abs(end_velocity)
    beta = -a3
    if beta != 0.0 and 0.0 < -a1 / beta < 1.0:
        s = -a1 / beta
        velocity = max(velocity, abs(s * s * (v2 + s * (v3 + s * v4))))
    acceleration = 0.0
    for s in unit_roots(j0, j1, j2):
        acceleration = max(acceleration, abs(s * (a1 + s * (a2 + s * a3))))
    jerk = quadratic_peak(j0, j1, j2)[0]
    return PhasePeaks(velocity, acceleration, jerk, voltage, torque)


def one_signed_acceleration(motion: tuple) -> bool:
    """Whether a phase's acceleration s (1 - s)(alpha + beta s) (motion_coefficients) keeps
    one sign over 0 <= s <= 1: alpha = a1 and alpha + beta = a1 - a3 do not differ in sign.
    Its velocity then has that sign too (it starts from rest)."""
    a1, a3 = motion[1][1], motion[1][3]
    return a1 * (a1 - a3) >= 0.0


def taylor_shift(coeffs, shift: float) -> list:
    """Ascending coefficients of p(x + shift) from those of p (synthetic division)."""
    c = [float(x) for x in coeffs]
    n = len(c)
    for k in range(n - 1):
        for i in range(n - 2, k - 1, -1):
            c[i] += shift * c[i + 1]
    return c


def cubic_peak_between(c0: float, c1: float, c2: float, c3: float, lo: float,
                       hi: float) -> float:
    """Largest |c0 + c1 x + c2 x^2 + c3 x^3| over lo <= x <= hi: the ends and the roots of
    the derivative (the stable quadratic pair)."""
    value = lambda x: abs(c0 + x * (c1 + x * (c2 + x * c3)))  # noqa: E731
    best = max(value(lo), value(hi))
    if c3 != 0.0:
        roots = _quadratic(c1, 2.0 * c2, 3.0 * c3)
    else:
        roots = [-c1 / (2.0 * c2)] if c2 != 0.0 else []
    for x in roots:
        if lo < x < hi:
            best = max(best, value(x))
    return best
