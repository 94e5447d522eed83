"""Travel limits and unsupervisable trajectories, in the pure control law: the hostile
trajectories of doc/safety.md, Travel limits, are refused with a reason code before
anything moves, and no trajectory becomes an unsupervised step to its goal."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from cover_planner.control import ABORTED, MOVING, SUCCEEDED, ControlLaw, ControlSettings
from cover_planner.motor import MotorParameters
from cover_planner.plan import PlanRequest, plan
from cover_planner.plant import Plant
from cover_planner.trajectory import PointTrajectory, profile_points
from cover_planner.travel import MARGIN, OPEN_POSITION, Reason, Refusal, Travel, farthest

MS = 1_000_000  # ns
TRAVEL = Travel()


def law_at(position=0.0, now=0, **settings):
    law = ControlLaw(ControlSettings(**settings), realtime=False)
    law.feedback(position, 0.0, now)
    return law


def refusal(law, points, now=0, start=None):
    with pytest.raises(Refusal) as caught:
        law.accept(points, now, start)
    return caught.value.reason


def test_the_default_travel_is_the_rest_positions_with_a_margin():
    assert (TRAVEL.min_position, TRAVEL.max_position) == (-MARGIN, OPEN_POSITION + MARGIN)


@pytest.mark.parametrize('low, high', [(1.0, 1.0), (2.0, 1.0), (math.nan, 1.0),
                                       (0.0, math.inf)])
def test_a_travel_that_is_empty_or_not_finite_is_refused_naming_the_value(low, high):
    with pytest.raises(ValueError, match='min_position|max_position'):
        Travel(low, high)


def test_a_smooth_feasible_trajectory_to_200_degrees_is_refused():
    points = profile_points(plan(PlanRequest(0.0, math.radians(200.0), 2.0)).profile)
    law = law_at()
    assert refusal(law, points) == Reason.TRAVEL_LIMIT
    assert law.state != MOVING and law.tick(MS) == 0.0


def test_three_radians_in_a_millisecond_is_refused_for_its_travel():
    law = law_at()
    assert refusal(law, PointTrajectory([0, 1e-3], [0, 3.0], [0, 0], [0, 0])) == \
        Reason.TRAVEL_LIMIT


def test_a_trajectory_shorter_than_a_control_period_is_refused():
    law = law_at()
    assert refusal(law, PointTrajectory([0, 0.9e-3], [0, 1.0], [0, 0], [0, 0])) == \
        Reason.TOO_SHORT
    assert refusal(law, PointTrajectory([0], [0], [0], [0])) == Reason.TOO_SHORT


def test_a_trajectory_whose_end_has_passed_is_refused():
    """Stamped to start 50 ms in the past, a 1 ms trajectory (to 1 rad, inside
    the travel here, so that only its timing is wrong)."""
    law = law_at(now=100 * MS)
    points = PointTrajectory([0, 0.02], [0, 1.0], [0, 0], [0, 0])
    assert refusal(law, points, 100 * MS, start=50 * MS) == Reason.ENDED_BEFORE_START
    assert law.tick(101 * MS) == 0.0


def test_a_trajectory_whose_end_passes_before_its_first_period_aborts_on_path_error():
    """Accepted just before its end, first looked at after it (a stalled control thread):
    the path tolerance still applies, so it is no step at full voltage to the goal."""
    law = law_at(now=0)
    law.tick(0)
    law.accept(PointTrajectory([0, 0.01], [0, 1.0], [0, 0], [0, 0]), 0)
    law.feedback(0.0, 0.0, 20 * MS)
    assert law.tick(20 * MS) == 0.0
    assert law.state == ABORTED and 'path_tolerance' in law.events[-1][1]


def test_the_path_between_points_is_checked_at_its_true_extremum():
    """Both points inside, the quintic between them swings out: the start velocity
    carries it below min_position."""
    points = PointTrajectory([0, 0.2], [0.0, 0.5], [-3.0, 0.0], [0.0, 0.0])
    low = points.evaluate(np.linspace(0, 0.2, 20001)).min()
    assert low < TRAVEL.min_position
    assert refusal(law_at(), points) == Reason.TRAVEL_LIMIT


def test_a_new_travel_stops_a_motion_and_a_hold_that_leave_it():
    narrow = ControlSettings(travel=Travel(-0.05, 1.0))
    loop_law = law_at()
    loop_law.accept(profile_points(plan(PlanRequest(0.0, OPEN_POSITION, 0.2)).profile), 0)
    loop_law.configure(narrow)
    assert loop_law.state == ABORTED and loop_law.tick(MS) == 0.0
    plant, law = Plant(MotorParameters()), law_at()
    law.accept(profile_points(plan(PlanRequest(0.0, 1.5, 0.2)).profile), 0)
    for now in range(0, 400 * MS, MS):
        law.feedback(plant.position, plant.velocity, now)
        plant.step(law.tick(now), 1e-3)
    assert law.state == SUCCEEDED and law.tick(400 * MS) != 0.0  # holding 1.5 rad
    law.configure(narrow)
    assert law.state == ABORTED and law.tick(401 * MS) == 0.0


def test_a_cover_found_outside_the_travel_is_brought_back_in_never_further_out():
    """After an abort the cover may coast past a limit: a move back in is followed to its
    goal; one that goes beyond where the cover is, or ends outside, is refused."""
    plant, law = Plant(MotorParameters(), position=2.5), law_at(position=2.5)
    law.accept(profile_points(plan(PlanRequest(2.5, OPEN_POSITION, 0.2)).profile), 0)
    for now in range(0, 400 * MS, MS):
        law.feedback(plant.position, plant.velocity, now)
        plant.step(law.tick(now), 1e-3)
    assert law.state == SUCCEEDED and TRAVEL.contains(plant.position)
    further_out = PointTrajectory([0, 0.2], [2.5, 2.6], [0.0, 0.0], [0.0, 0.0])
    assert refusal(law_at(position=2.5), further_out) == Reason.TRAVEL_LIMIT
    overshoot = PointTrajectory([0, 0.2], [2.5, 2.0], [3.0, 0.0], [0.0, 0.0])
    assert farthest(overshoot, 2.0)[1] > 2.5  # starts outward before it turns back
    assert refusal(law_at(position=2.5), overshoot) == Reason.TRAVEL_LIMIT
    ends_outside = PointTrajectory([0, 0.2], [2.5, 2.3], [0.0, 0.0], [0.0, 0.0])
    assert refusal(law_at(position=2.5), ends_outside) == Reason.TRAVEL_LIMIT


quintic = st.floats(-30.0, 30.0)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.floats(1e-3, 0.5), st.floats(-1.0, 3.0), quintic, quintic),
                min_size=1, max_size=6))
def test_the_farthest_position_is_the_interpolants_not_a_samples(rows):
    widths, positions, velocities, accelerations = map(list, zip(*rows))
    times = np.concatenate([[0.0], np.cumsum(widths)])
    points = PointTrajectory(times, [0.0] + positions, [0.0] + velocities[:-1] + [0.0],
                             [0.0] + accelerations[:-1] + [0.0])
    centre = 1.0
    t, position = farthest(points, centre)
    dense = points.evaluate(np.linspace(0.0, times[-1], 40001))
    sampled = np.abs(dense - centre).max()
    # never below what the samples show, and a point the path really passes through
    assert abs(position - centre) >= sampled - 1e-9 * max(1.0, sampled)
    assert position == pytest.approx(float(points.evaluate(t)), rel=1e-9, abs=1e-9)
    # and the least and greatest positions: points on the path, beyond every sample
    least, greatest = points.extremes
    assert least[1] <= dense.min() + 1e-9 * max(1.0, abs(dense.min()))
    assert greatest[1] >= dense.max() - 1e-9 * max(1.0, abs(dense.max()))
    for t, position in (least, greatest):
        assert position == pytest.approx(float(points.evaluate(t)), rel=1e-9, abs=1e-9)
