"""Start-up, where the sim idled (20 Hz) before the controller heard it: does the controller
get fresh feedback while it commands at full rate?

Default: separate processes in realtime (the venv's console scripts, defaults): the sim
alone for --idle s, then the controller; a probe counts joint_states and voltage commands
in 100 ms windows from the first command it hears. Before the sim rested only on its own
criteria, and went on sampling at 20 Hz while the controller, not yet at rest, commanded
at 1 kHz on feedback up to 50 ms old.
--law: the control law alone (control.ControlLaw, simulated stamps, no ROS): the idle sim's
still samples every 50 ms, a request at a uniform time after the controller's first one.
Run: scripts/iso env ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=84
.venv/bin/python bench/investigations/startup_window.py [--idle 3] [--rounds 2] | --law
"""
from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

from cover_planner.codes import Refused
from cover_planner.control import ControlLaw, ControlSettings
from cover_planner.optimal import optimal_profile
from cover_planner.trajectory import profile_points
BIN = Path(sys.executable).parent


def law_refused(settings: ControlSettings, request_ns: int) -> bool:
    law = ControlLaw(settings, realtime=False)
    stamp = 0
    while stamp <= request_ns:
        law.feedback(0.0, 0.0, stamp)
        stamp += settings.idle_period_ns
    try:
        law.accept(profile_points(optimal_profile(0.0, 1.0, 0.2)), request_ns)
    except Refused:
        return True
    return False


def law_rounds(trials: int) -> None:
    settings = ControlSettings()
    times = np.random.default_rng(1).uniform(0.0, 0.2, trials)
    for low, high in ((0.0, 0.05), (0.05, 0.1), (0.1, 0.2)):
        chosen = [t for t in times if low <= t < high]
        count = sum(law_refused(settings, round(t * 1e9)) for t in chosen)
        print(f'request {low * 1e3:3.0f}-{high * 1e3:3.0f} ms after the first sample: '
              f'{count} of {len(chosen)} refused')


def realtime_round(idle: float, watch: float = 3.0) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node('startup_probe')
    seen: dict = {'states': [], 'commands': []}
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)
    for topic, key in (('joint_states', 'states'), ('cover/voltage_command', 'commands')):
        node.create_subscription(JointState, topic,
                                 lambda _, key=key: seen[key].append(time.monotonic()), qos)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    sim = subprocess.Popen([str(BIN / 'sim')], stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL)
    time.sleep(idle)
    controller = subprocess.Popen([str(BIN / 'controller')], stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL)
    time.sleep(watch)
    for process in (controller, sim):
        process.send_signal(signal.SIGINT)
        process.wait(10.0)
    executor.shutdown(timeout_sec=1.0)
    rclpy.try_shutdown()
    if not seen['commands']:
        print(f'the probe heard no command in {watch:g} s')
        return
    first = seen['commands'][0]
    states, commands = (np.array(seen[key]) - first for key in ('states', 'commands'))
    edges = np.arange(-1, 21) * 0.1
    print('from the first command (ms)  states  commands')
    for low, high in zip(edges, edges[1:]):
        counts = [int(((t >= low) & (t < high)).sum()) for t in (states, commands)]
        print(f'{low * 1e3:6.0f} to {high * 1e3:4.0f}  {counts[0]:7d} {counts[1]:9d}')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--law', action='store_true')
    parser.add_argument('--trials', type=int, default=2000)
    parser.add_argument('--rounds', type=int, default=2)
    parser.add_argument('--idle', type=float, default=3.0,
                        help='s the sim runs alone before the controller starts')
    args = parser.parse_args()
    if args.law:
        law_rounds(args.trials)
        return
    for _ in range(args.rounds):
        realtime_round(args.idle)


if __name__ == '__main__':
    main()
