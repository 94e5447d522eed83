"""The motor's drive as the sim sees it, with no ROS in it: the last command held
(clamped to the supply, non-finite as 0 V), dropped to 0 V when commands stop,
and the plant integrated exactly over the time that passes.

Times are integer nanoseconds on the sim's clock.
"""
from __future__ import annotations

import math
from typing import Optional

from cover_planner.plant import Plant

NS = 1e-9


class Drive:
    """A plant behind a zero-order hold that switches when a command arrives."""

    def __init__(self, plant: Plant, now: int, max_voltage: float = 24.0,
                 command_timeout: float = 0.05, load_torque: float = 0.0) -> None:
        self.plant = plant
        self.time = now  # the instant the plant's state holds
        self.voltage = 0.0
        self._commanded: Optional[int] = None
        self.configure(max_voltage, command_timeout, load_torque)

    def configure(self, max_voltage: float, command_timeout: float, load_torque: float) -> None:
        self.max_voltage = max_voltage
        self.command_timeout = command_timeout
        self.load_torque = load_torque

    def command(self, voltage: float, now: int) -> list[tuple[str, str]]:
        """A new voltage from now on; returns (kind, text) for what was wrong with it."""
        problems = self.advance_to(now)  # the old voltage acted until now
        limit = self.max_voltage
        if not math.isfinite(voltage):
            problems.append(('nan', f'non-finite voltage {voltage!r} treated as 0 V'))
            voltage = 0.0
        elif abs(voltage) > limit:
            problems.append(('clamp', f'voltage {voltage:g} V clamped to +-{limit:g} V'))
        self.voltage = min(max(voltage, -limit), limit)
        self._commanded = max(now, self.time)
        return problems

    def advance_to(self, now: int) -> list[tuple[str, str]]:
        """Integrate up to now; the watchdog cuts the voltage command_timeout after the last
        command, at that very instant (as ros2_control's cmd_timeout)."""
        problems = []
        if self._commanded is not None and self.voltage != 0.0:
            cutoff = self._commanded + round(self.command_timeout * 1e9)
            if now > cutoff:
                self._integrate(cutoff)
                self.voltage = 0.0
                problems.append(('timeout', f'no command for {self.command_timeout:g} s: 0 V'))
        self._integrate(now)
        return problems

    def _integrate(self, until: int) -> None:
        if until > self.time:
            self.plant.step(self.voltage, (until - self.time) * NS, self.load_torque)
            self.time = until
