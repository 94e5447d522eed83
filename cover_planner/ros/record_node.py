"""cover-record DIR [TOPIC ...]: record the cover's topics into a rosbag2 folder (MCAP, CDR).

Each topic is subscribed once its publishers appear in the graph, with its type from the
graph and QoS matched to them as rosbag2 does (reliable only if every publisher is,
transient local only if every publisher is, so latched messages are replayed). Messages
are stored as received, already serialised (no decode), stamped with the node's clock
(use_sim_time applies). Names given twice (also after resolution: rosout and /rosout) are
recorded once. Ctrl-C or SIGTERM closes the bag cleanly.

Exit status: 0 once the bag is closed, also when nothing was recorded (then a warning
names the topics that never had a publisher: the bag is valid, only empty); 2 for bad
input (a folder that exists, a topic name the node cannot resolve, bad --ros-args), said
in one line, before the bag folder is created; 1 if stopped before it could start.
"""
from __future__ import annotations

import argparse
import functools
import importlib
import re
import sys
from pathlib import Path
from typing import Callable, Optional, Sequence, Union

from rclpy.logging import LoggingSeverity, get_logger_level, set_logger_level
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.topic_endpoint_info import TopicEndpointInfo
from rclpy.utilities import remove_ros_args

from cover_planner.ros import messages
from cover_planner.bag import BagError, BagWriter, OfferedQos
from cover_planner.ros.node_main import (ROS_ARGUMENT_ERRORS, NodeLog, bad_ros_arguments,
                                         rcl_reason, run)

TIP_DEFLECTION_TOPIC = 'cover/tip_deflection'
DEFAULT_TOPICS = (messages.JOINT_STATES_TOPIC, messages.VOLTAGE_TOPIC,
                  messages.TRAJECTORY_TOPIC, messages.STATUS_TOPIC, TIP_DEFLECTION_TOPIC,
                  '/clock')
#: keep-last queue of each subscription: room for a burst while a chunk is written
QUEUE_DEPTH = 1000
DISCOVERY_PERIOD_S = 0.1
#: the tail rcl's argument lexer gives a rule it cannot parse: its token numbers, not the fault
RCL_LEXER_DETAIL = re.compile(r'\. Error: (Expected lexeme|Expecting token|error not set).*')
#: what each kind of --ros-args rule looks like, said instead of that tail
RULE_FORMS = {
    'remap rule': 'FROM:=TO with ROS names; a namespace is absolute, as in __ns:=/left_cover',
    'parameter override rule': 'NAME:=VALUE',
}


class BadTopic(Exception):
    """A topic name the node cannot resolve, in one line naming it."""


def matched_qos(publishers: Sequence[TopicEndpointInfo]) -> QoSProfile:
    """The subscription QoS that every publisher matches and that keeps what they keep."""
    profiles = [p.qos_profile for p in publishers]
    reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in profiles)
    latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in profiles)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=QUEUE_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE if reliable
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


def offered(info: TopicEndpointInfo) -> OfferedQos:
    q = info.qos_profile
    return OfferedQos(int(q.history), q.depth, int(q.reliability), int(q.durability),
                      q.deadline.nanoseconds, q.lifespan.nanoseconds, int(q.liveliness),
                      q.liveliness_lease_duration.nanoseconds,
                      q.avoid_ros_namespace_conventions)


def message_class(msgtype: str):
    """sensor_msgs/msg/JointState -> the generated Python class."""
    package, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


class Recorder(Node):
    """Subscribes to each wanted topic when it is published and writes what arrives.

    bag is the bag, or what opens it once every name has resolved (so that a refused start
    leaves no folder behind). A name the node cannot resolve raises BadTopic.
    """

    def __init__(self, bag: Union[BagWriter, Callable[[], BagWriter]], topics: Sequence[str],
                 **node_options) -> None:
        super().__init__('cover_record', **node_options)
        self._log = NodeLog(self.get_logger())
        try:
            self._pending = self._resolved(topics)
            self.counts: dict[str, int] = {}
            # the graph is first looked at by the timer: nothing after the bag can fail
            self._timer = self.create_timer(DISCOVERY_PERIOD_S, self._discover)
            self.bag = bag() if callable(bag) else bag
        except BaseException:
            self.destroy_node()
            raise
        self._log.info(f'recording into {self.bag.folder}; waiting for '
                       + ', '.join(self._pending))

    @property
    def subscribed(self) -> set[str]:
        """Fully qualified names of the topics being recorded."""
        return set(self.counts)

    @property
    def unpublished(self) -> list[str]:
        """Fully qualified names of the wanted topics that no publisher has offered yet."""
        return list(self._pending)

    def _resolved(self, topics: Sequence[str]) -> list[str]:
        """Fully qualified names as the node resolves them (namespace, remaps), each once."""
        names: dict[str, list[str]] = {}
        for topic in topics:
            names.setdefault(self._resolve(topic), []).append(topic)
        for name, given in names.items():
            if len(given) > 1:
                self._log.warning(f'{name} is given {len(given)} times ('
                                  + ', '.join(map(repr, given)) + '): recorded once')
        return list(names)

    def _resolve(self, topic: str) -> str:
        try:
            return self.resolve_topic_name(topic)
        except ROS_ARGUMENT_ERRORS as error:  # rcl's RCLError, which node_main holds
            why = rcl_reason(error).removeprefix('failed to resolve name: ')
            raise BadTopic(f'bad topic name {topic!r}: {why}') from None

    def _discover(self) -> None:
        types = dict(self.get_topic_names_and_types())
        for topic in [t for t in self._pending if t in types]:
            publishers = self.get_publishers_info_by_topic(topic)
            if publishers:
                self._subscribe(topic, types[topic][0], publishers)
        if not self._pending:
            self._timer.cancel()

    def _subscribe(self, topic: str, msgtype: str, publishers) -> None:
        self._pending.remove(topic)
        try:
            self.bag.add_topic(topic, msgtype, [offered(p) for p in publishers])
            cls = message_class(msgtype)
        except (BagError, ImportError, AttributeError) as error:
            self._log.error(f'not recording {topic}: {error}')
            return
        self.counts[topic] = 0
        self.create_subscription(cls, topic, lambda data, topic=topic: self._store(topic, data),
                                 matched_qos(publishers), raw=True)
        self._log.info(f'recording {topic} ({msgtype})')

    def _store(self, topic: str, data: bytes) -> None:
        self.bag.write(topic, self.get_clock().now().nanoseconds, data)
        self.counts[topic] += 1


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog='cover-record', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    # a str, not a Path: Path('') is '.', and an empty name must be told from '.'
    parser.add_argument('folder', metavar='DIR', help='bag folder to create (must not exist)')
    parser.add_argument('topics', metavar='TOPIC', nargs='*', default=list(DEFAULT_TOPICS),
                        help='topics (default: %(default)s); relative names follow the '
                             'node namespace (--ros-args -r __ns:=/left_cover)')
    return parser.parse_args(argv)


def without_ros_args(argv: Sequence[str]) -> list[str]:
    """argv less its --ros-args, rcl's warnings held back while it parses them: a bad rule
    gets one line (ros_arguments_problem), and rclpy.init parses good ones again and warns."""
    level = get_logger_level('rcl')
    set_logger_level('rcl', LoggingSeverity.ERROR)
    try:
        return remove_ros_args(argv)
    finally:
        set_logger_level('rcl', level)


def ros_arguments_problem(error: Exception) -> str:
    """bad_ros_arguments' line, with the form of the rule instead of rcl's lexer tokens."""
    text = bad_ros_arguments(error)
    lexer = RCL_LEXER_DETAIL.search(text)
    if lexer is None:
        return text
    form = next((f for rule, f in RULE_FORMS.items() if rule in text), None)
    return text[:lexer.start()] + (f' (expected {form})' if form else '')


def folder_problem(name: str) -> Optional[str]:
    """Why DIR cannot be the new bag folder, or None."""
    if not name:
        return 'empty folder name; give a new folder'
    if Path(name).exists():
        return f'{name} exists already; give a new folder'
    return None


def empty_warning(recorder: Recorder) -> Optional[str]:
    """The warning for a bag without a message, naming the topics it waited for; or None."""
    if any(recorder.counts.values()):
        return None
    silent = [t for t, n in recorder.counts.items() if not n]
    why = '; '.join(f'{label} ' + ', '.join(topics) for label, topics in (
        ('no publisher appeared for', recorder.unpublished),
        ('nothing was published on', silent)) if topics)
    return f'no messages recorded: {why}' if why else 'no messages recorded'


def main(argv: Optional[Sequence[str]] = None) -> int:
    argv = sys.argv if argv is None else ['cover-record', *argv]
    try:
        args = parse_args(without_ros_args(argv)[1:])
    except ROS_ARGUMENT_ERRORS as error:
        sys.stderr.write(f'cover-record: {ros_arguments_problem(error)}\n')
        return 2
    problem = folder_problem(args.folder)
    if problem:
        sys.stderr.write(f'cover-record: {problem}\n')
        return 2
    folder = Path(args.folder)
    recorders: list[Recorder] = []

    def recorder() -> Recorder:
        recorders.append(Recorder(functools.partial(BagWriter, folder), args.topics))
        return recorders[-1]

    try:
        # as every node: the loopback-UDP transport, and Ctrl-C or SIGTERM end the spin
        run(recorder, argv)
    except (BadTopic, BagError) as error:
        sys.stderr.write(f'cover-record: {error}\n')
        return 2
    finally:
        for made in recorders:
            made.bag.close()
    if not recorders:  # the context was shut down from outside before the node was made
        sys.stderr.write('cover-record: stopped before the recorder started; no bag\n')
        return 1
    counts = ', '.join(f'{t}: {n}' for t, n in recorders[0].counts.items())
    print(f'cover-record: wrote {folder} ({counts or "nothing recorded"})')
    warning = empty_warning(recorders[0])
    if warning:
        sys.stderr.write(f'cover-record: warning: {warning}\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
