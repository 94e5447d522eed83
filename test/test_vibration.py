"""Residual vibration A of interface.md in closed form, against numerical integration."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy import integrate, signal

from cover_planner.optimal import optimal_profile
from cover_planner.profile import paper_profile
from cover_planner.trajectory import PointTrajectory
from cover_planner.vibration import Mode, Spectrum, band_residual, deflection, \
    peak_deflection, residual_vibration

MOVE = math.radians(120.0)
# quad reports round-off at epsrel 1e-13 when the integrand nearly cancels; the comparisons
# below bound the difference themselves
pytestmark = pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
EXAMPLE = Mode(30.0, 0.02, 0.3)


def pieces(profile):
    return list(profile.boundaries), profile.coefficients(2).tolist()


def quadrature_residual(profile, mode):
    """A from interface.md's integral by adaptive quadrature, per phase."""
    s = complex(mode.damping * mode.natural_frequency, mode.damped_frequency)
    total = 0j
    for a, b in zip(profile.boundaries[:-1], profile.boundaries[1:]):
        if b > a:
            for part in (np.real, np.imag):
                value = integrate.quad(lambda t: part(profile.evaluate(t, 2) *
                                                      np.exp(s * (t - profile.t3))),
                                       a, b, epsabs=0.0, epsrel=1e-13, limit=200)[0]
                total += value if part is np.real else 1j * value
    return mode.lever / mode.damped_frequency * abs(total)


@pytest.mark.parametrize('profile, micrometres', [
    (optimal_profile(0.0, MOVE, 0.2), 444), (paper_profile(0.0, MOVE, 0.2, 0.302), 1744)])
def test_issue_figures_and_quadrature(profile, micrometres):
    value = residual_vibration(*pieces(profile), EXAMPLE)
    assert value * 1e6 == pytest.approx(micrometres, abs=0.5)
    assert value == pytest.approx(quadrature_residual(profile, EXAMPLE), rel=1e-10)


@settings(max_examples=25, deadline=None)
@given(frequency=st.floats(5.0, 120.0), damping=st.floats(0.0, 0.3),
       duration=st.floats(0.05, 0.6), b=st.floats(0.05, 0.45))
def test_closed_form_matches_quadrature(frequency, damping, duration, b):
    profile = paper_profile(0.0, MOVE, duration, b)
    mode = Mode(frequency, damping, 0.3)
    exact = residual_vibration(*pieces(profile), mode)
    assert exact == pytest.approx(quadrature_residual(profile, mode), rel=1e-8, abs=1e-13)


def lsim_deflection(profile, mode, end, count=200001):
    t = np.linspace(0.0, end, count)
    plant = signal.lti([-mode.lever], [1.0, 2.0 * mode.damping * mode.natural_frequency,
                                       mode.natural_frequency**2])
    return t, signal.lsim(plant, profile.evaluate(t, 2), t)[1]


def test_deflection_and_its_peak_match_lsim():
    profile = optimal_profile(0.0, MOVE, 0.2)
    t, q = lsim_deflection(profile, EXAMPLE, 0.4)
    for when in (0.05, 0.13, 0.2, 0.31):
        assert deflection(*pieces(profile), EXAMPLE, when) == pytest.approx(
            np.interp(when, t, q), rel=1e-6)
    peak, _ = peak_deflection(*pieces(profile), EXAMPLE)
    assert peak == pytest.approx(np.abs(q[t <= 0.2]).max(), rel=1e-6)


def test_residual_is_the_free_vibration_amplitude():
    """After t3 q is a damped sinusoid of amplitude A e^{-zeta wn (t - t3)}."""
    profile = paper_profile(0.0, MOVE, 0.2, 0.302)
    value = residual_vibration(*pieces(profile), EXAMPLE)
    t, q = lsim_deflection(profile, EXAMPLE, 0.2 + 2.0 / EXAMPLE.frequency)
    after = t >= 0.2
    envelope = value * np.exp(-EXAMPLE.damping * EXAMPLE.natural_frequency * (t[after] - 0.2))
    assert np.all(np.abs(q[after]) <= envelope * (1 + 1e-6))
    assert np.max(np.abs(q[after]) / envelope) == pytest.approx(1.0, abs=2e-3)


@settings(max_examples=15, deadline=None)
@given(frequency=st.floats(8.0, 90.0), tolerance=st.floats(0.0, 0.3),
       duration=st.floats(0.1, 0.5), b=st.floats(0.1, 0.45))
def test_band_worst_is_never_beaten_by_brute_force(frequency, tolerance, duration, b):
    profile = paper_profile(0.0, MOVE, duration, b)
    mode = Mode(frequency, 0.02, 0.3)
    worst = band_residual(*pieces(profile), mode, tolerance)
    spectrum = Spectrum.of(*pieces(profile))
    dense = max(spectrum.residual(mode.scaled(f))
                for f in np.linspace(1 - tolerance, 1 + tolerance, 4001))
    assert dense <= worst * (1 + 1e-9)
    assert worst <= dense * (1 + 1e-3)


def test_points_give_the_same_residual_as_the_profile():
    profile = paper_profile(0.0, MOVE, 0.2, 0.302)
    times = profile.boundaries
    velocity, acceleration = profile.evaluate(times, 1), profile.evaluate(times, 2)
    velocity[-1] = acceleration[-1] = 0.0
    points = PointTrajectory(times, profile.evaluate(times), velocity, acceleration)
    from_points = residual_vibration(list(points.times), points.coefficients(2).tolist(),
                                     EXAMPLE)
    assert from_points == pytest.approx(residual_vibration(*pieces(profile), EXAMPLE),
                                        rel=1e-9)


def test_pieces_must_match_breakpoints():
    with pytest.raises(ValueError, match='one more breakpoint'):
        Spectrum.of([0.0, 1.0], [[1.0], [2.0]])


def test_the_ceiling_is_never_below_the_residual_over_the_band():
    """Spectrum.ceiling and ShapedMotion.ceiling, which settle the band checks of long
    motions, bound A from above at every frequency of the band: 200 random profiles and
    shapers (random moves of 0.01-100 s, modes of 1-200 Hz, zeta 0-0.3)."""
    import random
    from cover_planner.limits import Limits
    from cover_planner.plan import PlanRequest, plan
    from cover_planner.shaping import ShapedMotion, base_spectrum, standard_shapers
    rng = random.Random(1)
    for _ in range(200):
        duration, move = 10 ** rng.uniform(-2, 2), rng.uniform(0.1, 5.0)
        limits = rng.choice([Limits(), Limits(velocity=1.2 * move / duration)])
        profile = plan(PlanRequest(0.0, move, duration, limits=limits)).profile
        mode = Mode(rng.uniform(1.0, 200.0), rng.uniform(0.0, 0.3), 0.3)
        spectrum = base_spectrum(profile)
        ceiling = spectrum.ceiling(mode.frequency, mode.damping, mode.lever)
        assert all(spectrum.amplitude(mode.frequency * (1.0 + 0.01 * k), mode.damping,
                                      mode.lever) <= ceiling for k in range(50))
        shaped = ShapedMotion(profile, rng.choice(list(standard_shapers(mode).values())))
        amplitude, ceiling = shaped.amplitude(mode), shaped.ceiling(0.9 * mode.frequency, mode)
        assert all(amplitude(mode.frequency * (0.9 + 0.004 * k)) <= ceiling
                   for k in range(50))
