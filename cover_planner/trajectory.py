"""Trajectories as timed points, the way joint_trajectory_controller sees them.

A profile becomes points at its phase boundaries (and optionally every
sample period) carrying position, velocity and acceleration; between points
a quintic Hermite rebuilds it exactly, because each phase is a polynomial of
degree <= 5. Pure numpy; the ROS message conversion is in messages.py.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from cover_planner.motor import MotorParameters
from cover_planner.phase import peak_of
from cover_planner.profile import TIME_RESOLUTION, Peaks, Profile, horner, peak_abs, \
    polynomial_derivatives, quintic_hermite

#: joint_trajectory_controller rejects a last point that moves faster than this
REST_EPSILON = float(np.finfo(float).eps)


@dataclass(frozen=True)
class PointTrajectory:
    """Points (times from start in s, rad, rad/s, rad/s^2) of one joint, validated."""

    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray

    def __post_init__(self) -> None:
        arrays = [np.asarray(a, dtype=float) for a in
                  (self.times, self.positions, self.velocities, self.accelerations)]
        for name, value in zip(('times', 'positions', 'velocities', 'accelerations'), arrays):
            object.__setattr__(self, name, value)
        problem = _problem(*arrays)
        if problem:
            raise ValueError(problem)
        heights = np.diff(self.times)
        coeffs = quintic_hermite(self.positions[:-1], self.velocities[:-1],
                                 self.accelerations[:-1], self.positions[1:],
                                 self.velocities[1:], self.accelerations[1:], heights)
        object.__setattr__(self, '_derivatives', polynomial_derivatives(coeffs, 4))
        # plain floats for state_at(), which the controller calls every period: a handful
        # of scalar operations is several times faster in Python than a numpy call
        object.__setattr__(self, '_scalar', (self.times.tolist(), coeffs.tolist()))

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def coefficients(self, order: int = 0) -> np.ndarray:
        """(segments, 6) ascending coefficients of each segment's d^order theta / dt^order,
        in local time from the segment's first point (order 0..2)."""
        return self._derivatives[order]

    def peaks(self, motor: MotorParameters = MotorParameters()) -> Peaks:
        """Peak |velocity|, |acceleration|, |jerk|, |voltage| and |torque| of the
        interpolated trajectory, analytically (as Profile.peaks)."""
        if len(self.times) == 1:
            return Peaks(0.0, 0.0, 0.0, 0.0, 0.0)
        vel, acc, jerk = self._derivatives[1:4]
        stacked = np.stack([vel, acc, jerk, motor.voltage(vel, acc), motor.torque(vel, acc)])
        return Peaks(*_peaks_by_rows(stacked, np.diff(self.times)))

    def peak_acceleration(self) -> float:
        """Largest |acceleration| of the interpolated trajectory, from the roots of jerk."""
        if len(self.times) == 1:
            return 0.0
        return float(peak_abs(self._derivatives[2], np.diff(self.times)))

    @cached_property
    def extremes(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """(time, position) of the interpolant's least and of its greatest position, exactly:
        the points and every stationary point inside a segment that might pass them. Computed
        once, when first asked for (the controller asks on receipt, outside its lock)."""
        times, positions = self.times, self.positions
        candidates_t, candidates_p = [times], [positions]
        if len(times) > 1:
            widths = np.diff(times)
            normalised = self.coefficients(0)
            normalised = normalised * widths[:, None] ** np.arange(normalised.shape[1])
            # on 0 <= s <= 1 a segment stays within sum |a_k| (k >= 1) of its first point:
            # only those that might pass the points' range are solved
            reach = np.abs(normalised[:, 1:]).sum(axis=1)
            segments = np.flatnonzero((normalised[:, 0] + reach > positions.max()) |
                                      (normalised[:, 0] - reach < positions.min()))
            if segments.size:
                local, values = _stationary(normalised[segments])
                candidates_t.append((local * widths[segments, None] +
                                     times[segments, None]).ravel())
                candidates_p.append(values.ravel())
        t, p = np.concatenate(candidates_t), np.concatenate(candidates_p)
        least, greatest = int(np.argmin(p)), int(np.argmax(p))
        return (float(t[least]), float(p[least])), (float(t[greatest]), float(p[greatest]))

    def state_at(self, t: float) -> tuple[float, float, float]:
        """sample() at one time, in pure Python: position, velocity, acceleration."""
        times, coeffs = self._scalar
        if t < times[0] or t > times[-1] or len(times) == 1:
            return float(self.positions[0] if t < times[-1] else self.positions[-1]), 0.0, 0.0
        segment = min(bisect.bisect_right(times, t) - 1, len(coeffs) - 1)
        c0, c1, c2, c3, c4, c5 = coeffs[segment]
        tau = t - times[segment]
        position = c0 + tau * (c1 + tau * (c2 + tau * (c3 + tau * (c4 + tau * c5))))
        velocity = c1 + tau * (2.0 * c2 + tau * (3.0 * c3 + tau * (4.0 * c4 + tau * 5.0 * c5)))
        acceleration = 2.0 * c2 + tau * (6.0 * c3 + tau * (12.0 * c4 + tau * 20.0 * c5))
        return position, velocity, acceleration

    def evaluate(self, t, order: int = 0) -> np.ndarray:
        """d^order theta / dt^order (0..3) at times t; the first point before the start,
        the last point (at rest) after the end."""
        t = np.asarray(t, dtype=float)
        if len(self.times) == 1:
            return np.full(np.shape(t), self.positions[0] if order == 0 else 0.0)
        clipped = np.clip(t, self.times[0], self.times[-1])
        segment = np.clip(np.searchsorted(self.times, clipped, side='right') - 1,
                          0, len(self.times) - 2)
        value = horner(self._derivatives[order][segment], clipped - self.times[segment])
        if order == 0:
            return value
        return np.where((t < self.times[0]) | (t > self.times[-1]), 0.0, value)

    def sample(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration at times t (see evaluate)."""
        return self.evaluate(t, 0), self.evaluate(t, 1), self.evaluate(t, 2)


def _peaks_by_rows(coeffs: np.ndarray, widths: np.ndarray) -> list[float]:
    """peak_abs of each row of (rows, pieces, degree + 1) coefficients, exactly, with the
    roots sought only in pieces that may beat the largest end value.

    A polynomial on 0 <= s <= 1 lies within its Bernstein coefficients (convex hull), so a
    piece whose Bernstein coefficients are all within the best end value cannot hold the
    peak: most pieces of a trajectory are skipped without solving for a root.
    """
    columns = coeffs.shape[-1]
    normalised = coeffs * widths[:, None] ** np.arange(columns)
    ends = np.maximum(np.abs(normalised[..., 0]), np.abs(normalised.sum(axis=-1)))
    best = ends.max(axis=-1)
    hull = np.abs(normalised @ _bernstein(columns - 1)).max(axis=-1)
    peaks = []
    for row, level in enumerate(best.tolist()):
        for piece in np.flatnonzero(hull[row] > level).tolist():
            level = max(level, peak_of(normalised[row, piece].tolist()))
        peaks.append(level)
    return peaks


def _stationary(normalised: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(s, positions) at the roots of each segment's velocity, per segment (rows), from
    ascending coefficients in the normalised time s = tau / width (0 <= s <= 1).

    The roots are the eigenvalues of the velocity's companion matrix, all segments at once
    (20,000 segments in ~80 ms). Every root's real part clipped to [0, 1] is taken: each is
    a point on the path, so an extra candidate costs nothing and a root perturbed off the
    real axis is not missed.
    """
    degree = normalised.shape[1] - 2  # of the velocity
    velocity = normalised[:, 1:] * np.arange(1, degree + 2)
    scale = np.abs(velocity).max(axis=1)
    # a vanishing leading coefficient sends one root to infinity, where it is clipped; a
    # segment that does not move at all has every root at 0
    leading = velocity[:, -1]
    tiny = np.abs(leading) <= 1e-12 * scale
    leading = np.where(tiny, np.where(scale > 0.0, 1e-12 * scale, 1.0), leading)
    companion = np.zeros((len(normalised), degree, degree))
    companion[:, 1:, :-1] = np.eye(degree - 1)
    companion[:, :, -1] = -velocity[:, :-1] / leading[:, None]
    roots = np.clip(np.linalg.eigvals(companion).real, 0.0, 1.0)
    values = np.zeros(roots.shape)
    for k in range(normalised.shape[1] - 1, -1, -1):
        values = values * roots + normalised[:, k][:, None]
    return roots, values


@lru_cache(maxsize=None)
def _bernstein(degree: int) -> np.ndarray:
    """M with (power coefficients) @ M = Bernstein coefficients on [0, 1]:
    b_j = sum_{k <= j} C(j, k) / C(degree, k) c_k."""
    return np.array([[math.comb(j, k) / math.comb(degree, k) if k <= j else 0.0
                      for j in range(degree + 1)] for k in range(degree + 1)])


def _problem(times, positions, velocities, accelerations) -> str:
    """Why joint_trajectory_controller would refuse these points, or ''."""
    sizes = {len(times), len(positions), len(velocities), len(accelerations)}
    if len(sizes) != 1:
        return (f'field sizes differ: {len(times)} times, {len(positions)} positions, '
                f'{len(velocities)} velocities, {len(accelerations)} accelerations')
    if len(times) == 0:
        return 'trajectory has no points'
    for name, values in (('time_from_start', times), ('positions', positions),
                         ('velocities', velocities), ('accelerations', accelerations)):
        if not np.all(np.isfinite(values)):
            return f'{name} holds a non-finite value: {values[~np.isfinite(values)][0]!r}'
    if times[0] < 0.0:
        return f'time_from_start must not be negative, got {times[0]!r}'
    steps = np.diff(times)
    if np.any(steps <= 0.0):
        index = int(np.argmax(steps <= 0.0)) + 1
        return (f'time_from_start not strictly increasing at point {index}: '
                f'{times[index - 1]!r} then {times[index]!r}')
    if abs(velocities[-1]) > REST_EPSILON or abs(accelerations[-1]) > REST_EPSILON:
        return (f'last point is not at rest: velocity {velocities[-1]!r}, '
                f'acceleration {accelerations[-1]!r}')
    return ''


def profile_points(profile: Profile, sample_period: float = 0.0,
                   resolution: float = TIME_RESOLUTION) -> PointTrajectory:
    """Points at t0, t1, t2, t3 (t1 once when t1 == t2), plus every sample_period if > 0
    (except within half a period of those).

    Times are rounded to resolution (a message's Duration holds whole
    nanoseconds) and the profile is sampled at the rounded times. Planned
    profiles have their boundaries on that grid already (profile.on_time_grid),
    so the points rebuild them exactly. The last point is exactly
    at theta3 with velocity and acceleration 0.0.
    """
    if not (math.isfinite(sample_period) and sample_period >= 0.0):
        raise ValueError(f'sample_period must be finite and >= 0, got {sample_period!r}')
    times = list(profile.boundaries)
    if sample_period > 0.0:
        samples = np.arange(1, math.ceil(profile.t3 / sample_period)) * sample_period
        # a point just beside a boundary adds nothing and makes a segment so short that
        # its quintic loses digits to cancellation: keep half a period away
        gap = np.min(np.abs(samples[:, None] - profile.boundaries[None, :]), axis=1) \
            if samples.size else samples
        times.extend(samples[gap >= 0.5 * sample_period])
    times = np.unique(np.round(np.array(times) / resolution)) * resolution
    motion = profile.sample(times)
    positions, velocities, accelerations = (motion.position.copy(), motion.velocity.copy(),
                                            motion.acceleration.copy())
    positions[-1], velocities[-1], accelerations[-1] = profile.theta3, 0.0, 0.0
    return PointTrajectory(times, positions, velocities, accelerations)
