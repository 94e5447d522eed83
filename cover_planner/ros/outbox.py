"""Events sent in the order they happened, from any thread, with no thread waiting on
another's sending.

The controller's events come from two threads, the control thread and the executor's,
each taking them from the law under the law's lock. Sent after that lock is let go, a
thread preempted in between sent its `moving` after the control thread's `aborted`: the
latched status then said `moving` for good (the planner refused every request busy).
Events put here under the lock keep the law's order; whichever thread flushes sends them
all, oldest first.
"""
from __future__ import annotations

import collections
import threading
from typing import Callable, Generic, Iterable, TypeVar

T = TypeVar('T')


class Outbox(Generic[T]):
    """A queue of events and the one thread at a time that sends them."""

    def __init__(self, send: Callable[[T], None]) -> None:
        self._send = send
        self._queue: collections.deque[T] = collections.deque()
        self._sending = threading.Lock()

    def put(self, events: Iterable[T]) -> None:
        """Queue events; call under the lock that orders them."""
        self._queue.extend(events)

    def flush(self) -> None:
        """Send what is queued, unless another thread is sending it: that thread looks
        again after it lets go, so nothing put before this call is left behind."""
        while self._queue and self._sending.acquire(blocking=False):
            try:
                while self._queue:
                    self._send(self._queue.popleft())
            finally:
                self._sending.release()
