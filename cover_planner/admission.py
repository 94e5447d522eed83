"""The planner's admission rules and rest watch, with no ROS in it (as control.ControlLaw is
for the controller).

A request may start a motion only from a fresh measured state of a cover at rest: a joint
state received, not older than state_timeout, no motion running (the controller's status,
or a trajectory published and not yet reported on), the joint slower than rest_velocity,
and the target farther than goal_tolerance. After a motion's end and after new settings,
the planner looks at the newest state every SETTLE_PERIOD until the cover is still, so that
it can plan the moves from there ahead. Times are integer nanoseconds on the node's clock.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

from cover_planner.codes import ENDED, MotionState, Reason
from cover_planner.plan_cache import Settling

PENDING_GRACE = 1.0  # s past a published motion's end without word from the controller
#: s past the end of a motion this planner published after which a `moving` with no end
#: reported is taken as a report lost (a controller of ours once latched `moving` after its
#: `aborted`, sent from two threads; another controller may do worse): the controller
#: itself refuses a trajectory while it moves, and reports within its goal_time (0.5 s by
#: default) after the end
LOST_REPORT = 5.0
SETTLE_PERIOD = 0.05  # s between looks at the joint state while waiting for the cover to rest
SETTLE_LOOKS = 100  # looks (5 s) after which a cover that never came to rest is left alone
#: new settings' plans wait while a motion runs, looking every SETTLE_PERIOD, this many looks
#: at most (5 s: a controller that died mid-motion says nothing more)
DEFERRED_LOOKS = 100


@dataclass(frozen=True)
class AdmissionSettings:
    """The planner parameters the rules read; SI units."""

    joint_name: str = 'cover_joint'
    goal_tolerance: float = 1e-3  # rad: a request this close to its target is refused
    state_timeout: float = 0.5  # s: a request on an older joint state is refused
    rest_velocity: float = 0.05  # rad/s: a request while the joint moves faster is refused


class Admission:
    """Whether a request may start a motion now, and where the cover came to rest."""

    def __init__(self, settings: AdmissionSettings = AdmissionSettings()) -> None:
        self.settings = settings
        self.position: Optional[float] = None  # rad, of the newest joint state
        self.velocity = 0.0
        self.stamp = 0  # ns, of the newest joint state
        self.motion_state = MotionState.IDLE
        self.watching = False  # looking for the cover at rest
        self.looks = 0
        self._pending_until: Optional[int] = None  # published, not yet confirmed (ns)
        self._report_due: Optional[int] = None  # when its end must have been reported (ns)
        self._settling = Settling()

    # inputs -----------------------------------------------------------------------------
    def joint_state(self, position: Optional[float], velocity: Optional[float],
                    stamp: int) -> None:
        """The newest measured state; one without a finite position is ignored."""
        if position is None or not math.isfinite(position):
            return
        self.position, self.stamp = position, stamp
        # no velocity sent: rest is judged by the controller's status alone; a non-finite
        # one is taken as moving
        velocity = 0.0 if velocity is None else velocity
        self.velocity = velocity if math.isfinite(velocity) else math.inf

    def motion_status(self, state: str) -> None:
        """The controller's state; after a motion's end the cover may come to rest anywhere."""
        self.motion_state = state
        if state != MotionState.IDLE:
            self._pending_until = None
        if state in ENDED:
            self._report_due = None
            self.watch()

    def published(self, now: int, duration: float) -> None:
        """A trajectory went out at now: busy until the controller reports on it, or the
        motion would have ended; its end starts the watch again."""
        self._pending_until = now + round((duration + PENDING_GRACE) * 1e9)
        self._report_due = now + round((duration + LOST_REPORT) * 1e9)
        self.watching = False

    # rules ------------------------------------------------------------------------------
    def in_motion(self, now: int) -> bool:
        """Whether a motion runs: the controller says so (for a motion this planner
        published, until LOST_REPORT past its end), or a trajectory went out and it has not
        reported on it yet (while the control loop runs at its full rate)."""
        moving = self.motion_state == MotionState.MOVING and \
            (self._report_due is None or now < self._report_due)
        return moving or (self._pending_until is not None and now < self._pending_until)

    def refusal(self, now: int) -> tuple[Reason, str]:
        """Why no motion may start from the newest joint state at now (Reason.NONE if one
        may) and a line for people."""
        settings = self.settings
        if self.position is None:
            return Reason.NO_FEEDBACK, f'no joint state received yet for {settings.joint_name!r}'
        age = (now - self.stamp) * 1e-9
        if age > settings.state_timeout:
            return Reason.STALE_FEEDBACK, (f'the newest joint state is {age:.3g} s old '
                                           f'(state_timeout {settings.state_timeout:g} s): '
                                           f'is the drive running?')
        if self.in_motion(now) or abs(self.velocity) > settings.rest_velocity:
            return Reason.BUSY, (f'a motion is still running (state {self.motion_state}, '
                                 f'velocity {self.velocity:.3g} rad/s); request again when '
                                 f'it has ended')
        return Reason.NONE, ''

    def request(self, target_name: str, target: float, now: int) -> tuple[Reason, str]:
        """Why a move to target may not start now (Reason.NONE if it may)."""
        reason, text = self.refusal(now)
        if reason:
            return reason, text
        if abs(target - self.position) <= self.settings.goal_tolerance:
            return Reason.AT_TARGET, (f'already at {target_name} {target:.6g} rad (measured '
                                      f'{self.position:.6g} rad)')
        return Reason.NONE, ''

    # the rest watch ---------------------------------------------------------------------
    def watch(self) -> None:
        """Look for the cover at rest from now on (SETTLE_LOOKS looks)."""
        self.looks = 0
        self._settling = Settling()
        self.watching = True

    def look(self, now: int) -> Optional[float]:
        """One look, SETTLE_PERIOD after the last: the position once the cover is still
        (the watch then ends, as it does after SETTLE_LOOKS looks), else None."""
        if not self.watching:
            return None
        self.looks += 1
        still = self._settling.settled(None if self.refusal(now)[0] else self.position)
        if still or self.looks >= SETTLE_LOOKS:
            self.watching = False
        return self.position if still else None
