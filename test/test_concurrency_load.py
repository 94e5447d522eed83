"""Many clients at once, requests while moving, and the realtime loop on a loaded machine."""
import functools
import math
import subprocess
import sys

import pytest

from cover_sim.closed_loop import Client, ClosedLoop, overrides
from cover_planner.codes import Reason, code_of

DOMAIN = 85
OPEN = math.radians(120.0)


def test_many_clients_at_once_get_one_consistent_answer():
    loop = ClosedLoop(domain_id=DOMAIN)
    clients = [Client(context=loop.context, parameter_overrides=overrides({'use_sim_time': True}))
               for _ in range(6)]
    try:
        for client in clients:
            loop.executor.add_node(client)
        assert loop.spin_until(lambda: all(c.triggers['open'].service_is_ready()
                                           for c in clients), 10.0)
        assert loop.spin_until(lambda: bool(loop.client.recording.states), 10.0)
        after = len(loop.client.recording.statuses)
        futures = [c.triggers['open'].call_async(c.triggers['open'].srv_type.Request())
                   for c in clients]
        futures += [c.triggers['close'].call_async(c.triggers['close'].srv_type.Request())
                    for c in clients[:3]]
        assert loop.spin_until(lambda: all(f.done() for f in futures), 10.0)
        answers = [f.result() for f in futures]
        accepted = [a for a in answers if a.success]
        assert len(accepted) == 1 and accepted[0].message.startswith('120.00 deg')
        for refused in (a for a in answers if not a.success):
            assert code_of(refused.message) in (Reason.BUSY, Reason.AT_TARGET)
        status = loop.wait_for_end(after)
        assert status['state'] == 'succeeded'
        loop.run_for(0.1)
        assert abs(loop.client.recording.states[-1][1] - OPEN) < math.radians(0.01)
        assert len(loop.client.recording.trajectories) == 1
    finally:
        for client in clients:
            loop.executor.remove_node(client)
            client.destroy_node()
        loop.close()


def test_close_while_opening_is_refused_and_the_cover_ends_open():
    loop = ClosedLoop(domain_id=DOMAIN + 1)
    try:
        after = len(loop.client.recording.statuses)
        assert loop.call('open').success
        loop.run_for(0.1)
        refused = loop.call('close')
        assert not refused.success and code_of(refused.message) == Reason.BUSY
        assert loop.wait_for_end(after)['state'] == 'succeeded'
        loop.run_for(0.1)
        assert abs(loop.client.recording.states[-1][1] - OPEN) < math.radians(0.01)
    finally:
        loop.close()


@pytest.fixture
def burner():
    """One core kept busy for at most 60 s by another process."""
    process = subprocess.Popen([sys.executable, '-c',
                                'import time\nend = time.time() + 60\n'
                                'while time.time() < end: pass'])
    yield process
    process.kill()
    process.wait()


def test_realtime_loop_holds_with_the_other_core_loaded(burner, freeze, capsys):
    loop = ClosedLoop(time_mode='realtime', domain_id=DOMAIN + 2)
    report = []

    def succeeded(name):
        move = loop.move(name)
        assert move.status and move.status['state'] == 'succeeded', move.status
        return move
    try:
        for name in ('open', 'close', 'open', 'close'):
            move = freeze.retried(functools.partial(succeeded, name))
            report.append((name, int(move.status['late_periods']),
                           int(move.status['control_periods']),
                           math.degrees(move.value('max_tracking_error_rad'))))
    finally:
        loop.close()
    with capsys.disabled():
        for name, late, periods, error in report:
            print(f'\n  loaded realtime {name}: {late}/{periods} periods late (> 1.5 T), '
                  f'max tracking error {error:.3f} deg', end='')
    # documented tolerance: the controller's path_tolerance, 0.1 rad
    assert max(error for *_, error in report) < math.degrees(0.1)
