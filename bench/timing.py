"""The benches' one timing loop (bench/ is on sys.path when a bench runs as a script)."""
from __future__ import annotations

import time
from typing import Callable, Mapping

import numpy as np


def timed(function: Callable[[], object], repeat: int) -> np.ndarray:
    """Seconds taken by each of repeat calls of function, after one call to warm up."""
    return timed_together({'': (function, 1)}, repeat)['']


def timed_together(functions: Mapping[str, tuple[Callable[[], object], int]],
                   rounds: int) -> dict[str, np.ndarray]:
    """Seconds taken by each call of each function, name -> (function, calls per round),
    the functions taking turns round after round (after one call each to warm up): a
    machine that slows down for a while slows every function alike, so the ratios between
    them hold where one function timed in a block of its own would take the slow spell
    alone."""
    for function, _ in functions.values():
        function()
    samples: dict[str, list] = {name: [] for name in functions}
    for _ in range(rounds):
        for name, (function, calls) in functions.items():
            for _ in range(calls):
                start = time.perf_counter()
                function()
                samples[name].append(time.perf_counter() - start)
    return {name: np.array(values) for name, values in samples.items()}
