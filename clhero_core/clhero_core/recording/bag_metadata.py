"""What rosbag2 (Jazzy, bag format version 9) keeps beside the messages, as text: a topic's
offered QoS profiles (channel metadata `offered_qos_profiles`) and the bag's metadata (the
`serialized_metadata` of the MCAP metadata record `rosbag2`, the content of metadata.yaml), so
that `ros2 bag info` / `ros2 bag play` and the `rosbags` library take a recording as one of theirs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import yaml

#: rosbag2's spelling of "no limit" for a QoS duration (deadline, lifespan, lease).
INFINITE_DURATION = {"sec": 9223372036, "nsec": 854775807}
BAG_FORMAT_VERSION = 9
STORAGE_IDENTIFIER = "mcap"
#: The MCAP metadata record rosbag2 reads its bag metadata from.
ROSBAG2_METADATA_NAME = "rosbag2"


@dataclass(frozen=True)
class OfferedQos:
    """One publisher's QoS as rosbag2 records it (lower-case policy names, version 9)."""

    reliability: str = "reliable"  # reliable | best_effort
    durability: str = "volatile"  # volatile | transient_local
    history: str = "keep_last"
    depth: int = 10

    def as_dict(self) -> dict:
        return {"history": self.history, "depth": self.depth, "reliability": self.reliability,
                "durability": self.durability, "deadline": dict(INFINITE_DURATION),
                "lifespan": dict(INFINITE_DURATION), "liveliness": "automatic",
                "liveliness_lease_duration": dict(INFINITE_DURATION), "avoid_ros_namespace_conventions": False}


def offered_qos_text(profiles: Sequence[OfferedQos]) -> str:
    """The YAML list rosbag2 stores for a topic ('' for no publisher seen)."""
    if not profiles:
        return ""
    return yaml.safe_dump([profile.as_dict() for profile in profiles], sort_keys=False).strip()


@dataclass(frozen=True)
class TopicRecord:
    """A recorded topic as the bag metadata lists it."""

    name: str
    type_name: str
    offered_qos: tuple[OfferedQos, ...]
    type_hash: str
    message_count: int


def bag_metadata_text(relative_path: str, topics: Sequence[TopicRecord], start_ns: int, end_ns: int,
                      custom_data: Mapping[str, str]) -> str:
    """metadata.yaml's content for a one-file MCAP bag (times: the messages' log times)."""
    count = sum(topic.message_count for topic in topics)
    duration = max(0, end_ns - start_ns) if count else 0
    start = start_ns if count else 0
    information = {
        "version": BAG_FORMAT_VERSION, "storage_identifier": STORAGE_IDENTIFIER,
        "duration": {"nanoseconds": duration}, "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {"name": topic.name, "type": topic.type_name, "serialization_format": "cdr",
                                "offered_qos_profiles": [profile.as_dict() for profile in topic.offered_qos], "type_description_hash": topic.type_hash},
             "message_count": topic.message_count} for topic in topics],
        "compression_format": "", "compression_mode": "",
        "relative_file_paths": [relative_path],
        "files": [{"path": relative_path, "starting_time": {"nanoseconds_since_epoch": start},
                   "duration": {"nanoseconds": duration}, "message_count": count}],
        "custom_data": dict(custom_data), "ros_distro": "jazzy",
    }
    return yaml.safe_dump({"rosbag2_bagfile_information": information}, sort_keys=False)
