"""Reading a recording back: every message that reached the disk, even from a file whose writer
died (no summary, a chunk cut short): the records are read in file order up to the first that is
not whole, which is how a crashed recording is read (writer.py says what it can lose).

`repair()` writes such a file again whole (summary, indexes, bag metadata), for the tools that
need the summary, as `ros2 bag reindex` does for rosbag2.
"""

from __future__ import annotations

import statistics as stats
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator, Optional

from mcap.exceptions import McapError
from mcap.records import Channel, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from ..atomic_files import replacing
from .bag_metadata import ROSBAG2_METADATA_NAME, OfferedQos
from .writer import RecordingWriter

#: A gap between two messages of a topic longer than this many median periods is listed.
GAP_FACTOR = 5.0


@dataclass(frozen=True)
class RecordedMessage:
    topic: str
    type_name: str
    log_time_ns: int  # when the recorder received it (wall clock, ns since the epoch)
    publish_time_ns: int  # when the publisher sent it (its wall clock; 0 where unknown)
    sequence: int  # per topic, from 0: a missing number is a message the file lost
    data: bytes  # CDR, as on the wire


@dataclass
class TopicInfo:
    name: str
    type_name: str
    definition: str
    offered_qos_text: str
    type_hash: str
    log_times_ns: list[int] = field(default_factory=list)

    @property
    def count(self) -> int:
        return len(self.log_times_ns)

    @property
    def duration_s(self) -> float:
        return (self.log_times_ns[-1] - self.log_times_ns[0]) * 1e-9 if self.count > 1 else 0.0

    @property
    def rate_hz(self) -> float:
        """Messages per second between its first and last message (0 for fewer than two)."""
        return (self.count - 1) / self.duration_s if self.duration_s > 0 else 0.0

    def gaps(self, factor: float = GAP_FACTOR) -> list[tuple[float, float]]:
        """(start [s since its first message], length [s]) of every silence longer than `factor`
        median periods."""
        times = self.log_times_ns
        periods = [b - a for a, b in zip(times, times[1:])]
        if len(periods) < 2:
            return []
        limit = factor * stats.median(periods)
        return [((times[index] - times[0]) * 1e-9, period * 1e-9) for index, period in enumerate(periods)
                if period > limit and period > 0]

    @property
    def largest_gap_s(self) -> float:
        times = self.log_times_ns
        return max(((b - a) * 1e-9 for a, b in zip(times, times[1:])), default=0.0)


@dataclass
class Recording:
    """A recording read into memory (messages in file order)."""

    path: Path
    library: str = ""
    profile: str = ""
    complete: bool = False  # the footer was reached: written to its end and closed
    stopped_at: str = ""  # why reading stopped early (a cut record), '' for a complete file
    topics: dict[str, TopicInfo] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    messages: list[RecordedMessage] = field(default_factory=list)

    @property
    def start_ns(self) -> int:
        return min((message.log_time_ns for message in self.messages), default=0)

    @property
    def end_ns(self) -> int:
        return max((message.log_time_ns for message in self.messages), default=0)

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) * 1e-9

    def on(self, *topics: str) -> Iterator[RecordedMessage]:
        """The messages of these topics (all when none is named), in log-time order."""
        chosen = set(topics)
        selected = [message for message in self.messages if not chosen or message.topic in chosen]
        return iter(sorted(selected, key=lambda message: message.log_time_ns))

    def lost_messages(self) -> dict[str, int]:
        """Per topic, sequence numbers missing between its first and its last message."""
        sequences: dict[str, list[int]] = {}
        for message in self.messages:
            sequences.setdefault(message.topic, []).append(message.sequence)
        lost = {topic: max(numbers) - min(numbers) + 1 - len(set(numbers)) for topic, numbers in sequences.items()}
        return {topic: count for topic, count in lost.items() if count}


def read_recording(path: Path) -> Recording:
    """Every whole record of an MCAP file; reading stops quietly at a record cut short. A
    message whose channel is described only later (in the summary) is kept."""
    recording = Recording(Path(path))
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    orphans: list[Message] = []

    def take(channel: Channel, record: Message) -> None:
        info = recording.topics[channel.topic]
        info.log_times_ns.append(record.log_time)
        recording.messages.append(RecordedMessage(channel.topic, info.type_name, record.log_time,
                                                  record.publish_time, record.sequence, record.data))
    with open(path, "rb") as stream:
        try:
            for record in StreamReader(stream, validate_crcs=True).records:
                if isinstance(record, Header):
                    recording.library, recording.profile = record.library, record.profile
                elif isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    if record.id in channels:
                        continue  # repeated in the summary
                    channels[record.id] = record
                    schema = schemas.get(record.schema_id)
                    recording.topics.setdefault(record.topic, TopicInfo(
                        record.topic, schema.name if schema else "",
                        schema.data.decode(errors="replace") if schema else "",
                        record.metadata.get("offered_qos_profiles", ""), record.metadata.get("topic_type_hash", "")))
                elif isinstance(record, Message):
                    if record.channel_id not in channels:  # its channel may come later (the summary)
                        orphans.append(record)
                        continue
                    take(channels[record.channel_id], record)
                elif isinstance(record, Metadata):
                    recording.metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Footer):
                    recording.complete = True
        except (McapError, ValueError, EOFError) as error:  # a record cut short, or a torn chunk
            recording.stopped_at = f"{type(error).__name__} {error}".strip()
    for record in orphans:  # a message written before its channel record (another writer's order)
        if record.channel_id in channels:
            take(channels[record.channel_id], record)
    for info in recording.topics.values():
        info.log_times_ns.sort()
    return recording


def offered_qos_from_text(text: str) -> tuple[OfferedQos, ...]:
    """The profiles of a channel's `offered_qos_profiles` (as written by offered_qos_text)."""
    import yaml

    entries = yaml.safe_load(text) if text else []
    return tuple(OfferedQos(str(entry.get("reliability", "reliable")), str(entry.get("durability", "volatile")),
                            str(entry.get("history", "keep_last")), int(entry.get("depth", 10)))
                 for entry in entries or ())


def repair(source: Path, target: Optional[Path] = None, library: str = "clhero repair") -> Recording:
    """Write what a (cut) recording holds again as a complete file at `target` (default: over the
    source, atomically); the recording as read."""
    recording = read_recording(source)
    target = Path(source if target is None else target)
    with replacing(target) as temporary:
        temporary.unlink(missing_ok=True)
        writer = RecordingWriter(temporary, library)
        channels = {name: writer.add_topic(name, info.type_name, info.definition,
                                           offered_qos_from_text(info.offered_qos_text), info.type_hash)
                    for name, info in recording.topics.items()}
        for name, values in recording.metadata.items():
            if name != ROSBAG2_METADATA_NAME:
                writer.add_metadata(name, values)
        for message in recording.messages:
            writer.write(channels[message.topic], message.log_time_ns, message.publish_time_ns, message.data,
                         message.sequence)
        writer.close()
        if writer.failure:
            raise OSError(writer.failure)
    return recording

