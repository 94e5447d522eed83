"""Figures in the style of the paper's Fig. 3-6 (planned motion) and Fig. 7-9 (tracking).

matplotlib with the Agg backend: no display is needed. Axes are in degrees,
as the paper's are.
"""
from __future__ import annotations

import math
from typing import Mapping

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cover_planner.profile import Profile  # noqa: E402


def plot_profiles(path: str, profiles: Mapping[str, Profile], samples: int = 801) -> None:
    """Position, velocity (Fig. 3, 5) and acceleration (Fig. 4, 6) of labelled profiles."""
    figure, axes = plt.subplots(3, 1, figsize=(7.0, 8.0), sharex=True)
    for index, (label, profile) in enumerate(profiles.items()):
        t = np.linspace(0.0, profile.t3, samples)
        motion = profile.sample(t)
        style = '-' if index == 0 else '--'
        for axis, values in zip(axes, motion[:3]):
            axis.plot(t, np.degrees(values), style, label=label)
        peak = math.degrees(profile.peaks().acceleration)
        axes[2].annotate(f'{peak:,.0f}', (t[np.argmax(motion.acceleration)], peak),
                         textcoords='offset points', xytext=(4, 4), fontsize=8)
    for axis, name in zip(axes, ('position / deg', 'velocity / (deg/s)',
                                 'acceleration / (deg/s$^2$)')):
        axis.set_ylabel(name)
        axis.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel('t / s')
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def plot_tracking(path: str, time: np.ndarray, planned: np.ndarray, measured: np.ndarray,
                  title: str = '') -> None:
    """Planned (y_d, v_d, a_d) against measured (y, v, a): Fig. 7-9.

    planned and measured have rows position, velocity, acceleration (SI).
    """
    figure, axes = plt.subplots(3, 1, figsize=(7.0, 8.0), sharex=True)
    names = (('y_d', 'y', 'position / deg'), ('v_d', 'v', 'velocity / (deg/s)'),
             ('a_d', 'a', 'acceleration / (deg/s$^2$)'))
    for axis, (want, got, unit), ref, meas in zip(axes, names, planned, measured):
        axis.plot(time, np.degrees(ref), '-', label=want)
        axis.plot(time, np.degrees(meas), '--', label=got)
        axis.set_ylabel(unit)
        axis.grid(True, alpha=0.3)
        axis.legend(fontsize=8)
    axes[0].set_title(title)
    axes[-1].set_xlabel('t / s')
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def plot_identification(path: str, t: np.ndarray, measured: np.ndarray, fitted: np.ndarray,
                        motion: tuple[float, float], title: str) -> None:
    """Measured against fitted tip deflection (um), the move shaded."""
    figure, axis = plt.subplots(figsize=(8.0, 4.0))
    axis.axvspan(*motion, color='0.9', label='move')
    axis.plot(t, measured * 1e6, '.', markersize=2, label='measured')
    axis.plot(t, fitted * 1e6, '-', linewidth=1, label='fitted')
    axis.set_xlabel('t / s')
    axis.set_ylabel('tip deflection / um')
    axis.set_title(title, fontsize=9)
    axis.grid(True, alpha=0.3)
    axis.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
