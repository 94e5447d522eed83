"""The tests' oracle for the plant: scipy's exact ZOH of the augmented linear system.

x = [theta, omega, q, q'] (just [theta, omega] without a mode), u = voltage:
    theta' = omega, omega' = (K1 u - omega) / Tm,
    q'' = -2 zeta wn q' - wn^2 q - L omega'
discretised by cont2discrete (a matrix exponential) for each step duration, run by dlsim.
"""
import numpy as np
from scipy import signal


def augmented(motor, mode):
    """Continuous (A, B)."""
    tm, k1 = motor.time_constant, motor.gain
    if mode is None:
        return np.array([[0.0, 1.0], [0.0, -1.0 / tm]]), np.array([[0.0], [k1 / tm]])
    wn, zeta, lever = mode.natural_frequency, mode.damping, mode.lever
    a = np.array([[0.0, 1.0, 0.0, 0.0],
                  [0.0, -1.0 / tm, 0.0, 0.0],
                  [0.0, 0.0, 0.0, 1.0],
                  [0.0, lever / tm, -wn**2, -2.0 * zeta * wn]])
    b = np.array([[0.0], [k1 / tm], [0.0], [-lever * k1 / tm]])
    return a, b


def oracle(motor, mode, x0, voltages, durations):
    """Rows: the state before the first and after each held voltage."""
    a, b = augmented(motor, mode)
    size = a.shape[0]
    states, x = [np.array(x0, dtype=float)], np.array(x0, dtype=float)
    for u, duration in zip(voltages, durations):
        system = signal.cont2discrete((a, b, np.eye(size), np.zeros((size, 1))), duration, 'zoh')
        _, _, xs = signal.dlsim(system, np.array([[u], [u]]), x0=x)
        x = xs[1]
        states.append(x)
    return np.array(states)
