"""Identify the motor of eq. 23, theta/u = K1 / (s (Tm s + 1)), from a recording; no ROS.

Input: the voltage commands, each applied from its instant and held until the next (the
drive's zero-order hold, clamped to the supply, cut to 0 V command_timeout after the last
command as the sim's watchdog does), and the hub angle at the joint_states instants.

Between switching instants the motor integrates exactly (eq. 24-26, plant.motor_step):
with Tm fixed, theta at every sample is linear in K1 and in the initial state
(theta0, omega0), so those are solved by least squares inside every evaluation (variable
projection) and Tm alone is searched: a logarithmic grid, then a bounded 1-D minimisation.
All four are then polished together by nonlinear least squares, whose covariance, scaled
by the residual variance, gives the one-sigma uncertainties. Position is the measurement;
velocity is not used (a real drive's velocity is derived from it).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np
from scipy.optimize import least_squares, minimize_scalar

from cover_planner.identify import ChoiceError, IdentificationError, covariance
from cover_planner.parameters import COMMAND_TIMEOUT as DRIVE_COMMAND_TIMEOUT, \
    SUPPLY_VOLTAGE

#: the sim's defaults: the supply it clamps to (V) and its watchdog (s)
MAX_VOLTAGE = SUPPLY_VOLTAGE.default
COMMAND_TIMEOUT = DRIVE_COMMAND_TIMEOUT.default
#: the smallest supply taken for a drive's (V): no drive resolves an output below a
#: millivolt, and a clamp to 1e-100 V gave K1 = 8e-100, to 1e-300 V an overflow in the fit
MIN_VOLTAGE = 1e-3
#: joint_states received within this of their stamps: the recorder shares their clock (s)
SAME_CLOCK_S = 1.0
#: Tm search range (s) and grid density (points per decade)
TM_LOWEST = 1e-4
TM_HIGHEST = 10.0
TM_PER_DECADE = 8
#: within one block of the exact recursion, exp(elapsed / Tm) stays below exp(this)
BLOCK_EXPONENT = 600.0
#: fewest position samples under commands, and the smallest move (in noise deviations)
MIN_SAMPLES = 20
NOISE_MULTIPLE = 20.0
#: a fit whose residual exceeds this many position-noise deviations does not explain the
#: recording (the warning of MotorIdentification.misfit)
MISFIT_MULTIPLE = 5.0


@dataclass(frozen=True)
class MotorRecord:
    """Voltage commands (instants from which each applies, s; volts as commanded) and hub
    angle samples (s, rad), all on one clock."""

    command_time: np.ndarray
    voltage: np.ndarray
    state_time: np.ndarray
    position: np.ndarray


@dataclass(frozen=True)
class AppliedInput:
    """The voltage the motor saw: level[j] (V) from switch[j] until switch[j + 1]."""

    switch: np.ndarray
    level: np.ndarray


@dataclass(frozen=True)
class MotorIdentification:
    """K1 (rad/(V s)) and Tm (s) of eq. 23 with one-sigma uncertainties, and the fit."""

    gain: float
    time_constant: float
    gain_std: float
    time_constant_std: float
    residual_rms: float
    noise: float
    fit_start: float
    fit_end: float
    samples: int
    commands: int
    clamped: int
    load_voltage: Optional[float] = None  # V, a constant load's equivalent (K2 Mc / K1)
    load_voltage_std: Optional[float] = None

    @property
    def misfit(self) -> bool:
        """The residual is well above the position noise: the model or the timing is off."""
        return self.residual_rms > MISFIT_MULTIPLE * max(self.noise, 1e-12)

    def as_json(self) -> dict:
        return {'motor_gain': self.gain, 'motor_time_constant': self.time_constant,
                'motor_gain_std': self.gain_std,
                'motor_time_constant_std': self.time_constant_std,
                'motor_residual_rms_rad': self.residual_rms,
                'motor_fit_start_s': self.fit_start, 'motor_fit_end_s': self.fit_end,
                'motor_samples': self.samples, 'motor_commands': self.commands,
                'motor_clamped_commands': self.clamped,
                'motor_load_voltage_v': self.load_voltage,
                'motor_load_voltage_std_v': self.load_voltage_std}

    def yaml_items(self) -> str:
        """The parameter file's motor entries (controller, planner and sim all take them)."""
        return (f'motor_gain: {self.gain:.6g}, '
                f'motor_time_constant: {self.time_constant:.6g}')


def applied_input(command_time, voltage, max_voltage: float = MAX_VOLTAGE,
                  command_timeout: float = COMMAND_TIMEOUT, command_delay: float = 0.0
                  ) -> AppliedInput:
    """What the drive applies (cover_sim.drive): each command clamped to +-max_voltage
    from its instant (+ command_delay, a drive's known output latency) until the next, and
    0 V from command_timeout after a command that no other follows within that time. A
    non-finite command is dropped, as the drive drops it: the voltage before it holds.
    Commands at one instant: the last recorded wins."""
    check_supply(max_voltage)
    _positive('command_timeout', command_timeout)
    if not math.isfinite(command_delay):
        raise IdentificationError(f'command_delay must be finite, got {command_delay!r}')
    t, u = _placed(command_time, voltage, command_delay)
    u = np.clip(u, -max_voltage, max_voltage)
    cut = np.append(np.diff(t) > command_timeout, True)
    switch = np.concatenate((t, t[cut] + command_timeout))
    level = np.concatenate((u, np.zeros(int(cut.sum()))))
    order = np.argsort(switch, kind='stable')
    return AppliedInput(switch[order], level[order])


def _placed(command_time, voltage, command_delay: float = 0.0
            ) -> tuple[np.ndarray, np.ndarray]:
    """The finite commands' instants (+ command_delay) in order, and their volts; of
    commands at one instant, the last recorded."""
    t = np.asarray(command_time, dtype=float) + command_delay
    u = np.asarray(voltage, dtype=float)
    if t.size == 0:
        raise IdentificationError('no voltage commands: the record has no cover/voltage_command')
    placed = np.isfinite(t) & np.isfinite(u)
    t, u = t[placed], u[placed]
    if t.size == 0:
        raise IdentificationError('no finite voltage commands could be placed in time')
    order = np.argsort(t, kind='stable')
    t, u = t[order], u[order]
    keep = np.append(t[1:] != t[:-1], True)  # the last of equal instants
    return t[keep], u[keep]


def check_supply(max_voltage: float) -> None:
    """IdentificationError unless max_voltage (V) is finite and at least MIN_VOLTAGE."""
    _positive('max_voltage', max_voltage)
    if max_voltage < MIN_VOLTAGE:
        raise IdentificationError(f"max_voltage {max_voltage:g} V is below {MIN_VOLTAGE:g} V: "
                                  f"no drive's supply")


def check_watchdog(command_time, voltage, command_timeout: float) -> None:
    """ChoiceError when command_timeout is shorter than the commands' median spacing: the
    watchdog would cut every command to 0 V before the next came (a 1e-4 s watchdog on 1 ms
    commands read K1 10 times too large, a 1e-9 s one left the fit nothing to start from)."""
    t = _placed(command_time, voltage)[0]
    if t.size < 2:
        return
    spacing = float(np.median(np.diff(t)))
    if command_timeout < spacing:
        raise ChoiceError('command_timeout', command_timeout,
                          f"shorter than the commands' spacing ({spacing:.3g} s median): the "
                          f'watchdog would cut each command to 0 V before the next')


def receipt_instants(command_receipt, state_receipt, state_stamp) -> np.ndarray:
    """Instants (on the joint_states stamps' clock, s) from which unstamped commands
    (std_msgs/Float64) applied, from their receive times: those themselves when the
    recorder's clock is the stamps' (joint_states received within SAME_CLOCK_S of their
    stamps, as in realtime or with use_sim_time); otherwise (a wall-clock recorder in
    simulated time) the stamp of the last joint_states received before the command, the
    state it answers, from whose instant the simulated drive applies it. NaN for a command
    received before any state."""
    command_receipt = np.asarray(command_receipt, dtype=float)
    state_receipt = np.asarray(state_receipt, dtype=float)
    state_stamp = np.asarray(state_stamp, dtype=float)
    if state_stamp.size == 0:
        raise IdentificationError('no joint_states: unstamped voltage commands need the '
                                  "states' receive times to be placed in time")
    if abs(float(np.median(state_receipt - state_stamp))) < SAME_CLOCK_S:
        return command_receipt
    order = np.argsort(state_receipt, kind='stable')
    latest = np.searchsorted(state_receipt[order], command_receipt, side='right') - 1
    instants = state_stamp[order][np.maximum(latest, 0)]
    return np.where(latest >= 0, instants, np.nan)


def _positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0.0):
        raise IdentificationError(f'{name} must be finite and > 0, got {value!r}')


def unit_response(applied: AppliedInput, sample_time: np.ndarray, time_constant: float
                  ) -> np.ndarray:
    """theta at sample_time (all >= applied.switch[0]) of eq. 23 with K1 = 1 from rest at
    the first switch, exact under the zero-order hold (eq. 24-26 stepped interval by
    interval, as plant.motor_step)."""
    times = np.concatenate((applied.switch, sample_time))
    order = np.argsort(times, kind='stable')
    times = times[order]
    # the level in force on each interval [times[k], times[k + 1])
    index = np.searchsorted(applied.switch, times[:-1], side='right') - 1
    level = applied.level[index]
    duration = np.diff(times)
    rise = -np.expm1(-duration / time_constant)
    velocity = _velocity(times, level, rise, time_constant)
    step = level * duration + (velocity[:-1] - level) * time_constant * rise
    position = np.concatenate(([0.0], np.cumsum(step)))
    is_sample = order >= applied.switch.size
    result = np.empty(sample_time.size)
    result[order[is_sample] - applied.switch.size] = position[is_sample]
    return result


def _velocity(times: np.ndarray, level: np.ndarray, rise: np.ndarray, time_constant: float
              ) -> np.ndarray:
    """omega at every instant of omega_{k+1} = omega_k + (level_k - omega_k) rise_k from
    omega_0 = 0, in closed form by blocks: within one, omega_k = exp(-(t_k - t_b)/Tm)
    (omega_b + sum_{j<k} rise_j level_j exp((t_{j+1} - t_b)/Tm))."""
    velocity = np.zeros(times.size)
    begin = 0
    while begin < times.size - 1:
        reach = times[begin] + BLOCK_EXPONENT * time_constant
        end = min(int(np.searchsorted(times, reach, side='right')), times.size)
        if end <= begin + 2:  # one interval, perhaps longer than the block: one exact step
            velocity[begin + 1] = velocity[begin] + (level[begin] - velocity[begin]) * rise[begin]
            begin += 1
            continue
        scaled = (times[begin:end] - times[begin]) / time_constant
        terms = rise[begin:end - 1] * level[begin:end - 1] * np.exp(scaled[1:])
        sums = np.concatenate(([velocity[begin]], velocity[begin] + np.cumsum(terms)))
        velocity[begin:end] = np.exp(-scaled) * sums
        begin = end - 1
    return velocity


class _Model:
    """theta = theta0 + omega0 Tm (1 - exp(-(t - t0)/Tm)) + K1 y(t; Tm) - K1 uL r(t; Tm):
    linear in (K1, theta0, omega0, K1 uL) for a given Tm. uL (V) is a constant load's
    equivalent voltage (eq. 23: K2 Mc / K1), acting always; r is the response to 1 V held
    from t0, (t - t0) - Tm (1 - exp(-(t - t0)/Tm)). Without load the last column is left out."""

    def __init__(self, applied: AppliedInput, time: np.ndarray, position: np.ndarray,
                 load: bool) -> None:
        self.applied, self.time, self.position, self.load = applied, time, position, load
        self.elapsed = time - applied.switch[0]
        # residuals relative to the angle's spread, so the solver's tolerances are relative
        self.scale = max(float(np.ptp(position)), 1e-12)

    def basis(self, time_constant: float) -> np.ndarray:
        """Columns d theta / d (K1, theta0, omega0[, -K1 uL])."""
        free = -time_constant * np.expm1(-self.elapsed / time_constant)
        columns = [unit_response(self.applied, self.time, time_constant),
                   np.ones_like(self.time), free]
        if self.load:
            columns.append(self.elapsed - free)
        return np.column_stack(columns)

    def projected(self, time_constant: float) -> tuple[float, np.ndarray]:
        """Sum of squared residuals with the linear coefficients solved, and those."""
        basis = self.basis(time_constant)
        coefficients = np.linalg.lstsq(basis, self.position, rcond=None)[0]
        residual = basis @ coefficients - self.position
        return float(residual @ residual), coefficients

    def parameters(self, time_constant: float) -> np.ndarray:
        """(K1, Tm, theta0, omega0[, uL]) of the projected solution at Tm."""
        gain, start, speed, *load = self.projected(time_constant)[1]
        extra = [-load[0] / gain if gain != 0.0 else 0.0] if self.load else []
        return np.array([gain, time_constant, start, speed, *extra])

    def residual(self, p: np.ndarray) -> np.ndarray:
        """p = (K1, Tm, theta0, omega0[, uL]), scaled residuals."""
        gain, time_constant, start, speed, *load = p
        coefficients = [gain, start, speed] + ([-gain * load[0]] if self.load else [])
        return (self.basis(time_constant) @ np.array(coefficients) - self.position) / self.scale


def _search_time_constant(model: _Model) -> float:
    """Tm of the least projected residual: a log grid, then a bounded 1-D search between
    the best point's neighbours."""
    decades = math.log10(TM_HIGHEST / TM_LOWEST)
    grid = np.logspace(math.log10(TM_LOWEST), math.log10(TM_HIGHEST),
                       int(round(decades * TM_PER_DECADE)) + 1)
    ssr = [model.projected(tm)[0] for tm in grid]
    best = int(np.argmin(ssr))
    if best in (0, grid.size - 1):
        raise IdentificationError(
            f'the motor time constant is not resolved: the best fit is at the search bound '
            f'Tm = {grid[best]:.3g} s (searched {TM_LOWEST:g}-{TM_HIGHEST:g} s)')
    low, high = math.log(grid[best - 1]), math.log(grid[best + 1])
    found = minimize_scalar(lambda x: model.projected(math.exp(x))[0], bounds=(low, high),
                            method='bounded', options={'xatol': 1e-7})
    return math.exp(found.x)


def _polish(model: _Model, time_constant: float) -> tuple[np.ndarray, np.ndarray, float]:
    """(K1, Tm, theta0, omega0[, uL]), their one-sigma deviations and the residual variance
    (rad^2)."""
    initial = model.parameters(time_constant)
    if not (np.all(np.isfinite(initial)) and initial[0] != 0.0):
        # K1 scales the solver's step: 0 (the applied voltage's response too faint for
        # lstsq) is no start for it
        raise IdentificationError(
            f'the voltage as applied explains none of the motion: least squares give K1 = '
            f'{initial[0]:.3g} rad/(V s) at Tm = {time_constant:.3g} s (check max_voltage '
            f'and command_timeout)')
    # K1 and Tm relative to themselves; theta0 (rad), omega0 (rad/s), uL (V) at least 1
    floor = np.array([0.0, 0.0, 1.0, 1.0, 1.0])[:initial.size]
    fit = least_squares(model.residual, initial, jac='3-point', method='lm',
                        x_scale=np.abs(initial) + floor, xtol=1e-12, ftol=1e-12)
    count = fit.fun.size
    variance = 2.0 * fit.cost / max(count - initial.size, 1)
    spread = np.sqrt(np.abs(np.diag(covariance(fit.jac, variance, 'motor'))))
    return fit.x, spread, variance * model.scale ** 2


def fit_window(record: MotorRecord, applied: AppliedInput) -> tuple[np.ndarray, np.ndarray]:
    """The samples from the first command on (before it the voltage is unknown)."""
    time, index = np.unique(np.asarray(record.state_time, dtype=float), return_index=True)
    position = np.asarray(record.position, dtype=float)[index]
    finite = np.isfinite(time) & np.isfinite(position) & (time >= applied.switch[0])
    if finite.sum() < MIN_SAMPLES:
        raise IdentificationError(
            f'too few joint_states samples while cover/voltage_command applies: '
            f'{int(finite.sum())}, at least {MIN_SAMPLES} needed')
    return time[finite], position[finite]


def position_noise(position: np.ndarray) -> float:
    """Standard deviation of white position noise from the median absolute fourth difference
    (70 sigma^2 its variance): a move's own fourth difference is far below 1e-5 rad at 1 kHz,
    where a second difference carries theta'' T^2 and overstates the noise during a move."""
    if position.size < 5:
        return 0.0
    fourth = np.diff(position, 4)
    return float(1.4826 * np.median(np.abs(fourth - np.median(fourth))) / math.sqrt(70.0))


def _check_excitation(applied: AppliedInput, position: np.ndarray) -> float:
    """The position noise (rad); IdentificationError when nothing moves."""
    if not np.any(applied.level != 0.0):
        raise IdentificationError('no excitation: every cover/voltage_command is 0 V')
    noise = position_noise(position)
    spread = float(np.ptp(position))
    if not spread > max(NOISE_MULTIPLE * noise, 1e-9):
        raise IdentificationError(
            f'no motion: the hub moves {spread:.3g} rad in joint_states while the voltage is '
            f'commanded, against {noise:.3g} rad of position noise')
    return noise


def identify_motor(record: MotorRecord, max_voltage: float = MAX_VOLTAGE,
                   command_timeout: float = COMMAND_TIMEOUT, command_delay: float = 0.0,
                   load: bool = True) -> MotorIdentification:
    """Fit K1 and Tm of eq. 23 (and the initial angle and speed, and with load a constant
    load's equivalent voltage) to the recording.

    The command instants must be the instants the drive applied them: a delay d the fit
    does not know reads as a time constant about d longer (Tm + d, to first order)."""
    applied = applied_input(record.command_time, record.voltage, max_voltage, command_timeout,
                            command_delay)
    check_watchdog(record.command_time, record.voltage, command_timeout)
    time, position = fit_window(record, applied)
    noise = _check_excitation(applied, position)
    model = _Model(applied, time, position, load)
    p, std, variance = _polish(model, _search_time_constant(model))
    gain, time_constant = p[0], p[1]
    if not (gain > 0.0 and time_constant > 0.0):
        raise IdentificationError(
            f'the hub does not follow cover/voltage_command: fitted K1 = {gain:.3g} rad/(V s), '
            f'Tm = {time_constant:.3g} s (check the joint and the sign of the voltage)')
    commanded = np.asarray(record.voltage, dtype=float)
    clamped = int(np.sum(np.abs(commanded[np.isfinite(commanded)]) > max_voltage))
    return MotorIdentification(float(gain), float(time_constant), float(std[0]),
                               float(std[1]), math.sqrt(variance), noise, float(time[0]),
                               float(time[-1]), int(time.size), int(commanded.size), clamped,
                               float(p[4]) if load else None, float(std[4]) if load else None)
