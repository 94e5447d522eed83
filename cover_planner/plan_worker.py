"""Plans made in a process of its own, for a planner that shares its process with a realtime
loop.

In one process (cover-system, a component container) a plan is Python beside the
controller's 1 kHz thread, and they take the GIL in turns. A PlanWorker sends the request
to a process of its own, which plans it and computes its points, and waits for the answer
with the GIL released; the worker yields the CPU to this process (NICENESS). It plans with
the same code, so the same request gets the same plan to the bit.

A worker that dies (SIGKILL, out of memory) or does not answer within `timeout` is ended
and a new one started; the request it held is planned here, so no request is lost to it.
Where the system refuses a new process (no processes or file descriptors left) requests
are planned here, and a worker is tried again at the next.
Until a new worker has imported the planner (~0.7 s) requests are planned here too,
rather than wait for it. The worker ends when its socket closes: with this process, even
one SIGKILLed. Pure Python, no ROS.
"""
from __future__ import annotations

import gc
import subprocess
import sys
from multiprocessing.connection import Connection, Pipe
from typing import Optional

from cover_planner.plan import PlanRequest, PlanResult
from cover_planner.plan_cache import plan_points
from cover_planner.trajectory import PointTrajectory

#: s a worker may take over one plan before it is taken for stuck; the slowest plans
#: (min-time with a mode) take 15-30 ms here
DEFAULT_TIMEOUT = 5.0
#: the worker yields the CPU to this process's threads: an executor thread that holds the
#: GIL, preempted by the worker, holds the controller's thread up as a plan here did
#: (doc/performance.md, "Plans beside the control loop")
NICENESS = 10
#: the worker's start: its niceness, this process's import path, then serve(). A new
#: interpreter, not multiprocessing's: a fork copies the DDS threads' locks in whatever
#: state they hold, and its spawn runs the caller's main script again, which a script
#: without a __main__ guard (a test, a user's own launcher) cannot survive
_BOOT = ('import os, sys\n'
         f'os.nice({NICENESS})\n'
         'from multiprocessing.connection import Connection\n'
         'pipe = Connection(int(sys.argv[1]))\n'
         'sys.path[:] = pipe.recv()\n'
         'from cover_planner.plan_worker import serve\n'
         'serve(pipe)\n')
#: what a worker sends once it can plan
READY = 'ready'


class PlanWorker:
    """plan_cache.plan_points in a worker process: the plan and its points both, so that
    only their unpickling is left to this process's GIL."""

    def __init__(self, timeout: float = DEFAULT_TIMEOUT) -> None:
        if not timeout > 0.0:
            raise ValueError(f'timeout must be > 0 s, got {timeout!r}')
        self.timeout = timeout
        self.restarts = 0  # workers replaced after a death or a stall
        self.start_failures = 0  # workers the system refused to start (EAGAIN, EMFILE, ...)
        self._closed = False
        self._process: Optional[subprocess.Popen] = None
        self._start()

    @property
    def pid(self) -> Optional[int]:
        """The worker's process id; None once closed, or while none could be started."""
        return None if self._process is None else self._process.pid

    def __call__(self, request: PlanRequest, sample_period: float = 0.0) -> tuple[
            PlanResult, Optional[PointTrajectory]]:
        """The worker's plan_points; planned here if the worker failed it or has none."""
        if self._closed:
            raise RuntimeError('the plan worker is closed')
        if self._process is None:
            self._start()  # the last start failed: meanwhile, every request plans here
        if not self.ready():
            return plan_points(request, sample_period)
        try:
            self._pipe.send((request, sample_period))
            if self._pipe.poll(self.timeout):
                planned, answer = self._pipe.recv()
                if planned:
                    return answer
                raise answer  # it raised: as it would have here
        except (OSError, EOFError):
            pass  # the worker is gone
        self._replace()
        return plan_points(request, sample_period)

    def ready(self, timeout: float = 0.0) -> bool:
        """Whether the worker can plan, waiting up to timeout s for it to say so (one found
        dead is replaced)."""
        if not self._ready and self._process is not None:
            try:
                self._ready = self._pipe.poll(timeout) and self._pipe.recv() == READY
            except (OSError, EOFError):
                self._replace()
        return self._ready

    def close(self) -> None:
        """End the worker."""
        self._closed = True
        if self._process is not None:
            self._pipe.close()  # the worker reads end-of-file and returns
            try:
                self._process.wait(1.0)
            except subprocess.TimeoutExpired:
                pass
            self._end()

    def _start(self) -> None:
        """A new worker; none (and one more start failure) where the system refuses it."""
        self._ready = False
        try:
            self._pipe, child = Pipe()
        except OSError:
            self.start_failures += 1
            return
        try:
            # a session of its own: Ctrl-C in a terminal is for this process, which ends it
            self._process = subprocess.Popen(
                [sys.executable, '-c', _BOOT, str(child.fileno())],
                pass_fds=(child.fileno(),), start_new_session=True)
            self._pipe.send(sys.path)
        except OSError:
            self.start_failures += 1
            self._pipe.close()
            if self._process is not None:
                self._end()
        finally:
            child.close()  # the worker holds the only other end: its end-of-file is ours

    def _replace(self) -> None:
        self.restarts += 1
        self._pipe.close()
        self._end()
        self._start()

    def _end(self) -> None:
        if self._process.poll() is None:
            self._process.kill()
            self._process.wait()
        self._process = None


def serve(pipe: Connection) -> None:
    """The worker: plan each request that comes, until the socket closes."""
    # as node_main.run does: collections no longer walk the ~60,000 objects of the imports
    gc.freeze()
    try:
        pipe.send(READY)
        while True:
            request, sample_period = pipe.recv()
            try:
                answer = (True, plan_points(request, sample_period))
            except Exception as error:  # sent back, to be raised where it was asked for
                answer = (False, error)
            pipe.send(answer)
    except (EOFError, OSError):
        return  # the socket closed: this worker's caller is done with it, or gone
