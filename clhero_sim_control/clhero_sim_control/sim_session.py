"""A Python API over the simulated robot: bring the stack up, give orders, watch what it does.

    with SimulatedRobot(real_time_factor=2.0) as robot:
        robot.orders.start("stand_up")
        robot.wait_until(lambda: robot.legs_near(0.0, math.radians(3)), timeout=30)
        robot.orders.start("alternating_tripod")
        robot.wait_for_state_entries("alternating_tripod", 3, count=11)
        print(robot.latest_pose())

It starts a bring-up profile (default `sim`) as separate processes, and one observer node
(recording ground truth, leg states, pattern states and the simulation's status, and calling the
simulation's services) plus a GaitCommander in this process. The main job (walk_report), the
end-to-end tests and the benchmark use it.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional, Sequence

import rclpy
from nav_msgs.msg import Odometry
from std_srvs.srv import SetBool, Trigger

from clhero_gait_controller import ros_common as rc
from clhero_gait_controller.angles import all_near
from clhero_gait_controller.bringup import Bringup, load_profile
from clhero_gait_controller.commander import GaitCommander
from clhero_msgs.msg import LegCommand, LegState, PatternState, SimulationStatus
from clhero_msgs.srv import SetRobotPose, StepSimulation

from .sim_control_interface import GROUND_TRUTH_TOPIC

SIM_NODE = "sim_control_interface"
#: How long start() waits for the patterns to register [s of wall time].
STARTUP_TIMEOUT_S = 60.0
SERVICE_TIMEOUT_S = 10.0


@dataclass(frozen=True)
class PoseSample:
    time: float  # sim time [s]
    x: float
    y: float
    z: float
    roll: float
    pitch: float
    yaw: float


@dataclass(frozen=True)
class LegSample:
    time: float
    positions: tuple[float, ...]
    velocities: tuple[float, ...]
    efforts: tuple[float, ...]


@dataclass(frozen=True)
class CommandSample:
    time: float  # the command interface's stamp (sim time)
    source_pattern: str  # "" for the command interface's own halts (stop, e-stop, silent pattern)
    velocities: tuple[float, ...]
    position_command: tuple[bool, ...]


@dataclass(frozen=True)
class StateEntry:
    time: float  # sim time of the pattern's state change
    pattern: str
    state: int


def pose_from_odometry(message: Odometry) -> PoseSample:
    stamp = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
    position, q = message.pose.pose.position, message.pose.pose.orientation
    roll = math.atan2(2.0 * (q.w * q.x + q.y * q.z), 1.0 - 2.0 * (q.x * q.x + q.y * q.y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (q.w * q.y - q.z * q.x))))
    yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
    return PoseSample(stamp, position.x, position.y, position.z, roll, pitch, yaw)


class SimObserver:
    """One node recording what the simulated robot does, and calling the simulation's services."""

    def __init__(self, context: Optional[rclpy.context.Context] = None, node_name: str = "sim_observer",
                 record_legs: bool = True, record_poses: bool = True) -> None:
        self.node = rclpy.create_node(node_name, context=context)
        self._lock = threading.Lock()
        self.poses: list[PoseSample] = []
        self.legs: list[LegSample] = []
        self.state_entries: list[StateEntry] = []
        self.commands: list[CommandSample] = []
        self.relayed_states = 0  # legs_state_com messages seen (counted only until the first few)
        #: (applied, received) CLOCK_MONOTONIC times of the commands that changed the drives.
        self.applied_commands: list[tuple[float, float]] = []
        self.status: Optional[SimulationStatus] = None
        self._last_state: dict[str, int] = {}
        node = self.node
        if record_poses:
            node.create_subscription(Odometry, GROUND_TRUTH_TOPIC, self._on_pose, 50)
        if record_legs:  # legs_state and legs_command (the busiest topics)
            node.create_subscription(LegState, rc.LEGS_STATE, self._on_legs, rc.STATE_QOS)
            node.create_subscription(LegCommand, rc.LEGS_COMMAND, self._on_command, rc.COMMAND_QOS)
        node.create_subscription(PatternState, rc.PATTERN_STATE, self._on_pattern_state, rc.ORDER_QOS)
        self._relay_subscription = node.create_subscription(LegState, rc.LEGS_STATE_COM, self._on_relayed, 1,
                                                            raw=True)
        node.create_subscription(SimulationStatus, f"/{SIM_NODE}/status", self._on_status, 10)
        self._pause = node.create_client(SetBool, f"/{SIM_NODE}/pause")
        self._step = node.create_client(StepSimulation, f"/{SIM_NODE}/step")
        self._reset = node.create_client(Trigger, f"/{SIM_NODE}/reset")
        self._set_pose = node.create_client(SetRobotPose, f"/{SIM_NODE}/set_pose")

    def _on_pose(self, message: Odometry) -> None:
        sample = pose_from_odometry(message)
        with self._lock:
            self.poses.append(sample)

    def _on_legs(self, message: LegState) -> None:
        if not rc.has_six_legs(message):
            return
        stamp = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
        sample = LegSample(stamp, tuple(message.pos), tuple(message.vel), tuple(message.torq))
        with self._lock:
            self.legs.append(sample)

    def _on_relayed(self, _raw: bytes) -> None:
        self.relayed_states += 1
        if self.relayed_states >= 3 and self._relay_subscription is not None:  # readiness is all it is for
            self.node.destroy_subscription(self._relay_subscription)
            self._relay_subscription = None

    def _on_command(self, message: LegCommand) -> None:
        stamp = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
        sample = CommandSample(stamp, message.source_pattern, tuple(message.vel), tuple(message.position_command))
        with self._lock:
            self.commands.append(sample)

    def _on_pattern_state(self, message: PatternState) -> None:
        key = message.pattern_name
        with self._lock:
            if self._last_state.get(key) == message.active_state:
                return  # a heartbeat
            self._last_state[key] = message.active_state
            stamp = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
            self.state_entries.append(StateEntry(stamp, key, message.active_state))

    def _on_status(self, message: SimulationStatus) -> None:
        self.status = message
        applied = (message.last_command_applied_monotonic_s, message.last_command_received_monotonic_s)
        with self._lock:
            if applied[0] > 0.0 and (not self.applied_commands or self.applied_commands[-1] != applied):
                self.applied_commands.append(applied)

    def snapshot(self) -> tuple[list[PoseSample], list[LegSample], list[StateEntry]]:
        with self._lock:
            return list(self.poses), list(self.legs), list(self.state_entries)

    def clear(self) -> None:
        with self._lock:
            self.poses.clear()
            self.legs.clear()
            self.state_entries.clear()
            self.commands.clear()

    # ----------------------------------------------------------------- simulation services
    def _call(self, client, request) -> object:
        if not client.wait_for_service(timeout_sec=SERVICE_TIMEOUT_S):
            raise TimeoutError(f"{client.srv_name} is not available")
        response = rc.call_blocking(client, request, SERVICE_TIMEOUT_S)
        if response is None:
            raise TimeoutError(f"{client.srv_name} did not answer")
        return response

    def pause(self, paused: bool) -> SetBool.Response:
        return self._call(self._pause, SetBool.Request(data=bool(paused)))

    def step(self, steps: int) -> StepSimulation.Response:
        return self._call(self._step, StepSimulation.Request(steps=int(steps)))

    def reset(self) -> Trigger.Response:
        return self._call(self._reset, Trigger.Request())

    def set_pose(self, x: float, y: float, yaw: float, leg_positions: Sequence[float] = (),
                 z: float = math.nan) -> SetRobotPose.Response:
        request = SetRobotPose.Request(x=float(x), y=float(y), yaw=float(yaw), z=float(z),
                                       leg_positions=[float(angle) for angle in leg_positions])
        return self._call(self._set_pose, request)


class SimulatedRobot:
    """The bring-up profile running, observed and commanded from this process."""

    def __init__(self, real_time_factor: float = 1.0, profile: str = "sim", overrides: Sequence[str] = (),
                 log_dir: Optional[Path] = None, context: Optional[rclpy.context.Context] = None,
                 patterns: Sequence[str] = ("stand_up", "lay_down", "alternating_tripod", "turn"),
                 record_legs: bool = True, record_poses: bool = True) -> None:
        settings = [f"{SIM_NODE}.real_time_factor={real_time_factor}", *overrides]
        self.bringup = Bringup(load_profile(profile).with_overrides(settings), log_dir)
        self.context = context
        self.patterns = list(patterns)
        self.record_legs, self.record_poses = record_legs, record_poses
        self.observer: Optional[SimObserver] = None
        self.orders: Optional[GaitCommander] = None
        self._spinner: Optional[rc.SpinThread] = None
        self.ready_after_s: Optional[float] = None

    def __enter__(self) -> "SimulatedRobot":
        self.start()
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def start(self, timeout: float = STARTUP_TIMEOUT_S) -> None:
        """Start the processes and wait until every pattern has registered."""
        self.bringup.start()
        self.observer = SimObserver(self.context, record_legs=self.record_legs, record_poses=self.record_poses)
        self._spinner = rc.SpinThread([self.observer.node], name="sim_observer")
        self.orders = GaitCommander("sim_session_commander", context=self.context)
        if not self.orders.wait_for_patterns(self.patterns, timeout=timeout):
            dead = "; ".join(self.bringup.describe_death(spec, code) for spec, code in self.bringup.dead())
            self.close()
            raise RuntimeError(f"patterns {self.patterns} did not register within {timeout:g} s"
                               + (f" ({dead})" if dead else ""))
        # Ready = registered, and the leg states flow through the command interface.
        if not self.wait_until(lambda: self.observer.relayed_states > 0, timeout):
            self.close()
            raise RuntimeError(f"no {rc.LEGS_STATE_COM} within {timeout:g} s of the patterns registering")
        self.ready_after_s = time.monotonic() - self.bringup.started_monotonic

    def close(self) -> None:
        if self.orders is not None:
            self.orders.close()
            self.orders = None
        if self._spinner is not None:
            self._spinner.stop()
            self._spinner = None
        if self.observer is not None:
            self.observer.node.destroy_node()
            self.observer = None
        self.bringup.stop()

    # ----------------------------------------------------------------- watching
    def wait_until(self, predicate: Callable[[], bool], timeout: float, period: float = 0.02) -> bool:
        """Poll predicate until True or timeout [s of wall time]; raises if a process died."""
        deadline = time.monotonic() + timeout
        while True:
            if predicate():
                return True
            dead = self.bringup.dead()
            if dead:
                raise RuntimeError("; ".join(self.bringup.describe_death(spec, code) for spec, code in dead))
            if time.monotonic() >= deadline:
                return False
            time.sleep(period)

    def latest_pose(self) -> Optional[PoseSample]:
        return self.observer.poses[-1] if self.observer.poses else None

    def latest_legs(self) -> Optional[LegSample]:
        return self.observer.legs[-1] if self.observer.legs else None

    def sim_time(self) -> float:
        """The latest sim time seen (ground truth, else the simulation's status) [s]."""
        pose = self.latest_pose()
        if pose is not None:
            return pose.time
        status = self.observer.status
        return status.sim_time if status is not None else 0.0

    def wait_sim_time(self, seconds: float, timeout: float = 120.0) -> bool:
        """Wait until the simulation has advanced by seconds."""
        target = self.sim_time() + seconds
        return self.wait_until(lambda: self.sim_time() >= target, timeout)

    def legs_near(self, target: float | Sequence[float], tolerance: float) -> bool:
        legs = self.latest_legs()
        return legs is not None and all_near(legs.positions, target, tolerance)

    def legs_still(self, max_speed: float) -> bool:
        legs = self.latest_legs()
        return legs is not None and all(abs(v) <= max_speed for v in legs.velocities)

    def entries(self, pattern: str, state: Optional[int] = None, since: float = -math.inf) -> list[StateEntry]:
        return [entry for entry in list(self.observer.state_entries)
                if entry.pattern == pattern and (state is None or entry.state == state) and entry.time >= since]

    def wait_for_state_entries(self, pattern: str, state: int, count: int, since: float = -math.inf,
                               timeout: float = 120.0) -> list[StateEntry]:
        """Wait until the pattern has entered state `count` times (since a sim time)."""
        self.wait_until(lambda: len(self.entries(pattern, state, since)) >= count, timeout)
        return self.entries(pattern, state, since)

    def pose_at(self, sim_time: float) -> PoseSample:
        """The ground-truth sample nearest to a sim time."""
        poses = list(self.observer.poses)
        if not poses:
            raise RuntimeError("no ground truth received")
        return min(poses, key=lambda sample: abs(sample.time - sim_time))
