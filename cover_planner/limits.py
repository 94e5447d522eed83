"""Kinematic and motor limits a plan must respect, and the defaults of Table I."""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Optional

from cover_planner.profile import Peaks

#: Table I: rated torque 1.27 N m; the supply is 24 V.
RATED_TORQUE = 1.27
SUPPLY_VOLTAGE = 24.0
#: every limit's name (a Limits and Peaks field) and unit, in Peaks order
UNITS = {'velocity': 'rad/s', 'acceleration': 'rad/s^2', 'jerk': 'rad/s^3', 'voltage': 'V',
         'torque': 'N m'}


@dataclass(frozen=True)
class Limits:
    """Upper bounds on the peak magnitudes along a profile; None means unlimited.

    Units: rad/s, rad/s^2, rad/s^3, V, N m. Field names match Peaks.
    """

    velocity: Optional[float] = None
    acceleration: Optional[float] = None
    jerk: Optional[float] = None
    voltage: Optional[float] = None
    torque: Optional[float] = None

    def __post_init__(self) -> None:
        items = tuple((name, getattr(self, name)) for name in UNITS
                      if getattr(self, name) is not None)
        for name, value in items:
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise ValueError(f'limit {name} must be a finite number > 0, got {value!r}')
            object.__setattr__(self, name, float(value))
        items = tuple((name, getattr(self, name)) for name, _ in items)
        # planning asks for these on every plan: computed once
        object.__setattr__(self, '_items', items)

    @classmethod
    def table_one(cls) -> 'Limits':
        """Torque and voltage limits of the paper's motor on a 24 V supply."""
        return cls(voltage=SUPPLY_VOLTAGE, torque=RATED_TORQUE)

    def items(self) -> list[tuple[str, float]]:
        """(name, bound) of the limits that are set, in Peaks order."""
        return list(self._items)

    def without(self, name: str) -> 'Limits':
        """The same limits with one of them removed."""
        return Limits(**{k: v for k, v in self.items() if k != name})

    def __bool__(self) -> bool:
        return bool(self._items)

    def ratios(self, peaks: Peaks) -> dict[str, float]:
        """peak / bound of every limit that is set (> 1 means violated)."""
        return {name: getattr(peaks, name) / bound for name, bound in self._items}

    def worst(self, peaks: Peaks) -> tuple[Optional[str], float]:
        """The limit with the largest peak / bound and that ratio (None, 0 if unlimited)."""
        if not self._items:
            return None, 0.0
        ratios = self.ratios(peaks)
        name = max(ratios, key=ratios.__getitem__)
        return name, ratios[name]


assert tuple(UNITS) == tuple(f.name for f in fields(Limits))
