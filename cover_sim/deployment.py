"""The deployment users run, measured from outside: `sim`, `controller` and `planner` as
separate processes (the venv's console scripts, as `ros2 run` starts them: defaults,
realtime), a monitoring client in a process of its own (deployment_clients.py), and the
scenarios of doc/deployment.md, The figures (consecutive moves, SIGKILLs, SIGINT, feedback
held back). Shared by test/test_deployment.py and
bench/bench_deployment.py.

Every child runs in its own session with ROS_DOMAIN_ID of the caller's choosing and
LOCALHOST discovery, dies with the harness (PR_SET_PDEATHSIG), and is stopped by close().
Times are time.monotonic(), the same clock in every process.
"""
from __future__ import annotations

import ctypes
import json
import math
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

NODES = ('sim', 'controller', 'planner')
SYSTEM = 'cover-system'  # the three in one process (Deployment.start_system)
BIN = Path(sys.executable).parent
CLIENTS = Path(__file__).with_name('deployment_clients.py')
TICKS_PER_SECOND = os.sysconf('SC_CLK_TCK')
PR_SET_PDEATHSIG = 1
KILL_DELAY = 0.08   # s after the `moving` status: near the peak velocity of the 0.2 s move
HOLD_DELAY = 0.05   # s after `moving`: the relay starts holding feedback
SETTLE = 0.3        # s recorded after the terminal status (voltages after an abort)
END_TIMEOUT = 3.0   # s from the planner's answer to a terminal status: 15x the move
DISCOVERY_GRACE = 1.0  # s after the monitor is matched, for the nodes to match each other
# after a sim restart, for the controller to match it too: the nodes' participants announce
# themselves 10 times in their first second, then every second (dds_transport); from the
# sim's `ready` to its first sample at a controller-like subscriber took at most 0.93 s in
# 30 restarts (with Fast DDS's 3 s default: up to 1.84 s, bench/bench_rediscovery.py)
RESTART_GRACE = 2.0


def _die_with_parent() -> None:
    ctypes.CDLL('libc.so.6', use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)


class Process:
    """One child in its own session. Its output goes to a file (an unread pipe would block
    it); a client's stdin/stdout carry JSON lines, read by a thread into `events`."""

    def __init__(self, name: str, args: list[str], env: dict, log_dir: Path,
                 client: bool = False) -> None:
        self.name = name
        self.log_path = log_dir / f'{name}-{time.monotonic_ns()}.log'
        self._log = open(self.log_path, 'w')
        self.popen = subprocess.Popen(
            args, env=env, text=True, start_new_session=True, preexec_fn=_die_with_parent,
            stdin=subprocess.PIPE if client else subprocess.DEVNULL,
            stdout=subprocess.PIPE if client else self._log, stderr=self._log)
        self.events: queue.Queue = queue.Queue()
        if client:
            threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.popen.stdout:
            try:
                self.events.put(json.loads(line))
            except json.JSONDecodeError:  # not the protocol: kept as text, never expected
                self.events.put({'event': 'text', 'line': line})
        self.events.put({'event': 'exit'})

    @property
    def pid(self) -> int:
        return self.popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None

    def send(self, **command) -> None:
        self.popen.stdin.write(json.dumps(command) + '\n')
        self.popen.stdin.flush()

    def expect(self, *kinds: str, timeout: float) -> Optional[dict]:
        """The next event of one of these kinds (others are dropped), or None on timeout."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                event = self.events.get(timeout=max(deadline - time.monotonic(), 0.0))
            except queue.Empty:
                return None
            if event['event'] in kinds or event['event'] == 'exit':
                return event if event['event'] in kinds else None

    def cpu_seconds(self) -> float:
        """utime + stime from /proc/PID/stat (fields 14 and 15; the name may hold spaces)."""
        with open(f'/proc/{self.pid}/stat') as stat:
            fields = stat.read().rsplit(')', 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / TICKS_PER_SECOND

    def signal(self, number: int) -> float:
        """Send a signal; the monotonic time just before it was sent."""
        sent = time.monotonic()
        os.kill(self.pid, number)
        return sent

    def wait(self, timeout: float) -> Optional[int]:
        try:
            return self.popen.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None

    def output(self) -> str:
        self._log.flush()
        return self.log_path.read_text(errors='replace')

    def stop(self, timeout: float = 10.0) -> None:
        """Ask it to end (stdin closed, SIGINT), then SIGKILL its session: no orphans."""
        if self.alive():
            try:
                if self.popen.stdin:
                    self.popen.stdin.close()
                self.popen.send_signal(signal.SIGINT)
            except (OSError, ValueError):
                pass
            if self.wait(timeout) is None:
                try:
                    os.killpg(self.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                self.popen.wait(timeout=timeout)
        self._log.close()


@dataclass
class Move:
    """One open or close as the monitor saw it (SI units, monotonic seconds)."""

    data: dict
    action_time: Optional[float] = None  # when the harness killed or held something

    @property
    def succeeded(self) -> bool:
        return self.data['state'] == 'succeeded'

    @property
    def aborted(self) -> bool:
        return self.data['state'] == 'aborted'

    @property
    def tracking_error_deg(self) -> float:
        return math.degrees(self.data['max_tracking_error_rad'])

    @property
    def late_fraction(self) -> float:
        periods = self.data['control_periods']
        return self.data['late_periods'] / periods if periods else math.nan

    @property
    def max_gap_ms(self) -> float:
        return self.data['max_gap_s'] * 1e3

    @property
    def abort_delay_ms(self) -> float:
        """From the kill (or hold) to the aborted status's arrival at the monitor."""
        if self.data['t_aborted'] is None or self.action_time is None:
            return math.inf
        return (self.data['t_aborted'] - self.action_time) * 1e3

    @property
    def moving_at_action(self) -> bool:
        """Still moving when the harness acted: no terminal status before it."""
        ended = self.data['t_end']
        return self.action_time is not None and (ended is None or ended > self.action_time)

    @property
    def last_voltage(self) -> float:
        return self.data['last_voltage']

    def nonzero_after_abort(self, slack: float) -> list[tuple[float, float]]:
        """(s after the aborted status, V) of nonzero commands received more than slack s
        after it: commands sent before the abort may still be in flight."""
        return [(t, v) for t, v in self.data['voltages_after_abort'] if t > slack]

    def line(self) -> str:
        d = self.data
        text = (f'{d["direction"]:<5} {d["state"]:<9} err {self.tracking_error_deg:8.4f} deg  '
                f'late {d["late_periods"]:3d}/{d["control_periods"]:3d}  '
                f'gap {self.max_gap_ms:7.1f} ms  |u|max {d["max_abs_voltage"]:6.2f} V  '
                f'last {self.last_voltage:6.2f} V')
        if self.action_time is not None and d['t_aborted'] is not None:
            text += f'  aborted {self.abort_delay_ms:7.1f} ms after the kill/hold'
        if not self.succeeded:
            text += f'  ({d["status_message"] or d["response"]})'
        return text


@dataclass
class NodeExit:
    name: str
    returncode: Optional[int]  # None: still running after the timeout (then killed)
    traceback: bool
    seconds: float

    @property
    def clean(self) -> bool:
        return self.returncode == 0 and not self.traceback


@dataclass
class Idle:
    cores: dict[str, float]  # per process: the nodes and the monitor
    joint_states_hz: float   # as the monitor received them
    voltage_hz: float

    @property
    def nodes_total(self) -> float:
        return sum(self.cores[name] for name in NODES)


class Deployment:
    """The three nodes, the monitor and optional peers; a context manager that cleans up."""

    def __init__(self, domain_id: int, log_dir: Path, *, joint_states_qos: str = 'reliable',
                 relay: bool = False, parameters: Optional[dict[str, dict]] = None) -> None:
        self.env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED='1',
                        ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.joint_states_qos = joint_states_qos
        self.relay: Optional[Process] = None
        self.relayed = relay
        self.parameters = parameters or {}  # node name -> {parameter: value}, as -p name:=value
        self.nodes: dict[str, Process] = {}
        self.monitor: Optional[Process] = None
        self.sees_joint_states = False
        self._others: list[Process] = []

    def __enter__(self) -> 'Deployment':
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # processes --------------------------------------------------------------------------
    def start_node(self, name: str) -> Process:
        old = self.nodes.get(name)
        if old is not None:
            if old.alive():
                raise RuntimeError(f'{name} (pid {old.pid}) is still running')
            old.stop()
        ros_args = [arg for key, value in self.parameters.get(name, {}).items()
                    for arg in ('-p', f'{key}:={value}')]
        if name == 'sim' and self.relayed:
            ros_args += ['-r', 'joint_states:=raw_joint_states']
        args = [str(BIN / name)] + (['--ros-args', *ros_args] if ros_args else [])
        self.nodes[name] = Process(name, args, self.env, self.log_dir)
        return self.nodes[name]

    def start_client(self, role: str, *options: str) -> Process:
        process = Process(role, [sys.executable, str(CLIENTS), role, *options], self.env,
                          self.log_dir, client=True)
        self._others.append(process)
        return process

    def start_system(self) -> Process:
        """`cover-system`, the three nodes in one process, in place of start_node's three;
        the parameters go in a parameter file, each under its node's name."""
        path = self.log_dir / f'system-parameters-{time.monotonic_ns()}.yaml'
        path.write_text(json.dumps({name: {'ros__parameters': values}
                                    for name, values in self.parameters.items()}))
        args = [str(BIN / 'cover-system'), '--ros-args', '--params-file', str(path)]
        self.nodes = {SYSTEM: Process(SYSTEM, args, self.env, self.log_dir)}
        return self.nodes[SYSTEM]

    def start(self, timeout: float = 90.0, joint_states_timeout: float = 10.0,
              system: bool = False) -> dict:
        """Start everything at once (the nodes in one process if system) and wait until the
        monitor sees the planner's services, the controller's status and voltage, then
        joint_states; raises on timeout."""
        if system:
            self.start_system()
        for name in () if system else NODES:
            self.start_node(name)
        if self.relayed:
            self.relay = self.start_client('relay')
        self.monitor = self.start_client('monitor', self.joint_states_qos)
        self.monitor.send(cmd='ready', timeout=timeout, joint_states_timeout=joint_states_timeout)
        ready = self.monitor.expect('ready', timeout=timeout + joint_states_timeout + 30.0)
        if not (ready and ready['up']):
            raise RuntimeError(f'deployment not up: {ready}; {self.dead()}')
        self.sees_joint_states = ready['joint_states'] > 0
        time.sleep(DISCOVERY_GRACE)
        return ready

    def dead(self) -> dict[str, str]:
        """Nodes that have exited, with the end of their output."""
        return {name: p.output()[-2000:] for name, p in self.nodes.items() if not p.alive()}

    def bystander(self, timeout: float = 30.0) -> Process:
        """A subscriber to joint_states and cover/voltage_command, matched and receiving."""
        process = self.start_client('bystander')
        if process.expect('ready', timeout=timeout) is None:
            raise RuntimeError('bystander never received cover/voltage_command')
        return process

    def tuner(self, *nodes: str, timeout: float = 60.0) -> Process:
        """A parameter client (rqt's, `ros2 param set`'s), ready once those nodes' parameter
        services are."""
        process = self.start_client('tuner', *nodes)
        ready = process.expect('ready', timeout=timeout)
        if not (ready and ready['up']):
            raise RuntimeError(f'the tuner found no parameter services: {ready}')
        return process

    def restart_sim(self, timeout: float = 30.0) -> None:
        """A new sim after a kill; returns once the monitor has a sample from it and the
        other nodes have had RESTART_GRACE to match it too."""
        self.start_node('sim')
        if self.sees_joint_states:
            self.monitor.send(cmd='fresh_state', timeout=timeout)
            self.monitor.expect('fresh_state', timeout=timeout + 10.0)
        else:  # a monitor that cannot match joint_states: give the sim time to start
            time.sleep(3.0)
        time.sleep(RESTART_GRACE)

    def close(self) -> None:
        for process in [*self._others, *self.nodes.values()]:
            process.stop()

    # measurements -----------------------------------------------------------------------
    def idle(self, seconds: float, quiet: float = 1.0) -> 'Idle':
        """Cores used by each node (and the monitor) over `seconds` of wall time, after
        `quiet` s in which start-up and discovery traffic die down, and the message rates
        the monitor received meanwhile (a starved node uses less CPU: the rates show it)."""
        time.sleep(quiet)
        processes = {**self.nodes, 'monitor': self.monitor}
        counted = self._counts()
        before = {name: p.cpu_seconds() for name, p in processes.items()}
        started = time.monotonic()
        time.sleep(seconds)
        after = {name: p.cpu_seconds() for name, p in processes.items()}
        wall = time.monotonic() - started
        counts = self._counts()
        rates = {topic: (counts[topic] - counted[topic]) / (counts['t'] - counted['t'])
                 for topic in ('joint_states', 'voltage')}
        return Idle({name: (after[name] - before[name]) / wall for name in processes},
                    rates['joint_states'], rates['voltage'])

    def _counts(self) -> dict:
        self.monitor.send(cmd='counts')
        counts = self.monitor.expect('counts', timeout=10.0)
        if counts is None:
            raise RuntimeError('monitor did not report its counts')
        return counts

    def move(self, direction: str = 'toggle', during: Optional[Callable[[], float]] = None,
             delay: float = KILL_DELAY, settle: float = SETTLE,
             call_timeout: float = 10.0) -> Move:
        """One move; `during` (returning the monotonic time it acted) runs `delay` s after
        the monitor received the `moving` status."""
        self.monitor.send(cmd='move', direction=direction, end_timeout=END_TIMEOUT,
                          settle=settle, call_timeout=call_timeout)
        wait = call_timeout + END_TIMEOUT + settle + 30.0
        action_time = None
        if during is not None:
            event = self.monitor.expect('moving', 'result', timeout=wait)
            if event is not None and event['event'] == 'result':
                return Move(event)
            time.sleep(max(event['t'] + delay - time.monotonic(), 0.0) if event else delay)
            action_time = during()
        result = self.monitor.expect('result', timeout=wait)
        if result is None:
            raise RuntimeError(f'monitor gave no result; nodes dead: {self.dead()}')
        return Move(result, action_time)

    def interrupt(self, name: str, timeout: float = 10.0) -> NodeExit:
        """SIGINT (Ctrl-C) to one node; its exit code and whether it printed a traceback."""
        process = self.nodes[name]
        sent = process.signal(signal.SIGINT)
        code = process.wait(timeout)
        seconds = time.monotonic() - sent
        if code is None:
            process.stop()
        return NodeExit(name, code, 'Traceback' in process.output(), seconds)

    def hold_feedback(self, seconds: float) -> float:
        """Tell the relay to hold joint_states for `seconds`; when it began holding."""
        self.relay.send(cmd='hold', seconds=seconds)
        event = self.relay.expect('holding', timeout=5.0)
        if event is None:
            raise RuntimeError('relay did not start holding')
        return event['t']


# the scenarios: consecutive moves, SIGKILLs, SIGINT, feedback held back -----------------
def consecutive_moves(deployment: Deployment, count: int) -> list[Move]:
    return [deployment.move() for _ in range(count)]


def bystander_kills(deployment: Deployment, count: int, tries: int = 1,
                    join_grace: float = DISCOVERY_GRACE) -> list[Move]:
    """Each time a new bystander, SIGKILLed mid-motion; the move starts join_grace s after the
    bystander receives. A move that ended before the kill is not what this scenario
    measures (on this machine, a stall of the machine itself: doc/deployment.md, "the
    stalls that were left"): it is kept in the list and, up to `tries` moves per kill, tried
    again with a new bystander. Every move is returned, in order."""
    moves = []
    for _ in range(count):
        for _ in range(tries):
            bystander = deployment.bystander()
            time.sleep(join_grace)
            moves.append(deployment.move(during=lambda: bystander.signal(signal.SIGKILL)))
            _kill(bystander)
            if moves[-1].moving_at_action:
                break
    return moves


def sim_kills(deployment: Deployment, count: int) -> list[Move]:
    """The sim SIGKILLed mid-motion, then restarted for the next time."""
    moves = []
    for _ in range(count):
        sim = deployment.nodes['sim']
        moves.append(deployment.move(during=lambda: sim.signal(signal.SIGKILL)))
        _kill(sim)
        deployment.restart_sim()
    return moves


def _kill(process: Process) -> None:
    """Make sure it is gone, also when the move ended before the harness could act."""
    if process.alive():
        process.signal(signal.SIGKILL)
    process.wait(10.0)


def interrupts(deployment: Deployment) -> list[NodeExit]:
    """SIGINT to each node in turn, the others still running."""
    return [deployment.interrupt(name) for name in ('planner', 'controller', 'sim')]


def feedback_burst(deployment: Deployment, hold: float) -> tuple[Move, Optional[dict]]:
    """A move during which the relay holds joint_states for `hold` s, then releases the
    burst; the move and the relay's `released` event (time, count). The move starts
    DISCOVERY_GRACE after the call, as bystander_kills does after a join (README)."""
    time.sleep(DISCOVERY_GRACE)
    move = deployment.move(during=lambda: deployment.hold_feedback(hold), delay=HOLD_DELAY,
                           settle=hold + SETTLE)
    if move.action_time is not None:
        remaining = move.action_time + hold + 1.0 - time.monotonic()
        released = deployment.relay.expect('released', timeout=max(remaining, 0.0))
    else:
        released = None
    return move, released


# figures over several moves ----------------------------------------------------------------
def late_percent(moves: list[Move]) -> float:
    """Late control periods over all periods of the moves, in %."""
    periods = sum(m.data['control_periods'] for m in moves)
    return 100.0 * sum(m.data['late_periods'] for m in moves) / periods if periods else math.nan


def worst(values) -> float:
    """The largest value; NaN (nothing measured) wins, so it cannot pass a bound."""
    values = list(values)
    return math.nan if not values or any(math.isnan(v) for v in values) else max(values)
