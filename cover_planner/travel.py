"""The cover's travel, and the checks a trajectory passes before it moves anything.

Used by the controller's law (control.py) and by the planner. The travel is
checked on the interpolant the controller follows (the quintic Hermite between points,
trajectory.py) at its true extrema, not at samples: a feasible-looking trajectory between
two points inside the travel can still swing out of it between them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from cover_planner.codes import Reason
from cover_planner.codes import Refused as Refusal
from cover_planner.trajectory import PointTrajectory

OPEN_POSITION = math.radians(120.0)  # rad, the paper's theta3
CLOSED_POSITION = 0.0  # rad
#: rad beyond the rest positions the travel reaches by default (2.9 deg): a cover resting
#: at a rest position measures a little off it, and a plan starts where it measures
MARGIN = 0.05


@dataclass(frozen=True)
class Travel:
    """The positions (rad) the cover may be commanded to: [min_position, max_position]."""

    min_position: float = CLOSED_POSITION - MARGIN
    max_position: float = OPEN_POSITION + MARGIN

    def __post_init__(self) -> None:
        for name in ('min_position', 'max_position'):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ValueError(f'{name} must be finite, got {value!r}')
        if not self.min_position < self.max_position:
            raise ValueError(f'min_position {self.min_position!r} rad must be below '
                             f'max_position {self.max_position!r} rad')

    def contains(self, position: float) -> bool:
        return self.min_position <= position <= self.max_position

    def describe(self) -> str:
        return f'[min_position {self.min_position:.6g}, max_position {self.max_position:.6g}] rad'

    def check_position(self, name: str, position: float) -> None:
        """Refusal when position (a rest position, a measured start) is outside."""
        if not self.contains(position):
            raise Refusal(Reason.TRAVEL_LIMIT, f'{name} {position:.6g} rad is outside the '
                                               f'travel {self.describe()}')

    def check(self, points: PointTrajectory) -> None:
        """Refusal when the trajectory's goal is outside the travel, or when its interpolant
        goes farther out than the travel or than its own start: a cover found outside (after
        an abort it coasted past a limit) may be brought back in, never taken further out."""
        goal = float(points.positions[-1])
        if not self.contains(goal):
            raise Refusal(Reason.TRAVEL_LIMIT, f'goal {goal:.6g} rad is outside the travel '
                                               f'{self.describe()}')
        start = float(points.positions[0])
        allowed = Travel(min(self.min_position, start), max(self.max_position, start))
        t, position = farthest(points, 0.5 * (allowed.min_position + allowed.max_position))
        if not allowed.contains(position):
            raise Refusal(Reason.TRAVEL_LIMIT, f'trajectory reaches {position:.6g} rad at '
                                               f'{t:.6g} s, outside the travel {self.describe()}'
                                               + ('' if self.contains(start) else
                                                  f' and beyond its start {start:.6g} rad'))


def farthest(points: PointTrajectory, centre: float) -> tuple[float, float]:
    """(time, position) of the interpolant's position farthest from centre, exactly: its
    least or its greatest (PointTrajectory.extremes)."""
    least, greatest = points.extremes
    return greatest if abs(greatest[1] - centre) >= abs(least[1] - centre) else least


def check_timing(duration: float, start: int, now: int, period: float) -> None:
    """Refusal for a trajectory no control period could supervise: shorter than one period
    (its goal would be a step), or whose end (start + duration, ns) had passed by now."""
    if duration < period:
        raise Refusal(Reason.TOO_SHORT, f'trajectory lasts {duration:.6g} s, less than one '
                                        f'control period ({period:.6g} s)')
    late = (now - start) * 1e-9 - duration
    if late >= 0.0:
        raise Refusal(Reason.ENDED_BEFORE_START, f'trajectory ended {late:.6g} s before it '
                                                 f'was accepted (start stamped '
                                                 f'{(now - start) * 1e-9:.6g} s ago)')
