"""/diagnostics as diagnostic_updater publishes it (that package is not installable here).

One DiagnosticStatus per node, at 1 Hz of the node's clock: name = the node's fully
qualified name, hardware_id = the joint's name, level and message from the node's report,
and its figures as key/values. rqt_robot_monitor and diagnostic_aggregator read it.
"""
from __future__ import annotations

import math
from typing import Callable, NamedTuple, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from cover_planner.codes import Level
from cover_planner.control import NS

TOPIC = '/diagnostics'
#: diagnostic_updater's publisher: reliable, volatile, depth 10
QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
PERIOD_S = 1.0


class Report(NamedTuple):
    """What a node says about itself once a second; values in SI units."""

    level: Level
    message: str
    values: dict[str, object]


def seconds(ns: Optional[int]) -> float:
    """A time in ns as a value in s; NaN for none (value_text prints it as nan)."""
    return math.nan if ns is None else ns * NS


def value_text(value: object) -> str:
    """A key/value's text: floats in full precision (repr), everything else as str."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value).lower()
    return str(value)


def status(report: Report, name: str, hardware_id: str) -> DiagnosticStatus:
    """One node's DiagnosticStatus."""
    return DiagnosticStatus(level=bytes([int(report.level)]), name=name, message=report.message,
                            hardware_id=hardware_id,
                            values=[KeyValue(key=key, value=value_text(value))
                                    for key, value in report.values.items()])


class Diagnostics:
    """Publishes node's report on /diagnostics every PERIOD_S of the node's clock."""

    def __init__(self, node: Node, report: Callable[[], Report],
                 hardware_id: Callable[[], str]) -> None:
        self._node, self._report, self._hardware_id = node, report, hardware_id
        self._publisher = node.create_publisher(DiagnosticArray, TOPIC, QOS)
        self._timer = node.create_timer(PERIOD_S, self.publish)

    def publish(self) -> None:
        """Publish now (the timer calls this; a node may also call it on a change)."""
        node = self._node
        array = DiagnosticArray()
        array.header.stamp = node.get_clock().now().to_msg()
        try:
            report = self._report()
        except Exception as error:  # a bug in a report must not take the node down
            report = Report(Level.ERROR, f'diagnostics report failed: {error!r}', {})
        array.status = [status(report, node.get_fully_qualified_name(), self._hardware_id())]
        self._publisher.publish(array)
