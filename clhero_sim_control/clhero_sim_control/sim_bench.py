"""The simulation node's side of the test bench (docs/test-bench.md): motion capture out (the
robot's chassis and, in the treadmill world, the bench's centre, on vrpn_mocap's topics), the
belt's set-points in, belt/state out. The physics thread calls before_step and publish; the
executor delivers the set-points."""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Callable

from geometry_msgs.msg import PoseStamped
from rclpy.node import Node

from clhero_core.ros.messages import stamp_seconds, time_message
from clhero_core.ros.qos import MEASUREMENT_QOS
from clhero_core.ros.topics import BELT_SET_POINT, BELT_STATE, mocap_pose_topic
from clhero_msgs.msg import BeltSpeed

from .mocap import Capture, MocapStream
from .sim_parameters import BenchSimSettings
from .simulation import OutputSchedule, RobotSimulation
from .treadmill import Treadmill

#: The node whose set-points the simulation awaits (clhero_test_bench's bench_control), and the
#: bench's log, whose listening it awaits at the start.
BENCH_CONTROL_NODE, BENCH_LOG_NODE = "bench_control", "bench_log"
#: How long the physics waits at its start for bench_control to be on the graph [s of wall time]:
#: a process starting beside the others, on a loaded machine.
BENCH_CONTROL_START_TIMEOUT_S = 60.0
#: How long one wait for a set-point lasts before the physics thread serves requests and looks at
#: shutdown again [s].
WAIT_SLICE_S = 0.01


class SimulatedBench:
    def __init__(self, node: Node, simulation: RobotSimulation, settings: BenchSimSettings, lockstep: bool) -> None:
        self._node, self._simulation, self._settings = node, simulation, settings
        self.treadmill = Treadmill(simulation.world, replace(settings.treadmill, lockstep=lockstep)) \
            if simulation.has_belt else None
        self._mocap = MocapStream(settings.mocap_settings) if settings.mocap else None
        self._capture_schedule = OutputSchedule(settings.mocap_settings.rate_hz)
        self._belt_schedule = OutputSchedule(settings.belt_state_rate_hz)
        trackers = [settings.robot_tracker] + ([settings.bench_tracker] if self.treadmill else [])
        self._pose_publishers = {tracker: node.create_publisher(PoseStamped, mocap_pose_topic(tracker), MEASUREMENT_QOS)
                                 for tracker in trackers} if self._mocap else {}
        self._pose_message = PoseStamped()
        self._pose_message.header.frame_id = settings.capture_frame
        if self.treadmill is not None:
            self._belt_state = node.create_publisher(BeltSpeed, BELT_STATE, MEASUREMENT_QOS)
            node.create_subscription(BeltSpeed, BELT_SET_POINT, self._on_set_point, 10)
        self._refused = ""
        #: In lockstep with bench_control expected, the physics waits for it before its first step:
        #: a capture it missed while starting would never be answered (and which one it first
        #: hears would differ from run to run).
        self._await_bench_control = bool(self.treadmill is not None and lockstep and settings.treadmill.expected)

    @property
    def active(self) -> bool:
        return self._mocap is not None or self.treadmill is not None

    # ----------------------------------------------------------------- executor thread
    def _on_set_point(self, message: BeltSpeed) -> None:
        why = self.treadmill.set_point(message.speed, stamp_seconds(message.header.stamp), self._simulation.time)
        if why and why != self._refused:
            self._node.get_logger().warning(f"belt set-point {why}")
        self._refused = why

    # ----------------------------------------------------------------- physics thread
    def before_step(self, until: float, timeout_wall_s: float, running: Callable[[], bool], lockstep: bool,
                    serve: Callable[[], None]) -> None:
        """Before the physics steps to sim time `until`: in lockstep, the set-points due by then
        have come (or bench_control is given up on after timeout_wall_s), the node's service
        requests served meanwhile (a service callback waits for this thread, and holds the
        executor that delivers the set-points); the belt's speed set."""
        treadmill = self.treadmill
        if treadmill is None:
            return
        if self._await_bench_control:
            self._await_bench_control = False
            self._wait_for_bench_control(running, serve)
        if lockstep:
            owed = treadmill.owed_before(until)
            deadline = time.monotonic() + timeout_wall_s
            while owed is not None and running():
                if treadmill.await_set_points(until, min(WAIT_SLICE_S, max(0.0, deadline - time.monotonic()))):
                    break
                serve()
                if time.monotonic() >= deadline:
                    treadmill.give_up()
                    self._node.get_logger().error(
                        f"bench_control has not answered the capture of {owed:.3f} s within {timeout_wall_s:.1f} s "
                        "of wall time: the belt stops on its set-point's silence")
                    break
        self._simulation.set_belt_speed(treadmill.speed(self._simulation.time))

    def _listening(self, name: str, topics: list[str]) -> bool:
        """Node `name` subscribes to every one of these topics."""
        return all(any(info.node_name == name for info in self._node.get_subscriptions_info_by_topic(topic))
                   for topic in topics)

    def _bench_control_on_the_graph(self) -> bool:
        node = self._node
        listens = self._listening(BENCH_CONTROL_NODE, [publisher.topic_name for publisher in self._pose_publishers.values()])
        answers = any(info.node_name == BENCH_CONTROL_NODE for info in node.get_publishers_info_by_topic(
            node.resolve_topic_name(BELT_SET_POINT)))
        return listens and answers

    def _bench_log_listening(self) -> bool:
        topics = [publisher.topic_name for publisher in self._pose_publishers.values()] + [self._belt_state.topic_name]
        return not self._settings.log_expected or self._listening(BENCH_LOG_NODE, topics)

    def _wait_for_bench_control(self, running: Callable[[], bool], serve: Callable[[], None]) -> None:
        deadline = time.monotonic() + BENCH_CONTROL_START_TIMEOUT_S
        while running() and not (self._bench_control_on_the_graph() and self._bench_log_listening()):
            if time.monotonic() > deadline:
                if not self._bench_control_on_the_graph():
                    self.treadmill.give_up()
                    self._node.get_logger().error(f"{BENCH_CONTROL_NODE} is not on the graph after "
                                                  f"{BENCH_CONTROL_START_TIMEOUT_S:g} s: the belt is not awaited")
                else:
                    self._node.get_logger().warning(f"{BENCH_LOG_NODE} does not listen after "
                                                    f"{BENCH_CONTROL_START_TIMEOUT_S:g} s: its log starts when it does")
                return
            serve()
            time.sleep(WAIT_SLICE_S)  # wall time before the first step: the graph, not the simulation

    def publish(self, sim_time: float) -> None:
        """The captures taken and delivered at this sim time, and belt/state when due."""
        if self._mocap is not None:
            if self._capture_schedule.due(sim_time):
                self._mocap.capture(self._captures(sim_time))
            for capture in self._mocap.delivered(sim_time):
                self._publish_capture(capture)
        if self.treadmill is not None and self._belt_schedule.due(sim_time):
            message = BeltSpeed(speed=self._simulation.belt_speed(), stale=self.treadmill.silent,
                                travel=self._simulation.belt_travel())
            message.header.stamp = time_message(sim_time)
            message.header.frame_id = "bench"
            self._belt_state.publish(message)

    def _captures(self, sim_time: float) -> list[Capture]:
        settings, simulation, stream = self._settings, self._simulation, self._mocap
        base = simulation.base_state()
        w, x, y, z = base.orientation
        captures = []
        if self.treadmill is not None:  # the bench first: bench_control pairs the two of a frame
            position, (bw, bx, by, bz) = simulation.bench_pose()
            captures.append(stream.noisy(settings.bench_tracker, sim_time, position, (bx, by, bz, bw)))
        captures.append(stream.noisy(settings.robot_tracker, sim_time, base.position, (x, y, z, w)))
        return captures

    def _publish_capture(self, capture: Capture) -> None:
        message = self._pose_message
        message.header.stamp = time_message(capture.stamp)
        position, orientation = message.pose.position, message.pose.orientation
        position.x, position.y, position.z = capture.position
        orientation.x, orientation.y, orientation.z, orientation.w = capture.orientation
        self._pose_publishers[capture.tracker].publish(message)
        if capture.tracker == self._settings.robot_tracker and self.treadmill is not None:
            self.treadmill.captured(capture.stamp)
