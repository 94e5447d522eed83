"""What every node shares: main() (init, spin, shut down, one clear line for a bad start)
and a warning that is said once."""
from __future__ import annotations

import gc
import os
import signal
import sys
import threading

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
# rclpy raises these C-extension errors for --ros-args it cannot use and exports them nowhere
# else, and its logger's own call into rcutils is there too: this is the one place the
# package reaches for them
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.logging import LoggingSeverity
from rclpy.signals import SignalHandlerOptions

from cover_planner.ros.dds_transport import participant_environment
from cover_planner.ros.polling import LOOP_FAILED


class NodeLog:
    """A node logger's info, warning and error lines, made by the rcutils call that rclpy's
    logger makes (the same console line, /rosout message and level filter), without the
    caller lookup it runs first on every call: inspect.getframeinfo, four times, reading
    source files. That took 0.2 ms a line in a loop and 0.7 ms (median) in a served request,
    most of the planner's service callback; the caller's frame here is sys._getframe's."""

    def __init__(self, logger) -> None:
        self._logger = logger
        # rclpy's own logging is the fallback for an rclpy whose C extension lacks the call
        self._rcutils_log = getattr(_rclpy, 'rclpy_logging_rcutils_log', None)

    # rclpy's logger, the fallback, ties one severity to each call site: one site each
    def info(self, text: str) -> None:
        if not self._log(LoggingSeverity.INFO, text):
            self._logger.info(text)

    def warning(self, text: str) -> None:
        if not self._log(LoggingSeverity.WARN, text):
            self._logger.warning(text)

    def error(self, text: str) -> None:
        if not self._log(LoggingSeverity.ERROR, text):
            self._logger.error(text)

    def _log(self, severity: LoggingSeverity, text: str) -> bool:
        """Log through rcutils; False if this rclpy has no such call."""
        if self._rcutils_log is None:
            return False
        if self._logger.is_enabled_for(severity):
            caller = sys._getframe(2)
            self._rcutils_log(severity, self._logger.name, text, caller.f_code.co_name,
                              caller.f_code.co_filename, caller.f_lineno)
        return True


class WarnOnce:
    """Say each kind of problem once: bad input can arrive at 1 kHz."""

    def __init__(self, logger) -> None:
        self._logger = logger
        self._said: set[str] = set()

    def __call__(self, key: str, text: str) -> None:
        if key not in self._said:
            self._said.add(key)
            self._logger.warning(text)


#: how long a Python thread may hold the GIL while another waits for it (default 5 ms):
#: a control period is 1 ms, so the control thread must not wait behind a callback
SWITCH_INTERVAL = 1e-4
#: longest wait of the main loop between checks of the stop flag (s): the latency of Ctrl-C
SPIN_TIMEOUT = 0.2


def run(node_class, args=None, *more_classes) -> None:
    """init, spin, shut down; SIGINT or SIGTERM end it with exit status 0, a realtime loop
    that died of an exception with 1. Several node
    classes share one process and one executor (as a component container would)."""
    sys.setswitchinterval(SWITCH_INTERVAL)
    # SIGINT and SIGTERM only set a flag that the main loop reads between bounded waits:
    # a KeyboardInterrupt raised inside rclpy's C++ calls (a take, a publish) would
    # surface as an unrelated RuntimeError with a traceback
    # no Fast DDS shared memory: a peer SIGKILLed while holding its port's lock stalls
    # every writer to it for 1 s, GIL held (dds_transport.py)
    try:
        os.environ.update(participant_environment(os.environ))
    except ValueError as error:
        _refuse(node_class, str(error))
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except ROS_ARGUMENT_ERRORS as error:
        # --ros-args rcl cannot use: a missing --params-file, `-p name` without a value
        _refuse(node_class, bad_ros_arguments(error))
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    nodes = []
    try:
        executor = SingleThreadedExecutor()
        for make in (node_class, *more_classes):
            nodes.append(_start(make))
            executor.add_node(nodes[-1])
        # a full collection walks every tracked object with the GIL held: after start-up
        # (rclpy, numpy, the nodes) 37,000-65,000, 14-30 ms in which every realtime loop of
        # the process stands still; frozen, it walks only what came later
        gc.freeze()
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_TIMEOUT)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # a signal before the handlers were set, or the context shut down elsewhere
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    if LOOP_FAILED.is_set():
        sys.exit(1)  # a realtime loop died (its traceback is on stderr)


def _start(node_class):
    """The node, or exit status 2 and one line naming a bad parameter (no traceback)."""
    try:
        return node_class()
    except (ValueError, InvalidParameterTypeException, InvalidParameterValueException) as error:
        _refuse(node_class, str(error))


def _refuse(node_class, reason: str) -> None:
    sys.stderr.write(f'{node_class.__name__.lower()}: refused to start: {reason}\n')
    sys.exit(2)


#: what rclpy raises for --ros-args it cannot use
ROS_ARGUMENT_ERRORS = (_rclpy.UnknownROSArgsError, _rclpy.RCLError)


def bad_ros_arguments(error: Exception) -> str:
    """'bad ROS arguments: ' and rcl's reason."""
    return f'bad ROS arguments: {rcl_reason(error)}'


def rcl_reason(error: Exception) -> str:
    """rcl's message without the source locations it appends (", at /project/src/...")."""
    return str(error).split(', at /')[0]
