"""Plans made ahead: the moves between the rest positions, ready before anyone asks.

A request's compute time adds to the time the cover takes to open, so the
planner plans the open and close moves when its parameters change, from the
rest positions, and serves a request from a start within REST_TOLERANCE of
one of them with the plan made ahead. Any other request is planned when it
comes. A plan made ahead is for one exact request (every PlanRequest field but
the start, the sample period and the joint name): changed parameters make a
different request, so nothing stale is served even before prepare() runs again.
A plan made ahead also holds what is published for it (render: the node's
message), so a request served from it builds nothing.

A cover that comes to rest elsewhere (a move aborted, a drive that stops within its
goal tolerance but farther than REST_TOLERANCE from the target, a cover found half open
at start-up) is planned for ahead too, once the node sees it settled (Settling):
prepare_resting() keeps the moves from there beside the rest moves, in place of the last
such place's. Pure Python, no ROS.
"""
from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any, Callable, Iterable, Optional

from cover_planner.plan import PlanRequest, PlanResult, PlanStatus, plan
from cover_planner.trajectory import PointTrajectory

#: what plans a request: its result and, if it succeeded, its points at a sample period
Planner = Callable[[PlanRequest, float], tuple[PlanResult, Optional[PointTrajectory]]]

#: a start this close to a rest position (rad) is served with the plan from there; the
#: controller accepts a first point up to its start_tolerance (0.02 rad) away
REST_TOLERANCE = 1e-4


#: the most points a published trajectory has: 100 s at the 1 ms a sample period may be
#: (a min-time move of 1.4e7 s sampled every 0.77 s was 1.8e7 points, 0.4 GB: a hang)
MAX_POINTS = 100_000


def plan_points(request: PlanRequest, sample_period: float = 0.0) -> tuple[
        PlanResult, Optional[PointTrajectory]]:
    """plan(), and the points to publish if it succeeded (a Planner); too_many_points where
    the sample period would give more than MAX_POINTS."""
    result = plan(request)
    if not result.ok:
        return result, None
    duration = result.duration
    if sample_period > 0.0 and duration / sample_period > MAX_POINTS:
        return replace(result, status=PlanStatus.TOO_MANY_POINTS, refusal=(
            f'a {duration:.6g} s move sampled every {sample_period:g} s has '
            f'{duration / sample_period:.3g} points, more than the {MAX_POINTS} a trajectory '
            f'may carry: sample_period must be at least {duration / MAX_POINTS:.3g} s, or 0 '
            f'(phase boundaries only)')), None
    return result, result.points(sample_period)


@dataclass(frozen=True)
class Planned:
    """A plan and, if it succeeded, the points to publish and their rendering; ahead: made
    before the request came (no planning time in its answer)."""

    result: PlanResult
    points: Optional[PointTrajectory]
    message: Any = None
    ahead: bool = False


class PlanCache:
    """The plans between rest positions and from where the cover last came to rest, made
    ahead; everything else planned on demand."""

    def __init__(self, tolerance: float = REST_TOLERANCE,
                 planner: Planner = plan_points,
                 render: Optional[Callable[[PointTrajectory, str], Any]] = None) -> None:
        self.tolerance = tolerance
        self._planner = planner
        self._render = render
        self._ahead: dict[tuple, list[tuple[float, Planned]]] = {}
        self._resting: dict[tuple, list[tuple[float, Planned]]] = {}
        self.hits = 0
        self.misses = 0

    def prepare(self, requests: Iterable[PlanRequest], sample_period: float = 0.0,
                joint_name: str = '') -> None:
        """Forget every plan made before and plan these requests now."""
        self._resting = {}
        self._ahead = self._planned(requests, sample_period, joint_name)

    def prepare_resting(self, requests: Iterable[PlanRequest], sample_period: float = 0.0,
                        joint_name: str = '') -> None:
        """Plan these requests, from where the cover has come to rest, now; kept beside the
        rest moves in place of the plans an earlier call made."""
        self._resting = self._planned(requests, sample_period, joint_name)

    @property
    def held(self) -> int:
        """How many plans made ahead are held: the rest moves, and the moves from where the
        cover last came to rest."""
        return sum(len(plans) for made in (self._ahead, self._resting) for plans in made.values())

    def has_ahead(self, request: PlanRequest, sample_period: float = 0.0,
                  joint_name: str = '') -> bool:
        """Whether plan() would serve this request with a plan made ahead."""
        return self._made_ahead(request, sample_period, joint_name) is not None

    def plan(self, request: PlanRequest, sample_period: float = 0.0,
             joint_name: str = '') -> Planned:
        """The plan made ahead for this request if its start is a rest position, else a
        new one; sample_period and joint_name are how its points are published."""
        planned = self._made_ahead(request, sample_period, joint_name)
        if planned is not None:
            self.hits += 1
            return planned
        self.misses += 1
        return self._plan(request, sample_period, joint_name)

    def _made_ahead(self, request: PlanRequest, sample_period: float,
                    joint_name: str) -> Optional[Planned]:
        key = _key(request, sample_period, joint_name)
        for start, planned in (*self._ahead.get(key, ()), *self._resting.get(key, ())):
            if abs(request.start - start) <= self.tolerance:
                return planned
        return None

    def _planned(self, requests: Iterable[PlanRequest], sample_period: float,
                 joint_name: str) -> dict[tuple, list[tuple[float, Planned]]]:
        planned: dict[tuple, list[tuple[float, Planned]]] = {}
        for request in requests:
            planned.setdefault(_key(request, sample_period, joint_name), []).append(
                (request.start, replace(self._plan(request, sample_period, joint_name),
                                        ahead=True)))
        return planned

    def _plan(self, request: PlanRequest, sample_period: float, joint_name: str) -> Planned:
        result, points = self._planner(request, sample_period)
        if points is None:
            return Planned(result, None)
        return Planned(result, points,
                       self._render(points, joint_name) if self._render else None)


class Settling:
    """Whether the cover has come to rest: two looks in a row (a node's SETTLE_PERIOD apart)
    at most `still` apart, so that a plan made from there is still within its tolerance when
    a request comes."""

    def __init__(self, still: float = 0.25 * REST_TOLERANCE) -> None:
        self.still = still
        self._last: Optional[float] = None

    def settled(self, position: Optional[float]) -> bool:
        """Take a look: the measured position, or None where the cover may not be at rest
        (moving, or no fresh measurement); True once it is still."""
        last, self._last = self._last, position
        return position is not None and last is not None and abs(position - last) <= self.still


def rest_moves(open_position: float, closed_position: float,
               make: Callable[[float, float], PlanRequest]) -> list[PlanRequest]:
    """The open move (closed -> open) and the close move (open -> closed)."""
    return [make(closed_position, open_position), make(open_position, closed_position)]


def _key(request: PlanRequest, sample_period: float, joint_name: str) -> tuple:
    return (sample_period, joint_name) + tuple(getattr(request, f.name) for f in _FIELDS)


_FIELDS = tuple(f for f in fields(PlanRequest) if f.name != 'start')
