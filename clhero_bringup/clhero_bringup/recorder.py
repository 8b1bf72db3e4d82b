"""record: the robot's topics into an MCAP recording, as `ros2 bag record` would write it.

    ros2 run clhero_bringup record --ros-args -p output:=run.mcap            # the default topic set
    ros2 run clhero_bringup record --ros-args -p output:=run.mcap -p "topics:=[legs_state, imu]"
    clhero_bringup sim --record output/runs                                  # with the stack

Runs on any host of the ROS graph (the robot's PC, or an operator's machine). Each topic of
`topics` is subscribed once a publisher offers it, with the publishers' reliability and
durability (rosbag2's rule: reliable / transient local only where every publisher is), and its
messages are written as they came off the wire (CDR, not decoded: cheap on the robot's PC), with
the message definitions, the offered QoS profiles and the type hashes rosbag2 stores
(clhero_core/recording). A message's log time (and publish time) is the wall clock when this
recorder received it; sim time is never mixed in: it is on /clock and in the messages' own
header stamps. The robot's configuration goes in as MCAP
metadata: `clhero.recording` (profile, host, software version, time base) and `clhero.parameters`
(every parameter of every node, read once each node is seen).

Chunks are put on the disk every `flush_period_s`: a recorder killed in any way leaves a file
with everything up to its last flush. A failing disk (full, removed) is reported (log, and an
ERROR on /diagnostics) and the recorder keeps running, writing nothing: the stack is not held up.
"""

from __future__ import annotations

import collections
import functools
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import GetParameters, ListParameters
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from clhero_core.recording.bag_metadata import OfferedQos
from clhero_core.recording.definitions import DefinitionNotFound, message_definition, type_hash
from clhero_core.recording.writer import RecordingWriter
from clhero_core.ros.messages import message_class
from clhero_core.ros.parameters import parameter_declarer
from clhero_core.ros.spinning import process_failure, run_node_main, steady_clock
from clhero_core.ros.topics import DIAGNOSTICS
from clhero_core.threads import start_guarded

RECORDER_NODE = "recorder"
#: Metadata record names (MCAP metadata; rosbag2 keeps its own under `rosbag2`): the recording,
#: and one record of parameters per node, `clhero.parameters/<node's full name>`.
RECORDING_METADATA = "clhero.recording"
PARAMETERS_METADATA = "clhero.parameters"
#: The default topic set (config/recorder.yaml): orders and states of the chain, the patterns, the
#: sensors, the simulation's ground truth, the odometry, the operators' inputs, diagnostics, clock,
#: the laser, the map and the frames (docs/mapping.md: slam_replay maps a recording again).
DEFAULT_TOPICS = ("legs_command", "legs_state", "gait_manager_status", "pattern_state", "pattern_command",
                  "joint_states", "imu", "ground_truth/odom", "legs_odom", "legs_odom/thesis", "legs_odometry/resets",
                  "cmd_vel", "joy", "operator_link", "emergency_stop_active", "/diagnostics", "/clock",
                  "scan", "map", "/tf", "/tf_static")
#: How the two stamps of every message are to be read (written into the metadata).
TIME_BASE = ("log_time and publish_time: wall clock (CLOCK_REALTIME, ns since the epoch) at the recorder's "
             "reception; sim time: /clock and the messages' header stamps")
#: The writer thread takes what arrived this often [s] (the queues hold seconds; each wake costs).
WRITE_PERIOD_S = 0.05
#: Parameter services answer within this, or the node's parameters are not recorded [s].
PARAMETER_TIMEOUT_S = 5.0
_RELIABILITY = {ReliabilityPolicy.RELIABLE: "reliable", ReliabilityPolicy.BEST_EFFORT: "best_effort"}
_DURABILITY = {DurabilityPolicy.TRANSIENT_LOCAL: "transient_local", DurabilityPolicy.VOLATILE: "volatile"}


def software_version() -> str:
    """clhero's package version, and the source commit where the code runs from a git checkout."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        manifest = Path(get_package_share_directory("clhero_core")) / "package.xml"
        version = manifest.read_text().split("<version>", 1)[1].split("</version>", 1)[0]
    except (PackageNotFoundError, OSError, IndexError):
        version = "unknown"
    source = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(["git", "-C", str(source), "describe", "--always", "--dirty"], capture_output=True,
                                text=True, timeout=5.0, check=False).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        commit = ""
    return f"clhero {version}" + (f" ({commit})" if commit else "")


def subscription_qos(offered: list[OfferedQos], depth: int) -> QoSProfile:
    """rosbag2's adaptive QoS: reliable and transient local only where every publisher offers it."""
    reliable = bool(offered) and all(profile.reliability == "reliable" for profile in offered)
    latched = bool(offered) and all(profile.durability == "transient_local" for profile in offered)
    return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def parameter_text(value: Any) -> str:
    """A rcl_interfaces ParameterValue as the text `ros2 param get` prints."""
    kind = value.type
    field = {ParameterType.PARAMETER_BOOL: "bool_value", ParameterType.PARAMETER_INTEGER: "integer_value",
             ParameterType.PARAMETER_DOUBLE: "double_value", ParameterType.PARAMETER_STRING: "string_value",
             ParameterType.PARAMETER_BYTE_ARRAY: "byte_array_value",
             ParameterType.PARAMETER_BOOL_ARRAY: "bool_array_value",
             ParameterType.PARAMETER_INTEGER_ARRAY: "integer_array_value",
             ParameterType.PARAMETER_DOUBLE_ARRAY: "double_array_value",
             ParameterType.PARAMETER_STRING_ARRAY: "string_array_value"}.get(kind)
    if field is None:
        return ""
    content = getattr(value, field)
    return str(list(content)) if kind >= ParameterType.PARAMETER_BYTE_ARRAY else str(content)


class Recorder(Node):
    """Subscribes to the chosen topics as their publishers appear; a writer thread writes."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__(RECORDER_NODE, **node_kwargs)
        declare = parameter_declarer(self)
        output = declare("output", "", "The MCAP file to write (an existing file is never overwritten); "
                                       "'' = recording_<date>_<time>.mcap here")
        self.topics = [self.resolve_topic_name(name) for name in declare(
            "topics", list(DEFAULT_TOPICS), "The topics to record (relative names resolve in this node's namespace)")]
        self._depth = declare("queue_depth", 500, "Subscription queue per topic [messages]", 1, 100000)
        flush_period = declare("flush_period_s", 1.0, "Chunks go to the disk this often [s]: a crash loses at most "
                                                      "this much", 0.05, 60.0)
        discovery_period = declare("discovery_period_s", 0.5, "How often the graph is looked at for publishers "
                                                              "and nodes [s]", 0.05, 10.0)
        diagnostics_period = declare("diagnostics_period_s", 1.0, "/diagnostics period [s]", 0.1, 60.0)
        self._record_parameters = declare("record_parameters", True, "Record every node's parameters as metadata")
        profile = declare("profile", "", "The bring-up profile the stack runs (metadata)")
        compression = declare("compression", "zstd", "Chunk compression: zstd | lz4 | none")
        chunk_size = declare("chunk_size_bytes", 4 << 20, "A chunk ends at this size or at a flush [bytes]",
                             1024, 1 << 30)
        fsync = declare("fsync", True, "Each flush waits until the disk has the chunk (power-cut safe)")
        self.path = Path(output or time.strftime("recording_%Y%m%d_%H%M%S.mcap")).expanduser().resolve()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.writer = RecordingWriter(self.path, software_version(), chunk_size, compression, sync=fsync)
        self.writer.add_metadata(RECORDING_METADATA, {
            "profile": profile, "host": socket.gethostname(), "software": software_version(),
            "node": self.get_fully_qualified_name(), "topics": ",".join(self.topics), "time_base": TIME_BASE,
            "started_wall_time": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "ros_domain_id": os.environ.get("ROS_DOMAIN_ID", "0")})
        self._queue: collections.deque = collections.deque()  # (topic, received, sent, data)
        self._metadata: collections.deque = collections.deque()  # (name, values)
        #: Topics subscribed, for the writer thread to register (topic, type name, offered QoS):
        #: the executor never waits on the file (a flush's fsync holds the writer).
        self._registrations: collections.deque = collections.deque()
        self._channels: dict[str, Any] = {}
        self._subscribed: dict[str, Any] = {}
        self._parameters_asked: set[str] = set()
        self._reported_failure = False
        self._stopping = threading.Event()
        # Its death ends the process, named (clhero_core.threads): a recording that silently stops
        # growing would be found out only after the run.
        self._writer_thread = start_guarded(lambda: self._write_loop(flush_period), "recorder_writer",
                                            process_failure(self))
        self._diagnostics = self.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)
        self.create_timer(discovery_period, self._discover, clock=steady_clock())
        self.create_timer(diagnostics_period, self._publish_diagnostics, clock=steady_clock())
        self.get_logger().info(f"recording {', '.join(self.topics)} to {self.path}")
        self._discover()

    # ----------------------------------------------------------------- graph
    def _discover(self) -> None:
        """Subscribe to every chosen topic that has a publisher now; ask new nodes for parameters."""
        types = dict(self.get_topic_names_and_types())
        for topic in self.topics:
            if topic in self._subscribed or topic not in types:
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            self._subscribe(topic, types[topic][0], publishers)
        if self._record_parameters:
            for name, namespace in self.get_node_names_and_namespaces():
                full = (namespace.rstrip("/") + "/" + name) if namespace != "/" else "/" + name
                if full not in self._parameters_asked and full != self.get_fully_qualified_name():
                    self._parameters_asked.add(full)
                    self._ask_parameters(full)

    def _subscribe(self, topic: str, type_name: str, publishers: list) -> None:
        offered = [OfferedQos(_RELIABILITY.get(info.qos_profile.reliability, "reliable"),
                              _DURABILITY.get(info.qos_profile.durability, "volatile"), "keep_last",
                              int(info.qos_profile.depth)) for info in publishers]
        try:
            message_type = message_class(type_name)
        except (ImportError, AttributeError, ValueError) as error:
            self.get_logger().error(f"{topic}: cannot subscribe to {type_name} ({error}); not recorded")
            self._subscribed[topic] = None
            return
        self._registrations.append((topic, type_name, offered))  # before any of its messages is queued
        self._subscribed[topic] = self.create_subscription(
            message_type, topic, functools.partial(self._on_message, topic), subscription_qos(offered, self._depth),
            raw=True)
        self.get_logger().info(f"recording {topic} ({type_name}, {len(publishers)} publisher(s))")

    def _on_message(self, topic: str, data: bytes) -> None:
        """Short: the writer thread writes. Both stamps are the reception's wall clock [ns] (the
        EventsExecutor hands raw messages over without the rmw's message info, so the send time
        is not known here: rosbag2 writes the same where its middleware gives none)."""
        received = time.time_ns()
        self._queue.append((topic, received, received, data))

    # ----------------------------------------------------------------- writing
    def _write_loop(self, flush_period: float) -> None:
        next_flush = time.monotonic() + flush_period
        while not self._stopping.is_set():
            self._drain()
            if time.monotonic() >= next_flush:
                self.writer.flush()
                next_flush = time.monotonic() + flush_period
            self._stopping.wait(WRITE_PERIOD_S)
        self._drain()

    def _drain(self) -> None:
        queue, channels, writer = self._queue, self._channels, self.writer
        self._register_topics()
        while self._metadata:
            writer.add_metadata(*self._metadata.popleft())
        while queue:
            topic, received, sent, data = queue.popleft()
            if topic not in channels:  # subscribed during this drain: its registration came first
                self._register_topics()
            writer.write(channels[topic], received, sent, data)

    def _register_topics(self) -> None:
        """A channel for each topic subscribed since: its definition and type hash (read from the
        installed interface packages), on the writer thread."""
        while self._registrations:
            topic, type_name, offered = self._registrations.popleft()
            try:
                definition = message_definition(type_name)
            except (DefinitionNotFound, OSError, ValueError) as error:
                definition = ""
                self.get_logger().warning(f"{topic}: {error}; recorded without its definition")
            self._channels[topic] = self.writer.add_topic(topic, type_name, definition, offered, type_hash(type_name))

    def close(self) -> None:
        """Write what is queued, complete the file."""
        if not self._stopping.is_set():
            self._stopping.set()
            self._writer_thread.join(timeout=30.0)
            self.writer.close({"recorded_by": software_version()})

    def destroy_node(self) -> None:
        """Ctrl-C, SIGTERM, the end of the bring-up: the file is completed first."""
        self.close()
        super().destroy_node()

    # ----------------------------------------------------------------- configuration
    def _ask_parameters(self, node_name: str) -> None:
        lister = self.create_client(ListParameters, f"{node_name}/list_parameters")
        getter = self.create_client(GetParameters, f"{node_name}/get_parameters")
        asked = time.monotonic()

        def got_values(names: list[str], future) -> None:
            response = future.result()
            if response is not None:
                values = {name: parameter_text(value) for name, value in zip(names, response.values)}
                self._metadata.append((f"{PARAMETERS_METADATA}{node_name}", values))
            self.destroy_client(lister)
            self.destroy_client(getter)

        def got_names(future) -> None:
            response = future.result()
            if response is None:
                return
            names = list(response.result.names)
            getter.call_async(GetParameters.Request(names=names)).add_done_callback(
                functools.partial(got_values, names))

        def ask() -> None:
            if lister.service_is_ready() and getter.service_is_ready():
                timer.cancel()
                lister.call_async(ListParameters.Request()).add_done_callback(got_names)
            elif time.monotonic() - asked > PARAMETER_TIMEOUT_S:
                timer.cancel()
                self.get_logger().warning(f"{node_name} did not offer its parameters: not recorded")

        timer = self.create_timer(0.1, ask, clock=steady_clock())

    # ----------------------------------------------------------------- diagnostics
    def _publish_diagnostics(self) -> None:
        writer = self.writer
        statistics = writer.statistics
        waiting = [topic for topic in self.topics if topic not in self._subscribed]
        recording = {topic: subscription for topic, subscription in self._subscribed.items() if subscription is not None}
        # Subscribed is not yet recording: a publisher found later, or one whose QoS the
        # subscription cannot match (best effort beside a reliable subscription), is not heard.
        unmatched = [topic for topic, subscription in recording.items()
                     if subscription.get_publisher_count() < self.count_publishers(topic)]
        if writer.failure:
            level, message = DiagnosticStatus.ERROR, f"recording stopped: {writer.failure}"
            if not self._reported_failure:
                self._reported_failure = True
                self.get_logger().error(message + f"; the stack runs on, {statistics.dropped_after_failure} "
                                                  "messages not recorded so far")
        else:
            level = DiagnosticStatus.OK
            message = (f"recording {len(recording)} topics" + (f", waiting for {len(waiting)}" if waiting else "")
                       + (f", {len(unmatched)} not matched with every publisher" if unmatched else ""))
        values = {"file": str(self.path), "messages": statistics.messages, "bytes": statistics.bytes,
                  "flushes": statistics.flushes, "not_recorded": statistics.dropped_after_failure,
                  "waiting_for": ",".join(waiting), "not_matched": ",".join(unmatched), "queued": len(self._queue)}
        array = DiagnosticArray(status=[DiagnosticStatus(
            level=level, name="clhero/recorder", hardware_id=socket.gethostname(), message=message,
            values=[KeyValue(key=key, value=str(value)) for key, value in values.items()])])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(array)


def main(args: Optional[list[str]] = None) -> None:
    # With Fast DDS's discovery server a plain client learns only the endpoints matching its own:
    # a recorder finds its topics in the graph, so it is a super client (sees the whole graph).
    if os.environ.get("ROS_DISCOVERY_SERVER"):
        os.environ.setdefault("ROS_SUPER_CLIENT", "TRUE")
    try:
        run_node_main(Recorder, args)
    except FileExistsError as error:
        sys.exit(f"record: {error.filename} exists: a recorder never overwrites a recording; choose another output")
    except (OSError, ValueError) as error:
        sys.exit(f"record: {error}")
