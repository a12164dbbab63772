"""A rosbag2 bag in MCAP storage (metadata.yaml + <name>.mcap, ros2 profile), written with rosbags.

Messages arrive already serialized (CDR, as DDS delivered them), so writing is an append; a topic
is registered on its first message with the QoS profiles its publishers offered, which rosbag2
writes into metadata.yaml and `ros2 bag play` offers again.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..problem.errors import InputError

INFINITE_NS = 2**63 - 1  # rmw's "no deadline / lifespan / lease"


@dataclass(frozen=True)
class OfferedQos:
    """One publisher's QoS profile, in rosbag2's vocabulary (lower-case policy names)."""

    reliability: str = "reliable"
    durability: str = "volatile"
    history: str = "keep_last"
    depth: int = 10
    deadline_ns: int = INFINITE_NS
    lifespan_ns: int = INFINITE_NS
    liveliness: str = "automatic"
    liveliness_lease_ns: int = INFINITE_NS
    avoid_ros_namespace_conventions: bool = False


def _rosbags_qos(q: OfferedQos):
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    def t(ns):
        ns = min(int(ns), INFINITE_NS)
        return QosTime(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)

    return Qos(history=QosHistory[q.history.upper()], depth=int(q.depth),
               reliability=QosReliability[q.reliability.upper()], durability=QosDurability[q.durability.upper()],
               deadline=t(q.deadline_ns), lifespan=t(q.lifespan_ns), liveliness=QosLiveliness[q.liveliness.upper()],
               liveliness_lease_duration=t(q.liveliness_lease_ns),
               avoid_ros_namespace_conventions=bool(q.avoid_ros_namespace_conventions))


class BagError(Exception):
    """A message that cannot go into the bag (unknown type, topic not registered)."""


class MissionBag:
    """Open on creation; `add_topic`, then `write` serialized messages; `close` writes the summary and
    metadata.yaml (a bag that was not closed has its messages in the .mcap but no metadata)."""

    def __init__(self, path, field: str = "--out"):
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore

        self.path = Path(path)
        if self.path.exists():
            raise InputError(field, f"{self.path} exists already (a bag is never overwritten)")
        if not self.path.parent.is_dir():
            raise InputError(field, f"no such folder: {self.path.parent}")
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self._connections = {}
        self.counts: dict[str, int] = {}
        self.types: dict[str, str] = {}

    def set_info(self, key: str, value: str) -> None:
        """A key/value pair in metadata.yaml's custom_data."""
        self._writer.set_custom_data(key, str(value))

    def has_topic(self, topic: str) -> bool:
        return topic in self._connections

    def knows_type(self, msgtype: str) -> bool:
        return msgtype in self._typestore.fielddefs

    def type_hash(self, msgtype: str) -> str:
        return self._typestore.hash_rihs01(msgtype)

    def add_topic(self, topic: str, msgtype: str, offered: list) -> None:
        if not self.knows_type(msgtype):
            raise BagError(f"{topic}: message type {msgtype} is not a ROS 2 Jazzy type rosbags knows")
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=self._typestore, offered_qos_profiles=[_rosbags_qos(q) for q in offered])
        self.counts[topic] = 0
        self.types[topic] = msgtype

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        connection = self._connections.get(topic)
        if connection is None:
            raise BagError(f"{topic}: not registered (add_topic first)")
        self._writer.write(connection, int(timestamp_ns), data)
        self.counts[topic] += 1

    @property
    def closed(self) -> bool:
        return self._writer is None

    def close(self) -> None:
        if self._writer is not None:
            writer, self._writer = self._writer, None
            writer.close()
