"""The drive without ROS: stamped commands applied at their stamps, late ones on arrival and
counted, bad ones dropped and counted, the watchdog, and when the cover is at rest."""
import math

import pytest

from cover_planner.motor import MotorParameters
from cover_planner.plant import Plant
from cover_planner.vibration import Mode
from cover_planner.parameters import COMMAND_TIMEOUT
from cover_sim.drive import DROPPED, Drive, Fault

MS = 1_000_000
T0 = 10**15  # a system-clock-like epoch: stamps are absolute


def drive(**settings):
    return Drive(Plant(MotorParameters()), T0, **settings)


def reference(pieces):
    """The plant stepped by hand through (voltage, seconds) pieces."""
    plant = Plant(MotorParameters())
    for voltage, seconds in pieces:
        plant.step(voltage, seconds)
    return plant


def test_each_command_applies_at_its_stamp_in_stamp_order_whenever_it_arrived():
    d = drive()
    # sent out of order, both before their stamps
    assert d.submit(-3.0, T0 + 5 * MS, T0 + 1 * MS) is None
    assert d.submit(6.0, T0 + 2 * MS, T0 + 1 * MS) is None
    d.advance_to(T0 + 1 * MS)
    assert d.voltage == 0.0  # nothing applies before its stamp
    d.advance_to(T0 + 9 * MS)
    exact = reference([(0.0, 0.002), (6.0, 0.003), (-3.0, 0.004)])
    assert d.plant.position == pytest.approx(exact.position, abs=1e-12)
    assert d.plant.velocity == pytest.approx(exact.velocity, abs=1e-12)
    assert (d.applied, d.late, sum(d.faults.values())) == (2, 0, 0)


def test_a_late_command_applies_on_arrival_and_is_counted():
    d = drive()
    d.advance_to(T0 + 4 * MS)
    assert d.submit(5.0, T0 + 2 * MS, T0 + 6 * MS) is None  # stamped 4 ms before arrival
    d.advance_to(T0 + 10 * MS)
    exact = reference([(0.0, 0.006), (5.0, 0.004)])
    assert d.plant.position == pytest.approx(exact.position, abs=1e-12)
    assert (d.applied, d.late) == (1, 1)


def test_the_least_lead_of_a_window_is_the_closest_command_to_its_instant():
    d = drive()
    assert d.take_least_lead() is None  # none came
    d.submit(1.0, T0 + 5 * MS, T0 + 2 * MS)
    d.submit(1.0, T0 + 6 * MS, T0 + 5 * MS)  # 1 ms ahead: the closest
    d.submit(1.0, T0 + 600 * MS, T0 + 7 * MS)  # dropped (too far ahead): not a lead
    assert d.take_least_lead() == 1 * MS
    d.submit(1.0, T0 + 8 * MS, T0 + 10 * MS)  # a new window: 2 ms late
    d.submit(1.0, T0 + 14 * MS, T0 + 11 * MS)
    assert d.take_least_lead() == -2 * MS
    assert d.take_least_lead() is None


@pytest.mark.parametrize('voltage, stamp, fault', [
    (12.0, T0 + 600 * MS, Fault.AHEAD),     # beyond max_command_lead 0.5 s
    (12.0, T0 - 110 * MS, Fault.STALE),     # older than command_timeout 0.1 s
    (math.nan, T0 + 1 * MS, Fault.NON_FINITE),
    (-math.inf, T0 + 1 * MS, Fault.NON_FINITE),
])
def test_a_bad_command_is_dropped_counted_and_never_applied(voltage, stamp, fault):
    assert COMMAND_TIMEOUT.default == 0.1  # the stale case above
    d = drive()
    assert d.submit(voltage, stamp, T0) is fault
    d.advance_to(T0 + 700 * MS)
    assert d.plant.position == 0.0 and d.voltage == 0.0
    assert d.faults[fault] == 1 and d.applied == 0
    assert fault in DROPPED


def test_commands_beyond_the_supply_are_clamped_and_counted():
    d = drive(max_voltage=24.0)
    d.submit(100.0, T0, T0)
    assert d.advance_to(T0 + MS) == [Fault.CLAMPED]
    assert d.voltage == 24.0


def test_the_watchdog_cuts_to_0_V_command_timeout_after_the_last_command_applied():
    d = drive(command_timeout=0.05)
    d.submit(10.0, T0 + 1 * MS, T0)
    assert d.advance_to(T0 + 100 * MS) == [Fault.TIMEOUT]
    exact = reference([(0.0, 0.001), (10.0, 0.05), (0.0, 0.049)])
    assert d.plant.position == pytest.approx(exact.position, abs=1e-12)
    assert d.voltage == 0.0


def test_the_cover_rests_once_the_motor_is_still_and_the_tip_stops_ringing():
    d = Drive(Plant(MotorParameters(), Mode(30.0, 0.02, 0.3)), T0)
    d.advance_to(T0 + 200 * MS)
    assert d.resting()
    d.submit(5.0, T0 + 201 * MS, T0 + 200 * MS)
    assert not d.resting()  # a queued command that changes the voltage
    d.advance_to(T0 + 210 * MS)
    d.submit(0.0, T0 + 211 * MS, T0 + 210 * MS)
    d.advance_to(T0 + 400 * MS)  # stopped, but the tip still rings
    assert abs(d.plant.velocity) < 1e-3 and not d.resting()
    d.advance_to(T0 + 5000 * MS)
    assert d.resting()
    d.configure(24.0, 0.05, 0.1)  # a load torque: motion to come
    d.plant.motor = MotorParameters(load_gain=10.0)
    d.advance_to(T0 + 5001 * MS)
    assert not d.resting()


def test_commands_at_a_controllers_full_rate_keep_the_drive_awake_until_they_come_seldom():
    # start-up: a sim idling, then a controller at 1 kHz that has not seen the rest yet
    d = Drive(Plant(MotorParameters()), T0)
    d.advance_to(T0 + 200 * MS)
    idle_half = 25 * MS  # half the sim's 20 Hz idle period
    assert d.resting(idle_half)
    for k in range(3):  # the same 0 V, a millisecond apart
        d.submit(0.0, T0 + (201 + k) * MS, T0 + (200 + k) * MS)
    d.advance_to(T0 + 203 * MS)
    assert not d.resting(idle_half) and d.resting()
    # the controller rests: one command per idle period (50 ms)
    d.submit(0.0, T0 + 253 * MS, T0 + 250 * MS)
    d.advance_to(T0 + 253 * MS)
    assert d.resting(idle_half)
    # commands that stop at full rate (a controller that died) keep it awake REST_DWELL
    d.submit(0.0, T0 + 261 * MS, T0 + 260 * MS)
    d.advance_to(T0 + 300 * MS)
    assert not d.resting(idle_half)
    d.advance_to(T0 + 361 * MS)
    assert d.resting(idle_half)
