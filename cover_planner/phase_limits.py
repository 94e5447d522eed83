"""Each limit on one phase as an explicit peak in the phase's physical variables, with its
first and second derivatives by the envelope theorem: no root finding.

A phase of width h, ending (or, time-reversed, starting) at the cruise velocity V and
covering r V h (r: its ratio, family.py), has velocity V g1(s), acceleration V q g2(s) and
jerk V q^2 g3(s) in s = t / h, q = 1 / h, where g_k(s) = G_k(s) + r R_k(s) are the unit
polynomials of phase.motion_coefficients(r, 1, 1) (R_k their derivatives in the ratio).
Every limit on the phase bounds the peak over 0 <= s <= 1 of

    V |e(s)|,  e = alpha g1 + beta q g2 + gamma q^2 g3,

with (alpha, beta, gamma) = (1, 0, 0) for velocity, (0, 1, 0) acceleration, (0, 0, 1) jerk,
(1 / K1, sign Tm / K1, 0) voltage (eq. 24) and (f_m, sign J_m, 0) torque (eq. 21), sign +1
accelerating and -1 decelerating. e is a polynomial of degree <= 4 in s, linear in r and
quadratic in q, so its peak m(q, r) = |e(s*)| at the argmax s* (the ends, or a root of the
cubic e' in closed form, phase.unit_roots) has the gradient sign e_x(s*) (the envelope
theorem: the argmax moves with x to second order only).
"""
from __future__ import annotations

from typing import NamedTuple, Optional

from cover_planner.phase import unit_roots

#: extrema closer than this to an end of the phase (in s) are the end's branch
END_GAP = 1e-9


class PeakTerms(NamedTuple):
    """A limit's (alpha, beta, gamma) on one phase (the module's docstring)."""

    alpha: float
    beta: float
    gamma: float


def limit_terms(name: str, sign: float, motor) -> PeakTerms:
    """(alpha, beta, gamma) of the limit called name on a phase of this sign."""
    if name == 'velocity':
        return PeakTerms(1.0, 0.0, 0.0)
    if name == 'acceleration':
        return PeakTerms(0.0, 1.0, 0.0)
    if name == 'jerk':
        return PeakTerms(0.0, 0.0, 1.0)
    if name == 'voltage':
        return PeakTerms(1.0 / motor.gain, sign * motor.time_constant / motor.gain, 0.0)
    if name == 'torque':
        return PeakTerms(motor.damping, sign * motor.inertia, 0.0)
    raise ValueError(f'unknown limit {name!r}')


def branch_gradients(terms: PeakTerms, q: float, r: float) -> dict:
    """|e| (module docstring) at each candidate for its peak, with its gradient in (q, r),
    as key -> (|e|, m_q, m_r, sign of e): key 0 and 1 for the ends s = 0 and 1, 2, 3, ... for the
    extrema of e inside (0, 1) in order. The peak is the largest. Each branch is smooth
    where the peak has a kink (its argmax jumping between branches: the jerk's ends at
    r = 1/2, the velocity's and voltage's near r = 3/5), so a limit on every branch is a
    smooth constraint where a limit on the peak is not. Branches where e vanishes (the
    ends of a quantity that starts from rest) are left out. The coefficients are those of
    phase.motion_coefficients(r, 1, 1) and their derivatives in r and q, written out."""
    (e0, e1, e2, e3, e4), (r0, r1, r2, r3, r4), (q0, q1, q2, q3) = peak_polynomials(terms, q, r)
    tiny = 1e-12 * max(abs(e0), abs(e1), abs(e2), abs(e3), abs(e4))
    found = {}
    for key, s in enumerate((0.0, 1.0, *_inner(e1, e2, e3, e4))):
        value = e0 + s * (e1 + s * (e2 + s * (e3 + s * e4)))
        if abs(value) <= tiny:
            continue
        m_q = q0 + s * (q1 + s * (q2 + s * q3))
        m_r = r0 + s * (r1 + s * (r2 + s * (r3 + s * r4)))
        found[key] = (value, m_q, m_r, 1.0) if value > 0.0 else (-value, -m_q, -m_r, -1.0)
    return found


def peak_polynomials(terms: PeakTerms, q: float, r: float) -> tuple:
    """e's ascending coefficients in s, and those of its derivatives in r and in q."""
    alpha, beta, gamma = terms
    b, g, gq = beta * q, gamma * q * q, 2.0 * gamma * q
    a1, a2, a3 = 60.0 * r - 24.0, 84.0 - 180.0 * r, 120.0 * r - 60.0
    j1, j2 = 168.0 - 360.0 * r, 360.0 * r - 180.0
    e0, e1, e2 = g * a1, b * a1 + g * j1, alpha * (30.0 * r - 12.0) + b * a2 + g * j2
    e3, e4 = alpha * (28.0 - 60.0 * r) + b * a3, alpha * (30.0 * r - 15.0)
    r0, r1, r2 = 60.0 * g, 60.0 * b - 360.0 * g, 30.0 * alpha - 180.0 * b + 360.0 * g
    r3, r4 = 120.0 * b - 60.0 * alpha, 30.0 * alpha
    q0, q1, q2, q3 = gq * a1, beta * a1 + gq * j1, beta * a2 + gq * j2, beta * a3
    return (e0, e1, e2, e3, e4), (r0, r1, r2, r3, r4), (q0, q1, q2, q3)


class Curvature(NamedTuple):
    """|e| at a branch's argmax s, and its first and second derivatives in (q, r)."""

    value: float
    q: float
    r: float
    qq: float
    qr: float
    rr: float


def branch_curvature(terms: PeakTerms, q: float, r: float, s: float) -> Curvature:
    """|e| of the branch whose argmax is s (an end, or an extremum of e inside), with its
    derivatives to second order: inside, the argmax moves with (q, r), which adds
    -e_sx e_sy / e_ss (the envelope theorem to second order); e is linear in r."""
    return _curvature(terms, q, r, peak_polynomials(terms, q, r), s)


def largest_inner(terms: PeakTerms, q: float, r: float) -> Optional[Curvature]:
    """branch_curvature at the largest extremum of |e| inside the phase (None where e has
    none), its polynomials computed once for every extremum."""
    polynomials = peak_polynomials(terms, q, r)
    e0, e1, e2, e3, e4 = polynomials[0]
    values = [(abs(e0 + s * (e1 + s * (e2 + s * (e3 + s * e4)))), s)
              for s in _inner(e1, e2, e3, e4)]
    if not values:
        return None
    # the first of equal values, as max over the extrema in order would take
    return _curvature(terms, q, r, polynomials, max(values, key=lambda v: v[0])[1])


def _curvature(terms: PeakTerms, q: float, r: float, polynomials: tuple, s: float
               ) -> Curvature:
    """branch_curvature from the branch's polynomials (peak_polynomials)."""
    alpha, beta, gamma = terms
    (e0, e1, e2, e3, e4), (r0, r1, r2, r3, r4), (q0, q1, q2, q3) = polynomials
    a1, j1, j2 = 60.0 * r - 24.0, 168.0 - 360.0 * r, 360.0 * r - 180.0
    value = e0 + s * (e1 + s * (e2 + s * (e3 + s * e4)))
    m_q = q0 + s * (q1 + s * (q2 + s * q3))
    m_r = r0 + s * (r1 + s * (r2 + s * (r3 + s * r4)))
    m_qq = 2.0 * gamma * (a1 + s * (j1 + s * j2))
    m_qr = 120.0 * gamma * q + s * (60.0 * beta - 720.0 * gamma * q + s * (
        720.0 * gamma * q - 180.0 * beta + s * 120.0 * beta))
    m_rr = 0.0
    if 0.0 < s < 1.0:
        e_ss = 2.0 * e2 + s * (6.0 * e3 + s * 12.0 * e4)
        if e_ss != 0.0:
            s_q = q1 + s * (2.0 * q2 + s * 3.0 * q3)
            s_r = r1 + s * (2.0 * r2 + s * (3.0 * r3 + s * 4.0 * r4))
            m_qq -= s_q * s_q / e_ss
            m_qr -= s_q * s_r / e_ss
            m_rr -= s_r * s_r / e_ss
    sign = 1.0 if value > 0.0 else -1.0
    return Curvature(sign * value, sign * m_q, sign * m_r, sign * m_qq, sign * m_qr,
                     sign * m_rr)


def inner_extrema(terms: PeakTerms, q: float, r: float) -> list:
    """The argmaxes s of e's extrema inside the phase, as branch_gradients finds them."""
    return _inner(*peak_polynomials(terms, q, r)[0][1:])


def _inner(e1: float, e2: float, e3: float, e4: float) -> list:
    # an extremum at an end (the acceleration's zeros there, the velocity's extrema) is
    # that end's branch: rounding would put it just inside, or not, and shift the keys
    return sorted(s for s in unit_roots(e1, 2.0 * e2, 3.0 * e3, 4.0 * e4)
                  if END_GAP < s < 1.0 - END_GAP)
