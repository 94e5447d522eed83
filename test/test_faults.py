"""Faults: a node dies or restarts mid-motion, feedback goes bad. The cover stays safe.

Node deaths are in realtime mode, like hardware: in simulated mode the sim is the clock, and
when it dies time itself stops. A realtime scenario that failed while the machine was away
is run again (cover_sim/freeze.py): one that fails with the machine there fails.
"""
import math

import numpy as np

from cover_planner.codes import Reason
from cover_planner.control import ControlSettings
from cover_sim.closed_loop import ClosedLoop

DOMAIN = 75
FEEDBACK_TIMEOUT, PERIOD = 0.03, 1e-3
TIMER_JITTER = 0.003  # p99 period of the realtime loop here is 2.3 ms (README)


#: before a move, s: the loop settles first, as a user's start-up would (a request just after
#: start-up was refused stale_feedback once in CI, feedback 38 ms old, before the sim sampled
#: at full rate for a controller at full rate)
SETTLE = 0.3


def start_open(loop, run=0.08):
    recording = loop.client.recording
    loop.run_for(SETTLE)
    after = len(recording.statuses)
    assert loop.call('open').success
    loop.run_for(run)
    return after


def terminal(loop, after, timeout=10.0):
    return loop.wait_for_end(after, wall_timeout=timeout)


def test_sim_dies_mid_motion_controller_aborts_to_zero_volts_then_recovers(freeze, capsys):
    freeze.retried(lambda: sim_dies(capsys))


def sim_dies(capsys):
    loop = ClosedLoop(time_mode='realtime', domain_id=DOMAIN)
    try:
        recording = loop.client.recording
        after = start_open(loop)
        loop.stop('sim')
        status = terminal(loop, after)
        assert status['state'] == 'aborted'
        assert status['reason'] == Reason.STALE_FEEDBACK
        # the controller's own account: how old its last feedback was when it aborted
        age = float(status['message'].split('stamped ')[1].split(' s')[0])
        with capsys.disabled():
            print(f'\n  sim died: controller aborted with feedback {age * 1e3:.1f} ms old', end='')
        assert FEEDBACK_TIMEOUT < age <= FEEDBACK_TIMEOUT + PERIOD + TIMER_JITTER, age
        sent = len(recording.voltages)
        loop.run_for(0.1)
        # 0 V keeps coming, at the rest rate at least: the drive's watchdog never has to act
        assert len(recording.voltages) >= sent + int(0.1 * ControlSettings().idle_rate_hz) - 1
        assert all(v == 0.0 for _, v in recording.voltages[sent:])
        position = recording.states[-1][1]
        assert 0.0 < position < math.radians(120.0)
        loop.start('sim', {'initial_position': position})
        loop.run_for(0.2)
        report = loop.move('open')
        assert report.response.success, report.response.message
        assert report.status['state'] == 'succeeded'
    finally:
        loop.close()


def test_controller_dies_mid_motion_sim_stops_driving_and_the_cover_coasts_to_rest(freeze):
    freeze.retried(controller_dies)


def controller_dies():
    loop = ClosedLoop(time_mode='realtime', domain_id=DOMAIN + 1)
    try:
        recording = loop.client.recording
        start_open(loop)
        speed_at_death = abs(recording.states[-1][2])
        assert speed_at_death > 1.0
        loop.stop('controller')
        loop.run_for(0.5)
        rows = np.array(recording.states)
        tail = rows[rows[:, 0] > rows[-1, 0] - 0.3]
        assert abs(tail[-1, 2]) < 1e-3  # rad/s: at rest
        # decaying, no kicks: the speed never grows (from 0.2 s after the kill, 0.1 s
        # after the watchdog's cut, it still falls by up to 0.03 rad/s a sample)
        assert np.all(np.diff(np.abs(tail[:, 2])) <= 1e-9)
        assert np.all(np.isfinite(rows[:, 1:]))
    finally:
        loop.close()


def test_restarted_controller_does_not_replay_the_latched_trajectory():
    loop = ClosedLoop(domain_id=DOMAIN + 2)
    try:
        assert loop.move('open').status['state'] == 'succeeded'
        recording = loop.client.recording
        loop.stop('controller')
        after = len(recording.statuses)
        loop.start('controller')
        assert loop.spin_until(lambda: any('not replayed' in s['message']
                                           for s in recording.statuses[after:]), 10.0)
        position = recording.states[-1][1]
        loop.run_for(0.3)
        assert all(s['state'] != 'moving' for s in recording.statuses[after:])
        # only the hold's last micro-volts coasting out: no replayed 120 deg move
        assert abs(recording.states[-1][1] - position) < 1e-6
        assert loop.move('close').status['state'] == 'succeeded'
    finally:
        loop.close()


def test_planner_restart_mid_motion_lets_the_motion_finish():
    loop = ClosedLoop(domain_id=DOMAIN + 3)
    try:
        after = start_open(loop, run=0.05)
        loop.stop('planner')
        assert terminal(loop, after)['state'] == 'succeeded'
        loop.start('planner')
        loop.run_for(0.2)
        report = loop.move('close')
        assert report.response.success, report.response.message
        assert report.status['state'] == 'succeeded'
    finally:
        loop.close()
