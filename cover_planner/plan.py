"""One entry point for planning: a request value in, a result value out.

The planner node, the command line and the tests all call plan(); nothing
here knows about ROS or I/O.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from enum import Enum, StrEnum
from functools import cached_property
from typing import Optional

import numpy as np

from cover_planner.limits import UNITS, Limits
from cover_planner.optimal import fits, limited_optimum, minimum_time, optimal_profile, \
    shortest_duration, slowed_down
from cover_planner.profile import TIME_RESOLUTION, Peaks, Profile, on_time_grid, \
    paper_duration_floor, paper_profile
from cover_planner.search import PAPER_START_B, subsection_search
from cover_planner.motor import MotorParameters
from cover_planner.trajectory import PointTrajectory, profile_points
from cover_planner.vibration import DEFAULT_FREQUENCY_TOLERANCE, DEFAULT_MAX_RESIDUAL, Mode
from cover_planner import vibration_plan

PAPER_B = 0.302
PAPER_DURATION = 0.2


class Method(str, Enum):
    """How the phase boundaries are chosen."""

    OPTIMAL = 'optimal'  # least peak acceleration, closed form (optimal.py)
    SEARCH = 'search'  # the paper's subsection search (search.py)
    PAPER_B = 'paper_b'  # section V's symmetric family at a given b

    @classmethod
    def parse(cls, text: str) -> 'Method':
        """Accept 'paper-b' as well as 'paper_b'; name the bad value otherwise."""
        try:
            return cls(str(text).replace('-', '_'))
        except ValueError:
            allowed = ', '.join(m.value for m in cls)
            raise ValueError(f'unknown method {text!r} (allowed: {allowed})') from None


class PlanStatus(StrEnum):
    """Outcome codes, one per cause, as ruckig's Result."""

    OK = 'ok'
    LIMIT_INFEASIBLE = 'limit_infeasible'  # binding_limit cannot be met in the duration
    VIBRATION_INFEASIBLE = 'vibration_infeasible'  # the vibration bound cannot be met
    OVERFLOW = 'overflow'  # limits so extreme that no move can be computed in floats
    TOO_MANY_POINTS = 'too_many_points'  # its points at the sample period: see plan_cache


#: the longest duration a trajectory message carries: builtin_interfaces/Duration's int32 s
MAX_DURATION = 2.0 ** 31 - 1.0
#: a plan whose |d| / h^5 (h: its narrowest phase; the points' quintic coefficients scale
#: so) and positions lie within these magnitudes has its points computed in floats; others
#: are checked by building them
MODERATE = (1e-250, 1e250)


#: the methods that plan from the paper's profile at some b (the search from PAPER_START_B)
PAPER_STARTS = frozenset({Method.PAPER_B, Method.SEARCH})


def _check_paper_phase(method: Method, duration: Optional[float], b: float) -> None:
    """ValueError where t1 = b t3 of the paper's profile rounds to no nanosecond in the
    duration (None: min-time), or in any a trajectory message holds."""
    shortest = paper_duration_floor(b)
    if shortest > MAX_DURATION:
        raise ValueError(f'b = {b!r} is too small for method {method.value}: t1 = b t3 rounds to '
                         f'no nanosecond, or t3 - t1 to t3, in any duration a trajectory '
                         f'message holds ({MAX_DURATION:.0f} s)')
    if duration is not None and duration < shortest:
        raise ValueError(f'duration {duration!r} s is too short for method {method.value} at '
                         f'b = {b!r}: t1 = b t3 = {b * duration:.3g} s rounds to 0 on the '
                         f'{TIME_RESOLUTION:g} s grid of a trajectory message; the shortest '
                         f'is {shortest:.12g} s')


def _finite(name: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value)):
        raise ValueError(f'{name} must be a finite number, got {value!r}')


@dataclass(frozen=True)
class PlanRequest:
    """A rest-to-rest move from start to target (rad) in duration (s, rounded to whole
    nanoseconds as a Duration message holds it), or as fast as the limits allow when
    min_time is set (duration is then ignored)."""

    start: float
    target: float
    duration: float = PAPER_DURATION
    method: Method = Method.OPTIMAL
    b: float = PAPER_B
    limits: Limits = Limits()  # frozen values: one shared default is safe
    min_time: bool = False
    motor: MotorParameters = MotorParameters()
    mode: Optional[Mode] = None  # the cover's mode to plan for; None = rigid
    max_residual_vibration: float = DEFAULT_MAX_RESIDUAL
    frequency_tolerance: float = DEFAULT_FREQUENCY_TOLERANCE

    def __post_init__(self) -> None:
        if self.mode is not None:
            self.vibration_spec()
        _finite('start angle', self.start)
        _finite('target angle', self.target)
        # numpy's scalars pass as floats but index and compare as numpy's: planned as floats
        object.__setattr__(self, 'start', float(self.start))
        object.__setattr__(self, 'target', float(self.target))
        if self.target == self.start:
            raise ValueError(f'move is zero: start and target are both {self.start!r} rad')
        if not self.min_time:
            _finite('duration', self.duration)
            if not TIME_RESOLUTION <= self.duration <= MAX_DURATION:
                raise ValueError(f'duration must be in [1 ns, {MAX_DURATION:.0f} s] (a '
                                 f'trajectory message holds no more), got {self.duration!r}')
            object.__setattr__(self, 'duration', float(on_time_grid(self.duration)))
        if not isinstance(self.method, Method):
            object.__setattr__(self, 'method', Method.parse(self.method))
        if self.method is Method.PAPER_B and not (math.isfinite(self.b) and 0.0 < self.b <= 0.5):
            raise ValueError(f'b must be in (0, 0.5], got {self.b!r}')
        if self.method is Method.PAPER_B:
            object.__setattr__(self, 'b', float(self.b))
        if self.method in PAPER_STARTS:
            _check_paper_phase(self.method, None if self.min_time else self.duration,
                               self.b if self.method is Method.PAPER_B else PAPER_START_B)
        if self.min_time and self.method is Method.SEARCH:
            raise ValueError('min-time mode works with methods optimal and paper_b, not search')

    def vibration_spec(self) -> Optional[vibration_plan.VibrationSpec]:
        """The mode, bound and band planned for (None when rigid); ValueError if bad."""
        if self.mode is None:
            return None
        return vibration_plan.VibrationSpec(self.mode, self.max_residual_vibration,
                                            self.frequency_tolerance)

    @property
    def angle(self) -> float:
        """Signed move, target - start (rad)."""
        return self.target - self.start

    def effective_limits(self) -> Limits:
        """The limits that apply: min-time mode fills in Table I's torque and 24 V."""
        if not self.min_time:
            return self.limits
        defaults = dict(Limits.table_one().items())
        return Limits(**{**defaults, **dict(self.limits.items())})


@dataclass(frozen=True)
class PlanResult:
    """The planned profile and its figures, or why there is none."""

    status: PlanStatus
    request: PlanRequest
    profile: Optional[Profile] = None
    peaks: Optional[Peaks] = None
    binding_limit: Optional[str] = None
    evaluations: int = 0
    compute_time: float = 0.0
    refusal: str = ''  # why there is no plan, for people ('' when there is one)
    shortest_duration: Optional[float] = None
    vibration: Optional[vibration_plan.VibrationPlan] = None  # with a mode: points, A
    residual_vibration: Optional[float] = None  # A at the nominal mode (m)
    residual_vibration_band: Optional[float] = None  # worst A over the band (m)

    @property
    def ok(self) -> bool:
        return self.status is PlanStatus.OK

    @cached_property
    def message(self) -> str:
        """One line for people: what was planned, or why nothing was. Written when first
        asked for: a plan's own time is the planning (its prose took a tenth of the optimum's)."""
        if not self.ok:
            return self.refusal
        if self.vibration is not None:
            return vibration_plan.summary(self.vibration, self.binding_limit)
        return summary(self.profile, self.peaks, self.binding_limit)

    @property
    def duration(self) -> float:
        """t3 of the planned motion (s): its points' last time, without building them."""
        if self.vibration is not None and self.vibration.shaper is not None:
            return self.vibration.points.duration
        return on_time_grid(self.profile.t3)  # as profile_points rounds it

    def points(self, sample_period: float = 0.0) -> PointTrajectory:
        """The timed points to publish; a shaped motion has one at every breakpoint."""
        if self.vibration is not None and self.vibration.shaper is not None:
            return vibration_plan.with_samples(self.vibration.points, sample_period)
        return profile_points(self.profile, sample_period)


def plan(request: PlanRequest) -> PlanResult:
    """Plan the move; the result's status says whether the limits could be met."""
    started = time.perf_counter()
    try:
        return _held(_computed(_plan(request, started)))
    except ArithmeticError as error:
        # limits so extreme (1e-300 rad/s^2, say) that the shortest move overflows a float
        return _overflow(request, started, str(error))
    except _NotComputed:  # moves so large, or so fast, that the points overflow
        return _overflow(request, started, 'its trajectory points overflow')


def _held(result: PlanResult) -> PlanResult:
    """result, unless it is a min-time plan longer than a trajectory message holds (a
    velocity limit of 1e-10 rad/s): then refused by the limit that binds, with that
    duration as the shortest. ArithmeticError where its points, on whole nanoseconds,
    would lose a phase (phases_kept)."""
    if result.ok and result.profile is not None and not phases_kept(result.profile):
        profile = result.profile
        raise ArithmeticError(f'its phases end at {profile.t1!r}, {profile.t2!r} and '
                              f'{profile.t3!r} s, which whole nanoseconds in floating point '
                              f'cannot tell apart')
    if not (result.ok and result.request.min_time):
        return result
    duration = result.duration
    if duration <= MAX_DURATION:
        return result
    limits = result.request.effective_limits()
    name = result.binding_limit or limits.worst(result.peaks)[0]
    what = f'the residual vibration bound ({result.request.max_residual_vibration:g} m)' \
        if name == 'vibration' else f'the {name} limit ({getattr(limits, name):g} {UNITS[name]})'
    message = (f'{what} cannot be met in the {MAX_DURATION:.0f} s a trajectory message holds; '
               f'the shortest feasible duration is {duration:.6g} s')
    return PlanResult(PlanStatus.LIMIT_INFEASIBLE, result.request, binding_limit=name,
                      compute_time=result.compute_time, refusal=message,
                      shortest_duration=duration)


def phases_kept(profile: Profile) -> bool:
    """Whether its points, at whole nanoseconds, keep every phase that has a cruise beside it:
    past 2^53 ns (104 days) t3's floats are coarser than a nanosecond, and a 1 ns phase
    (a tiny b, a move of months under a loose jerk limit) rounds into the cruise."""
    if profile.t1 == profile.t2:
        return True  # the phases meet, and whatever the points round, they join at rest
    t1, t2, t3 = (round(t / TIME_RESOLUTION) for t in (profile.t1, profile.t2, profile.t3))
    return 0 < t1 < t2 < t3


class _NotComputed(Exception):
    """A plan whose points cannot be computed in floats."""


def _computed(result: PlanResult) -> PlanResult:
    """result, once its points are known to be computed in floats: checked by building them
    only where its scale is outside MODERATE (a move of 1e304 rad in 0.2 s, or of 1e298 rad
    in 1 ns), so that ordinary plans pay next to nothing. A shaped plan (no profile) has
    its points already, checked when they were built."""
    profile = result.profile
    if result.status is not PlanStatus.OK or profile is None or _moderate(profile):
        return result
    try:
        # the overflow this looks for is reported as PlanStatus.OVERFLOW, not as warnings
        with np.errstate(over='ignore', invalid='ignore', divide='ignore'):
            result.points()
    except ValueError as error:
        raise _NotComputed from error
    return result


def _moderate(profile: Profile) -> bool:
    low, high = MODERATE
    h = profile.t1 if profile.t1 < profile.t3 - profile.t2 else profile.t3 - profile.t2
    theta0, theta3 = profile.theta0, profile.theta3
    return low <= abs(theta3 - theta0) / (h * h * h * h * h) <= high and \
        -high <= theta0 <= high and -high <= theta3 <= high


def _overflow(request: PlanRequest, started: float, cause: str) -> PlanResult:
    """The refusal of a request that cannot be computed in floating point."""
    limits = request.effective_limits()
    within = f' within {describe(limits)}' if limits else ''
    when = 'as fast as possible' if request.min_time else f'in {request.duration:g} s'
    message = (f'no move of {request.angle:g} rad {when}{within} can be computed in floating '
               f'point: {cause}')
    return PlanResult(PlanStatus.OVERFLOW, request, compute_time=time.perf_counter() - started,
                      refusal=message)


def _plan(request: PlanRequest, started: float) -> PlanResult:
    limits = request.effective_limits()
    if request.mode is not None:
        return _with_mode(request, limits, started)
    fastest = None
    if request.min_time:
        profile, evaluations = _min_time(request, limits), 0
    else:
        profile, evaluations, fastest = _fixed_time(request, limits)
    peaks = None if profile is None else profile.peaks(request.motor)
    if peaks is None or limits.worst(peaks)[1] > 1.0:
        return _infeasible(request, limits, peaks, started, fastest)
    elapsed = time.perf_counter() - started
    binding = limits.worst(peaks)[0] if request.min_time else None
    return PlanResult(PlanStatus.OK, request, profile, peaks, binding, evaluations, elapsed)


def _fixed_time(request: PlanRequest, limits: Limits
                ) -> tuple[Optional[Profile], int, Optional[Profile]]:
    """The profile, its profile evaluations, and the minimum-time profile if computed."""
    theta0, theta3, t3 = request.start, request.target, request.duration
    if request.method is Method.PAPER_B:
        return paper_profile(theta0, theta3, t3, request.b), 1, None
    if request.method is Method.SEARCH:
        result = subsection_search(theta0, theta3, t3)
        return result.profile, result.evaluations, None
    if not limits:
        return optimal_profile(theta0, theta3, t3), 1, None
    profile, fastest = limited_optimum(theta0, theta3, t3, limits, request.motor)
    return profile, 0, fastest


def _min_time(request: PlanRequest, limits: Limits) -> Profile:
    if request.method is Method.PAPER_B:
        make = lambda t3: paper_profile(request.start, request.target, t3, request.b)  # noqa
        estimate = max(request.duration if math.isfinite(request.duration) else 0.0, 1e-3)
        return make(shortest_duration(make, estimate, limits, request.motor,
                                      paper_duration_floor(request.b)))
    return minimum_time(request.start, request.target, limits, request.motor)


def _infeasible(request: PlanRequest, limits: Limits, peaks: Optional[Peaks],
                started: float, fastest: Optional[Profile]) -> PlanResult:
    """Name the limit that stops the move and the shortest duration that would meet all
    (the minimum-time profile, unless the fixed-time search computed it already)."""
    # the fixed-time search's minimum time ignores an acceleration limit: reuse it if it fits
    if fastest is None or not fits(fastest, limits, request.motor):
        fastest = _min_time(PlanRequest(request.start, request.target, request.duration,
                                        Method.PAPER_B if request.method is Method.PAPER_B
                                        else Method.OPTIMAL, request.b, limits, True,
                                        request.motor), limits)
    if request.method is Method.OPTIMAL and not request.min_time and \
            fastest.t3 <= request.duration:
        # the search missed a profile that exists: the shortest one, slowed down, fits
        slowed = slowed_down(fastest, request.duration)
        slowed_peaks = slowed.peaks(request.motor)
        if limits.worst(slowed_peaks)[1] <= 1.0:
            return PlanResult(PlanStatus.OK, request, slowed, slowed_peaks, None, 0,
                              time.perf_counter() - started)
    elapsed = time.perf_counter() - started
    name = limits.worst(peaks if peaks is not None else fastest.peaks(request.motor))[0]
    shortest = f'{fastest.t3:.6f}' if 1e-3 <= fastest.t3 < 1e6 else f'{fastest.t3:.6g}'
    # the paper's search does not aim at limits: the shortest duration is the optimum's
    method = ' (method optimal)' if request.method is Method.SEARCH else ''
    message = (f'{_unmet(name, limits, request.duration)}; the shortest feasible '
               f'duration{method} is {shortest} s')
    return PlanResult(PlanStatus.LIMIT_INFEASIBLE, request, binding_limit=name,
                      compute_time=elapsed,
                      refusal=message, shortest_duration=fastest.t3)


def _with_mode(request: PlanRequest, limits: Limits, started: float) -> PlanResult:
    """Plans that meet the vibration bound over the band: vibration_plan for the optimum,
    a check of the rigid plan for the paper's methods; refused otherwise."""
    spec = request.vibration_spec()
    rigid = None
    if request.method is Method.OPTIMAL:
        found = vibration_plan.minimum_time(request.start, request.target, spec, limits,
                                            request.motor) if request.min_time else \
            vibration_plan.fixed_time(request.start, request.target, request.duration, spec,
                                      limits, request.motor)
    else:
        rigid = _rigid(request)
        found = vibration_plan.settle(rigid.profile, spec, request.motor) if rigid.ok else None
        found = found if found is not None and found.band_residual <= spec.bound else None
    if found is None:
        return _vibration_refusal(request, limits, spec, started, rigid)
    elapsed = time.perf_counter() - started
    binding = vibration_plan.binding_limit(found, limits) if request.min_time else None
    profile = found.motion if found.shaper is None else None
    return PlanResult(PlanStatus.OK, request, profile, found.peaks, binding, 0, elapsed,
                      vibration=found, residual_vibration=found.residual,
                      residual_vibration_band=found.band_residual)


def _rigid(request: PlanRequest) -> PlanResult:
    """The plan of the request without its mode."""
    return plan(PlanRequest(request.start, request.target, request.duration, request.method,
                            request.b, request.limits, request.min_time, request.motor))


def _vibration_refusal(request: PlanRequest, limits: Limits,
                       spec: vibration_plan.VibrationSpec, started: float,
                       rigid: Optional[PlanResult]) -> PlanResult:
    """Name the bound and the shortest duration that meets it (within the limits, Table I's
    when none are set); or, where the limits cannot be met in the duration even without the
    mode (rigid: that plan, if made), the limit, as limit_infeasible, and the shortest
    duration that meets both."""
    within = limits if limits else Limits.table_one()
    # an optimal min-time request's own search was this one (its limits are never empty)
    searched = request.min_time and request.method is Method.OPTIMAL
    fastest = None if searched else vibration_plan.minimum_time(
        request.start, request.target, spec, within, request.motor)
    low, high = spec.band()
    what = (f'the residual vibration bound {spec.bound:g} m over {low:g}-{high:g} Hz '
            f'(zeta {spec.mode.damping:g})')
    if limits and not request.min_time:
        rigid = _rigid(request) if rigid is None else rigid
        if rigid.status is PlanStatus.LIMIT_INFEASIBLE:
            return _limits_refusal(request, limits, rigid, what, fastest, started)
    elapsed = time.perf_counter() - started
    when = 'in min-time mode' if request.min_time else f'in {request.duration:g} s'
    if request.method is not Method.OPTIMAL:
        when += f' with method {request.method.value}'
    shortest = (f'the shortest duration that meets it is {fastest.duration:.6f} s '
                f'(method optimal, within '
                f'{describe(within)})' if fastest is not None else
                'no duration found that meets it')
    return PlanResult(PlanStatus.VIBRATION_INFEASIBLE, request, binding_limit='vibration',
                      compute_time=elapsed,
                      refusal=f'{what} cannot be met {when}; {shortest}',
                      shortest_duration=None if fastest is None else fastest.duration)


def _unmet(name: str, limits: Limits, duration: float) -> str:
    """'the torque limit (1.27 N m) cannot be met in 0.15 s'."""
    return (f'the {name} limit ({getattr(limits, name):g} {UNITS[name]}) cannot be met in '
            f'{duration:g} s')


def _limits_refusal(request: PlanRequest, limits: Limits, rigid: PlanResult, bound: str,
                    fastest: Optional[vibration_plan.VibrationPlan],
                    started: float) -> PlanResult:
    """limit_infeasible for a request with a mode whose limits fail without it (rigid's
    refusal), with the shortest duration that meets the limits and the bound."""
    name = rigid.binding_limit
    shortest = (f'the shortest duration that meets it and {bound} is {fastest.duration:.6f} s'
                ' (method optimal)' if fastest is not None else
                f'no duration found that meets it and {bound}')
    return PlanResult(PlanStatus.LIMIT_INFEASIBLE, request, binding_limit=name,
                      compute_time=time.perf_counter() - started,
                      refusal=f'{_unmet(name, limits, request.duration)}; {shortest}',
                      shortest_duration=None if fastest is None else fastest.duration)


def describe(limits: Limits) -> str:
    """'voltage 24 V, torque 1.27 N m'."""
    return ', '.join(f'{name} {bound:g} {UNITS[name]}' for name, bound in limits.items())


def summary(profile: Profile, peaks: Peaks, binding: Optional[str] = None) -> str:
    """One line for people: move, duration and peak acceleration in degrees."""
    text = (f'{math.degrees(profile.theta3 - profile.theta0):.2f} deg in {profile.t3:.4f} s, '
            f'peak acceleration {math.degrees(peaks.acceleration):.0f} deg/s^2, '
            f'peak voltage {peaks.voltage:.2f} V')
    return text + (f', {binding} limit binds' if binding else '')
