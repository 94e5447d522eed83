"""Plans made in a worker process (cover-system's planner): the same plans to the bit, none
lost to a worker that dies or stalls, and no worker left behind by a caller that ends or
is SIGKILLed."""
import os
import signal
import subprocess
import sys
import threading
import time
from multiprocessing.connection import Pipe
from pathlib import Path

import numpy as np
import pytest

from cover_planner import plan_worker
from cover_sim.deployment import SYSTEM, Deployment
from cover_planner.limits import Limits
from cover_planner.plan import PlanRequest, PlanStatus
from cover_planner.plan_cache import plan_points
from cover_planner.plan_worker import READY, PlanWorker, serve
from cover_planner.vibration import Mode

REQUESTS = [
    PlanRequest(0.0, 2.0),  # the optimum
    PlanRequest(0.1, 2.3, min_time=True, limits=Limits(voltage=9.0, torque=1.27)),  # search
    PlanRequest(0.0, 2.0, duration=0.2, limits=Limits(voltage=10.0)),
    PlanRequest(0.0, 2.0, mode=Mode(30.0, 0.02, 0.1)),
    PlanRequest(0.0, 2.0, duration=0.05, limits=Limits(voltage=9.0)),  # refused
]
SYSTEM_DOMAIN = 172
READY_S = 60.0  # a new interpreter importing numpy and scipy: ~0.7 s here, far more in CI


def gone(pid: int, within: float) -> bool:
    """Whether the process pid has ended (and been reaped) within `within` s."""
    deadline = time.monotonic() + within
    while time.monotonic() < deadline:
        if not Path(f'/proc/{pid}').exists() or _zombie(pid):
            return True
        time.sleep(0.05)
    return False


def _zombie(pid: int) -> bool:
    try:
        return Path(f'/proc/{pid}/stat').read_text().split(') ')[1].startswith('Z')
    except (FileNotFoundError, IndexError):
        return True


@pytest.fixture
def worker():
    made = PlanWorker()
    assert made.ready(READY_S)
    yield made
    made.close()


def same(answer, request, sample_period=0.0) -> bool:
    """Whether a worker's answer is this process's plan_points, to the bit."""
    (a, points), (b, expected) = answer, plan_points(request, sample_period)
    if (a.status, a.profile, a.peaks, a.refusal, a.binding_limit) != \
            (b.status, b.profile, b.peaks, b.refusal, b.binding_limit):
        return False
    if points is None or expected is None:
        return points is expected
    return all(np.array_equal(getattr(points, name), getattr(expected, name))
               for name in ('times', 'positions', 'velocities', 'accelerations'))


@pytest.mark.ros
def test_the_worker_plans_every_request_as_this_process_does_to_the_bit(worker):
    answers = [worker(request, period) for request in REQUESTS for period in (0.0, 0.002)]
    assert answers[-1][0].status is PlanStatus.LIMIT_INFEASIBLE and answers[-1][1] is None
    assert all(same(answer, request, period) for answer, (request, period) in zip(
        answers, [(request, period) for request in REQUESTS for period in (0.0, 0.002)]))
    assert worker.restarts == 0


@pytest.mark.ros
def test_a_request_before_the_worker_can_plan_is_planned_here_at_once():
    made = PlanWorker()
    try:
        started = time.perf_counter()
        assert same(made(REQUESTS[0]), REQUESTS[0])
        # planned here: no wait for the worker's start-up
        assert not made.ready() or time.perf_counter() - started < 0.5
    finally:
        made.close()


@pytest.mark.ros
def test_a_worker_sigkilled_loses_no_request_and_is_replaced(worker):
    first = worker.pid
    os.kill(first, signal.SIGKILL)
    assert same(worker(REQUESTS[1]), REQUESTS[1])
    assert worker.restarts == 1 and worker.pid != first and gone(first, 5.0)
    assert worker.ready(READY_S)
    assert same(worker(REQUESTS[1]), REQUESTS[1]) and worker.restarts == 1


@pytest.mark.ros
def test_a_stalled_worker_is_ended_past_the_timeout_and_the_request_planned_here():
    made = PlanWorker(timeout=0.5)
    try:
        assert made.ready(READY_S)
        stalled = made.pid
        os.kill(stalled, signal.SIGSTOP)
        started = time.monotonic()
        assert same(made(REQUESTS[0]), REQUESTS[0])
        assert 0.5 <= time.monotonic() - started < 5.0
        assert made.restarts == 1 and gone(stalled, 5.0)
    finally:
        made.close()


@pytest.mark.ros
def test_close_ends_the_worker_and_a_closed_worker_refuses_to_plan():
    made = PlanWorker()
    pid = made.pid
    made.close()
    assert gone(pid, 5.0) and made.pid is None
    with pytest.raises(RuntimeError, match='closed'):
        made(REQUESTS[0])


@pytest.mark.ros
def test_a_worker_the_system_refuses_to_start_leaves_every_request_planned_here(monkeypatch):
    def refused(*args, **kwargs):
        raise BlockingIOError(11, 'Resource temporarily unavailable')  # fork's EAGAIN

    monkeypatch.setattr(plan_worker.subprocess, 'Popen', refused)
    made = PlanWorker()
    try:
        assert made.pid is None and not made.ready()
        assert same(made(REQUESTS[1]), REQUESTS[1]) and made.start_failures == 2
        monkeypatch.undo()  # processes to be had again: the next request starts a worker
        assert same(made(REQUESTS[0]), REQUESTS[0]) and made.pid is not None
        assert made.ready(READY_S) and same(made(REQUESTS[1]), REQUESTS[1])
        assert made.start_failures == 2 and made.restarts == 0
    finally:
        made.close()


@pytest.mark.parametrize('timeout', [0.0, -1.0, float('nan')])
def test_a_timeout_that_is_not_positive_is_refused(timeout):
    with pytest.raises(ValueError, match='timeout'):
        PlanWorker(timeout)


@pytest.mark.ros
def test_a_worker_whose_caller_is_sigkilled_ends():
    caller = subprocess.Popen(
        [sys.executable, '-c',
         'import time\n'
         'from cover_planner.plan_worker import PlanWorker\n'
         'worker = PlanWorker()\n'
         f'assert worker.ready({READY_S})\n'
         'print(worker.pid, flush=True)\n'
         'time.sleep(60)\n'], stdout=subprocess.PIPE, text=True)
    try:
        pid = int(caller.stdout.readline())
        assert not gone(pid, 0.2)
        caller.kill()
        assert gone(pid, 10.0)
    finally:
        caller.kill()
        caller.wait()


def test_an_exception_in_the_worker_is_sent_back_to_be_raised_there(monkeypatch):
    def failing(request, sample_period):
        raise ZeroDivisionError('in plan_points()')

    monkeypatch.setattr(plan_worker, 'plan_points', failing)
    ours, theirs = Pipe()
    thread = threading.Thread(target=serve, args=(theirs,))
    thread.start()
    assert ours.recv() == READY
    ours.send((REQUESTS[0], 0.0))
    planned, answer = ours.recv()
    assert not planned and isinstance(answer, ZeroDivisionError)
    ours.close()  # the worker's end-of-file: it returns
    thread.join(5.0)
    assert not thread.is_alive()


def children(pid: int) -> list[int]:
    """The live processes pid started, from any of its threads (not one ended and not yet
    reaped: a worker killed stays a zombie until the planner replaces it)."""
    return [int(child) for task in Path(f'/proc/{pid}/task').iterdir()
            for child in (task / 'children').read_text().split() if not _zombie(int(child))]


def wait_for(condition, within: float):
    """condition()'s first true value within `within` s, else None."""
    deadline = time.monotonic() + within
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.05)
    return None


@pytest.mark.ros
def test_cover_system_plans_in_a_worker_that_is_replaced_when_killed_and_ends_with_it(
        tmp_path):
    with Deployment(SYSTEM_DOMAIN, tmp_path) as deployment:
        deployment.start(system=True)
        system = deployment.nodes[SYSTEM]
        first = wait_for(lambda: children(system.pid), 10.0)
        assert first and len(first) == 1, first
        tuner = deployment.tuner('planner')
        os.kill(first[0], signal.SIGKILL)
        assert gone(first[0], 5.0)
        # new limits: the rest moves are planned again, here while a new worker starts
        tuner.send(cmd='set', node='planner', name='max_voltage', value=20.0)
        assert tuner.expect('set', timeout=30.0)['ok']
        second = wait_for(lambda: children(system.pid), 10.0)
        assert second and second != first, (first, second)
        move = deployment.move()
        assert move.succeeded, move.line()
        system.signal(signal.SIGTERM)
        assert system.wait(10.0) == 0, system.output()[-2000:]
        assert gone(second[0], 5.0)
