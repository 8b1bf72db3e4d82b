"""Watching and feeding the simulated robot from a test or script process: SimObserver records ground
truth, leg states, commands, pattern states and the simulation's status and calls the simulation's
services; RepeatingPublisher / CmdVelStream publish a message again and again, as a navigation stack
or a pad's driver does."""

from __future__ import annotations

import math
import threading
import time
from dataclasses import replace
from typing import Callable, Optional, Sequence

import rclpy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from std_srvs.srv import SetBool, Trigger

from clhero_core.ros.messages import has_six_legs, stamp_seconds
from clhero_core.ros.qos import MEASUREMENT_QOS, ORDER_QOS
from clhero_core.ros.services import call_blocking
from clhero_core.ros.spinning import THREAD_JOIN_TIMEOUT_S
from clhero_core.ros.topics import LEGS_COMMAND, LEGS_STATE, LEGS_STATE_COM, PATTERN_STATE
from clhero_msgs.msg import LegCommand, LegState, PatternState, SimulationStatus
from clhero_msgs.srv import ResetOdometry, SetRobotPose, StepSimulation
from clhero_sim_control.sim_control_interface import GROUND_TRUTH_TOPIC

from .sim_records import CommandSample, LegSample, PoseSample, StateChanges, StateEntry, pose_from_odometry

SIM_NODE = "sim_control_interface"
ODOMETRY_NODE = "legs_odometry"
#: The hardware interface of the hardware-in-the-loop stack (its drives' faults are cleared there).
HARDWARE_NODE = "hw_control_interface"
SERVICE_TIMEOUT_S = 10.0



class ClockRelation:
    """Wall-clock stamps as sim time: a stack on wall time (hardware in the loop, the simulation
    near 1x) stamps its messages with the wall clock, the ground truth with sim time; a stamp is
    placed by the latest (wall arrival, sim time) pair of the ground truth. Without wall stamps a
    stamp is sim time already."""

    def __init__(self, wall_stamps: bool) -> None:
        self.wall_stamps = wall_stamps
        self._pair: Optional[tuple[float, float]] = None  # (wall time, sim time) of the latest ground truth

    def heard(self, wall_s: float, sim_s: float) -> None:
        self._pair = (wall_s, sim_s)

    def sim_time_of(self, stamp_s: float) -> Optional[float]:
        """The stamp [s] as sim time; None while no ground truth relates the two clocks."""
        if not self.wall_stamps:
            return stamp_s
        if self._pair is None:
            return None
        wall, sim = self._pair
        return sim + (stamp_s - wall)

class RepeatingPublisher:
    """A node publishing one message again and again (as a navigation stack or a pad's driver
    does) until told otherwise, on a thread of its own."""

    def __init__(self, message_type: type, topic: str, context: Optional[rclpy.context.Context] = None,
                 period_s: float = 0.02, node_name: str = "repeating_publisher") -> None:
        self.node = rclpy.create_node(node_name, context=context, start_parameter_services=False)
        self._publisher = self.node.create_publisher(message_type, topic, 10)
        self._period_s = period_s
        self._message = None
        self._running = True
        self._thread = threading.Thread(target=self._run, name=node_name, daemon=True)
        self._thread.start()

    def hold(self, message) -> None:
        """Publish this message from now on."""
        self._message = message

    def silence(self) -> None:
        """Publish nothing from now on."""
        self._message = None

    def _run(self) -> None:
        while self._running:
            message = self._message
            if message is not None:
                self._publisher.publish(message)
            time.sleep(self._period_s)

    def close(self) -> None:
        self._running = False
        self._thread.join(timeout=THREAD_JOIN_TIMEOUT_S)
        self.node.destroy_node()


class CmdVelStream(RepeatingPublisher):
    """geometry_msgs/Twist on cmd_vel, repeated at 50 Hz: driving through the cmd_vel interface."""

    def __init__(self, context: Optional[rclpy.context.Context] = None, period_s: float = 0.02) -> None:
        super().__init__(Twist, "cmd_vel", context, period_s, node_name="cmd_vel_stream")

    def drive(self, linear: float, angular: float) -> None:
        """Publish linear.x [m/s] and angular.z [rad/s] from now on."""
        twist = Twist()
        twist.linear.x, twist.angular.z = float(linear), float(angular)
        self.hold(twist)


class SimObserver:
    """One node recording what the simulated robot does, and calling the simulation's services.

    A measuring instrument: its queues hold every sample (MEASUREMENT_QOS), so that a dropped
    leg state or pose never goes missing from the figures (and a recording's figures are the same)."""

    def __init__(self, context: Optional[rclpy.context.Context] = None, node_name: str = "sim_observer",
                 record_legs: bool = True, record_poses: bool = True, wall_stamps: bool = False,
                 odometry_topics: Sequence[str] = ()) -> None:
        """odometry_topics: nav_msgs/Odometry topics to record (legs_odom, ...). wall_stamps: the
        stack stamps its messages with wall time (hardware in the loop), the
        simulation with sim time; stamps are turned into sim time at reception, from the latest
        ground truth (whose subscription is then always made)."""
        self.node = rclpy.create_node(node_name, context=context)
        self._clocks = ClockRelation(wall_stamps)
        self._lock = threading.Lock()
        self.poses: list[PoseSample] = []
        self.legs: list[LegSample] = []
        self.state_entries: list[StateEntry] = []
        self.commands: list[CommandSample] = []
        self.relayed_states = 0  # legs_state_com messages seen (counted only until the first few)
        #: Each pattern's latest pattern_state sequence received (a lockstep tick's states are all
        #: in once these reach what the patterns published: lockstep_driver.py).
        self.pattern_sequences: dict[str, int] = {}
        #: Commands that changed the drives, by the simulation's count: (received, applied), CLOCK_MONOTONIC
        #: [s]. The status shows the latest one only: a count seen in no status is missing here.
        self.applied_commands: dict[int, tuple[float, float]] = {}
        self.status: Optional[SimulationStatus] = None
        self._state_changes = StateChanges()
        #: Called when a simulation service does not answer; returns a description for the error.
        self.on_unanswered: Callable[[], str] = lambda: ""
        node = self.node
        if record_poses or wall_stamps:
            node.create_subscription(Odometry, GROUND_TRUTH_TOPIC, self._on_pose, MEASUREMENT_QOS)
        self._record_poses = record_poses
        if record_legs:  # legs_state and legs_command (the busiest topics)
            node.create_subscription(LegState, LEGS_STATE, self._on_legs, MEASUREMENT_QOS)
            node.create_subscription(LegCommand, LEGS_COMMAND, self._on_command, MEASUREMENT_QOS)
        node.create_subscription(PatternState, PATTERN_STATE, self._on_pattern_state, ORDER_QOS)
        #: Leg odometry estimates by topic (legs_odom and the compared methods' legs_odom/<method>).
        self.odometry: dict[str, list[PoseSample]] = {topic: [] for topic in odometry_topics}
        for topic in odometry_topics:
            node.create_subscription(Odometry, topic,
                                     lambda message, topic=topic: self._on_odometry(topic, message), MEASUREMENT_QOS)
        self._relay_subscription = node.create_subscription(LegState, LEGS_STATE_COM, self._on_relayed, 1,
                                                            raw=True)
        node.create_subscription(SimulationStatus, f"/{SIM_NODE}/status", self._on_status, 10)
        self._pause = node.create_client(SetBool, f"/{SIM_NODE}/pause")
        self._set_parameters = node.create_client(SetParameters, f"/{SIM_NODE}/set_parameters")
        self._step = node.create_client(StepSimulation, f"/{SIM_NODE}/step")
        self._reset = node.create_client(Trigger, f"/{SIM_NODE}/reset")
        self._set_pose = node.create_client(SetRobotPose, f"/{SIM_NODE}/set_pose")
        self._reset_odometry = node.create_client(ResetOdometry, f"/{ODOMETRY_NODE}/reset")
        self._reset_drive_faults = node.create_client(Trigger, f"/{HARDWARE_NODE}/reset_faults")

    def _on_pose(self, message: Odometry) -> None:
        sample = pose_from_odometry(message)
        self._clocks.heard(time.time(), sample.time)
        if self._record_poses:
            with self._lock:
                if not self.poses or self.poses[-1].time != sample.time:  # a repeated tick is in already
                    self.poses.append(sample)

    def _on_odometry(self, topic: str, message: Odometry) -> None:
        sample = pose_from_odometry(message)
        when = self.sim_time_of(message.header.stamp)
        if when is not None:
            with self._lock:
                self.odometry[topic].append(replace(sample, time=when))

    def sim_time_of(self, stamp) -> Optional[float]:
        """A message stamp as sim time [s] (the simulation runs at ~1x when the stack is on wall
        time); None while no ground truth has come to relate the two clocks."""
        return self._clocks.sim_time_of(stamp_seconds(stamp))

    def _on_legs(self, message: LegState) -> None:
        if not has_six_legs(message):
            return
        when = self.sim_time_of(message.header.stamp)
        if when is None:
            return
        sample = LegSample(when, tuple(message.pos), tuple(message.vel),
                           tuple(message.torq))
        with self._lock:
            if not self.legs or self.legs[-1].time != sample.time:  # a repeated tick is in already
                self.legs.append(sample)

    def _on_relayed(self, _raw: bytes) -> None:
        self.relayed_states += 1
        if self.relayed_states >= 3 and self._relay_subscription is not None:  # readiness is all it is for
            self.node.destroy_subscription(self._relay_subscription)
            self._relay_subscription = None

    def _on_command(self, message: LegCommand) -> None:
        when = self.sim_time_of(message.header.stamp)
        if when is None:
            return
        sample = CommandSample(when, message.source_pattern, tuple(message.vel),
                               tuple(message.position_command))
        with self._lock:
            self.commands.append(sample)

    def _on_pattern_state(self, message: PatternState) -> None:
        key = message.pattern_name
        with self._lock:
            self.pattern_sequences[key] = max(message.sequence, self.pattern_sequences.get(key, -1))
            if not self._state_changes.is_entry(key, message.active_state):
                return
            when = self.sim_time_of(message.header.stamp)
            self.state_entries.append(StateEntry(0.0 if when is None else when, key, message.active_state))

    def _on_status(self, message: SimulationStatus) -> None:
        self.status = message
        if message.commands_applied == 0:
            return
        with self._lock:
            self.applied_commands[message.commands_applied] = (message.last_command_received_monotonic_s,
                                                               message.last_command_applied_monotonic_s)

    def sample_pose(self, timeout: float = SERVICE_TIMEOUT_S) -> PoseSample:
        """The next ground-truth pose, from a subscription that lives only until it arrives (for
        observers that must not cost the stack a 50 Hz stream)."""
        arrived = threading.Event()
        samples: list[PoseSample] = []

        def take(message: Odometry) -> None:
            if not samples:
                samples.append(pose_from_odometry(message))
                arrived.set()

        subscription = self.node.create_subscription(Odometry, GROUND_TRUTH_TOPIC, take, 1)
        try:
            if not arrived.wait(timeout):
                raise TimeoutError(f"no {GROUND_TRUTH_TOPIC} within {timeout:g} s")
        finally:
            self.node.destroy_subscription(subscription)
        return samples[0]

    def snapshot(self) -> tuple[list[PoseSample], list[LegSample], list[StateEntry]]:
        with self._lock:
            return list(self.poses), list(self.legs), list(self.state_entries)

    def odometry_samples(self, topic: str) -> list[PoseSample]:
        with self._lock:
            return list(self.odometry[topic])

    def clear(self) -> None:
        with self._lock:
            self.poses.clear()
            self.legs.clear()
            self.state_entries.clear()
            self.commands.clear()
            for samples in self.odometry.values():
                samples.clear()

    # ----------------------------------------------------------------- simulation services
    def _call(self, client, request, idempotent: bool = True) -> object:
        """The response; an idempotent request is sent once more when the first is not answered
        (a lost DDS response on a loaded machine), after `on_unanswered` has been told (which
        returns what the simulation was doing, for the error should the second go unanswered too)."""
        if not client.wait_for_service(timeout_sec=SERVICE_TIMEOUT_S):
            raise TimeoutError(f"{client.srv_name} is not available")
        response = call_blocking(client, request, SERVICE_TIMEOUT_S)
        if response is not None:
            return response
        state = self.on_unanswered()
        if idempotent:
            self.node.get_logger().warning(f"{client.srv_name} did not answer within {SERVICE_TIMEOUT_S:g} s: "
                                           "asking once more")
            response = call_blocking(client, request, SERVICE_TIMEOUT_S)
            if response is not None:
                return response
        raise TimeoutError(f"{client.srv_name} did not answer" + (f"; {state}" if state else ""))

    def pause(self, paused: bool) -> SetBool.Response:
        return self._call(self._pause, SetBool.Request(data=bool(paused)))

    def set_real_time_factor(self, factor: float) -> None:
        """The simulation's speed against wall time from now on (0: as fast as possible)."""
        parameter = Parameter("real_time_factor", value=float(factor)).to_parameter_msg()
        response = self._call(self._set_parameters, SetParameters.Request(parameters=[parameter]))
        if not response.results[0].successful:
            raise ValueError(f"real_time_factor {factor}: {response.results[0].reason}")

    def step(self, steps: int) -> StepSimulation.Response:
        return self._call(self._step, StepSimulation.Request(steps=int(steps)), idempotent=False)

    def reset(self) -> Trigger.Response:
        return self._call(self._reset, Trigger.Request())

    def reset_drive_faults(self) -> Trigger.Response:
        """Clear the drives' faults (hardware in the loop: hw_control_interface's ~/reset_faults);
        its message says how many drives were in fault."""
        return self._call(self._reset_drive_faults, Trigger.Request())

    def set_pose(self, x: float, y: float, yaw: float, leg_positions: Sequence[float] = (),
                 z: float = math.nan) -> SetRobotPose.Response:
        request = SetRobotPose.Request(x=float(x), y=float(y), yaw=float(yaw), z=float(z),
                                       leg_positions=[float(angle) for angle in leg_positions])
        return self._call(self._set_pose, request)

    def reset_odometry(self, x: float = 0.0, y: float = 0.0, yaw: float = 0.0,
                       at_stamp_ns: int = -1) -> ResetOdometry.Response:
        """Put the leg odometry at a pose (the truth's, to compare the two from there), after the
        leg state stamped at_stamp_ns (-1: the latest)."""
        return self._call(self._reset_odometry, ResetOdometry.Request(x=float(x), y=float(y), yaw=float(yaw),
                                                                      at_stamp_ns=int(at_stamp_ns)))
