"""Every test process talks DDS on loopback only, in a domain of its own.

The ros marker: tests that create rclpy contexts or nodes, or start processes, so that
`scripts/test -m "not ros"` runs the pure core alone. Whole modules are listed in
ROS_MODULES; a module that mixes both marks its ros tests with @pytest.mark.ros. A test
left unmarked that creates an rclpy context or starts a process fails, saying so.
"""
import contextlib
import os
import subprocess
import sys
from unittest import mock

import pytest

from cover_sim.freeze import FreezeWatch

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', '61')

# the CPU watchers of the realtime tests: wake every FREEZE_PERIOD_S (at 1 ms they took 3 %
# of a CPU each, a wake-up costing ~40 us here, beside nodes that fill the machine) and note
# wake-ups FREEZE_THRESHOLD_S late
FREEZE_PERIOD_S, FREEZE_THRESHOLD_S = 0.005, 0.003

#: the modules whose every test creates rclpy contexts or nodes, or starts processes
ROS_MODULES = {
    'test_bad_input', 'test_closed_loop', 'test_collector', 'test_concurrency_load', 'test_demo',
    'test_deployment', 'test_faults', 'test_feedback_faults', 'test_fuzz', 'test_hostile',
    'test_identify_loop', 'test_identify_motor_loop', 'test_loop_failure', 'test_node_log',
    'test_packaging', 'test_planner_rest', 'test_planner_vibration', 'test_processes',
    'test_record', 'test_rest_wake', 'test_sim_mode', 'test_sim_node', 'test_soak', 'test_stamped',
    'test_vibration_corners', 'test_vibration_loop',
}


def pytest_collection_modifyitems(items):
    for item in items:
        module = getattr(item, 'module', None)
        if module is not None and module.__name__.rpartition('.')[2] in ROS_MODULES:
            item.add_marker(pytest.mark.ros)


@contextlib.contextmanager
def _pure(item):
    """Refuse rclpy contexts and processes to a test not marked ros."""
    if item.get_closest_marker('ros') is not None:
        yield
        return

    def refuse(*args, **kwargs):
        raise RuntimeError(f'{item.nodeid} creates an rclpy context or starts a process: '
                           'mark it ros (test/conftest.py)')
    with contextlib.ExitStack() as patches:
        patches.enter_context(mock.patch.object(subprocess.Popen, '__init__', refuse))
        if 'rclpy.context' in sys.modules:  # imported by the test's module, or not needed
            patches.enter_context(mock.patch('rclpy.context.Context.init', refuse))
        yield


@pytest.hookimpl(wrapper=True)
def pytest_runtest_setup(item):
    with _pure(item):
        return (yield)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item):
    with _pure(item):
        return (yield)


@pytest.fixture(scope='module')
def freeze():
    """Watchers of every CPU while a module's realtime moves run (cover_sim/freeze.py): a
    move run while the machine was away is tried again, as one stalled by the machine."""
    with FreezeWatch(FREEZE_THRESHOLD_S, FREEZE_PERIOD_S) as watch:
        yield watch
