"""rosbag2 folders (metadata.yaml + one .mcap, CDR) written and read with rosbags; no ROS.

The recorder node hands serialised messages to BagWriter; cover-identify reads series
out of a bag (its own or one from `ros2 bag record -s mcap`) with read_topics.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Collection, Iterable, Mapping

from rosbags.interfaces import (Connection, Qos, QosDurability, QosHistory, QosLiveliness,
                                QosReliability, QosTime)
from rosbags.rosbag2 import Reader, ReaderError, StoragePlugin, Writer, WriterError
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_typestore

#: the message definitions rosbag2 on Jazzy writes into the schemas
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
#: rosbag2's metadata version that rosbags writes (Jazzy writes 9 too)
BAG_VERSION = 9


class BagError(Exception):
    """A bag that cannot be written or read, in one line naming the folder."""


@dataclass(frozen=True)
class OfferedQos:
    """One publisher's QoS as the ROS graph reports it: the rmw enum values and nanoseconds."""

    history: int
    depth: int
    reliability: int
    durability: int
    deadline_ns: int
    lifespan_ns: int
    liveliness: int
    liveliness_lease_duration_ns: int
    avoid_ros_namespace_conventions: bool

    def to_rosbags(self) -> Qos:
        """rosbags' Qos, whose enums share rmw's values; durations split as rosbag2 splits them."""
        return Qos(QosHistory(self.history), self.depth, QosReliability(self.reliability),
                   QosDurability(self.durability), _qos_time(self.deadline_ns),
                   _qos_time(self.lifespan_ns), QosLiveliness(self.liveliness),
                   _qos_time(self.liveliness_lease_duration_ns),
                   self.avoid_ros_namespace_conventions)


def _qos_time(nanoseconds: int) -> QosTime:
    return QosTime(nanoseconds // 1_000_000_000, nanoseconds % 1_000_000_000)


class BagWriter:
    """A rosbag2 folder being written: topics are added when their first message arrives
    (so their publishers' QoS is known); messages go out in 1 MiB chunks."""

    def __init__(self, folder: Path) -> None:
        self._writer = Writer(folder, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
        try:
            self._writer.open()
        except (WriterError, OSError) as error:
            raise BagError(f'cannot create the bag {folder}: {error}') from None
        self.folder = folder
        self._connections: dict[str, Connection] = {}

    def add_topic(self, topic: str, msgtype: str, offered: Iterable[OfferedQos]) -> None:
        """Register topic with its type (e.g. sensor_msgs/msg/JointState) and publishers' QoS."""
        if msgtype not in TYPESTORE.types:
            raise BagError(f'type {msgtype} of topic {topic} has no message definition here')
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=TYPESTORE,
            offered_qos_profiles=[q.to_rosbags() for q in offered])

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        """One CDR-serialised message received at timestamp_ns."""
        self._writer.write(self._connections[topic], timestamp_ns, data)

    def close(self) -> None:
        """Write the summary and metadata.yaml (counts, duration, start, topics with QoS)."""
        self._writer.close()


@dataclass(frozen=True)
class BagTopics:
    """What read_topics found: the wanted topics' messages, and every topic the bag holds
    (to say what it does hold when the wanted ones are missing)."""

    messages: dict[str, list[tuple[int, object]]]
    held: tuple[str, ...]


#: what rosbags lets out of a damaged file besides ReaderError: its MCAP parser raises
#: TypeError on a file that ends after its magic, struct.error, OverflowError or
#: UnicodeDecodeError (a ValueError) on flipped bytes in a record's lengths or strings
_DAMAGED = (TypeError, ValueError, ArithmeticError, LookupError, struct.error, AssertionError)


def read_topics(folder: Path, topics: Mapping[str, Collection[str]]) -> BagTopics:
    """Deserialised messages of the topics present (names with or without the leading /,
    each mapped to the message types it may have), as (receive time ns, message) in time
    order; a topic absent from the bag maps to []. BagError, in one line naming the bag,
    when it cannot be read, a wanted topic has another type or a message does not decode."""
    wanted = {_absolute(t): t for t in topics}
    found: dict[str, list[tuple[int, object]]] = {t: [] for t in wanted.values()}
    try:
        _check_metadata(folder)
        with Reader(folder) as reader:
            held = tuple(sorted({c.topic for c in reader.connections}))
            connections = [c for c in reader.connections if c.topic in wanted]
            for connection in connections:
                _check_type(connection, topics[wanted[connection.topic]])
            # rosbags reads every connection for an empty list: read none then
            for connection, timestamp, data in (reader.messages(connections=connections)
                                                if connections else ()):
                messages = found[wanted[connection.topic]]
                messages.append((timestamp, _deserialize(connection, data, len(messages) + 1)))
    except (ReaderError, OSError) as error:
        raise BagError(f'cannot read the bag {folder}: {_first_line(error)}') from None
    except _DAMAGED as error:
        raise BagError(f'cannot read the bag {folder}: its data is damaged or cut short '
                       f'({type(error).__name__}: {_first_line(error)})') from None
    except _Unreadable as error:
        raise BagError(f'cannot read the bag {folder}: {error}') from None
    return BagTopics(found, held)


class _Unreadable(Exception):
    """A bag that rosbags opens but cannot give what is wanted (message in one line)."""


def _check_metadata(folder: Path) -> None:
    """A rosbag2 folder's metadata.yaml, present and text, its faults said in one line
    (rosbags names the folder for a missing file and lets a UnicodeDecodeError out; its
    own YAML and structure errors are cut to their first line by read_topics)."""
    if not folder.is_dir():
        return  # a bare .mcap file, or one that does not exist: rosbags says so
    path = folder / 'metadata.yaml'
    if not path.exists():
        raise _Unreadable(f'no {path}: a bag that cover-record (or ros2 bag record) did not '
                          f'close has none (doc/recording.md: mcap recover)')
    try:
        path.read_bytes().decode('utf-8')
    except UnicodeDecodeError as error:
        raise _Unreadable(f'{path} is not UTF-8 text (byte {error.object[error.start]:#04x} '
                          f'at offset {error.start})') from None


def _check_type(connection: Connection, accepted: Collection[str]) -> None:
    if connection.msgtype not in accepted:
        raise _Unreadable(f'{connection.topic} has type {connection.msgtype}, expected '
                          + ' or '.join(accepted))


def _deserialize(connection: Connection, data: bytes, number: int) -> object:
    """The message, or _Unreadable naming its topic and number (from 1)."""
    try:
        return TYPESTORE.deserialize_cdr(data, connection.msgtype)
    except SerdeError as error:
        cause = error.__cause__ or error
        raise _Unreadable(f'message {number} of {connection.topic} is not a valid '
                          f'{connection.msgtype}: {_first_line(cause)}') from None


def _first_line(error: BaseException) -> str:
    """A library's message up to its first line break (YAML's run over several)."""
    return (str(error).strip().splitlines() or [type(error).__name__])[0]


def _absolute(topic: str) -> str:
    return topic if topic.startswith('/') else '/' + topic
