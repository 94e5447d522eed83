"""Plans made ahead: the moves between the rest positions, ready before anyone asks.

A request's compute time adds to the time the cover takes to open, so the
planner plans the open and close moves when its parameters change, from the
rest positions, and serves a request from a start within REST_TOLERANCE of
one of them with the plan made ahead. Any other request is planned when it
comes. A plan made ahead is for one exact request (every PlanRequest field but
the start, the sample period and the joint name): changed parameters make a
different request, so nothing stale is served even before prepare() runs again.
A plan made ahead also holds what is published for it (render: the node's
message), so a request served from it builds nothing. Pure Python, no ROS.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, Callable, Iterable, Optional

from cover_planner.plan import PlanRequest, PlanResult, plan
from cover_planner.trajectory import PointTrajectory

#: a start this close to a rest position (rad) is served with the plan from there; the
#: controller accepts a first point up to its start_tolerance (0.02 rad) away
REST_TOLERANCE = 1e-4


@dataclass(frozen=True)
class Planned:
    """A plan and, if it succeeded, the points to publish and their rendering."""

    result: PlanResult
    points: Optional[PointTrajectory]
    message: Any = None


class PlanCache:
    """The plans between rest positions, made ahead; everything else planned on demand."""

    def __init__(self, tolerance: float = REST_TOLERANCE,
                 planner: Callable[[PlanRequest], PlanResult] = plan,
                 render: Optional[Callable[[PointTrajectory, str], Any]] = None) -> None:
        self.tolerance = tolerance
        self._planner = planner
        self._render = render
        self._ahead: dict[tuple, list[tuple[float, Planned]]] = {}
        self.hits = 0
        self.misses = 0

    def prepare(self, requests: Iterable[PlanRequest], sample_period: float = 0.0,
                joint_name: str = '') -> None:
        """Forget every plan made before and plan these requests now."""
        self._ahead = {}
        for request in requests:
            key = _key(request, sample_period, joint_name)
            self._ahead.setdefault(key, []).append(
                (request.start, self._plan(request, sample_period, joint_name)))

    def plan(self, request: PlanRequest, sample_period: float = 0.0,
             joint_name: str = '') -> Planned:
        """The plan made ahead for this request if its start is a rest position, else a
        new one; sample_period and joint_name are how its points are published."""
        for start, planned in self._ahead.get(_key(request, sample_period, joint_name), ()):
            if abs(request.start - start) <= self.tolerance:
                self.hits += 1
                return planned
        self.misses += 1
        return self._plan(request, sample_period, joint_name)

    def _plan(self, request: PlanRequest, sample_period: float, joint_name: str) -> Planned:
        result = self._planner(request)
        if not result.ok:
            return Planned(result, None)
        points = result.points(sample_period)
        return Planned(result, points,
                       self._render(points, joint_name) if self._render else None)


def rest_moves(open_position: float, closed_position: float,
               make: Callable[[float, float], PlanRequest]) -> list[PlanRequest]:
    """The open move (closed -> open) and the close move (open -> closed)."""
    return [make(closed_position, open_position), make(open_position, closed_position)]


def _key(request: PlanRequest, sample_period: float, joint_name: str) -> tuple:
    return (sample_period, joint_name) + tuple(getattr(request, f.name) for f in _FIELDS)


_FIELDS = tuple(f for f in fields(PlanRequest) if f.name != 'start')
