"""The motor's drive as the sim sees it, with no ROS in it: stamped voltage commands kept
in stamp order, each applied at its stamp and held until the next (clamped to the supply),
dropped to 0 V when commands stop, and the plant integrated exactly over the time that
passes (interface.md, cover/voltage_command).

A command that arrives after its stamp applies on arrival and is counted late; one
stamped more than max_command_lead ahead of its arrival, older than command_timeout,
or with a non-finite voltage is dropped and counted, never applied.

Times are integer nanoseconds on the sim's clock (the controller's: system time).
"""
from __future__ import annotations

import heapq
import math
from collections import Counter
from enum import Enum
from typing import Optional

from cover_planner.control import NS, REST_DWELL_NS, REST_SPEED
from cover_planner.parameters import COMMAND_TIMEOUT
from cover_planner.plant import Plant

#: below this (rad/s^2) the held voltage balances the load: the motor will not start moving
REST_ACCELERATION = 1e-2
#: below this (m) the cover's tip no longer rings (1/500 of the paper's 5 um)
REST_DEFLECTION = 1e-8


class Fault(Enum):
    """Why a command was dropped (the /diagnostics keys), or what else was wrong."""

    AHEAD = 'too_far_ahead'
    STALE = 'stale'
    NON_FINITE = 'non_finite'
    WRONG_JOINT = 'wrong_joint'
    CLAMPED = 'clamped'  # applied, at the supply's bound
    TIMEOUT = 'timeout'  # no command for command_timeout: 0 V


DROPPED = (Fault.AHEAD, Fault.STALE, Fault.NON_FINITE, Fault.WRONG_JOINT)


class Drive:
    """A plant behind a zero-order hold that switches at each command's stamp."""

    def __init__(self, plant: Plant, now: int, max_voltage: float = 24.0,
                 command_timeout: float = COMMAND_TIMEOUT.default, load_torque: float = 0.0,
                 max_command_lead: float = 0.5) -> None:
        self.plant = plant
        self.time = now  # the instant the plant's state holds
        self.voltage = 0.0
        self.changed = now  # when the applied voltage or the load last changed
        self.faults: Counter[Fault] = Counter()
        self.applied = 0
        self.late = 0
        self.least_lead: Optional[int] = None  # ns from arrival to stamp, least since take
        self._queue: list[tuple[int, int, float]] = []  # (stamp, arrival order, voltage)
        self._received = 0
        self._commanded: Optional[int] = None  # when the last command applied
        self._arrived: Optional[int] = None  # when the last command was queued
        self._arrival_gap: Optional[int] = None  # and how long after the one before
        self.configure(max_voltage, command_timeout, load_torque, max_command_lead)

    def configure(self, max_voltage: float, command_timeout: float, load_torque: float,
                  max_command_lead: float = 0.5) -> None:
        if load_torque != getattr(self, 'load_torque', load_torque):
            self.changed = self.time
        self.max_voltage = max_voltage
        self.command_timeout = command_timeout
        self.load_torque = load_torque
        self.max_command_lead = max_command_lead

    @property
    def timeout_ns(self) -> int:
        return round(self.command_timeout * 1e9)

    def submit(self, voltage: float, stamp: int, arrival: int) -> Optional[Fault]:
        """A command received at arrival (ns) to apply from stamp; the fault it was dropped
        for, or None when it is queued (a late one for the instant it arrived)."""
        if not math.isfinite(voltage):
            return self._count(Fault.NON_FINITE)
        if stamp > arrival + round(self.max_command_lead * 1e9):
            return self._count(Fault.AHEAD)
        if stamp < arrival - self.timeout_ns:
            return self._count(Fault.STALE)
        lead = stamp - arrival
        self.least_lead = lead if self.least_lead is None else min(self.least_lead, lead)
        if stamp < arrival:
            self.late += 1
            stamp = arrival
        self._received += 1
        if self._arrived is not None:
            self._arrival_gap = arrival - self._arrived
        self._arrived = arrival
        heapq.heappush(self._queue, (max(stamp, self.time), self._received, voltage))
        return None

    def take_least_lead(self) -> Optional[int]:
        """The least lead (ns from arrival to stamp; negative: late) of the commands queued
        since the last call, None if none was; starts a new window. How close the
        commands come to their instants, before any is late."""
        least, self.least_lead = self.least_lead, None
        return least

    def reject(self, fault: Fault) -> Fault:
        """A command dropped before it reached the drive (e.g. another joint's name)."""
        return self._count(fault)

    def _count(self, fault: Fault) -> Fault:
        self.faults[fault] += 1
        return fault

    def advance_to(self, now: int) -> list[Fault]:
        """Integrate up to now, switching at each queued stamp on the way; the watchdog cuts
        the voltage command_timeout after the last command applied, at that very instant
        (as ros2_control's cmd_timeout). Returns what went wrong (clamps, timeouts)."""
        problems = []
        queue = self._queue
        while queue and queue[0][0] <= now:
            stamp, _, voltage = heapq.heappop(queue)
            problems += self._watchdog(stamp)
            self._integrate(stamp)
            problems += self._apply(voltage, stamp)
        problems += self._watchdog(now)
        self._integrate(now)
        return problems

    def _apply(self, voltage: float, stamp: int) -> list[Fault]:
        limit = self.max_voltage
        clamped = min(max(voltage, -limit), limit)
        if clamped != self.voltage:
            self.changed = stamp
        self.voltage = clamped
        self._commanded = stamp
        self.applied += 1
        return [self._count(Fault.CLAMPED)] if clamped != voltage else []

    def _watchdog(self, until: int) -> list[Fault]:
        if self._commanded is None or self.voltage == 0.0:
            return []
        cutoff = self._commanded + self.timeout_ns
        if until <= cutoff:
            return []
        self._integrate(cutoff)
        self.voltage, self.changed = 0.0, cutoff
        return [self._count(Fault.TIMEOUT)]

    def _integrate(self, until: int) -> None:
        if until > self.time:
            self.plant.step(self.voltage, (until - self.time) * NS, self.load_torque)
            self.time = until

    # rest -------------------------------------------------------------------------------
    def next_stamp(self) -> Optional[int]:
        """When the next queued command applies."""
        return self._queue[0][0] if self._queue else None

    def resting(self, busy_gap: int = 0) -> bool:
        """Nothing will change unless a command or a load does: the voltage and load have
        been steady for REST_DWELL, no queued command differs, the motor is still and the
        cover's tip has stopped ringing (interface.md, Rest); and commands do not come
        closer together than busy_gap (ns), the last within REST_DWELL: a controller at its
        full rate has not seen the rest yet (at start-up, a sim that idled before it) and
        wants the cover sampled at full rate."""
        plant = self.plant
        if self.time - self.changed < REST_DWELL_NS:
            return False
        if self._arrival_gap is not None and self._arrival_gap < busy_gap and \
                self.time - self._arrived < REST_DWELL_NS:
            return False
        if any(voltage != self.voltage for _, _, voltage in self._queue):
            return False
        if abs(plant.velocity) > REST_SPEED or abs(plant.acceleration) > REST_ACCELERATION:
            return False
        mode = plant.mode
        if mode is None:
            return True
        amplitude = math.hypot(plant.deflection, plant.deflection_rate / mode.natural_frequency)
        return amplitude <= REST_DEFLECTION
