"""phase_limits' explicit peaks against phase.phase_peaks, and their gradients against
finite differences."""
import pytest

from cover_planner.motor import MotorParameters
from cover_planner.phase import phase_peaks
from cover_planner.phase_limits import branch_curvature, branch_gradients, inner_extrema, \
    largest_inner, limit_terms

MOTOR = MotorParameters()
NAMES = ('velocity', 'acceleration', 'jerk', 'voltage', 'torque')


@pytest.mark.parametrize('ratio', [0.4, 0.5, 0.55, 0.58, 0.6, 0.62, 0.7, 0.85, 1.0])
@pytest.mark.parametrize('sign', [1.0, -1.0])
@pytest.mark.parametrize('velocity, width', [(20.0, 0.07), (3.0, 0.4), (60.0, 0.01)])
def test_the_largest_branch_is_the_phase_peak(ratio, sign, velocity, width):
    expected = phase_peaks(ratio * velocity * width, velocity * width, width, sign, MOTOR.gain,
                           MOTOR.time_constant, MOTOR.inertia, MOTOR.damping)
    for name, value in zip(NAMES, expected):
        found = branch_gradients(limit_terms(name, sign, MOTOR), 1.0 / width, ratio)
        assert velocity * max(found.values())[0] == pytest.approx(value, rel=1e-13), name


@pytest.mark.parametrize('ratio', [0.45, 0.55, 0.7, 0.9])
@pytest.mark.parametrize('sign', [1.0, -1.0])
@pytest.mark.parametrize('name', NAMES)
def test_each_branch_has_its_gradient(ratio, sign, name):
    """The gradient in (q, r) of every branch, by central differences (each branch is
    smooth where the peak is not). The differences carry rounding of about 30 eps / step of
    the peak (e sums coefficients ~30 times its peak): 1e-7 of the peak absolute."""
    terms, q, step = limit_terms(name, sign, MOTOR), 1.0 / 0.07, 1e-6
    at = branch_gradients(terms, q, ratio)
    size = max(at.values())[0]
    moved = {(dq, dr): branch_gradients(terms, q * (1 + dq * step), ratio + dr * step)
             for dq, dr in ((1, 0), (-1, 0), (0, 1), (0, -1))}
    for key, (value, m_q, m_r, _) in at.items():
        if not all(key in m for m in moved.values()):
            continue
        by_q = (moved[(1, 0)][key][0] - moved[(-1, 0)][key][0]) / (2 * q * step)
        by_r = (moved[(0, 1)][key][0] - moved[(0, -1)][key][0]) / (2 * step)
        assert m_q == pytest.approx(by_q, rel=1e-6, abs=1e-7 * size * 0.07), key
        assert m_r == pytest.approx(by_r, rel=1e-6, abs=1e-7 * size), key


@pytest.mark.parametrize('ratio', [0.45, 0.55, 0.7, 0.9])
@pytest.mark.parametrize('sign', [1.0, -1.0])
@pytest.mark.parametrize('name', ('voltage', 'torque', 'jerk'))
def test_an_inner_branch_has_its_curvature(ratio, sign, name):
    """branch_curvature at each inner extremum against central differences of its value
    with the argmax followed (inner_extrema), steps 1e-4 of q and of r: to 1e-3 of each
    derivative (times q per order in q) or of the branch's value, whichever is larger. The
    second derivatives carry the argmax's motion: without it in m_rr, 24 of these 24 cases
    fail, and without it in m_qq, 8."""
    terms, q = limit_terms(name, sign, MOTOR), 1.0 / 0.07

    def branch(q_, r_, s):
        nearest = min(inner_extrema(terms, q_, r_), key=lambda t: abs(t - s))
        return branch_curvature(terms, q_, r_, nearest).value

    for s in inner_extrema(terms, q, ratio):
        found = branch_curvature(terms, q, ratio, s)
        dq, dr = 1e-4 * q, 1e-4
        value = lambda a, b: branch(q + a * dq, ratio + b * dr, s)  # noqa: E731
        pairs = ((found.q * q, (value(1, 0) - value(-1, 0)) / (2 * dq) * q),
                 (found.r, (value(0, 1) - value(0, -1)) / (2 * dr)),
                 (found.qq * q * q,
                  (value(1, 0) - 2 * found.value + value(-1, 0)) / dq ** 2 * q * q),
                 (found.qr * q, (value(1, 1) - value(1, -1) - value(-1, 1) + value(-1, -1)) /
                  (4 * dq * dr) * q),
                 (found.rr, (value(0, 1) - 2 * found.value + value(0, -1)) / dr ** 2))
        for mine, differenced in pairs:
            assert mine == pytest.approx(differenced,
                                         abs=1e-3 * max(abs(differenced), found.value))


@pytest.mark.parametrize('ratio', [0.4, 0.5, 0.55, 0.58, 0.6, 0.62, 0.7, 0.85, 1.0])
@pytest.mark.parametrize('sign', [1.0, -1.0])
@pytest.mark.parametrize('name', NAMES)
@pytest.mark.parametrize('width', [0.07, 0.4, 0.01])
def test_the_largest_inner_branch_is_the_largest_of_every_inner_extremum(ratio, sign, name,
                                                                         width):
    """largest_inner, which builds the polynomials once, is branch_curvature at the inner
    extremum of largest |e| (the first of equal ones), to the bit; None where e has none."""
    terms, q = limit_terms(name, sign, MOTOR), 1.0 / width
    inner = [branch_curvature(terms, q, ratio, s) for s in inner_extrema(terms, q, ratio)]
    expected = max(inner, key=lambda c: c.value) if inner else None
    assert largest_inner(terms, q, ratio) == expected
