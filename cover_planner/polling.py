"""Subscriptions that a node's own loop reads, instead of an executor callback per message.

At 1 kHz, an executor's wake-up, wait-set rebuild and callback dispatch per
message cost more than the control law itself. A subscription in the Polled
callback group is never put in an executor's wait set (rclpy's executors
skip entities whose group cannot execute); the node takes its messages when
it needs them: every control period, or when a request comes.
"""
from __future__ import annotations

import time
from typing import Any, Iterator

from rclpy.callback_groups import CallbackGroup
from rclpy.context import Context
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.subscription import Subscription


class Polled(CallbackGroup):
    """A callback group that executors never run."""

    def can_execute(self, entity) -> bool:
        return False

    def beginning_execution(self, entity) -> bool:
        return False

    def ending_execution(self, entity) -> None:
        pass


def ignore(_message) -> None:
    """The callback of a polled subscription: never called."""


def take_all(subscription: Subscription) -> Iterator[tuple[Any, dict]]:
    """Every message waiting in the subscription's queue, oldest first, with its info."""
    while True:
        with subscription.handle:
            taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
        if taken is None:
            return
        yield taken


class Waiter:
    """Blocks until a polled subscription has a message or a timeout passes (the GIL is
    released while waiting)."""

    def __init__(self, subscription: Subscription, context: Context) -> None:
        self._subscription = subscription
        self._wait_set = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, context.handle)

    def wait(self, timeout_ns: int) -> None:
        wait_set = self._wait_set
        wait_set.clear_entities()
        wait_set.add_subscription(self._subscription.handle)
        wait_set.wait(max(int(timeout_ns), 0))


class Deadlines:
    """Period boundaries on the monotonic clock (ns). A loop that falls more than a period
    behind skips the boundaries it missed instead of running them back to back."""

    def __init__(self, period_ns: int) -> None:
        self.period_ns = period_ns
        self.next = time.monotonic_ns() + period_ns

    def remaining(self) -> int:
        """ns until the next boundary (<= 0: it has come)."""
        return self.next - time.monotonic_ns()

    def advance(self) -> None:
        self.next += self.period_ns
        now = time.monotonic_ns()
        if self.next <= now:
            self.next = now + self.period_ns
