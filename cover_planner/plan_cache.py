"""Plans made ahead: the moves between the rest positions, ready before anyone asks.

A request's compute time adds to the time the cover takes to open, so the
planner plans the open and close moves when its parameters change, from the
rest positions, and serves a request from a start within REST_TOLERANCE of
one of them with the plan made ahead. Any other request is planned when it
comes. A plan made ahead is for one exact request (every PlanRequest field but
the start, and the sample period): changed parameters make a different request,
so nothing stale is served even before prepare() runs again. Pure Python, no ROS.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Callable, Iterable, Optional

from cover_planner.plan import PlanRequest, PlanResult, plan
from cover_planner.trajectory import PointTrajectory

#: a start this close to a rest position (rad) is served with the plan from there; the
#: controller accepts a first point up to its start_tolerance (0.02 rad) away
REST_TOLERANCE = 1e-4


@dataclass(frozen=True)
class Planned:
    """A plan and, if it succeeded, the points to publish."""

    result: PlanResult
    points: Optional[PointTrajectory]


class PlanCache:
    """The plans between rest positions, made ahead; everything else planned on demand."""

    def __init__(self, tolerance: float = REST_TOLERANCE,
                 planner: Callable[[PlanRequest], PlanResult] = plan) -> None:
        self.tolerance = tolerance
        self._planner = planner
        self._ahead: dict[tuple, list[tuple[float, Planned]]] = {}
        self.hits = 0
        self.misses = 0

    def prepare(self, requests: Iterable[PlanRequest], sample_period: float = 0.0) -> None:
        """Forget every plan made before and plan these requests now."""
        self._ahead = {}
        for request in requests:
            key = _key(request, sample_period)
            self._ahead.setdefault(key, []).append(
                (request.start, self._plan(request, sample_period)))

    def plan(self, request: PlanRequest, sample_period: float = 0.0) -> Planned:
        """The plan made ahead for this request if its start is a rest position, else a
        new one."""
        for start, planned in self._ahead.get(_key(request, sample_period), ()):
            if abs(request.start - start) <= self.tolerance:
                self.hits += 1
                return planned
        self.misses += 1
        return self._plan(request, sample_period)

    def _plan(self, request: PlanRequest, sample_period: float) -> Planned:
        result = self._planner(request)
        points = result.points(sample_period) if result.ok else None
        return Planned(result, points)


def rest_moves(open_position: float, closed_position: float,
               make: Callable[[float, float], PlanRequest]) -> list[PlanRequest]:
    """The open move (closed -> open) and the close move (open -> closed)."""
    return [make(closed_position, open_position), make(open_position, closed_position)]


def _key(request: PlanRequest, sample_period: float) -> tuple:
    return (sample_period,) + tuple(getattr(request, f.name) for f in _FIELDS)


_FIELDS = tuple(f for f in fields(PlanRequest) if f.name != 'start')
