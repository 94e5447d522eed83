"""The paper's subsection search, reproduced as described, and what it converges to."""
import math

import pytest

from cover_planner.profile import paper_profile
from cover_planner.search import b_search, subsection_search

MOVE = math.radians(120.0)


def test_single_pass_from_b_021_stalls_near_the_start():
    """Each coordinate alone cannot improve the symmetric start much: the paper's
    four-coordinate search stops at 27,069 deg/s^2, not at b = 0.302."""
    result = subsection_search(0.0, MOVE, 0.2)
    peak = math.degrees(result.profile.peaks().acceleration)
    start = math.degrees(paper_profile(0.0, MOVE, 0.2, 0.21).peaks().acceleration)
    assert result.evaluations == 26 and result.rounds == 1
    assert peak < start
    assert peak == pytest.approx(27068.71, abs=0.01)
    assert result.profile.t1 == pytest.approx(0.042)


def test_more_rounds_converge_to_the_same_point():
    once = subsection_search(0.0, MOVE, 0.2)
    many = subsection_search(0.0, MOVE, 0.2, max_rounds=50)
    assert many.rounds == 2
    assert many.profile.peaks().acceleration == once.profile.peaks().acceleration


def test_b_search_runs_past_0302_to_the_end_of_the_family():
    result = b_search(0.0, MOVE, 0.2)
    b = result.profile.t1 / 0.2
    assert b == pytest.approx(0.499)
    assert math.degrees(result.profile.peaks().acceleration) == pytest.approx(18000.07, abs=0.01)
    assert result.evaluations == 23


def test_search_works_for_closing_moves_too():
    opening = subsection_search(0.0, MOVE, 0.2)
    closing = subsection_search(MOVE, 0.0, 0.2)
    assert closing.profile.peaks().acceleration == pytest.approx(
        opening.profile.peaks().acceleration, rel=1e-12)


@pytest.mark.parametrize('b', [0.0, 0.5, -1.0, math.inf])
def test_search_rejects_bad_start(b):
    with pytest.raises(ValueError, match='search start b'):
        subsection_search(0.0, MOVE, 0.2, b=b)
