"""Whether the machine itself stopped: the floor under every realtime figure.

One process per CPU, pinned to it, under SCHED_FIFO where allowed (priority 90, above every
thread of the nodes), sleeps a period (1 ms by default) at a time and notes each wake-up
more than a threshold late. Nothing of ROS runs there. A late wake-up on one CPU is that
CPU busy in the kernel (this VM's kernel does not preempt kernel code) or descheduled by the
host; one on every CPU at the same instant is the whole machine stopped (a VM's vCPUs
descheduled by its host), which no process inside can prevent: a 1 kHz loop, its DDS
traffic and its peers all stop with it.

Used by bench/bench_freeze.py, and by the realtime tests (FreezeWatch) to tell a move the
machine stopped from one the nodes got wrong. Times are time.monotonic(), one clock for
every process here.
"""
from __future__ import annotations

import math
import multiprocessing
import os
import queue
import time
from typing import Callable, Optional, TypeVar

T = TypeVar('T')

PRIORITY = 90
PERIOD_S = 1e-3
#: s a CPU may stop and a realtime move still be judged on its merits: the loops absorb stops
#: shorter than their command_lead (3 ms); one of 10 ms on the CPU a node runs on holds its
#: command or its samples back 7 ms past that (bench_freeze here: 1-2 a minute per CPU)
MACHINE_STOP_S = 0.010
#: the share of the CPUs' time the host took (steal, in /proc/stat) during a realtime move
#: past which it too is judged the machine's: the nodes fill about half of this 2-core VM,
#: and in one slow spell (no CPU stopped 10 ms) 22 % of their periods were late
MACHINE_STEAL = 0.10
MACHINE_TRIES = 3  # runs of a realtime scenario, when each failed while the machine was away
STEAL_PERIOD_S = 0.05  # s between samples of the steal time, by the first CPU's watcher
TICKS_PER_SECOND = os.sysconf('SC_CLK_TCK')


def steal_ticks() -> int:
    """The time the host took from every CPU of this VM so far, in clock ticks."""
    with open('/proc/stat') as stat:
        return int(stat.readline().split()[8])


def watch(cpu: int, stop, threshold: float, period: float, out, steal: bool) -> None:
    """Until stop (a shared byte) is set, sleeping period at a time, each wake-up on one CPU
    more than threshold late as ('late', cpu, when it was due, how late in s: the CPU
    certainly stopped for that long), and if steal, ('steal', time, steal_ticks()) every
    STEAL_PERIOD_S; then ('done', cpu, whether SCHED_FIFO was granted)."""
    os.sched_setaffinity(0, {cpu})
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(PRIORITY))
        realtime = True
    except OSError:
        realtime = False
    last = sampled = time.monotonic()
    while not stop.value:
        time.sleep(period)
        now = time.monotonic()
        if now - last - period > threshold:
            out.put(('late', cpu, last + period, now - last - period))
        if steal and now - sampled >= STEAL_PERIOD_S:
            out.put(('steal', now, steal_ticks()))
            sampled = now
        last = now
    out.put(('done', cpu, realtime))


def machine_wide(late: dict[int, list], threshold: float) -> list[tuple[float, float]]:
    """Intervals during which every CPU was stalled at once, longer than threshold: (start,
    length)."""
    intervals = sorted(((start, start + length) for start, length in next(iter(late.values()))))
    for other in list(late.values())[1:]:
        spans = [(s, s + length) for s, length in other]
        intervals = [(max(a, c), min(b, d)) for a, b in intervals for c, d in spans
                     if min(b, d) - max(a, c) > threshold]
    return [(a, b - a) for a, b in intervals]


class FreezeWatch:
    """The watchers on every CPU, from start() to stop(); stalls() as they have come."""

    def __init__(self, threshold: float, period: float = PERIOD_S) -> None:
        self.threshold = threshold
        self.cpus = sorted(os.sched_getaffinity(0))
        self.late: dict[int, list[tuple[float, float]]] = {cpu: [] for cpu in self.cpus}
        self.realtime: dict[int, bool] = {}
        self.steal: list[tuple[float, int]] = []  # (time.monotonic(), steal_ticks())
        spawn = multiprocessing.get_context('spawn')  # not a fork of a process running DDS
        self._stop = spawn.RawValue('b', 0)  # read every period: no lock, no system call
        self._out = spawn.Queue()
        self._workers = [spawn.Process(target=watch, daemon=True,
                                       args=(cpu, self._stop, threshold, period, self._out,
                                             cpu == self.cpus[0]))
                         for cpu in self.cpus]

    def __enter__(self) -> 'FreezeWatch':
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def start(self) -> None:
        for worker in self._workers:
            worker.start()

    def stop(self) -> None:
        self._stop.value = 1
        while len(self.realtime) < len(self._workers) and self._collect(timeout=5.0):
            pass
        for worker in self._workers:
            worker.join(5.0)

    def _collect(self, timeout: Optional[float] = None) -> bool:
        """Take one report (waiting up to timeout; None: only what has come); False if none."""
        try:
            kind, *report = self._out.get(timeout=timeout) if timeout else \
                self._out.get_nowait()
        except queue.Empty:
            return False
        if kind == 'late':
            cpu, start, length = report
            self.late[cpu].append((start, length))
        elif kind == 'steal':
            self.steal.append(tuple(report))
        else:
            cpu, realtime = report
            self.realtime[cpu] = realtime
        return True

    def _drain(self) -> None:
        """Take every report that has come."""
        while self._collect():
            pass

    def stalls(self, start: float = -math.inf, end: float = math.inf,
               longer_than: Optional[float] = None,
               every_cpu: bool = True) -> list[tuple[float, float]]:
        """Each stall, as (start, length), longer than longer_than (default: the threshold) that
        overlaps [start, end] of time.monotonic(), as reported so far (a watcher reports a
        stall when it wakes from it): of every CPU at once, or of any one."""
        self._drain()
        floor = self.threshold if longer_than is None else longer_than
        found = machine_wide(self.late, self.threshold) if every_cpu else \
            sorted(stall for late in self.late.values() for stall in late)
        return [(at, length) for at, length in found
                if length > floor and at < end and at + length > start]

    def stolen(self, start: float, end: float) -> float:
        """The share of the CPUs' time the host took (steal) from the last sample before
        start to the first after end; nan without both."""
        self._drain()
        before = [sample for sample in self.steal if sample[0] <= start]
        after = [sample for sample in self.steal if sample[0] >= end]
        if not before or not after:
            return math.nan
        (t0, ticks0), (t1, ticks1) = before[-1], after[0]
        return (ticks1 - ticks0) / ((t1 - t0) * TICKS_PER_SECOND * len(self.cpus))

    def away(self, start: float, end: float) -> str:
        """What took the machine away from the nodes during [start, end], for people ('' if
        nothing did): some CPU stopped longer than MACHINE_STOP_S, or the host took more
        than MACHINE_STEAL of the CPUs' time. A move then says more about the machine than
        about the nodes. Waits for the watchers' reports up to a little past end."""
        time.sleep(max(0.0, end + 2 * STEAL_PERIOD_S - time.monotonic()))
        stops = self.stalls(start, end, MACHINE_STOP_S, every_cpu=False)
        stolen = self.stolen(start, end)
        said = []
        if stops:
            said.append('a CPU stopped for '
                        + ', '.join(f'{length * 1e3:.1f}' for _, length in stops) + ' ms')
        if stolen > MACHINE_STEAL:
            said.append(f'the host took {stolen:.0%} of the CPUs\' time')
        return ' and '.join(said)

    def retried(self, scenario: Callable[[], T], tries: int = MACHINE_TRIES,
                say: Callable[[str], None] = print) -> T:
        """scenario() (which asserts what it tests), run again when it failed while the
        machine was away (away()), at most tries times: its result; a failure with the
        machine there, or the last one, is raised."""
        for attempt in range(1, tries + 1):
            started = time.monotonic()
            try:
                return scenario()
            except AssertionError as failure:
                away = self.away(started, time.monotonic())
                if not away or attempt == tries:
                    raise
                say(f'failed while {away}, tried again: {str(failure).splitlines()[0]}')
        raise AssertionError('no tries')  # tries < 1
