"""A full garbage collection in cover-system's process (the three nodes, realtime loops
running): as it is, with the start-up's objects frozen (node_main.run), and as it would be
without (the same process unfrozen for the one collection, then frozen again).
Run: scripts/iso env ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=97
.venv/bin/python bench/bench_collector.py [--rounds 5]
"""
from __future__ import annotations

import argparse
import gc
import os
import signal
import time

from rclpy.node import Node

from cover_planner.ros.controller_node import Controller
from cover_planner.ros.node_main import run
from cover_planner.ros.planner_node import Planner
from cover_sim.sim_node import Sim


def collection() -> tuple[int, float]:
    """Objects a full collection walks, and its time (s)."""
    walked = len(gc.get_objects())
    started = time.perf_counter()
    gc.collect()
    return walked, time.perf_counter() - started


class Probe(Node):
    """Times one frozen and one unfrozen full collection a round, then ends the process."""

    def __init__(self, rounds: int):
        super().__init__('collector_probe')
        self.rounds = rounds
        self.create_timer(0.2, self.report)

    def report(self) -> None:
        frozen = collection()
        gc.unfreeze()
        unfrozen = collection()
        gc.freeze()
        print(f'frozen: {frozen[0]:6d} objects walked, {frozen[1] * 1e3:6.2f} ms   '
              f'unfrozen: {unfrozen[0]:6d} objects walked, {unfrozen[1] * 1e3:6.2f} ms',
              flush=True)
        self.rounds -= 1
        if self.rounds == 0:
            os.kill(os.getpid(), signal.SIGINT)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--rounds', type=int, default=5)
    args = parser.parse_args()
    if args.rounds < 1:
        parser.error(f'--rounds must be at least 1, got {args.rounds}')
    run(Sim, None, Controller, Planner, lambda: Probe(args.rounds))


if __name__ == '__main__':
    main()
