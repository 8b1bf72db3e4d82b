"""The recording format without ROS nodes: message definitions as rosbag2 stores them, the writer's
crash safety (what a file holds after its writer died), a failing disk, the reader and its
summary (rates, gaps, lost messages), repair, and an independent reader (rosbags) on the files."""

from __future__ import annotations

import errno
import io
import shutil

import pytest
from mcap_ros2._dynamic import serialize_dynamic

from clhero_core.recording.bag_metadata import OfferedQos, offered_qos_text
from clhero_core.recording.definitions import (DEFINITION_SEPARATOR, field_types, message_definition,
    split_type_name, type_hash)
from clhero_core.recording.reader import read_recording, repair
from clhero_core.recording.writer import RecordingWriter

LEG_STATE = "clhero_msgs/msg/LegState"


#: CDR encoders made from the stored definitions by mcap-ros2-support (not this code base's).
ENCODERS = {name: serialize_dynamic(name, message_definition(name))[name]
            for name in (LEG_STATE, "std_msgs/msg/String")}


def leg_state(index: int) -> bytes:
    return ENCODERS[LEG_STATE]({"header": {"stamp": {"sec": index // 200, "nanosec": (index % 200) * 5_000_000},
                                           "frame_id": ""},
                                "pos": [0.01 * index] * 6, "vel": [1.0] * 6, "torq": [0.5] * 6, "current": [],
                                "homed": []})


def text(data: str) -> bytes:
    return ENCODERS["std_msgs/msg/String"]({"data": data})


def writer_with_states(path, count: int, flush_every: int = 0, **options) -> tuple[RecordingWriter, object]:
    writer = RecordingWriter(path, "test", **options)
    topic = writer.add_topic("/legs_state", LEG_STATE, message_definition(LEG_STATE), [OfferedQos()],
                             type_hash(LEG_STATE))
    write_states(writer, topic, range(count), flush_every)
    return writer, topic


def write_states(writer: RecordingWriter, topic, indices: range, flush_every: int = 0) -> None:
    for index in indices:
        writer.write(topic, 1_000_000_000 + index * 5_000_000, 0, leg_state(index))
        if flush_every and (index + 1) % flush_every == 0:
            writer.flush()


def test_a_definition_holds_the_type_then_each_type_it_uses_once():
    text = message_definition(LEG_STATE)
    assert text.startswith("# Measured state of the six legs")
    assert text.count(f"{DEFINITION_SEPARATOR}\nMSG: std_msgs/msg/Header\n") == 1
    assert text.count("MSG: builtin_interfaces/msg/Time") == 1
    assert text.index("MSG: std_msgs/msg/Header") < text.index("MSG: builtin_interfaces/msg/Time")
    assert type_hash(LEG_STATE).startswith("RIHS01_")


def test_field_types_skip_constants_and_primitives_and_qualify_names():
    definition = "\n".join([
        "uint8 STATUS_STOPPED = 0", "string NAME=fixed", "# builtin_interfaces/Time commented",
        "Header header", "float64[] pos", "string<=10 label", "PatternInfo[<=3] patterns",
        "geometry_msgs/Pose[6] poses", "bool flag # with a comment"])
    assert field_types(definition, "clhero_msgs") == [
        "std_msgs/msg/Header", "clhero_msgs/msg/PatternInfo", "geometry_msgs/msg/Pose"]
    assert split_type_name("std_msgs/String") == ("std_msgs", "String")
    with pytest.raises(ValueError):
        split_type_name("std_msgs/srv/Trigger")


def test_a_closed_recording_is_read_back_whole_and_by_rosbags(tmp_path):
    path = tmp_path / "run.mcap"
    writer, _ = writer_with_states(path, 400)
    writer.add_metadata("clhero.recording", {"profile": "sim"})
    writer.close({"note": "closed"})
    recording = read_recording(path)
    assert recording.complete and not recording.stopped_at
    assert recording.topics["/legs_state"].count == 400
    assert recording.topics["/legs_state"].rate_hz == pytest.approx(200.0)
    assert recording.metadata["clhero.recording"] == {"profile": "sim"}
    assert recording.lost_messages() == {}

    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    with Reader(path) as bag:
        assert bag.message_count == 400
        (connection,) = bag.connections
        assert (connection.topic, connection.msgtype, connection.msgcount) == ("/legs_state", LEG_STATE, 400)
        assert connection.ext.offered_qos_profiles[0].reliability.name == "RELIABLE"
        store = get_typestore(Stores.EMPTY)
        store.register(get_types_from_msg(connection.msgdef.data, connection.msgtype))
        last = [store.deserialize_cdr(raw, LEG_STATE) for _, _, raw in bag.messages()][-1]
        assert list(last.pos) == pytest.approx([3.99] * 6)


def test_a_writer_that_dies_leaves_every_flushed_chunk(tmp_path):
    path = tmp_path / "killed.mcap"
    writer, topic = writer_with_states(path, 200, flush_every=100, sync=False)
    size_after_two_chunks = path.stat().st_size
    write_states(writer, topic, range(200, 300))
    writer.flush()
    for index in range(300, 350):  # never flushed: in the chunk being filled when the writer "dies"
        writer.write(topic, 3_000_000_000 + index, 0, leg_state(index))
    recording = read_recording(path)  # the writer is still open: this is what a kill -9 leaves
    assert not recording.complete
    assert recording.topics["/legs_state"].count == 300
    assert [message.sequence for message in recording.messages] == list(range(300))

    cut = tmp_path / "cut.mcap"  # and a file cut in the middle of its last chunk (a torn write)
    data = path.read_bytes()
    cut.write_bytes(data[:(size_after_two_chunks + len(data)) // 2])
    torn = read_recording(cut)
    assert torn.stopped_at and torn.topics["/legs_state"].count == 200


def test_repair_makes_a_cut_recording_whole_for_other_tools(tmp_path):
    path = tmp_path / "killed.mcap"
    writer_with_states(path, 250, flush_every=50, sync=False)
    shutil.copy(path, tmp_path / "original.mcap")
    repaired = repair(path)
    assert repaired.topics["/legs_state"].count == 250
    again = read_recording(path)
    assert again.complete and again.topics["/legs_state"].count == 250
    assert again.topics["/legs_state"].definition == message_definition(LEG_STATE)

    from rosbags.rosbag2 import Reader
    with Reader(path) as bag:
        assert bag.message_count == 250


class FullDisk(io.RawIOBase):
    """A disk that takes `room` bytes, then answers ENOSPC."""

    def __init__(self, room: int) -> None:
        self.room, self.data = room, bytearray()

    def writable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def seek(self, offset: int, whence: int = io.SEEK_SET) -> int:
        """Where the writer is: the end (MCAP writers ask for their position, never go back)."""
        return len(self.data)

    def write(self, data) -> int:
        if len(self.data) + len(data) > self.room:
            raise OSError(errno.ENOSPC, "No space left on device")
        self.data += bytes(data)
        return len(data)


def test_a_full_disk_is_reported_and_nothing_is_written_after_it(tmp_path):
    disk = FullDisk(room=6000)
    writer = RecordingWriter(tmp_path / "full.mcap", "test", stream=io.BufferedWriter(disk, buffer_size=64))
    topic = writer.add_topic("/chatter", "std_msgs/msg/String", message_definition("std_msgs/msg/String"))
    outcomes = [writer.write(topic, index, index, text("x" * 200)) and writer.flush() for index in range(100)]
    assert "ENOSPC" in writer.failure
    accepted = outcomes.index(False)
    assert 5 < accepted < 100 and not any(outcomes[accepted:])
    size = len(disk.data)
    assert writer.write(topic, 10**9, 0, b"late") is False
    disk.room = 10**9  # room again (the stick back in): a summary now would index chunks that are not there
    writer.close()
    assert len(disk.data) == size  # nothing after the failure, not even the summary
    cut = tmp_path / "on_disk.mcap"
    cut.write_bytes(bytes(disk.data))
    assert read_recording(cut).topics["/chatter"].count == accepted  # every flushed message is there


def test_gaps_rates_and_lost_messages_are_found(tmp_path):
    path = tmp_path / "gaps.mcap"
    writer = RecordingWriter(path, "test")
    topic = writer.add_topic("/chatter", "std_msgs/msg/String", message_definition("std_msgs/msg/String"))
    times = [index * 10_000_000 for index in range(50)] + [2_000_000_000 + index * 10_000_000 for index in range(50)]
    for sequence, when in enumerate(times):
        if sequence != 70:  # one message lost on the way to the file
            writer.write(topic, when, when, text("x"), sequence)
    writer.close()
    info = read_recording(path).topics["/chatter"]
    (gap,) = info.gaps()
    assert gap[0] == pytest.approx(0.49) and gap[1] == pytest.approx(1.51)
    assert info.largest_gap_s == pytest.approx(1.51)
    assert read_recording(path).lost_messages() == {"/chatter": 1}


def test_offered_qos_text_is_what_rosbags_parses():
    from rosbags.rosbag2.metadata import parse_qos

    (profile,) = parse_qos(offered_qos_text([OfferedQos("best_effort", "transient_local", "keep_last", 7)]))
    assert (profile.reliability.name, profile.durability.name, profile.depth) == ("BEST_EFFORT", "TRANSIENT_LOCAL", 7)
    assert offered_qos_text([]) == ""


def test_an_existing_recording_is_never_overwritten(tmp_path):
    path = tmp_path / "run.mcap"
    path.write_bytes(b"earlier run")
    with pytest.raises(FileExistsError):
        RecordingWriter(path, "test")
    assert path.read_bytes() == b"earlier run"


def test_topics_registered_while_another_thread_writes_and_flushes_are_all_in_the_file(tmp_path):
    """A recorder registers topics on its executor's thread while its writer thread writes."""
    import threading

    path = tmp_path / "threads.mcap"
    writer, states = writer_with_states(path, 10, sync=False)
    topics, done = [], threading.Event()

    def register() -> None:
        for index in range(60):
            topics.append(writer.add_topic(f"/chatter_{index}", "std_msgs/msg/String",
                                           message_definition("std_msgs/msg/String")))
        done.set()

    thread = threading.Thread(target=register)
    thread.start()
    count, registered = 0, False
    while not (registered and count >= 2000):
        registered = done.is_set()  # before the list is read: this round writes on every topic
        writer.write(states, 2_000_000_000 + count, 0, leg_state(count))
        for topic in list(topics):
            writer.write(topic, 2_000_000_000 + count, 0, text("x"))
        if count % 5 == 0:
            writer.flush()
        count += 1
    thread.join()
    writer.flush()
    on_disk = read_recording(path)  # before close: no summary to find a channel in
    assert all(on_disk.topics[topic.name].count > 0 for topic in topics), "a channel missing from the data section"
    writer.close()
