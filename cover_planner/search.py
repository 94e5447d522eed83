"""The paper's subsection search (section III, Fig. 1), as the paper describes it.

Starting from the symmetric profile of section V at b = t1/t3, each of
t1, theta1, t2, theta2 in turn is moved in steps of 0.1, then 0.01, then
0.001 (of t3 for times, of the move for angles). The direction comes from
comparing the last peak acceleration a0 with the new one a1: a step that
lowers the peak is kept and repeated, one that does not turns the search
round or, when both directions fail, refines the step. The cruise velocity
follows from eq. 17, so t2 must stay above t1.

Section V's result is quoted for the one-parameter family b = t1/t3, so the
same search on b alone is here too (b_search).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from cover_planner.profile import Profile, on_time_grid, paper_duration_floor, paper_profile

PAPER_STEPS = (0.1, 0.01, 0.001)
PAPER_START_B = 0.21


@dataclass(frozen=True)
class SearchResult:
    """Where the search stopped, and what it cost."""

    profile: Profile
    evaluations: int
    rounds: int


class _Counted:
    """Peak |acceleration| of the profile a parameter vector names; counts its calls.

    make returns None for parameters outside the family (t2 <= t1, ...).
    """

    def __init__(self, make: Callable[[np.ndarray], Optional[Profile]]) -> None:
        self.make = make
        self.evaluations = 0

    def __call__(self, x: np.ndarray) -> float:
        self.evaluations += 1
        profile = self.make(x)
        return math.inf if profile is None else profile.peaks().acceleration


def _line_search(objective: _Counted, x: np.ndarray, index: int, best: float,
                 steps: tuple[float, ...]) -> tuple[np.ndarray, float]:
    """Fig. 1 on one coordinate: step while a1 < a0, else turn, else refine."""
    for step in steps:
        for direction in (1.0, -1.0):
            moved = False
            while True:
                trial = x.copy()
                trial[index] += direction * step
                peak = objective(trial)
                if not peak < best:
                    break
                x, best, moved = trial, peak, True
            if moved:
                break
    return x, best


def _subsection(make: Callable[[np.ndarray], Optional[Profile]], start: np.ndarray,
                steps: tuple[float, ...], max_rounds: int) -> SearchResult:
    """Line searches on each coordinate in turn, repeated while a round improves."""
    if max_rounds < 1:
        raise ValueError(f'max_rounds must be >= 1, got {max_rounds!r}')
    objective = _Counted(make)
    x, best = start, objective(start)
    rounds = 0
    while rounds < max_rounds:
        rounds += 1
        previous = best
        for index in range(len(x)):
            x, best = _line_search(objective, x, index, best, steps)
        if not best < previous:
            break
    return SearchResult(make(x), objective.evaluations, rounds)


def _check_start(b: float) -> None:
    if not (math.isfinite(b) and 0.0 < b < 0.5):
        raise ValueError(f'search start b must be in (0, 0.5), got {b!r}')


def subsection_search(theta0: float, theta3: float, t3: float, b: float = PAPER_START_B,
                      steps: tuple[float, ...] = PAPER_STEPS,
                      max_rounds: int = 1) -> SearchResult:
    """Section III: search t1, theta1, t2, theta2 in turn from the b profile.

    max_rounds = 1 is the single pass the paper describes; more rounds repeat
    the pass while it still lowers the peak.
    """
    _check_start(b)
    move = theta3 - theta0

    def make(x: np.ndarray) -> Optional[Profile]:
        t1, t2 = on_time_grid(x[0] * t3), on_time_grid(x[2] * t3)
        if not (0.0 < x[0] < x[2] < 1.0 and 0.0 < t1 < t2 < t3):
            return None  # outside the family, or its phases round to none on the grid
        theta1, theta2 = theta0 + x[1] * move, theta0 + x[3] * move
        return Profile(theta0, theta3, t1, theta1, t2, (theta2 - theta1) / (t2 - t1), t3)

    theta1 = 0.5 * b / (1.0 - b)
    return _subsection(make, np.array([b, theta1, 1.0 - b, 1.0 - theta1]), steps, max_rounds)


def b_search(theta0: float, theta3: float, t3: float, b: float = PAPER_START_B,
             steps: tuple[float, ...] = PAPER_STEPS) -> SearchResult:
    """Section V: the same subsection search on b alone, in the symmetric family."""
    _check_start(b)

    def make(x: np.ndarray) -> Optional[Profile]:
        if not (0.0 < x[0] <= 0.5 and t3 >= paper_duration_floor(x[0])):
            return None
        return paper_profile(theta0, theta3, t3, x[0])

    return _subsection(make, np.array([b]), steps, max_rounds=1)
