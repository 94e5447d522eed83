"""The planner's admission rules and rest watch, without ROS: codes, not wording."""
import math

import pytest

from cover_planner.admission import LOST_REPORT, PENDING_GRACE, SETTLE_LOOKS, Admission
from cover_planner.codes import Reason

S = 1_000_000_000  # ns
OPEN = math.radians(120.0)


def at_rest(position=0.0, stamp=0):
    admission = Admission()
    admission.joint_state(position, 0.0, stamp)
    return admission


def test_a_request_from_a_fresh_state_at_rest_is_admitted():
    assert at_rest().request('open_position', OPEN, S // 10) == (Reason.NONE, '')


@pytest.mark.parametrize('setup, now, reason', [
    (lambda a: None, 0, Reason.NO_FEEDBACK),
    (lambda a: a.joint_state(0.0, 0.0, 0), S, Reason.STALE_FEEDBACK),  # 1 s > state_timeout
    (lambda a: a.joint_state(0.0, 0.2, 0), 0, Reason.BUSY),  # faster than rest_velocity
    (lambda a: a.joint_state(0.0, math.nan, 0), 0, Reason.BUSY),  # non-finite: moving
    (lambda a: (a.joint_state(0.0, 0.0, 0), a.motion_status('moving')), 0, Reason.BUSY),
    (lambda a: a.joint_state(OPEN - 1e-4, 0.0, 0), 0, Reason.AT_TARGET),
])
def test_refusals_carry_their_code(setup, now, reason):
    admission = Admission()
    setup(admission)
    code, text = admission.request('open_position', OPEN, now)
    assert code == reason and text


def test_a_non_finite_position_is_not_taken():
    admission = at_rest(0.3)
    admission.joint_state(math.inf, 0.0, 5)
    assert admission.position == 0.3 and admission.stamp == 0


def test_a_published_motion_holds_requests_until_reported_or_its_end_and_grace():
    admission = at_rest()
    admission.published(0, 0.2)
    end = round((0.2 + PENDING_GRACE) * S)
    admission.joint_state(0.0, 0.0, end - 1)
    assert admission.refusal(end - 1)[0] == Reason.BUSY
    assert admission.refusal(end)[0] == Reason.NONE
    admission.published(0, 0.2)
    admission.motion_status('succeeded')  # the controller reported: no longer pending
    assert admission.refusal(1)[0] == Reason.NONE


def test_a_moving_status_whose_end_never_comes_holds_requests_until_a_grace_has_passed():
    """A status sample lost under load once left the planner refusing `busy` for good."""
    admission = at_rest()
    admission.published(0, 0.2)
    admission.motion_status('moving')
    due = round((0.2 + LOST_REPORT) * S)
    admission.joint_state(0.0, 0.0, due - 1)
    assert admission.refusal(due - 1)[0] == Reason.BUSY
    assert admission.refusal(due)[0] == Reason.NONE
    # a motion someone else started is the controller's word alone, however long
    other = at_rest()
    other.motion_status('moving')
    other.joint_state(0.0, 0.0, 10 * due)
    assert other.refusal(10 * due)[0] == Reason.BUSY
    # an end reported clears the deadline: a 'moving' after it (a motion started elsewhere)
    # holds as long as the controller says so
    admission.published(due, 0.2)
    admission.motion_status('moving')
    admission.motion_status('succeeded')
    admission.motion_status('moving')
    admission.joint_state(0.0, 0.0, 100 * due)
    assert admission.refusal(100 * due)[0] == Reason.BUSY


def test_the_watch_finds_the_rest_position_after_two_still_looks():
    admission = at_rest(0.7)
    admission.motion_status('aborted')
    assert admission.watching
    assert admission.look(1) is None  # one look: nothing to compare with yet
    assert admission.look(2) == 0.7 and not admission.watching
    assert admission.look(3) is None


def test_the_watch_gives_up_on_a_cover_that_never_rests():
    admission = Admission()
    admission.watch()
    for look in range(SETTLE_LOOKS):
        admission.joint_state(0.01 * look, 0.0, look)
        assert admission.look(look) is None
    assert not admission.watching
