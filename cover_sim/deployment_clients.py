"""Outside client processes of the deployment tests: `python deployment_clients.py ROLE`.

monitor    what a user's monitoring tool does: subscribes joint_states (default QoS:
           reliable, depth 10), cover/voltage_command and cover/motion_status, calls
           cover/open and cover/close; one JSON object per line on stdout per command.
bystander  subscribes joint_states (reliable) and cover/voltage_command, does nothing else;
           the harness SIGKILLs it mid-motion.
tuner      sets a node's parameter when told `{"cmd": "set", "node": N, "name": P, "value": V}`
           (rcl_interfaces' SetParameters, as rqt or `ros2 param set` do) and says when
           the answer came; `tuner NODE ...` is ready once those nodes' services are.
rates      told `{"cmd": "record", "seconds": S}`, records when joint_states and
           cover/voltage_command arrive (best effort: every sample the transport delivers)
           for S s, from when it has heard both, and says the times.
relay      forwards raw_joint_states to joint_states; told `{"cmd": "hold", "seconds": S}`
           it holds every sample for S and then publishes them all at once (a stall, then
           a burst of old samples, as DDS delivered them with shared memory: doc/deployment.md,
           The figures).

Commands arrive as JSON lines on stdin; end of stdin ends the process, so a harness that
dies leaves no client behind. Only names from doc/interface.md and its reason codes
(cover_planner.codes), nothing else of the package: these are the outside world. Times are
time.monotonic(), one clock for every process here.
"""
from __future__ import annotations

import json
import math
import statistics
import queue
import sys
import threading
import time
from typing import Callable

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from cover_planner.codes import Reason, code_of
from cover_planner.ros import messages
from cover_planner.ros.diagnostics import QOS as DIAGNOSTICS_QOS, TOPIC as DIAGNOSTICS
from cover_sim.spin import spin_until

JOINT_STATES, VOLTAGE, STATUS = \
    messages.JOINT_STATES_TOPIC, messages.VOLTAGE_TOPIC, messages.STATUS_TOPIC
# transient local to get the status on joining; depth 10 so that `moving` is not
# overwritten by the terminal status before this process takes it
STATUS_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
TERMINAL = ('succeeded', 'aborted')
OPEN_SIDE_RAD = math.radians(60.0)  # toggle: above this the cover counts as open


def say(**event) -> None:
    sys.stdout.write(json.dumps(event) + '\n')
    sys.stdout.flush()


def commands() -> queue.Queue:
    """stdin's JSON lines, then None at end of file."""
    lines: queue.Queue = queue.Queue()

    def read() -> None:
        for line in sys.stdin:
            if line.strip():
                lines.put(json.loads(line))
        lines.put(None)

    threading.Thread(target=read, daemon=True).start()
    return lines


def next_command(executor, lines: queue.Queue):
    """The next command from stdin (commands()), spinning executor until it comes; None at
    end of file or on quit."""
    spin_until(executor, lambda: not lines.empty(), 3600.0, step=0.005)
    command = lines.get()
    return None if command is None or command['cmd'] == 'quit' else command


def received(info: dict) -> float:
    """When DDS received a message, on time.monotonic(): not when this executor got to it,
    so that gaps and the order of voltages and statuses are the delivery's and not this
    process's scheduling (a monitor 133 ms late once shrank a 500 ms gap to 367 ms)."""
    return time.monotonic() - (time.time_ns() - info['received_timestamp']) * 1e-9


def lead(message: JointState, info: dict) -> float:
    """s from a command's arrival here (DDS's reception time) to the instant it is for."""
    return (messages.stamp_ns(message.header.stamp) - info['received_timestamp']) * 1e-9


class Window:
    """Everything received between a move request and the end of its settle time."""

    def __init__(self) -> None:
        self.arrivals: list[float] = []
        self.stamps: list[float] = []
        self.voltages: list[tuple[float, float]] = []
        self.leads: list[float] = []  # s from a command's arrival here to its stamp
        self.statuses: list[tuple[float, dict]] = []

    def first(self, states: tuple[str, ...]):
        return next(((t, s) for t, s in self.statuses if s['state'] in states), (None, None))


class Monitor(Node):
    def __init__(self, joint_states_qos) -> None:
        super().__init__('deployment_monitor')
        self.window: Window | None = None
        self.position: float | None = None
        self.seen = {'joint_states': 0, 'voltage': 0, 'status': 0}
        self.triggers = {name: self.create_client(Trigger, f'cover/{name}')
                         for name in ('open', 'close')}
        self.create_subscription(JointState, JOINT_STATES, self._on_state, joint_states_qos)
        self.create_subscription(JointState, VOLTAGE, self._on_voltage, 10)
        self.create_subscription(DiagnosticStatus, STATUS, self._on_status, STATUS_QOS)

    def _on_state(self, message: JointState, info: dict) -> None:
        self.seen['joint_states'] += 1
        self.position = message.position[0] if message.position else None
        if self.window is not None:
            self.window.arrivals.append(received(info))
            stamp = message.header.stamp
            self.window.stamps.append(stamp.sec + stamp.nanosec * 1e-9)

    def _on_voltage(self, message: JointState, info: dict) -> None:
        self.seen['voltage'] += 1
        if self.window is not None and message.effort:
            self.window.voltages.append((received(info), message.effort[0]))
            self.window.leads.append(lead(message, info))

    def _on_status(self, message: DiagnosticStatus, info: dict) -> None:
        self.seen['status'] += 1
        if self.window is not None:
            values = {kv.key: kv.value for kv in message.values}
            values['message'] = message.message
            self.window.statuses.append((received(info), values))
            if values['state'] == 'moving':
                say(event='moving', t=self.window.statuses[-1][0])


class MonitorProcess:
    """Runs the monitor's commands while spinning its node, so it never stops listening."""

    def __init__(self, node: Monitor, executor: SingleThreadedExecutor) -> None:
        self.node, self.executor = node, executor

    def spin_until(self, done, timeout: float) -> bool:
        return spin_until(self.executor, done, timeout, step=0.005)

    def ready(self, timeout: float, joint_states_timeout: float) -> None:
        """Services, status and voltage (the planner and controller), then joint_states."""
        seen = self.node.seen
        up = self.spin_until(lambda: all(t.service_is_ready()
                                         for t in self.node.triggers.values())
                             and seen['status'] and seen['voltage'], timeout)
        self.spin_until(lambda: seen['joint_states'] > 0, joint_states_timeout)
        say(event='ready', up=bool(up), **seen)

    def counts(self) -> None:
        """Messages received so far, per topic."""
        say(event='counts', t=time.monotonic(), **self.node.seen)

    def fresh_state(self, timeout: float) -> None:
        """Wait for a joint_states sample that arrives after this command."""
        count = self.node.seen['joint_states']
        ok = self.spin_until(lambda: self.node.seen['joint_states'] > count, timeout)
        say(event='fresh_state', ok=ok)

    def call(self, direction: str, timeout: float):
        """(name, response): retries a refusal (no fresh joint state yet, the last motion
        still ending) until `timeout`, as a user would; toggle picks the side the cover is
        not on."""
        names = [direction]
        if direction == 'toggle':
            position = self.node.position
            names = ['close', 'open'] if position is not None and position > OPEN_SIDE_RAD \
                else ['open', 'close']
        deadline = time.monotonic() + timeout
        while True:
            for name in names:
                future = self.node.triggers[name].call_async(Trigger.Request())
                if not self.spin_until(future.done, max(deadline - time.monotonic(), 0.1)):
                    return name, None
                response = future.result()
                if response.success or code_of(response.message) != Reason.AT_TARGET:
                    break
            if response.success or time.monotonic() > deadline:
                return name, response
            self.spin_until(lambda: False, 0.2)

    def move(self, direction: str, end_timeout: float, settle: float,
             call_timeout: float) -> None:
        window = self.node.window = Window()
        requested = time.monotonic()
        name, response = self.call(direction, call_timeout)
        answered = time.monotonic()
        if response is not None and response.success:
            self.spin_until(lambda: window.first(TERMINAL)[0] is not None, end_timeout)
            self.spin_until(lambda: False, settle)
        self.node.window = None
        say(event='result', **report(window, name, response, requested, answered))


def report(window: Window, name: str, response, requested: float, answered: float) -> dict:
    ended, status = window.first(TERMINAL)
    aborted, _ = window.first(('aborted',))
    moving, _ = window.first(('moving',))
    status = status or {}
    return {
        'direction': name,
        'answered': response is not None,
        'success': bool(response and response.success),
        'response': response.message if response else 'no answer',
        'state': status.get('state', 'none'),
        'states': [s['state'] for _, s in window.statuses],
        'status_message': status.get('message', ''),
        'max_tracking_error_rad': float(status.get('max_tracking_error_rad', 'nan')),
        'final_error_rad': float(status.get('final_error_rad', 'nan')),
        'late_periods': int(status.get('late_periods', 0)),
        'control_periods': int(status.get('control_periods', 0)),
        't_request': requested, 't_answer': answered, 't_moving': moving, 't_end': ended,
        't_aborted': aborted, 't_done': time.monotonic(),
        'joint_states': len(window.arrivals),
        'max_gap_s': _max_gap(window.arrivals),
        'max_stamp_gap_s': _max_gap(window.stamps),
        'voltages': len(window.voltages),
        'max_abs_voltage': max((abs(v) for _, v in window.voltages), default=math.nan),
        'last_voltage': window.voltages[-1][1] if window.voltages else math.nan,
        'voltages_after_abort': [(t - aborted, v) for t, v in window.voltages
                                 if aborted is not None and t > aborted and v != 0.0],
        'min_command_lead_s': min(window.leads, default=math.nan),
        'median_command_lead_s': statistics.median(window.leads) if window.leads else math.nan,
        'late_commands': sum(lead < 0.0 for lead in window.leads),
    }


def _max_gap(times: list[float]) -> float:
    return max((b - a for a, b in zip(times, times[1:])), default=math.nan)


def run_monitor(qos_name: str) -> None:
    qos = RELIABLE if qos_name == 'reliable' else qos_profile_sensor_data
    node = Monitor(qos)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    process = MonitorProcess(node, executor)
    lines = commands()
    while (command := next_command(executor, lines)) is not None:
        action = command.pop('cmd')
        getattr(process, action)(**command)


def run_bystander() -> None:
    node = Node('bystander')
    seen = []  # the controller's voltage, published every period: the bystander is matched
    node.create_subscription(JointState, JOINT_STATES, lambda message: None, RELIABLE)
    node.create_subscription(JointState, VOLTAGE, seen.append, RELIABLE)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    lines = commands()
    while not seen and lines.empty():
        executor.spin_once(timeout_sec=0.05)
    say(event='ready')
    while lines.empty():
        executor.spin_once(timeout_sec=0.05)


def run_rates() -> None:
    node = Node('rates')
    arrivals: dict[str, list] = {'states': [], 'commands': [], 'leads': [], 'diagnostics': []}
    heard = {'states': False, 'commands': False}
    recording = threading.Event()

    def arrived(key: str) -> Callable[[JointState, dict], None]:
        def on_message(message: JointState, info: dict) -> None:
            heard[key] = True
            if recording.is_set():
                arrivals[key].append(received(info))
                if key == 'commands':
                    arrivals['leads'].append(lead(message, info))
        return on_message

    def diagnosed(message: DiagnosticArray, info: dict) -> None:
        """Every node's /diagnostics figures: (arrival, node, {key: value text})."""
        if recording.is_set():
            arrivals['diagnostics'].extend(
                (received(info), status.name, {kv.key: kv.value for kv in status.values})
                for status in message.status)

    node.create_subscription(JointState, JOINT_STATES, arrived('states'),
                             qos_profile_sensor_data)
    node.create_subscription(JointState, VOLTAGE, arrived('commands'), qos_profile_sensor_data)
    node.create_subscription(DiagnosticArray, DIAGNOSTICS, diagnosed, DIAGNOSTICS_QOS)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    lines = commands()
    while (command := next_command(executor, lines)) is not None:
        # matched to both publishers first: discovery took up to 2 s here
        spin_until(executor, lambda: all(heard.values()), 30.0, step=0.005)
        started = time.monotonic()
        recording.set()
        spin_until(executor, lambda: False, command['seconds'], step=0.005)
        recording.clear()
        say(event='rates', t=started, **arrivals)
        arrivals = {key: [] for key in arrivals}


def run_tuner(*nodes: str) -> None:
    node = Node('tuner')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    # a request sent before its service is matched is lost, as `ros2 param set` knows: the
    # clients of the nodes named at start wait for their services, then the tuner is ready
    clients = {name: AsyncParameterClient(node, name) for name in nodes}
    say(event='ready', up=all(c.wait_for_services(timeout_sec=30.0) for c in clients.values()))
    lines = commands()
    while (command := next_command(executor, lines)) is not None:
        name = command['node']
        client = clients.setdefault(name, AsyncParameterClient(node, name))
        sent = time.monotonic()
        future = client.set_parameters([Parameter(command['name'], value=command['value'])])
        done = spin_until(executor, future.done, 30.0, step=0.001)
        results = future.result().results if done else []
        say(event='set', t_sent=sent, t_answered=time.monotonic(),
            ok=bool(results) and all(r.successful for r in results))


def run_relay() -> None:
    node = Node('relay')
    publisher = node.create_publisher(JointState, JOINT_STATES,
                                      QoSProfile(depth=1000,
                                                 reliability=ReliabilityPolicy.RELIABLE))
    held: list[JointState] = []
    hold_until = [0.0]

    def forward(message: JointState) -> None:
        if time.monotonic() < hold_until[0]:
            held.append(message)
            return
        if held:
            say(event='released', t=time.monotonic(), count=len(held))
            for old in held:
                publisher.publish(old)
            held.clear()
        publisher.publish(message)

    node.create_subscription(JointState, 'raw_joint_states', forward, qos_profile_sensor_data)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    lines = commands()
    while True:
        executor.spin_once(timeout_sec=0.05)
        if not lines.empty():
            command = lines.get()
            if command is None or command['cmd'] == 'quit':
                return
            hold_until[0] = time.monotonic() + command['seconds']
            say(event='holding', t=time.monotonic())


def serve(roles: dict[str, Callable[..., None]]) -> None:
    """A client process: `python MODULE ROLE [OPTION ...]` runs roles[ROLE](*OPTIONS)
    between rclpy's init and shutdown; a signal or an outside shutdown ends it quietly."""
    role, *options = sys.argv[1:]
    rclpy.init()
    try:
        roles[role](*options)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()


def main() -> None:
    serve({'monitor': run_monitor, 'bystander': run_bystander, 'relay': run_relay,
           'tuner': run_tuner, 'rates': run_rates})


if __name__ == '__main__':
    main()
