"""RecordingWriter: one MCAP file with ROS 2 profile being written, crash-safe chunk by chunk.

Messages go into compressed chunks (schemas and channels with them); `flush()` ends the chunk in
progress and puts it on the disk (fsync), so a recorder killed in any way leaves a file that holds
every message up to its last flush (the chunk being filled is what is lost, never the file).
`close()` adds the summary, the indexes and rosbag2's bag metadata: the complete file ROS tools
open directly. A write that fails (a full disk, a removed drive) is reported in `failure`, and
nothing is written after it: the file keeps what was flushed before; the caller carries on.
"""

from __future__ import annotations

import errno
import io
import os
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO, Callable, Mapping, Optional, Sequence, TypeVar

from mcap.writer import CompressionType, Writer

from .bag_metadata import (ROSBAG2_METADATA_NAME, OfferedQos, TopicRecord, bag_metadata_text, offered_qos_text)

#: A chunk is closed when it holds this many bytes (uncompressed), and at every flush.
DEFAULT_CHUNK_SIZE_BYTES = 1 << 20
COMPRESSIONS = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
#: The ROS 2 message encoding and schema encoding rosbag2 writes.
MESSAGE_ENCODING = "cdr"
SCHEMA_ENCODING = "ros2msg"
PROFILE = "ros2"

Result = TypeVar("Result")


@dataclass
class RecordedTopic:
    """A topic's channel and what was written on it."""

    name: str
    type_name: str
    channel_id: int
    offered_qos: tuple[OfferedQos, ...]
    type_hash: str
    message_count: int = 0
    first_log_time_ns: int = 0
    last_log_time_ns: int = 0
    bytes_written: int = 0


@dataclass
class WriterStatistics:
    messages: int = 0
    bytes: int = 0
    flushes: int = 0
    dropped_after_failure: int = 0
    start_ns: int = 0
    end_ns: int = 0
    by_topic: dict[str, RecordedTopic] = field(default_factory=dict)


class RecordingWriter:
    """One recording file (see the module's docstring)."""

    def __init__(self, path: Path, library: str, chunk_size_bytes: int = DEFAULT_CHUNK_SIZE_BYTES,
                 compression: str = "zstd", sync: bool = True, stream: Optional[BinaryIO] = None) -> None:
        """Opens `path` for writing; an existing file is never overwritten (FileExistsError).
        compression: zstd | lz4 | none (per chunk). sync: each flush ends with an fsync.
        stream: write there instead (a stream the caller opened; `path` only names it)."""
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression {compression!r}: one of {', '.join(COMPRESSIONS)}")
        self.path = Path(path)
        self.failure = ""
        self.statistics = WriterStatistics()
        self._sync = sync
        self._schemas: dict[str, int] = {}
        self._stream = open(self.path, "xb") if stream is None else stream
        #: One caller at a time: a recorder registers topics on its executor's thread while its
        #: writer thread writes (the mcap writer is not thread-safe: a channel registered during a
        #: flush went missing from the data section).
        self._lock = threading.RLock()
        self._mcap = Writer(self._stream, chunk_size=chunk_size_bytes, compression=COMPRESSIONS[compression])
        self._closed = False
        self._guard(lambda: self._mcap.start(profile=PROFILE, library=library))

    # ----------------------------------------------------------------- writing
    def add_topic(self, name: str, type_name: str, definition: str, offered_qos: Sequence[OfferedQos] = (),
                  type_hash: str = "") -> Optional[RecordedTopic]:
        """A channel for a topic (its schema registered once per type); None after a failure."""
        if name in self.statistics.by_topic:
            raise ValueError(f"topic {name} is already recorded")

        def register() -> RecordedTopic:
            schema_id = self._schemas.get(type_name)
            if schema_id is None:
                schema_id = self._mcap.register_schema(type_name, SCHEMA_ENCODING, definition.encode())
                self._schemas[type_name] = schema_id
            metadata = {"offered_qos_profiles": offered_qos_text(offered_qos), "topic_type_hash": type_hash}
            channel_id = self._mcap.register_channel(name, MESSAGE_ENCODING, schema_id, metadata)
            return RecordedTopic(name, type_name, channel_id, tuple(offered_qos), type_hash)

        topic = self._guard(register)
        if topic is not None:
            self.statistics.by_topic[name] = topic
        return topic

    def write(self, topic: RecordedTopic, log_time_ns: int, publish_time_ns: int, data: bytes,
              sequence: Optional[int] = None) -> bool:
        """One serialized message (sequence: default the topic's count so far); False (counted,
        not written) after a failure."""
        statistics = self.statistics
        if self.failure:
            statistics.dropped_after_failure += 1
            return False
        self._guard(lambda: self._mcap.add_message(topic.channel_id, log_time_ns, data, publish_time_ns,
                                                    topic.message_count if sequence is None else sequence))
        if self.failure:
            statistics.dropped_after_failure += 1
            return False
        if topic.message_count == 0:
            topic.first_log_time_ns = log_time_ns
        topic.message_count += 1
        topic.last_log_time_ns = log_time_ns
        topic.bytes_written += len(data)
        if statistics.messages == 0 or log_time_ns < statistics.start_ns:
            statistics.start_ns = log_time_ns
        statistics.end_ns = max(statistics.end_ns, log_time_ns)
        statistics.messages += 1
        statistics.bytes += len(data)
        return True

    def add_metadata(self, name: str, values: Mapping[str, str]) -> bool:
        """An MCAP metadata record (name -> text values); False after a failure."""
        return self._guard(lambda: self._mcap.add_metadata(name, {key: str(value) for key, value in values.items()})
                           or True) is not None

    def flush(self) -> bool:
        """End the chunk in progress and put everything on the disk; False after a failure."""
        def flush() -> bool:
            self._mcap.flush()
            if self._sync:
                self._fsync()
            return True

        done = self._guard(flush) is not None
        if done:
            self.statistics.flushes += 1
        return done

    def close(self, custom_data: Optional[Mapping[str, str]] = None) -> None:
        """Complete the file: rosbag2's bag metadata, summary, indexes, footer. After a failure the
        file is left as it was (its flushed chunks)."""
        if self._closed:
            return
        self._closed = True
        if not self.failure:
            statistics = self.statistics
            topics = [TopicRecord(topic.name, topic.type_name, topic.offered_qos, topic.type_hash,
                                  topic.message_count) for topic in statistics.by_topic.values()]
            text = bag_metadata_text(self.path.name, topics, statistics.start_ns, statistics.end_ns,
                                     custom_data or {})

            def finish() -> bool:
                self._mcap.add_metadata(ROSBAG2_METADATA_NAME, {"serialized_metadata": text})
                self._mcap.finish()
                self._stream.flush()
                if self._sync:
                    self._fsync()
                return True

            self._guard(finish)
        try:
            self._stream.close()
        except OSError as error:  # the buffer could not go to a full disk: what was flushed stays
            self.failure = self.failure or (f"{self.path}: closing it failed ({error.strerror or error}); the "
                                            f"file keeps what its {self.statistics.flushes} flushes put on the disk")

    def _fsync(self) -> None:
        try:
            descriptor = self._stream.fileno()
        except (AttributeError, ValueError, io.UnsupportedOperation):
            return  # a stream without a file behind it
        os.fsync(descriptor)

    # ----------------------------------------------------------------- failures
    def _guard(self, action: Callable[[], Result]) -> Optional[Result]:
        """Run a write (under the lock); on OSError record it (once) and write nothing more."""
        with self._lock:
            return self._guarded(action)

    def _guarded(self, action: Callable[[], Result]) -> Optional[Result]:
        if self.failure:
            return None
        try:
            return action()
        except OSError as error:
            name = errno.errorcode.get(error.errno or 0, "error")
            self.failure = (f"{self.path}: {name} {error.strerror or error} at {time.strftime('%H:%M:%S')}; "
                            f"nothing written after it: the file keeps what its {self.statistics.flushes} flushes "
                            "put on the disk")
            return None
