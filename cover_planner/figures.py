"""Figures in the style of the paper's Fig. 3-6 (planned motion) and Fig. 7-9 (tracking).

matplotlib with the Agg backend: no display is needed. Axes are in degrees,
as the paper's are.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping, Optional, Union

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.backend_bases import FigureCanvasBase  # noqa: E402
import numpy as np  # noqa: E402

from cover_planner.profile import Profile  # noqa: E402
from cover_planner.trajectory import PointTrajectory  # noqa: E402
from cover_planner.vibration import Mode, deflection  # noqa: E402


def figure_path_problem(flag: str, path: str) -> Optional[str]:
    """Why a figure cannot be written to path, found before the work that makes it: an
    empty name, a directory, a suffix naming no format matplotlib writes (without one it
    would write path + '.png', another file), or a path that does not open for writing (a
    file this creates is removed again: the figure comes later, after work that may fail)."""
    if not path:
        return f'{flag}: empty file name'
    target = Path(path)
    if target.is_dir():
        return f'{flag} {path}: is a directory'
    formats = sorted(FigureCanvasBase.get_supported_filetypes())
    if target.suffix[1:].lower() not in formats:
        return (f'{flag} {path}: the name must end in a format matplotlib writes, one of .'
                + ', .'.join(formats))
    existed = target.exists()
    try:
        with open(target, 'ab'):
            pass
    except OSError as error:
        return f"cannot write '{path}': {error.strerror}"
    if not existed:
        target.unlink()
    return None


def _sampled(motion: Union[Profile, PointTrajectory], t: np.ndarray) -> tuple:
    """Position, velocity and acceleration; breakpoints and acceleration pieces."""
    if isinstance(motion, Profile):
        samples = motion.sample(t)
        return (samples[:3], list(motion.boundaries), motion.coefficients(2).tolist())
    return motion.sample(t), list(motion.times), motion.coefficients(2).tolist()


def plot_profiles(path: str, profiles: Mapping[str, Union[Profile, PointTrajectory]],
                  mode: Optional[Mode] = None, samples: int = 801) -> None:
    """Position, velocity (Fig. 3, 5) and acceleration (Fig. 4, 6) of labelled motions;
    with a mode, a fourth panel of the tip deflection q (a Fig. 10), 0.3 s past the end."""
    rows = 3 if mode is None else 4
    figure, axes = plt.subplots(rows, 1, figsize=(7.0, 2.7 * rows), sharex=True)
    for index, (label, motion) in enumerate(profiles.items()):
        end = motion.t3 if isinstance(motion, Profile) else motion.duration
        t = np.linspace(0.0, end, samples)
        values, breakpoints, pieces = _sampled(motion, t)
        style = '-' if index == 0 else '--'
        for axis, series in zip(axes, values):
            axis.plot(t, np.degrees(series), style, label=label)
        peak = float(np.max(values[2]))
        axes[2].annotate(f'{math.degrees(peak):,.0f}', (t[np.argmax(values[2])],
                                                        math.degrees(peak)),
                         textcoords='offset points', xytext=(4, 4), fontsize=8)
        if mode is not None:
            after = np.linspace(0.0, end + 0.3, samples)
            q = [deflection(breakpoints, pieces, mode, float(x)) for x in after]
            axes[3].plot(after, np.asarray(q) * 1e6, style, label=label)
    names = ['position / deg', 'velocity / (deg/s)', 'acceleration / (deg/s$^2$)']
    if mode is not None:
        names.append(f'tip deflection / um ({mode.frequency:g} Hz, zeta {mode.damping:g})')
    for axis, name in zip(axes, names):
        axis.set_ylabel(name, fontsize=8 if mode is not None else None)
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


def plot_tip_deflection(path: str, series: Mapping[str, tuple[np.ndarray, np.ndarray]],
                        bound: float, title: str = '') -> None:
    """Measured tip deflection q of labelled moves against t from each start (a measured
    Fig. 10): q in um, and |q| on a log scale against the bound; series maps
    label -> (t (s), q (m))."""
    figure, axes = plt.subplots(2, 1, figsize=(7.0, 6.0), sharex=True)
    for index, (label, (t, q)) in enumerate(series.items()):
        style = '-' if index % 2 == 0 else '--'
        microns = np.asarray(q) * 1e6
        axes[0].plot(t, microns, style, label=label)
        axes[1].semilogy(t, np.maximum(np.abs(microns), 1e-3), style, linewidth=0.8)
    axes[1].axhline(bound * 1e6, color='k', linewidth=0.8)
    axes[1].annotate(f'{bound * 1e6:g} um', (0.0, bound * 1e6), textcoords='offset points',
                     xytext=(2, 3), fontsize=8)
    axes[1].set_ylim(1e-2, None)
    axes[0].set_ylabel('tip deflection q / um')
    axes[1].set_ylabel('|q| / um')
    for axis in axes:
        axis.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[0].set_title(title, fontsize=9)
    axes[-1].set_xlabel('t from the trajectory start / s')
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
