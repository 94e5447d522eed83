"""The benches' one timing loop (bench/ is on sys.path when a bench runs as a script)."""
from __future__ import annotations

import time
from typing import Callable

import numpy as np


def timed(function: Callable[[], object], repeat: int) -> np.ndarray:
    """Seconds taken by each of repeat calls of function, after one call to warm up."""
    function()
    samples = np.empty(repeat)
    for i in range(repeat):
        start = time.perf_counter()
        function()
        samples[i] = time.perf_counter() - start
    return samples
