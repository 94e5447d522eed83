"""What every node shares: main() (init, spin, shut down, one clear line for a bad start)
and a warning that is said once."""
from __future__ import annotations

import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy._rclpy_pybind11 import RCLError
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException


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
#: longest wait of the main loop between checks that the node is still to run (s)
SPIN_TIMEOUT = 0.2


def run(node_class, args=None) -> None:
    """init, spin, shut down; SIGINT or SIGTERM end it with exit status 0."""
    sys.setswitchinterval(SWITCH_INTERVAL)
    rclpy.init(args=args)
    node = None
    try:
        node = node_class()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        # a bounded wait, so that a signal that shut the context down (or raised
        # KeyboardInterrupt) ends the loop even if it did not wake the executor
        while rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_TIMEOUT)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, InvalidParameterTypeException, InvalidParameterValueException) as error:
        # a bad parameter file or override: say which value, no traceback
        sys.stderr.write(f'{node_class.__name__.lower()}: refused to start: {error}\n')
        sys.exit(2)
    except Exception:
        if rclpy.ok():
            raise
        # SIGTERM shut the context down while the executor was waiting: a clean stop
    finally:
        if node is not None:
            node.destroy_node()
        try:
            rclpy.try_shutdown()
        except RCLError:
            pass  # a signal shut the context down between try_shutdown's check and its call
