"""Min-time and fixed-time with limits against an independent search of the whole family.

The oracles search the four free parameters of eq. 10-17 (t1, t3 - t2, theta1 and
the cruise velocity, asymmetric and unrestricted), scored by Profile.peaks alone:
for min-time, differential evolution looks for any member within the limits in
1e-4 less time; for fixed time, a multi-start Nelder-Mead with an exact penalty on
the limits looks for a lower peak acceleration, and near the shortest time the
same differential evolution and the package's own search from 81 more starts do.
The product must never be worse than any of them by more than 1e-4.
"""
import dataclasses
import math

import numpy as np
import pytest
from scipy import optimize

from cover_planner.family import Shape, phase_times, shape_of, shortest_time
from cover_planner.limits import Limits
from cover_planner.motor import MotorParameters
from cover_planner import optimal
from cover_planner.optimal import ASYMMETRIC_SHAPE, NARROW_SHAPE, WIDER_STARTS, \
    best_within_limits, fits, limited_optimum, minimum_time
from cover_planner.profile import Profile

# exhaustive searches of the pure core: `-m "not ros and not slow"` leaves them out
pytestmark = pytest.mark.slow

MOTOR = MotorParameters()
STARTS = [(0.5, 0.5, 0.5, 1.83), (0.35, 0.45, 0.3, 1.6), (0.3, 0.3, 0.15, 1.4)]


def free_profile(x, move, t3):
    """Any member of the four-parameter family: t1, t3 - t2, theta1 and a11, normalised."""
    t1, tail, theta1, rho = x
    if not (0 < t1 and 0 < tail and t1 + tail <= 1):
        return None
    t1, t2 = t1 * t3, (1 - tail) * t3
    return Profile(0.0, move, t1, theta1 * move, max(t1, t2), rho * move / t3, t3)


def worst(x, move, t3, limits):
    profile = free_profile(x, move, t3)
    return math.inf if profile is None else limits.worst(profile.peaks(MOTOR))[1]


def nelder_mead(objective, starts):
    best = math.inf
    for start in starts:
        result = optimize.minimize(objective, start, method='Nelder-Mead',
                                   options={'xatol': 1e-8, 'fatol': 1e-11, 'maxiter': 700})
        best = min(best, result.fun)
    return best


def random_cases(kind, count, seed):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        move = math.radians(rng.uniform(30.0, 180.0))
        if kind == 'voltage':
            limits = Limits(voltage=rng.uniform(6.0, 12.0), torque=1.27)
        elif kind == 'torque':
            limits = Limits(voltage=24.0, torque=rng.uniform(0.5, 1.5))
        else:
            limits = Limits(velocity=rng.uniform(8.0, 16.0), torque=1.27)
        yield move, limits


CASES = [case for kind, seed in (('voltage', 1), ('torque', 2), ('velocity', 3))
         for case in random_cases(kind, 2, seed)]
#: random cases (wider ranges, jerk and acceleration too) where a search that ignored the
#: kink of the phase times at ratio 3/5 (optimal.RATIO_KINK) stopped 1e-4 to 3e-2 short
KINKED = [(5.829676, Limits(voltage=5.450907, torque=0.492396)),
          (4.578006, Limits(velocity=23.025394, voltage=8.814715, torque=1.27)),
          (2.748191, Limits(acceleration=198.529317, jerk=39180.126621, voltage=3.416517)),
          (3.836784, Limits(voltage=3.923742, torque=1.800578)),
          (2.834815, Limits(acceleration=377.771156, jerk=49757.001397, voltage=4.47943)),
          (6.053097, Limits(acceleration=563.010645, jerk=77615.535457, voltage=14.113679))]
#: bench_family seed 8, where a search without a start with short phases and a long cruise
#: (optimal.NARROW_SHAPE) fell 0.5 % short in min-time and, at 1.01 x the shortest time,
#: 3.1 % short in fixed time
NARROW = [(5.477074652252595, Limits(velocity=11.930029368133244, acceleration=294.28798612357326,
                                     jerk=19288.424126607075, voltage=7.071155526990525,
                                     torque=1.6835070392635356)),
          (1.1361569262105757, Limits(acceleration=813.5184525632994, jerk=94519.25856396825,
                                      voltage=13.7140274299757))]

#: bench_family seed 5, where min-time without a start at the jerk's ratio 1/2
#: (optimal.JERK_LIMITED_SHAPE) ended 0.47 % slower than the wider search: every start
#: settled with the deceleration phase voltage-bound, above 3/5, where jerk binds best
JERK = [(4.41519006657793, Limits(velocity=21.761521140165478, jerk=51132.11514073552,
                                  voltage=7.960076696313134))]


def least_worst(move, t3, limits):
    """The least worst peak / limit ratio a global search (differential evolution, which the
    kinks of the peaks do not stop) finds among members of duration t3: > 1 if it finds
    none within the limits. It searches the deceleration phase's width as a fraction of
    what the acceleration phase leaves, so that profiles without a cruise phase (where
    the best can lie) are on the bounds of its box."""
    return optimize.differential_evolution(
        lambda x: worst((x[0], x[1] * (1 - x[0]), x[2], x[3]), move, t3, limits),
        [(0.01, 0.99), (0.01, 1.0), (0.0, 1.0), (1.0, 3.0)], seed=0, tol=1e-10, maxiter=300,
        popsize=20, polish=False).fun


@pytest.mark.parametrize('move, limits', CASES + KINKED + NARROW + JERK)
def test_min_time_is_never_worse_than_a_free_search(move, limits):
    """No member of the family meets the limits in 1e-4 less time."""
    found = minimum_time(0.0, move, limits, MOTOR)
    assert limits.worst(found.peaks(MOTOR))[1] <= 1.0
    least = least_worst(move, found.t3 / (1 + 1e-4), limits)
    assert least > 1.0, (found.t3, least)


#: bench_family at 1.001 x the shortest time, where the search's best results sat a rounding
#: error outside the voltage limit, and their fits toward the minimum-time shape returned no
#: plan (seeds 4 and 8) or cost 11 % more acceleration (seed 7)
EDGE = [(math.radians(124.09628741427329), Limits(acceleration=652.3822000408309,
                                                  jerk=57257.832572128675,
                                                  voltage=15.959409898915665)),
        (math.radians(296.46645716376423), Limits(acceleration=947.4964317880462,
                                                  jerk=81415.74635039925,
                                                  voltage=23.584451716960263)),
        (math.radians(289.72298518903574), Limits(acceleration=547.1389453264185,
                                                  jerk=91647.90807497251,
                                                  voltage=3.9796969970316307))]


@pytest.mark.parametrize('move, limits, slack', [(*case, 1.01) for case in NARROW] +
                         [(*case, 1.001) for case in EDGE])
def test_fixed_time_with_limits_is_never_worse_than_a_wider_search(move, limits, slack):
    """No lower peak acceleration by more than 1e-4 from 81 more starts, and no member
    within the limits with 1e-4 less peak acceleration that differential evolution finds.

    The 81 starts share the package's fit of a result to the limits, and differential
    evolution misses the best of NARROW's second case (a ridge without a cruise phase, as
    narrow as 1e-3 of the move in theta1: it stops at 1.00002 x a limit, and Nelder-Mead at
    757 where the wider start grid finds 718), so each catches what the other cannot."""
    t3 = round(minimum_time(0.0, move, limits, MOTOR).t3 * slack, 6)
    found = best_within_limits(0.0, move, t3, limits, MOTOR)
    assert found is not None and limits.worst(found.peaks(MOTOR))[1] <= 1.0
    acceleration = found.peaks(MOTOR).acceleration
    wider = limited_optimum(0.0, move, t3, limits, MOTOR, WIDER_STARTS)[0]
    assert acceleration <= wider.peaks(MOTOR).acceleration * (1 + 1e-4)
    least = least_worst(move, t3, dataclasses.replace(limits,
                                                      acceleration=acceleration / (1 + 1e-4)))
    assert least > 1.0, (acceleration, least)


#: bench_family cases where NARROW_SHAPE meets the limits other than acceleration at t3 and
#: ASYMMETRIC_SHAPE does not: with it as the anchor, fixed time does not compute the minimum
#: time first (seed 5 at 1.001 x, seeds 4 and 5 at 1.05 x)
NARROW_ANCHORED = [
    (3.1342687896528805, Limits(velocity=5.118568078482703, acceleration=52.607946087825944,
                                voltage=7.098349953536711, torque=0.880847813001179), 0.751422),
    (0.9086384881096943, Limits(velocity=12.529889047074766, voltage=21.830712372091195),
     0.085735),
    (5.378822396366152, Limits(acceleration=426.26715953892835, jerk=78387.05615990638,
                               voltage=9.774540605567744), 0.427902)]


@pytest.mark.parametrize('move, limits, t3', NARROW_ANCHORED)
def test_fixed_time_anchored_on_the_narrow_start_loses_nothing(move, limits, t3, monkeypatch):
    """Against the same search with the minimum-time shape as its anchor and start (within
    1e-6, where bench_family's 102 such cases differ by 7.4e-9 at most)."""
    others = limits.without('acceleration')
    assert fits(NARROW_SHAPE.profile(0.0, move, t3), others, MOTOR)
    assert not fits(ASYMMETRIC_SHAPE.profile(0.0, move, t3), others, MOTOR)
    anchored = limited_optimum(0.0, move, t3, limits, MOTOR)
    monkeypatch.setattr(optimal, 'ANCHORS', (ASYMMETRIC_SHAPE,))
    first = limited_optimum(0.0, move, t3, limits, MOTOR)
    assert anchored[1] is None and first[1] is not None
    assert limits.worst(anchored[0].peaks(MOTOR))[1] <= 1.0
    assert anchored[0].peaks(MOTOR).acceleration <= \
        first[0].peaks(MOTOR).acceleration * (1 + 1e-6)


#: random cases close to the shortest time where the search's result sat a rounding error
#: outside the voltage limit and the way to the anchor climbed first (3-9 % more acceleration)
TIGHT = [(5.490755059281011, Limits(acceleration=891.010699526636, jerk=78619.31132204265,
                                    voltage=19.94419870283121)),
         (4.069365894759042, Limits(acceleration=954.9959351664832, jerk=73920.89106015448,
                                    voltage=11.571550719551603)),
         (2.2416293636831797, Limits(acceleration=986.7249328106708, jerk=94681.15630998893,
                                     voltage=13.029854976155926))]


@pytest.mark.parametrize('move, limits, slack', [(*case, 1.15) for case in CASES + KINKED] +
                         [(*case, 1.05) for case in KINKED] + [(*case, 1.03) for case in TIGHT])
def test_fixed_time_with_limits_is_never_worse_than_a_free_search(move, limits, slack):
    t3 = round(minimum_time(0.0, move, limits, MOTOR).t3 * slack, 6)
    found = best_within_limits(0.0, move, t3, limits, MOTOR)
    assert found is not None and found.t3 == t3
    assert limits.worst(found.peaks(MOTOR))[1] <= 1.0

    def penalised(x):
        profile = free_profile(x, move, t3)
        if profile is None:
            return math.inf
        peaks = profile.peaks(MOTOR)
        return peaks.acceleration * (1 + 1e3 * max(limits.worst(peaks)[1] - 1.0, 0.0))

    oracle = nelder_mead(penalised, STARTS)
    assert found.peaks(MOTOR).acceleration <= oracle * (1 + 1e-4)


#: random motors and limits (cover_sim.random_limits.torque_cases seeds 1-3) where min-time
#: without a start at a long, high-ratio deceleration (optimal.LONG_DECELERATION_SHAPE) came
#: out 0.48-1.05 % slower than the wider search: every start ended with the deceleration
#: torque-bound near 0.54-0.58, where it is best voltage-bound in braking at 0.70-0.96
LONG_DECELERATION = [
    (-1.5929677873442982, 4.312862835820104,
     Limits(voltage=25.632606497275287, torque=1.5780840926012825),
     MotorParameters(3.678438181720988, 0.08784350689013096, 0.0012152146680538556,
                     0.0008010329397713302)),
    (-0.34789910470347074, 3.154774792629417,
     Limits(acceleration=1495.899527472489, voltage=16.025009297704766,
            torque=1.4676292692860775),
     MotorParameters(3.373032578302054, 0.05016292820556594, 0.00110791418874827,
                     1.2355616189749307e-05)),
    (-1.3661991460783314, 2.996643760365858,
     Limits(velocity=87.6426658943879, voltage=48.810098965584146, torque=1.1941575486892948),
     MotorParameters(0.5905664691836744, 0.043532417116414604, 0.0009803238801720314,
                     1.8838054302804286e-05)),
    (1.5207266775416777, -4.2325075306466715,
     Limits(acceleration=798.0491522022589, voltage=6.931525013283423,
            torque=0.18886129397442497),
     MotorParameters(3.1400530377203584, 0.09328213710101689, 0.0005481318107343324,
                     3.7634410571813065e-05))]


@pytest.mark.parametrize('theta0, move, limits, motor', LONG_DECELERATION)
def test_min_time_finds_a_long_braking_deceleration(theta0, move, limits, motor):
    """Within 1e-4 of the wider search (81 more starts), within every limit."""
    found = minimum_time(theta0, theta0 + move, limits, motor)
    wider = optimal.search_minimum_time(theta0, theta0 + move, limits, motor, WIDER_STARTS)
    assert fits(found, limits, motor)
    assert found.t3 <= wider.t3 * (1 + 1e-4), (found.t3, wider.t3)


def test_voltage_binding_min_time_is_asymmetric_and_beats_the_symmetric_family():
    """9 V and Table I torque: the deceleration needs less voltage, so it is shorter."""
    limits = Limits(voltage=9.0, torque=1.27)
    move = math.radians(120.0)
    found = minimum_time(0.0, move, limits, MOTOR)
    symmetric = min(shortest_time(Shape(eta, eta, ratio, ratio), move, limits, MOTOR)
                    for eta in np.linspace(0.2, 0.5, 31) for ratio in np.linspace(0.4, 0.6, 21))
    assert found.t3 < symmetric * (1 - 5e-3)
    assert found.t3 - found.t2 < found.t1 * 0.9 or found.t3 - found.t2 > found.t1 * 1.1
    ratios = limits.ratios(found.peaks(MOTOR))
    assert max(ratios.values()) <= 1.0 and min(ratios.values()) > 1.0 - 1e-6


def test_phase_times_meet_their_limit_exactly():
    """Each phase's time from the root finder puts that phase's peak on its bound."""
    shape = Shape(0.3, 0.4, 0.55, 0.7)
    limits = Limits(velocity=20.0, acceleration=300.0, jerk=2e4, voltage=10.0, torque=1.0)
    move = 1.5
    times = phase_times(shape, move, limits, MOTOR)
    names = [name for name, _ in limits.items()]
    for index, t3 in enumerate(times):
        name, bound = names[index % len(names)], getattr(limits, names[index % len(names)])
        profile = shape.profile(0.0, move, t3)
        phase = 0 if index < len(names) else 1
        # the nanosecond grid of t1, t2 moves a peak by ~1e-9; compare at that precision
        peak = _phase_peak(profile, phase, name)
        assert peak == pytest.approx(bound, rel=1e-7), (name, phase)


def _phase_peak(profile, phase, name):
    start, end = ((0.0, profile.t1), (profile.t2, profile.t3))[phase]
    t = np.linspace(start, end, 20001)
    motion = profile.sample(t)
    values = {'velocity': motion.velocity, 'acceleration': motion.acceleration,
              'jerk': motion.jerk,
              'voltage': MOTOR.voltage(motion.velocity, motion.acceleration),
              'torque': MOTOR.torque(motion.velocity, motion.acceleration)}[name]
    return float(np.abs(values).max())


@pytest.mark.parametrize('shape', [Shape(0.2867553306, 0.2867551358, 0.5000000012, 0.4999999137),
                                   Shape(0.3, 0.4, 0.55, 0.7), Shape(0.5, 0.5, 0.5, 0.5)])
def test_grid_rounding_keeps_each_phase_ratio_and_moves_peaks_smoothly(shape):
    """t1 and t2 round to whole nanoseconds; the cruise velocity takes up the rounding,
    so both ratios stay the shape's and the peaks move by ~1 ns / width per nanosecond
    of t3 (the decel ratio used to take it up, and the peaks jumped by 6e-7)."""
    move, limits = -4.647177331100721, Limits(velocity=9.0, jerk=1000.0, voltage=5.0)
    t3 = shortest_time(shape, abs(move), limits, MOTOR)
    worst = []
    for k in range(-3, 4):
        profile = shape.profile(2.0, 2.0 + move, t3 + k * 1e-9)
        rounded = shape_of(profile)
        assert rounded.accel_ratio == pytest.approx(shape.accel_ratio, rel=1e-12)
        assert rounded.decel_ratio == pytest.approx(shape.decel_ratio, rel=1e-12)
        worst.append(limits.worst(profile.peaks(MOTOR))[1])
    smallest_width = min(shape.accel_width, shape.decel_width) * t3
    steps = np.abs(np.diff(worst))
    assert steps.max() <= 4 * 1e-9 / smallest_width


def test_phase_times_ignore_guesses_that_are_not_numbers():
    """A NaN time seeded the next shape's Newton steps and max() then skipped the NaN
    voltage time: the shape looked 40 % faster than it is."""
    shape, move = Shape(0.5, 0.5, 0.6, 0.6), 6.053097248954565
    limits = Limits(acceleration=563.0106448416457, jerk=77615.53545743132,
                    voltage=14.113678960237563)
    cold = phase_times(shape, move, limits, MOTOR)
    for guess in (math.nan, math.inf, -1.0, 0.0):
        assert phase_times(shape, move, limits, MOTOR, [guess] * len(cold)) == \
            pytest.approx(cold, rel=1e-12)
    assert shortest_time(shape, move, limits, MOTOR, [math.nan] * len(cold)) == \
        pytest.approx(0.4238331892538482, rel=1e-9)


def test_a_shape_that_covers_no_distance_takes_forever():
    """Widths of 1 and ratios of 0.4 and 0.6 leave no distance for the cruise velocity
    to cover (a point SLSQP may try): every time is infinite, none is NaN."""
    limits = Limits(velocity=10.0, voltage=10.0)
    gradients = []
    times = phase_times(Shape(1.0, 1.0, 0.4, 0.6), 1.0, limits, MOTOR, gradients=gradients)
    assert times == [math.inf] * 4 and len(gradients) == 4


def test_fixed_time_just_past_the_shortest_time_is_planned():
    """bench_family seed 9 at 1.001 x the shortest time, where the search with
    optimal.NARROW_SHAPE among its starts first returned no plan: its best result sat
    3.8e-10 outside the voltage limit, and the fit toward the minimum-time anchor went on
    to 1.3 x the acceleration limit. Every result is now fitted in turn."""
    move = 0.5495112091813451
    limits = Limits(velocity=24.923470720093558, acceleration=654.0889730139504,
                    voltage=9.781021685570877)
    assert minimum_time(0.0, move, limits, MOTOR).t3 * 1.001 <= 0.073245
    found = best_within_limits(0.0, move, 0.073245, limits, MOTOR)
    assert found is not None and limits.worst(found.peaks(MOTOR))[1] <= 1.0


#: relative perturbations of every limit: a few ulps either way, and 1e-12 either way
PERTURBATIONS = (4e-16, -4e-16, 1e-12, -1e-12)


def _perturbed(limits, relative):
    return Limits(**{name: bound * (1.0 + relative) for name, bound in limits.items()})


def test_fixed_time_near_the_shortest_time_does_not_flip_with_the_last_bits():
    """The search's answer flipped with the last bits of SLSQP's arithmetic: on an
    AMD EPYC no plan for EDGE's first case at 1.001 x its shortest time, where the wider
    search finds 643.74 rad/s^2. With every limit perturbed by a few ulps or 1e-12 either
    way, there is always a plan, within every limit, and none worse than the unperturbed
    wider search by 1e-4."""
    move, limits = EDGE[0]
    t3 = round(minimum_time(0.0, move, limits, MOTOR).t3 * 1.001, 6)
    wider = limited_optimum(0.0, move, t3, limits, MOTOR, WIDER_STARTS)[0]
    bound = wider.peaks(MOTOR).acceleration * (1 + 1e-4)
    for relative in PERTURBATIONS:
        perturbed = _perturbed(limits, relative)
        found = best_within_limits(0.0, move, t3, perturbed, MOTOR)
        assert found is not None, relative
        assert perturbed.worst(found.peaks(MOTOR))[1] <= 1.0, relative
        assert found.peaks(MOTOR).acceleration <= bound, relative


@pytest.mark.parametrize('move, limits', EDGE + NARROW)
def test_no_fixed_time_request_just_past_the_shortest_time_is_refused(move, limits):
    """plan() at 1.0001-1.01 x the shortest time, every limit perturbed (PERTURBATIONS):
    every request is served (doc/performance.md, Compute time: 0 of 60 refused over the five
    cases)."""
    from cover_planner.plan import PlanRequest, plan
    # the perturbed shortest times lie within ~1e-12 of this one, far inside 1.0001 x it
    shortest = minimum_time(0.0, move, limits, MOTOR).t3
    for relative in PERTURBATIONS:
        perturbed = _perturbed(limits, relative)
        for slack in (1.0001, 1.001, 1.01):
            result = plan(PlanRequest(0.0, move, round(shortest * slack, 9), limits=perturbed,
                                      motor=MOTOR))
            assert result.ok, (relative, slack, result.message)
