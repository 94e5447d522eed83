"""The cover's first bending mode (interface.md, "Flexible cover"), excited by the hub:

    q'' + 2 zeta wn q' + wn^2 q = -L theta''

Pure Python; no ROS. The sim integrates it, the planner plans against it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

#: interface.md's defaults
DEFAULT_DAMPING = 0.02
DEFAULT_LEVER = 0.3
DEFAULT_MAX_RESIDUAL = 5e-6
DEFAULT_FREQUENCY_TOLERANCE = 0.1


@dataclass(frozen=True)
class Mode:
    """Natural frequency (Hz), damping ratio zeta and effective lever L (m) of the mode."""

    frequency: float
    damping: float = DEFAULT_DAMPING
    lever: float = DEFAULT_LEVER

    def __post_init__(self) -> None:
        if not (math.isfinite(self.frequency) and self.frequency > 0.0):
            raise ValueError(f'mode frequency must be finite and > 0 Hz, got {self.frequency!r}')
        if not (math.isfinite(self.damping) and 0.0 <= self.damping < 1.0):
            raise ValueError(f'mode damping must be in [0, 1), got {self.damping!r}')
        if not (math.isfinite(self.lever) and self.lever > 0.0):
            raise ValueError(f'mode lever must be finite and > 0 m, got {self.lever!r}')

    @property
    def natural_frequency(self) -> float:
        """wn (rad/s)."""
        return 2.0 * math.pi * self.frequency

    @property
    def damped_frequency(self) -> float:
        """wd = wn sqrt(1 - zeta^2) (rad/s)."""
        return self.natural_frequency * math.sqrt(1.0 - self.damping**2)

    def scaled(self, factor: float) -> 'Mode':
        """The same mode at factor times the frequency (a point of a tolerance band)."""
        return Mode(self.frequency * factor, self.damping, self.lever)


def check_tolerance(tolerance: float) -> float:
    """A relative band half-width in [0, 1): the band (1 -+ f) mode_frequency stays above 0 Hz."""
    if not (math.isfinite(tolerance) and 0.0 <= tolerance < 1.0):
        raise ValueError(f'frequency tolerance must be in [0, 1) so that the band stays above '
                         f'0 Hz, got {tolerance!r}')
    return tolerance
