"""A recording as the harness reads it (clhero_harness.recorded_run), on small files written here:
when a stack that records is ready (every measured stream and each pattern's state already in
the file), and orders put on sim time, those sent before the recording began included. Messages
serialized by rclpy, no nodes."""

from __future__ import annotations

from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message

from clhero_core.recording.definitions import message_definition, type_hash
from clhero_core.recording.reader import read_recording
from clhero_core.recording.writer import RecordingWriter
from clhero_harness.recorded_run import (GROUND_TRUTH_TOPIC, LEGS_STATE_TOPIC, PATTERN_COMMAND_TOPIC,
                                         PATTERN_STATE_TOPIC, RecordedRun, unheard_streams)
from clhero_msgs.msg import LegState, PatternCommand, PatternState

TYPES = {GROUND_TRUTH_TOPIC: "nav_msgs/msg/Odometry", LEGS_STATE_TOPIC: "clhero_msgs/msg/LegState",
         PATTERN_STATE_TOPIC: "clhero_msgs/msg/PatternState", PATTERN_COMMAND_TOPIC: "clhero_msgs/msg/PatternCommand"}
#: The wall clock at which the recorder received the first ground truth [ns].
FIRST_TRUTH_WALL_NS = 1_797_000_000_000_000_000
#: Its sim stamp [s]; the truth comes every 0.02 s of sim time, received 0.02 s of wall time apart.
FIRST_TRUTH_SIM_S = 7.0


def stamped(message, seconds: float):
    message.header.stamp.sec = int(seconds)
    message.header.stamp.nanosec = int(round((seconds - int(seconds)) * 1e9))
    return message


def write(path, messages: dict[str, list[tuple[int, object]]], empty: tuple[str, ...] = ()):
    """A closed recording: (log time [ns], message) per topic; `empty` topics subscribed, never heard."""
    writer = RecordingWriter(path, "test", sync=False)
    for topic in [*messages, *empty]:
        channel = writer.add_topic(topic, TYPES[topic], message_definition(TYPES[topic]), (), type_hash(TYPES[topic]))
        for log_time, message in messages.get(topic, []):
            writer.write(channel, log_time, log_time, serialize_message(message))
    writer.close()
    return read_recording(path)


def truth(count: int) -> list[tuple[int, Odometry]]:
    return [(FIRST_TRUTH_WALL_NS + index * 20_000_000, stamped(Odometry(), FIRST_TRUTH_SIM_S + 0.02 * index))
            for index in range(count)]


def legs(count: int) -> list[tuple[int, LegState]]:
    return [(FIRST_TRUTH_WALL_NS + index * 5_000_000, stamped(LegState(pos=[0.0] * 6, vel=[0.0] * 6, torq=[0.0] * 6),
                                                                FIRST_TRUTH_SIM_S + 0.005 * index))
            for index in range(count)]


def state(pattern: str, log_time: int) -> tuple[int, PatternState]:
    return log_time, stamped(PatternState(pattern_name=pattern, active_state=0), FIRST_TRUTH_SIM_S)


def test_a_stack_is_ready_to_record_once_each_stream_and_each_patterns_state_is_in_the_file(tmp_path):
    streams = [LEGS_STATE_TOPIC, GROUND_TRUTH_TOPIC, PATTERN_STATE_TOPIC]
    subscribed_only = write(tmp_path / "subscribed.mcap", {GROUND_TRUTH_TOPIC: truth(3)},
                            empty=(LEGS_STATE_TOPIC, PATTERN_STATE_TOPIC))
    assert unheard_streams(subscribed_only, streams, ["stand_up"]) == [LEGS_STATE_TOPIC, PATTERN_STATE_TOPIC]
    one_pattern = write(tmp_path / "one_pattern.mcap", {GROUND_TRUTH_TOPIC: truth(3), LEGS_STATE_TOPIC: legs(3),
                                                         PATTERN_STATE_TOPIC: [state("stand_up", FIRST_TRUTH_WALL_NS)]})
    assert unheard_streams(one_pattern, streams, ["stand_up", "alternating_tripod"]) == [
        f"{PATTERN_STATE_TOPIC} of alternating_tripod"]
    assert unheard_streams(one_pattern, streams, ["stand_up"]) == []
    assert unheard_streams(one_pattern, [GROUND_TRUTH_TOPIC], ["alternating_tripod"]) == []  # states not waited for


def test_orders_go_on_sim_time_and_one_sent_before_the_recording_began_at_its_first_pose(tmp_path):
    wall_s = FIRST_TRUTH_WALL_NS * 1e-9

    def order(name: str, stamp_s: float, log_time: int) -> tuple[int, PatternCommand]:
        return log_time, stamped(PatternCommand(pattern_name="alternating_tripod", order=name), stamp_s)

    recording = write(tmp_path / "orders.mcap", {
        GROUND_TRUTH_TOPIC: truth(100), LEGS_STATE_TOPIC: legs(10),
        PATTERN_COMMAND_TOPIC: [order("start", wall_s - 0.5, FIRST_TRUTH_WALL_NS - 400_000_000),  # before any truth
                                order("stop", wall_s + 1.01, FIRST_TRUTH_WALL_NS + 1_015_000_000),  # wall stamps
                                order("start", 9.5, FIRST_TRUTH_WALL_NS + 1_600_000_000)]})  # a sim stamp
    orders = RecordedRun(recording).orders()
    assert [(item.order, round(item.time, 6)) for item in orders] == [
        ("start", FIRST_TRUTH_SIM_S), ("stop", FIRST_TRUTH_SIM_S + 1.0), ("start", 9.5)]
