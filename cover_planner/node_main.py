"""The main() of every node: init, spin, shut down, and a clear line for a bad start."""
from __future__ import annotations

import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException


def run(node_class, args=None) -> None:
    rclpy.init(args=args)
    try:
        rclpy.spin(node_class())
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
        rclpy.try_shutdown()
