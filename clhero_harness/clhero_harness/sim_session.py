"""A Python API over the simulated robot: bring the stack up, give orders, watch what it does.

    with SimulatedRobot(real_time_factor=2.0) as robot:
        robot.stand_up()
        walk = robot.walk(cycles=4, ground_angle=1.047)
        print(f"{walk.distance_m:.2f} m in {walk.duration_s:.1f} s")
        robot.turn("left", math.radians(90))
        robot.lay_down()

It starts a bring-up profile (default `sim`) as separate processes, and one observer node
(recording ground truth, leg states, pattern states and the simulation's status, and calling the
simulation's services) plus a GaitCommander in this process (`robot.orders`, for any order the
task verbs do not cover). It initialises rclpy in a context of its own when none is given (and
shuts it down on close), and whatever start() had started is stopped again if it fails. The
main job (walk_report), the end-to-end tests and the benchmark use it.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable, Optional, Sequence

import rclpy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from std_srvs.srv import SetBool, Trigger

from clhero_bringup.profiles import Bringup, load_profile
from clhero_core.angles import all_near, signed_difference, yaw_from_quaternion
from clhero_core.ros.messages import has_six_legs, stamp_seconds
from clhero_core.ros.qos import COMMAND_QOS, ORDER_QOS, STATE_QOS
from clhero_core.ros.services import call_blocking
from clhero_core.ros.spinning import THREAD_JOIN_TIMEOUT_S, SpinThread
from clhero_core.ros.topics import LEGS_COMMAND, LEGS_STATE, LEGS_STATE_COM, PATTERN_STATE
from clhero_gait_controller.commander import GaitCommander
from clhero_msgs.msg import LegCommand, LegState, PatternState, SimulationStatus
from clhero_msgs.srv import ResetOdometry, SetRobotPose, StepSimulation
from clhero_odom.accuracy import TrajectoryError, trajectory_error
from clhero_sim_control.sim_control_interface import GROUND_TRUTH_TOPIC

SIM_NODE = "sim_control_interface"
ODOMETRY_NODE = "legs_odometry"
#: How long start() waits for the patterns to register [s of wall time].
STARTUP_TIMEOUT_S = 60.0
SERVICE_TIMEOUT_S = 10.0
#: After an odometry reset, comparisons start this much later [s of sim time] (the reset is in).
ODOMETRY_RESET_SETTLE_S = 0.1
#: Default wall-time limit of one task verb [s] (each takes seconds of sim time).
TASK_TIMEOUT_S = 90.0
#: Standing / lying = every leg within this of its target and slower than SETTLED_SPEED.
SETTLED_TOLERANCE_RAD = math.radians(3.0)
SETTLED_SPEED_RAD_PER_S = 0.05
#: A crossing that moved less than this along x over its stall time is stuck [m].
STALL_DISTANCE_M = 0.03


class TaskFailed(RuntimeError):
    """A task verb (stand_up, walk, turn, lay_down) was refused or did not finish in time."""


@dataclass(frozen=True)
class PoseSample:
    time: float  # sim time [s]
    x: float
    y: float
    z: float
    roll: float
    pitch: float
    yaw: float

    def moved_to(self, later: "PoseSample") -> tuple[float, float]:
        """(along, across) [m]: the displacement to a later pose, along this pose's heading and
        across it (positive = to the left)."""
        dx, dy = later.x - self.x, later.y - self.y
        cos_yaw, sin_yaw = math.cos(self.yaw), math.sin(self.yaw)
        return dx * cos_yaw + dy * sin_yaw, -dx * sin_yaw + dy * cos_yaw

    @property
    def tilt(self) -> float:
        """How far the chassis leans [rad]: the larger of |roll| and |pitch|."""
        return max(abs(self.roll), abs(self.pitch))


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


@dataclass(frozen=True)
class WalkResult:
    """What one walk task did: ground truth at the first and last counted phase entries."""

    cycles: int
    begin_time: float  # sim time of the start order [s]
    start: PoseSample  # at the first entry of the gait's first phase (state 3)
    end: PoseSample  # `cycles` entries of state 3 later

    @property
    def duration_s(self) -> float:
        return self.end.time - self.start.time

    @property
    def distance_m(self) -> float:
        """Distance along the heading the walk started with [m]."""
        return self.start.moved_to(self.end)[0]

    @property
    def drift_m(self) -> float:
        """Drift across the heading the walk started with [m] (positive = to the left)."""
        return self.start.moved_to(self.end)[1]


@dataclass(frozen=True)
class TurnResult:
    direction: str
    begin_time: float
    start: PoseSample
    end: PoseSample  # after the turn stopped and the robot settled
    yaw_turned_rad: float  # unwrapped, positive = counter-clockwise (left)


@dataclass(frozen=True)
class CrossingResult:
    """A pattern walking the robot towards a world x (over a terrain feature): how far it got."""

    pattern: str
    goal_x_m: float
    reached: bool  # the chassis centre passed goal_x_m
    fell: bool  # rolled or pitched past the limit on the way
    start: PoseSample  # at the start order
    end: PoseSample  # when it reached, fell or ran out of time
    max_tilt_rad: float  # largest |roll| or |pitch| on the way

    @property
    def average_speed_m_per_s(self) -> float:
        """Speed along x from the start order to the end [m/s] (stand-up and positioning included)."""
        duration = self.end.time - self.start.time
        return (self.end.x - self.start.x) / duration if duration > 0.0 else math.nan


def crossing_result(pattern: str, goal_x: float, max_tilt_rad: float, start: PoseSample,
                    walked: Sequence[PoseSample]) -> CrossingResult:
    """How a crossing ended: at the first pose past the goal (reached) or tilted past the limit
    (fell), else at the last pose. Judged on the way, not at the last pose: a body that rocks
    back a little after passing the goal (the halt comes later) has still reached it."""
    walked = list(walked) or [start]
    end = next((pose for pose in walked if pose.x >= goal_x or pose.tilt > max_tilt_rad), walked[-1])
    largest_tilt = max(pose.tilt for pose in walked if pose.time <= end.time)
    return CrossingResult(pattern, goal_x, end.x >= goal_x, largest_tilt > max_tilt_rad, start, end, largest_tilt)


def unwrap_yaw_change(poses: Sequence[PoseSample]) -> float:
    """Total yaw change [rad] along a sequence of samples (unwrapped)."""
    return sum(signed_difference(after.yaw, before.yaw) for before, after in zip(poses, poses[1:]))


def pose_from_odometry(message: Odometry) -> PoseSample:
    position, q = message.pose.pose.position, message.pose.pose.orientation
    roll = math.atan2(2.0 * (q.w * q.x + q.y * q.z), 1.0 - 2.0 * (q.x * q.x + q.y * q.y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (q.w * q.y - q.z * q.x))))
    return PoseSample(stamp_seconds(message.header.stamp), position.x, position.y, position.z, roll, pitch,
                      yaw_from_quaternion(q.w, q.x, q.y, q.z))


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
    """One node recording what the simulated robot does, and calling the simulation's services."""

    def __init__(self, context: Optional[rclpy.context.Context] = None, node_name: str = "sim_observer",
                 record_legs: bool = True, record_poses: bool = True, wall_stamps: bool = False,
                 odometry_topics: Sequence[str] = ()) -> None:
        """odometry_topics: nav_msgs/Odometry topics to record (legs_odom, ...). wall_stamps: the
        stack stamps its messages with wall time (hardware in the loop), the
        simulation with sim time; stamps are turned into sim time at reception, from the latest
        ground truth (whose subscription is then always made)."""
        self.node = rclpy.create_node(node_name, context=context)
        self._wall_stamps = wall_stamps
        self._clock_pair = (0.0, 0.0)  # (wall time, sim time) of the latest ground truth
        self._lock = threading.Lock()
        self.poses: list[PoseSample] = []
        self.legs: list[LegSample] = []
        self.state_entries: list[StateEntry] = []
        self.commands: list[CommandSample] = []
        self.relayed_states = 0  # legs_state_com messages seen (counted only until the first few)
        #: Commands that changed the drives, by the simulation's count: (received, applied), CLOCK_MONOTONIC
        #: [s]. The status shows the latest one only: a count seen in no status is missing here.
        self.applied_commands: dict[int, tuple[float, float]] = {}
        self.status: Optional[SimulationStatus] = None
        self._last_state: dict[str, int] = {}
        #: Called when a simulation service does not answer; returns a description for the error.
        self.on_unanswered: Callable[[], str] = lambda: ""
        node = self.node
        if record_poses or wall_stamps:
            node.create_subscription(Odometry, GROUND_TRUTH_TOPIC, self._on_pose, 50)
        self._record_poses = record_poses
        if record_legs:  # legs_state and legs_command (the busiest topics)
            node.create_subscription(LegState, LEGS_STATE, self._on_legs, STATE_QOS)
            node.create_subscription(LegCommand, LEGS_COMMAND, self._on_command, COMMAND_QOS)
        node.create_subscription(PatternState, PATTERN_STATE, self._on_pattern_state, ORDER_QOS)
        #: Leg odometry estimates by topic (legs_odom and the compared methods' legs_odom/<method>).
        self.odometry: dict[str, list[PoseSample]] = {topic: [] for topic in odometry_topics}
        for topic in odometry_topics:
            node.create_subscription(Odometry, topic,
                                     lambda message, topic=topic: self._on_odometry(topic, message), 50)
        self._relay_subscription = node.create_subscription(LegState, LEGS_STATE_COM, self._on_relayed, 1,
                                                            raw=True)
        node.create_subscription(SimulationStatus, f"/{SIM_NODE}/status", self._on_status, 10)
        self._pause = node.create_client(SetBool, f"/{SIM_NODE}/pause")
        self._step = node.create_client(StepSimulation, f"/{SIM_NODE}/step")
        self._reset = node.create_client(Trigger, f"/{SIM_NODE}/reset")
        self._set_pose = node.create_client(SetRobotPose, f"/{SIM_NODE}/set_pose")
        self._reset_odometry = node.create_client(ResetOdometry, f"/{ODOMETRY_NODE}/reset")

    def _on_pose(self, message: Odometry) -> None:
        sample = pose_from_odometry(message)
        self._clock_pair = (time.time(), sample.time)
        if self._record_poses:
            with self._lock:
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
        seconds = stamp_seconds(stamp)
        if not self._wall_stamps:
            return seconds
        wall, sim = self._clock_pair
        return None if wall == 0.0 else sim + (seconds - wall)

    def _on_legs(self, message: LegState) -> None:
        if not has_six_legs(message):
            return
        when = self.sim_time_of(message.header.stamp)
        if when is None:
            return
        sample = LegSample(when, tuple(message.pos), tuple(message.vel),
                           tuple(message.torq))
        with self._lock:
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
            if self._last_state.get(key) == message.active_state:
                return  # a heartbeat
            self._last_state[key] = message.active_state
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

    def step(self, steps: int) -> StepSimulation.Response:
        return self._call(self._step, StepSimulation.Request(steps=int(steps)), idempotent=False)

    def reset(self) -> Trigger.Response:
        return self._call(self._reset, Trigger.Request())

    def set_pose(self, x: float, y: float, yaw: float, leg_positions: Sequence[float] = (),
                 z: float = math.nan) -> SetRobotPose.Response:
        request = SetRobotPose.Request(x=float(x), y=float(y), yaw=float(yaw), z=float(z),
                                       leg_positions=[float(angle) for angle in leg_positions])
        return self._call(self._set_pose, request)

    def reset_odometry(self, x: float = 0.0, y: float = 0.0, yaw: float = 0.0) -> ResetOdometry.Response:
        """Put the leg odometry at a pose (the truth's, to compare the two from there)."""
        return self._call(self._reset_odometry, ResetOdometry.Request(x=float(x), y=float(y), yaw=float(yaw)))


class SimulatedRobot:
    """The bring-up profile running, observed and commanded from this process."""

    def __init__(self, real_time_factor: float = 1.0, profile: str = "sim", overrides: Sequence[str] = (),
                 log_dir: Optional[Path] = None, context: Optional[rclpy.context.Context] = None,
                 patterns: Sequence[str] = ("stand_up", "lay_down", "alternating_tripod", "turn", "step_climb"),
                 record_legs: bool = True, record_poses: bool = True, odometry_topics: Sequence[str] = (),
                 pin_cpus: bool = True) -> None:
        """pin_cpus False: no process of the profile is pinned (several robots side by side)."""
        settings = [f"{SIM_NODE}.real_time_factor={real_time_factor}", *overrides]
        chosen = load_profile(profile)
        self.bringup = Bringup((chosen if pin_cpus else chosen.without_pinning()).with_overrides(settings), log_dir)
        self.context = context
        self.patterns = list(patterns)
        self.record_legs, self.record_poses = record_legs, record_poses
        self.odometry_topics = list(odometry_topics)
        self.observer: Optional[SimObserver] = None
        self.orders: Optional[GaitCommander] = None
        self._spinner: Optional[SpinThread] = None
        self._owned_context: Optional[rclpy.context.Context] = None
        self.ready_after_s: Optional[float] = None

    def __enter__(self) -> "SimulatedRobot":
        self.start()
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def start(self, timeout: float = STARTUP_TIMEOUT_S) -> None:
        """Start the processes and wait until every pattern has registered and leg states flow.

        On any failure everything started so far is stopped again before the error propagates."""
        try:
            if self.context is None and not rclpy.ok():
                self.context = rclpy.context.Context()
                rclpy.init(context=self.context)
                self._owned_context = self.context
            self.bringup.start()
            self.observer = SimObserver(self.context, record_legs=self.record_legs, record_poses=self.record_poses,
                                        wall_stamps=not self.bringup.profile.use_sim_time,
                                        odometry_topics=self.odometry_topics)
            self.observer.on_unanswered = lambda: self.bringup.dump_stacks(SIM_NODE)
            self._spinner = SpinThread([self.observer.node], name="sim_observer")
            self.orders = GaitCommander("sim_session_commander", context=self.context)
            if not self.orders.wait_for_patterns(self.patterns, timeout=timeout):
                dead = "; ".join(self.bringup.describe_death(spec, code) for spec, code in self.bringup.dead())
                raise RuntimeError(f"patterns {self.patterns} did not register within {timeout:g} s"
                                   + (f" ({dead})" if dead else ""))
            # Ready = registered, and the leg states flow through the command interface.
            if not self.wait_until(lambda: self.observer.relayed_states > 0, timeout):
                raise RuntimeError(f"no {LEGS_STATE_COM} within {timeout:g} s of the patterns registering")
        except BaseException:
            self.close()
            raise
        self.ready_after_s = time.monotonic() - self.bringup.started_monotonic

    def close(self) -> None:
        """Stop the processes and this process' nodes (and rclpy, if start() initialised it)."""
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
        if self._owned_context is not None:
            if self._owned_context.ok():
                rclpy.shutdown(context=self._owned_context)
            self.context = self._owned_context = None

    # ----------------------------------------------------------------- tasks
    def start_pattern(self, pattern: str, args: str = "") -> float:
        """Start a pattern; the sim time of the order. Raises TaskFailed when it is refused."""
        result = self.orders.start(pattern, args)
        if not result.ok:
            raise TaskFailed(f"start {pattern} refused ({result.code}): {result.message}")
        return self.sim_time()

    def _settle_at(self, target: float, what: str, timeout: float) -> None:
        if not self.wait_until(lambda: self.legs_near(target, SETTLED_TOLERANCE_RAD)
                               and self.legs_still(SETTLED_SPEED_RAD_PER_S), timeout):
            raise TaskFailed(f"{what} not reached within {timeout:g} s")

    def stand_up(self, velocity: Optional[float] = None, timeout: float = TASK_TIMEOUT_S) -> float:
        """Stand up (stand_up pattern) and wait until every leg is at 0 and still; the start's sim time."""
        begin = self.start_pattern("stand_up", f"velocity: {velocity}" if velocity is not None else "")
        self._settle_at(0.0, "standing", timeout)
        return begin

    def walk(self, cycles: int, ground_angle: Optional[float] = None, ground_velocity: Optional[float] = None,
             timeout: float = TASK_TIMEOUT_S) -> WalkResult:
        """Walk `cycles` tripod cycles with the alternating tripod, then stop (the legs halt).

        Measured from the gait's first phase (state 3) to `cycles` entries of it later."""
        args = ", ".join(f"{name}: {value}" for name, value in (("ground_angle", ground_angle),
                                                                ("ground_velocity", ground_velocity))
                         if value is not None)
        begin = self.start_pattern("alternating_tripod", args)
        entries = self.wait_for_state_entries("alternating_tripod", 3, cycles + 1, since=begin, timeout=timeout)
        self.orders.stop("alternating_tripod")
        if len(entries) < cycles + 1:
            raise TaskFailed(f"{cycles} tripod cycles not walked within {timeout:g} s "
                             f"({self.describe('alternating_tripod')})")
        return WalkResult(cycles, begin, self.pose_at(entries[0].time), self.pose_at(entries[cycles].time))

    def turn(self, direction: str, angle: float, timeout: float = TASK_TIMEOUT_S,
             settle_s: float = 0.3) -> TurnResult:
        """Turn in place (turn pattern) by at least `angle` [rad] in `direction` (left | right), then stop."""
        begin = self.start_pattern("turn", f"direction: {direction}")
        start = self.pose_at(begin)
        sense = 1.0 if direction == "left" else -1.0

        def turned() -> float:
            return unwrap_yaw_change([pose for pose in list(self.observer.poses) if pose.time >= begin])

        reached = self.wait_until(lambda: sense * turned() >= angle, timeout)
        self.orders.stop("turn")
        if not reached:
            raise TaskFailed(f"a {math.degrees(angle):.0f} deg {direction} turn not reached within {timeout:g} s")
        self.wait_sim_time(settle_s)
        end = self.latest_pose()
        return TurnResult(direction, begin, start, end, turned())

    def lay_down(self, timeout: float = TASK_TIMEOUT_S, settle_s: float = 0.5) -> float:
        """Lay down (lay_down pattern) and wait until the legs rest at pi, still; the start's sim time."""
        begin = self.start_pattern("lay_down")
        self._settle_at(math.pi, "laying down", timeout)
        self.wait_sim_time(settle_s)
        return begin

    def cross(self, pattern: str, goal_x: float, args: str = "", sim_timeout_s: float = 60.0,
              max_tilt_rad: float = math.radians(70.0), stall_s: float = math.inf,
              timeout: float = TASK_TIMEOUT_S) -> CrossingResult:
        """Run a walking pattern until the chassis passes world x goal_x, tilts past max_tilt_rad
        (fell), has not moved STALL_DISTANCE_M along x for stall_s of sim time (stuck), or
        sim_timeout_s of sim time pass; then stop it."""
        begin = self.start_pattern(pattern, args)
        start = self.pose_at(begin)
        deadline = begin + sim_timeout_s

        def stuck(now: PoseSample) -> bool:
            if now.time - begin < stall_s:
                return False
            recent = [pose.x for pose in list(self.observer.poses) if pose.time >= now.time - stall_s]
            return max(recent) - min(recent) < STALL_DISTANCE_M

        def over() -> bool:
            now = self.latest_pose()
            return now.time >= deadline or now.x >= goal_x or now.tilt > max_tilt_rad or stuck(now)

        self.wait_until(over, timeout, period=0.1)
        self.orders.stop(pattern)
        return crossing_result(pattern, goal_x, max_tilt_rad, start,
                               [pose for pose in list(self.observer.poses) if pose.time >= begin])

    def describe(self, pattern: str) -> str:
        """Where a pattern and the legs are (for a task's failure message)."""
        states = self.entries(pattern)
        legs = self.latest_legs()
        where = f"{pattern} last entered state {states[-1].state} at t = {states[-1].time:.2f} s" if states \
            else f"{pattern} entered no state"
        if legs is not None:
            where += "; legs at " + ", ".join(f"{math.degrees(angle):.1f}" for angle in legs.positions) + " deg"
        return where + f"; sim time {self.sim_time():.2f} s"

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

    def reset_odometry_to_truth(self) -> float:
        """Put the leg odometry at the true pose; the sim time from which the two are compared."""
        pose = self.latest_pose()
        if pose is None:
            raise RuntimeError("no ground truth received")
        response = self.observer.reset_odometry(pose.x, pose.y, pose.yaw)
        if response.ans != ResetOdometry.Response.SUCCESS:
            raise TaskFailed(f"odometry reset refused: {response.message}")
        self.wait_sim_time(ODOMETRY_RESET_SETTLE_S)
        return self.sim_time()

    def odometry_error(self, topic: str, begin: float, end: float) -> TrajectoryError:
        """How far a recorded odometry topic was from the truth between two sim times."""
        poses, _, _ = self.observer.snapshot()
        estimate = [sample for sample in self.observer.odometry_samples(topic) if begin <= sample.time <= end]
        return trajectory_error([pose for pose in poses if begin <= pose.time <= end], estimate)

    def whole_cycles(self, pattern: str, cycles: int, since: float,
                     timeout: float = TASK_TIMEOUT_S) -> tuple[PoseSample, PoseSample, list[PoseSample]]:
        """Ground truth over `cycles` whole gait cycles of a running pattern: from its 2nd entry into
        state 3 after `since` (the first cycle, from standing, is left out) to `cycles` entries later;
        (first pose, last pose, every pose between). Raises TaskFailed when they do not come."""
        entries = self.wait_for_state_entries(pattern, 3, cycles + 2, since=since, timeout=timeout)
        if len(entries) < cycles + 2:
            raise TaskFailed(f"{cycles} {pattern} cycles not seen within {timeout:g} s ({self.describe(pattern)})")
        begin, end = self.pose_at(entries[1].time), self.pose_at(entries[cycles + 1].time)
        return begin, end, [pose for pose in list(self.observer.poses) if begin.time <= pose.time <= end.time]

    def pose_at(self, sim_time: float) -> PoseSample:
        """The ground-truth sample nearest to a sim time."""
        poses = list(self.observer.poses)
        if not poses:
            raise RuntimeError("no ground truth received")
        return min(poses, key=lambda sample: abs(sample.time - sim_time))
