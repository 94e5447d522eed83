"""Hostile input across processes (doc/safety.md): the three executables in realtime with their
defaults, and outside clients (hostile_clients.py) that send every kind of bad trajectory,
bad voltage commands and bad parameters, and call the services in bursts. Every node stays
up, nothing moves, every call is answered, and an ordinary open and close succeed after.

What each input got is printed (pytest -s).
"""
import math
import sys
from pathlib import Path

import pytest

from cover_sim.deployment import Deployment, Process

DOMAIN = 171
CLIENTS = Path(__file__).with_name('hostile_clients.py')
MOVED_RAD = 1e-3  # one period at 24 V moves the cover ~0.04 rad: far above this
BURST = 200
BURST_CLIENTS = 4
# every call of a burst answered within this. The planner answers a call in 1-2 ms of its
# own (0.4 ms of it the log line), but rclpy's executor takes one request per wait, at 2-12
# ms a wait on this loaded 2-core machine: 800 calls took 1.4-10.3 s. A lost call never comes.
ANSWER_TIMEOUT_S = 30.0
READY_TIMEOUT_S = 60.0
#: each bad trajectory and the reason code its refusal must carry (cover/motion_status)
TRAJECTORIES = {
    'wrong joint': 'bad_trajectory', 'two joints': 'bad_trajectory',
    'no points': 'bad_trajectory', 'nan position': 'bad_trajectory',
    'huge position': 'travel_limit', 'inf velocity': 'bad_trajectory',
    'time backwards': 'bad_trajectory', 'size mismatch': 'bad_trajectory',
    'last point moving': 'bad_trajectory', 'far start': 'start_tolerance',
    # beyond the travel (doc/safety.md, Travel limits)
    'to 200 deg in 2 s': 'travel_limit', 'to 3 rad in 1 ms': 'travel_limit',
    'to 3 rad in 1 ms, 50 ms ago': 'travel_limit', 'out between points': 'travel_limit',
    '20,000 points out of travel': 'travel_limit', 'shorter than a period': 'too_short',
    'ended 30 ms ago': 'ended_before_start',
}
PARAMETERS = [
    ('planner', 'duration', math.nan), ('planner', 'duration', -1.0),
    ('planner', 'open_position', math.inf), ('planner', 'open_position', 3.0),
    ('planner', 'max_position', 1.0), ('planner', 'min_position', 0.5),
    ('planner', 'method', 5), ('planner', 'b', 'wide'), ('planner', 'mode_frequency', 1e6),
    ('controller', 'kp', math.nan), ('controller', 'rate_hz', 0.0),
    ('controller', 'max_voltage', -24.0), ('controller', 'min_position', -math.inf),
    ('controller', 'max_position', 100.0), ('controller', 'max_position', -1.0),
    ('controller', 'path_tolerance', 'wide'), ('controller', 'feedforward', 1),
    ('sim', 'rate_hz', math.nan), ('sim', 'max_voltage', math.inf),
    ('sim', 'motor_gain', -1.0), ('sim', 'initial_position', 'a'),
]
#: of those, the values of a wrong type: rclpy's own check refuses them without naming the
#: parameter ("Wrong parameter type, expected 'Type.STRING' got 'Type.INTEGER'")
WRONG_TYPE = {('planner', 'method'), ('planner', 'b'), ('controller', 'path_tolerance'),
              ('controller', 'feedforward'), ('sim', 'initial_position')}
BURST_REFUSALS = {'busy', 'at_target'}  # the planner's refusals of a burst, by code
# This VM stops both CPUs for 5-56 ms about every 13 s (bench/bench_freeze.py): near a move's start
# that aborts it on path_tolerance (seen twice here, a 60 ms and a 213 ms stall). A burst or
# move whose motion aborted is tried once more; a defect fails every try.
TRIES = 2


def client(deployment: Deployment, role: str, name: str) -> Process:
    process = Process(name, [sys.executable, str(CLIENTS), role], deployment.env,
                      deployment.log_dir, client=True)
    deployment._others.append(process)
    process.send(cmd='ready', timeout=READY_TIMEOUT_S)
    ready = process.expect('ready', timeout=READY_TIMEOUT_S + 10.0)
    assert ready and ready['up'], f'{name} never saw the nodes: {deployment.dead()}'
    return process


@pytest.fixture(scope='module')
def system(tmp_path_factory):
    with Deployment(DOMAIN, tmp_path_factory.mktemp('hostile')) as deployment:
        deployment.start()
        attacker = client(deployment, 'attacker', 'attacker')
        bursts = [client(deployment, 'burst', f'burst{i}') for i in range(BURST_CLIENTS)]
        yield deployment, attacker, bursts


def ask(process: Process, kind: str, **command) -> dict:
    process.send(cmd=kind, **command)
    answer = process.expect(kind, timeout=120.0)
    assert answer is not None, f'{process.name} gave no answer to {kind}'
    return answer


def show(capsys, text: str) -> None:
    with capsys.disabled():
        print(text)


@pytest.mark.parametrize('case', TRAJECTORIES)
def test_a_bad_trajectory_is_refused_and_nothing_moves(system, capsys, case):
    _, attacker, _ = system
    got = ask(attacker, 'trajectory', case=case)
    show(capsys, f'\n  trajectory {case!r}: {got["state"]} {got["reason"]}, moved '
                 f'{got["moved"]:.3g} rad: {got["message"]}')
    assert (got['state'], got['reason']) == ('aborted', TRAJECTORIES[case])
    assert got['moved'] < MOVED_RAD


def test_bad_voltage_commands_are_dropped_and_nothing_moves(system, capsys):
    _, attacker, _ = system
    results = ask(attacker, 'voltages')['results']
    for result in results:
        show(capsys, f'\n  {result["case"]}: moved {result["moved"]:.3g} rad')
    assert results and all(result['moved'] < MOVED_RAD for result in results)


@pytest.mark.parametrize('node, name, value', PARAMETERS)
def test_a_bad_parameter_is_refused_with_a_reason_and_the_old_value_kept(system, capsys,
                                                                         node, name, value):
    _, attacker, _ = system
    got = ask(attacker, 'parameter', node=node, name=name, value=value)
    show(capsys, f'\n  {node} {name} := {got["value"]}: successful {got["successful"]}, '
                 f'kept {got["kept"]}: {got["reason"]}')
    assert got['successful'] is False and got['kept'] and got['reason']
    if (node, name) not in WRONG_TYPE:
        assert name in got['reason']


def burst(processes, names: list[str]) -> list[dict]:
    for process in processes:
        process.send(cmd='burst', names=names, timeout=ANSWER_TIMEOUT_S)
    return [process.expect('burst', timeout=ANSWER_TIMEOUT_S + 30.0) for process in processes]


def check_answers(names: list[str], got: dict) -> list[int]:
    """Every call answered, each service's in the order called, each refusal busy or
    already there; returns the indices of the accepted calls."""
    answers = got['answers']
    assert all(answer is not None for answer in answers), \
        f'{sum(a is None for a in answers)} of {len(answers)} calls never answered'
    for service in set(names):
        ranks = [index for index in got['arrivals'] if names[index] == service]
        assert ranks == sorted(ranks), f'cover/{service} answered out of order'
    codes = {message.split(': ', 1)[0] for success, message in answers if not success}
    assert codes <= BURST_REFUSALS, codes  # a refusal is '<code>: <text>'
    return [index for index, (success, _) in enumerate(answers) if success]


def moves(statuses: list[dict]) -> list[str]:
    """The terminal states of the motions the controller ran, and no trajectory refused.

    Not necessarily every motion's: the status is latched with depth 1, so a reader that
    falls behind gets the newest only (the planner's counts are exact)."""
    assert not [s for s in statuses if s['message'].startswith('trajectory refused')]
    return [s['state'] for s in statuses if s['state'] in ('succeeded', 'aborted')]


def planner_counts(attacker: Process) -> dict:
    status = ask(attacker, 'diagnostics', name='/planner')['status']
    assert status, 'no planner status on /diagnostics'
    return status


@pytest.mark.parametrize('service', ['open', 'close'])
def test_a_burst_from_one_client_is_answered_whole_and_in_order(system, capsys, service):
    _, attacker, bursts = system
    names = [service] * BURST
    for _ in range(TRIES):
        ask(attacker, 'statuses')
        before = planner_counts(attacker)
        got, = burst(bursts[:1], names)
        accepted = check_answers(names, got)
        ended = moves(wait_for_end(attacker))
        after = planner_counts(attacker)
        show(capsys, f'\n  {BURST} x cover/{service} from one client: all answered in '
                     f'{got["elapsed"]:.2f} s, accepted {accepted}, ended {ended}\n'
                     f'  planner on /diagnostics: {after}')
        assert int(after['served']) - int(before['served']) == len(accepted)
        assert int(after['refused']) - int(before['refused']) == BURST - len(accepted)
        assert after['level'] == 0 and int(after['plans_held_ahead']) >= 2
        if 'aborted' not in ended:
            break
    assert accepted == [0]  # the first moves it; the others: busy, then already there
    assert ended == ['succeeded']


def wait_for_end(attacker: Process) -> list[dict]:
    """Statuses until the last accepted motion has ended (it may still run)."""
    statuses = []
    for _ in range(30):
        statuses += ask(attacker, 'statuses')['statuses']
        if statuses and statuses[-1]['state'] in ('succeeded', 'aborted'):
            break
        ask(attacker, 'position')
    return statuses


def test_bursts_from_four_clients_at_once_run_one_move_at_a_time(system, capsys):
    _, attacker, bursts = system
    names = ['open', 'close'] * (BURST // 2)
    for _ in range(TRIES):
        ask(attacker, 'statuses')
        before = planner_counts(attacker)
        results = burst(bursts, names)
        accepted = [check_answers(names, got) for got in results]
        statuses = ask(attacker, 'statuses')['statuses']
        if any(accepted):
            statuses += wait_for_end(attacker)
        ended = moves(statuses)
        show(capsys, f'\n  {BURST_CLIENTS} clients x {BURST} alternating: all answered in '
                     f'{max(got["elapsed"] for got in results):.2f} s; accepted {accepted}; '
                     f'{len(ended)} ends seen, {set(ended)}')
        # every accepted call is one motion that ran to its end, none refused by the
        # controller as a second one while one ran
        total = sum(map(len, accepted))
        assert total >= 1 and 1 <= len(ended) <= total
        assert set(ended) <= {'succeeded', 'aborted'}
        after = planner_counts(attacker)
        assert int(after['served']) - int(before['served']) == total
        assert int(after['refused']) - int(before['refused']) == BURST_CLIENTS * BURST - total
        if 'succeeded' in ended:
            break
    assert 'succeeded' in ended  # a stalled machine may abort one try, a defect every one


def test_every_node_is_alive_and_an_ordinary_open_and_close_succeed(system, capsys):
    deployment, _, _ = system
    assert deployment.dead() == {}
    for _ in range(2):
        for _ in range(TRIES):
            move = deployment.move('toggle')
            show(capsys, f'\n  ordinary {move.data["direction"]}: {move.data["state"]} '
                         f'{move.data["status_message"]}')
            if move.succeeded:
                break
        assert move.succeeded, move.data
