"""The executables as `ros2 run` starts them: separate processes discovering each other over
DDS on loopback, in realtime mode, and a client node in this process calling open and close.
Defaults throughout: 1 kHz controller and sim.
"""
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
from rcl_interfaces.srv import GetParameters
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from cover_sim.closed_loop import Client
from cover_sim.spin import spin_until
from cover_planner.codes import Reason, code_of

DOMAIN = 72
BIN = Path(sys.executable).parent
CONFIG = Path(__file__).resolve().parents[1] / 'config' / 'cover_planner.yaml'


def start(name, *ros_args, **environ):
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               **environ)
    args = [str(BIN / name)] + (['--ros-args', *ros_args] if ros_args else [])
    return subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)


@pytest.fixture(scope='module')
def system():
    processes = [start('sim'), start('controller'),
                 start('planner', '--params-file', str(CONFIG))]
    context = Context()
    rclpy.init(context=context, domain_id=DOMAIN)
    client = Client(context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(client)
    yield client, executor, processes
    executor.shutdown()
    client.destroy_node()
    rclpy.try_shutdown(context=context)
    for process in processes:
        process.terminate()
    for process in processes:
        output, _ = process.communicate(timeout=20)
        assert 'Traceback' not in output, output


def move(client, executor, name):
    trigger = client.triggers[name]
    assert trigger.wait_for_service(timeout_sec=30.0), 'planner not discovered'
    assert spin_until(executor, lambda: bool(client.recording.states), 30.0), 'no joint_states'
    statuses = client.recording.statuses
    spin_until(executor, lambda: bool(statuses) and statuses[-1]['state'] != 'moving', 5.0)
    spin_until(executor, lambda: False, 0.3)  # let the cover come to rest
    after = len(statuses)
    deadline = time.monotonic() + 30.0
    while True:
        # a first request can go unanswered while DDS still matches the reply path, and
        # the planner process may discover the sim later than this client did: ask again
        future = trigger.call_async(trigger.srv_type.Request())
        answered = spin_until(executor, future.done, 5.0)
        assert answered or time.monotonic() < deadline, f'cover/{name} did not answer'
        if answered and (code_of(future.result().message) != Reason.NO_FEEDBACK
                         or time.monotonic() > deadline):
            break
        spin_until(executor, lambda: False, 0.2)
    response = future.result()
    assert response.success, response.message
    assert spin_until(executor, lambda: any(s['state'] in ('succeeded', 'aborted')
                                            for s in statuses[after:]), 10.0)
    return next(s for s in statuses[after:] if s['state'] in ('succeeded', 'aborted'))


@pytest.mark.parametrize('name', ['open', 'close'])
def test_round_trip_across_processes_in_realtime(system, freeze, name):
    client, executor, processes = system
    assert all(p.poll() is None for p in processes)

    def round_trip():
        status = move(client, executor, name)
        assert status['state'] == 'succeeded', status
        return status
    # a move the machine stopped (cover_sim/freeze.py) is tried again; one it did not, fails
    status = freeze.retried(round_trip)
    assert math.degrees(float(status['max_tracking_error_rad'])) < 5.7  # path_tolerance


def test_planner_took_its_parameters_from_the_yaml_file(system):
    client, executor, _ = system
    service = client.create_client(GetParameters, 'planner/get_parameters')
    assert service.wait_for_service(timeout_sec=10.0)
    future = service.call_async(GetParameters.Request(names=['open_position', 'method']))
    assert spin_until(executor, future.done, 10.0)
    values = future.result().values
    assert values[0].double_value == pytest.approx(math.radians(120.0))
    assert values[1].string_value == 'optimal'


def test_a_bad_parameter_file_value_stops_the_node_with_one_clear_line(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('planner:\n  ros__parameters:\n    method: fastest\n')
    process = start('planner', '--params-file', str(bad))
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 2
    assert "method must be one of optimal, search, paper_b, got 'fastest'" in output
    assert 'Traceback' not in output


@pytest.mark.parametrize('ros_args, named', [
    (('--params-file', '/nonexistent/cover.yaml'), "Couldn't parse params file"),
    (('-p', 'max_voltage'), "Couldn't parse parameter override rule"),
    (('--no-such-flag',), "['--no-such-flag']"),
])
def test_ros_arguments_rcl_cannot_use_stop_the_node_with_one_clear_line(ros_args, named):
    process = start('planner', *ros_args)
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 2, output
    # rcl logs its own "[ERROR] [rcl]: Failed to parse ..." line first
    last = output.strip().splitlines()[-1]
    assert last.startswith('planner: refused to start: bad ROS arguments') and named in last
    assert 'Traceback' not in output, output


@pytest.mark.parametrize('value', ['high', '100', '-1'])
def test_a_bad_reception_priority_stops_the_node_with_one_clear_line(value):
    process = start('controller', COVER_RECEPTION_PRIORITY=value)
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 2, output
    assert output.strip() == ('controller: refused to start: COVER_RECEPTION_PRIORITY must be '
                              'an integer from 0 (ordinary scheduling) to 99, got '
                              f'{value!r}'), output
