"""A Python API over the simulated robot: bring the stack up, give orders, watch what it does.

    with SimulatedRobot(real_time_factor=2.0) as robot:
        robot.stand_up()
        walk = robot.walk(cycles=4, ground_angle=1.047)
        print(f"{walk.distance_m:.2f} m in {walk.duration_s:.1f} s")
        robot.turn("left", math.radians(90))
        robot.lay_down()

On a profile whose simulation runs in lockstep (the `sim` profile; docs/simulation.md "Lockstep")
the robot is in step with it: it holds the simulation at a tick while it decides, every order it
gives acts at the next tick, and its waits look at the run every `decision_period_s` of sim time,
so the same script gives the same run at any real-time factor and on any load.

It starts a bring-up profile (default `sim`) as separate processes, and one observer node
(recording ground truth, leg states, pattern states and the simulation's status, and calling the
simulation's services) plus a GaitCommander in this process (`robot.orders`, for any order the
task verbs do not cover). It initialises rclpy in a context of its own when none is given (and
shuts it down on close), and whatever start() had started is stopped again if it fails. The
main job (walk_report), the end-to-end tests and the benchmark use it.

One concept: a script's simulated robot (the stack it brings up, its orders, what it watches, and
its place in the lockstep barrier).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from pathlib import Path
from typing import Callable, Optional, Sequence

import rclpy

from clhero_bringup.profiles import (COMMAND_INTERFACE_PROCESS, SIMULATION_PROCESS, Bringup, load_profile,
                                     lockstep_participants, process_parameter)
from clhero_bringup.recorder import DEFAULT_TOPICS, RECORDER_NODE
from clhero_core.angles import all_near
from clhero_core.lockstep import stamp_ns_of, tick_period_ns
from clhero_core.recording.reader import read_recording
from clhero_core.ros.spinning import SpinThread
from clhero_core.ros.topics import LEGS_STATE, LEGS_STATE_COM, PATTERN_STATE
from clhero_gait_controller.commander import GaitCommander
from clhero_gait_controller.patterns.tripod import PHASE_STATES, TripodState
from clhero_msgs.srv import ResetOdometry
from clhero_odom.accuracy import TrajectoryError, trajectory_error
from clhero_sim_control.sim_control_interface import GROUND_TRUTH_TOPIC

from .lockstep_driver import HARNESS_PARTICIPANT, LockstepDriver
from .recorded_run import unheard_streams
from .sim_observer import SIM_NODE, CmdVelStream, RepeatingPublisher, SimObserver
from .sim_records import (CrossingResult, LegSample, PoseSample, StateEntry, TaskFailed, TurnResult, WalkResult,
    crossing_result, nearest_pose, uninterrupted_cycles, unwrap_yaw_change)

#: The harness' API: the robot, and what its verbs return (defined beside it, importable from here).
__all__ = ["SimulatedRobot", "TaskFailed", "PoseSample", "LegSample", "StateEntry", "WalkResult", "TurnResult",
           "CrossingResult", "crossing_result", "unwrap_yaw_change", "CmdVelStream", "RepeatingPublisher"]

#: How long start() waits for the patterns to register [s of wall time].
STARTUP_TIMEOUT_S = 60.0
#: How often start() looks whether a process of the stack has died meanwhile [s].
STARTUP_POLL_S = 0.5
#: The streams a recording must already hold before the stack is ready (what the analyses measure;
#: volatile, so what the recorder did not hear yet is never in the file), pattern_state from each
#: pattern (a publisher each).
RECORDER_READY_STREAMS = (LEGS_STATE, GROUND_TRUTH_TOPIC, PATTERN_STATE)
#: After an odometry reset, comparisons start this much later [s of sim time] (the reset is in).
ODOMETRY_RESET_SETTLE_S = 0.1
#: Default wall-time limit of one task verb [s] (each takes seconds of sim time).
TASK_TIMEOUT_S = 90.0
#: Standing / lying = every leg within this of its target and slower than SETTLED_SPEED.
SETTLED_TOLERANCE_RAD = math.radians(3.0)
SETTLED_SPEED_RAD_PER_S = 0.05
#: A crossing that moved less than this along x over its stall time is stuck [m].
STALL_DISTANCE_M = 0.03
#: In lockstep, how often the verbs look at the run [s of sim time]: the ground truth's period.
DECISION_PERIOD_S = 0.02
#: Not in step, how long pose_at waits for the ground truth to reach the time asked for [s of wall
#: time], and how often it looks [s].
POSE_ARRIVAL_TIMEOUT_S = 2.0
POSE_ARRIVAL_POLL_S = 0.005
#: In lockstep, how long a wait for the leg odometry's estimates up to the held tick may take [s].
ESTIMATES_TIMEOUT_S = 10.0


class SimulatedRobot:
    """The bring-up profile running, observed and commanded from this process."""

    def __init__(self, real_time_factor: float = 1.0, profile: str = "sim", overrides: Sequence[str] = (),
                 log_dir: Optional[Path] = None, context: Optional[rclpy.context.Context] = None,
                 patterns: Sequence[str] = ("stand_up", "lay_down", "alternating_tripod", "turn", "step_climb"),
                 record_legs: bool = True, record_poses: bool = True, odometry_topics: Sequence[str] = (),
                 pin_cpus: bool = True, domain_id: Optional[int] = None,
                 discovery_server_port: Optional[int] = None, recording: Optional[Path] = None,
                 recorded_topics: Sequence[str] = (), decision_period_s: float = DECISION_PERIOD_S,
                 in_step: bool = True, free_running: bool = False, separate_processes: bool = False,
                 bench: bool = False, bench_log_folder: Optional[Path] = None, slam: bool = False,
                 gait_params: Optional[Path] = None) -> None:
        """pin_cpus False: no process of the profile is pinned (several robots side by side).
        domain_id: the stack's processes in that ROS domain instead of this process' one (a context
        given must be initialised with it; one made here is). discovery_server_port: the stack with
        Fast DDS's discovery server (clhero_bringup --discovery-server); this process' own nodes
        need ROS_DISCOVERY_SERVER=127.0.0.1:<port> in the environment before rclpy starts.
        recording: the stack with the recorder writing this MCAP file (recorded_topics: its
        default set when empty; Profile.with_recording). decision_period_s: in lockstep, how often
        the verbs look at the run [s of sim time]. in_step False: on a lockstep profile this robot
        stays out of the barrier (the stack is in step within itself; a test that feeds it on wall
        time, a terminal, a pad, a cmd_vel stream, waits on wall time too). separate_processes: every
        entry of the profile in a process of its own (Profile.with_separate_processes), for a test
        that stops one node's process. bench: the test bench beside it (Profile.with_bench: motion
        capture, bench_control, bench_log into bench_log_folder; the treadmill world turns the belt).
        slam: the SLAM beside it (Profile.with_slam, docs/mapping.md). gait_params: a gait file
        whose pattern starts from its args (Profile.with_gait_params, docs/gait-search.md)."""
        settings = [f"{SIM_NODE}.real_time_factor={real_time_factor}", *overrides]
        chosen = load_profile(profile)
        chosen = chosen.without_lockstep() if free_running else chosen
        chosen = chosen.with_separate_processes() if separate_processes else chosen
        chosen = chosen.with_bench(bench_log_folder) if bench else chosen
        chosen = chosen.with_slam() if slam else chosen
        chosen = chosen.with_gait_params(gait_params) if gait_params is not None else chosen
        chosen = (chosen if pin_cpus else chosen.without_pinning()).with_overrides(settings)
        #: The simulation runs in lockstep and this robot is in step with it.
        self.lockstep = in_step and bool(process_parameter(chosen, SIMULATION_PROCESS, "lockstep", False))
        if self.lockstep:  # the barrier waits for this script from the first tick on, beside the profile's
            named = [*lockstep_participants(chosen), HARNESS_PARTICIPANT]
            chosen = chosen.with_overrides([f"{COMMAND_INTERFACE_PROCESS}.lockstep_participants=[{', '.join(named)}]"])
        self._decision_period_s = decision_period_s
        rate = process_parameter(chosen, SIMULATION_PROCESS, "ground_truth_rate_hz", 50.0)
        self._truth_period_ns = tick_period_ns(float(rate)) if float(rate) > 0.0 else None
        rate = process_parameter(chosen, "legs_odometry", "publish_rate_hz", 50.0)
        self._estimate_period_ns = tick_period_ns(float(rate))
        self._lockstep: Optional[LockstepDriver] = None
        self._released: Optional[LockstepDriver] = None  # the driver while let go
        if discovery_server_port is not None:
            chosen = chosen.with_discovery_server(discovery_server_port)
        if recording is not None:
            chosen = chosen.with_recording(recording, recorded_topics)
        self.recording, self.recorded_topics = recording, list(recorded_topics)
        if domain_id is not None:
            chosen = replace(chosen, environment={**chosen.environment, "ROS_DOMAIN_ID": str(domain_id)})
        self.bringup = Bringup(chosen, log_dir)
        #: The ROS domain of the stack (None: this process' own).
        self.domain_id = domain_id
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
                rclpy.init(context=self.context, domain_id=self.domain_id)
                self._owned_context = self.context
            self.bringup.start()
            self.observer = SimObserver(self.context, record_legs=self.record_legs, record_poses=self.record_poses,
                                        wall_stamps=not self.bringup.profile.use_sim_time,
                                        odometry_topics=self.odometry_topics)
            self.observer.on_unanswered = lambda: self.bringup.dump_stacks(SIM_NODE)
            if self.lockstep:
                self._lockstep = LockstepDriver(self.observer.node, self._decision_period_s, self._tick_data_in)
            self._spinner = SpinThread([self.observer.node], name="sim_observer")
            self.orders = GaitCommander("sim_session_commander", context=self.context)
            if self._lockstep is not None:  # every order names the held tick and is awaited by it
                self.orders.decided_at = lambda: self._lockstep.horizon_ns
                self.orders.on_order_sent = self._lockstep.order_sent
            deadline = time.monotonic() + timeout
            while not self.orders.wait_for_patterns(self.patterns, timeout=STARTUP_POLL_S):
                dead = "; ".join(self.bringup.describe_death(spec, code) for spec, code in self.bringup.dead())
                if dead or time.monotonic() > deadline:  # a process that died will not register anything
                    raise RuntimeError(f"patterns {self.patterns} did not register"
                                       + (f": {dead}" if dead else f" within {timeout:g} s"))
            # Ready = registered, and the leg states flow through the command interface (in lockstep
            # the simulation repeats its first tick until this robot lets it go on).
            if not self._wait_wall(lambda: self.observer.relayed_states > 0, timeout):
                raise RuntimeError(f"no {LEGS_STATE_COM} within {timeout:g} s of the patterns registering")
            if self.recording is not None and not self._wait_wall(self._recorder_subscribed, timeout):
                raise RuntimeError(f"the recorder did not subscribe to {', '.join(self._recorder_missing())} within "
                                   f"{timeout:g} s")
            if self.recording is not None and not self._wait_wall(lambda: not self._recorder_unheard(), timeout,
                                                                  period=STARTUP_POLL_S):
                raise RuntimeError(f"the recording holds no {', '.join(self._recorder_unheard())} within {timeout:g} s")
            if self._lockstep is not None:
                self._lockstep.wait_for_first_tick(self.patterns, timeout, self._raise_if_dead)
        except BaseException:
            self.close()
            raise
        self.ready_after_s = time.monotonic() - self.bringup.started_monotonic

    def _recorded_topic_names(self) -> list[str]:
        """The recorder's topics, resolved as it resolves them (its default set when none were chosen)."""
        return [self.observer.node.resolve_topic_name(name) for name in (self.recorded_topics or DEFAULT_TOPICS)]

    def _recorder_missing(self) -> list[str]:
        """Recorded topics with a publisher that the recorder has not subscribed to yet (an order
        sent before it has would be missing from the recording)."""
        node = self.observer.node
        return [topic for topic in self._recorded_topic_names() if node.count_publishers(topic) > 0 and not any(
            info.node_name == RECORDER_NODE for info in node.get_subscriptions_info_by_topic(topic))]

    def _recorder_subscribed(self) -> bool:
        return not self._recorder_missing()

    def _recorder_unheard(self) -> list[str]:
        """What of RECORDER_READY_STREAMS the recording does not hold yet (recorded_run.unheard_streams;
        the file is flushed once a second)."""
        recorded = self._recorded_topic_names()
        streams = [topic for topic in map(self.observer.node.resolve_topic_name, RECORDER_READY_STREAMS)
                   if topic in recorded]
        if not self.recording.exists():
            return streams
        return unheard_streams(read_recording(self.recording), streams, self.patterns)

    def close(self) -> None:
        """Stop the processes and this process' nodes (and rclpy, if start() initialised it)."""
        self._lockstep = None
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

    def _tick_data_in(self, tick_ns: int, states_published: dict[str, int]) -> bool:
        """Lockstep: everything up to a tick is here (its leg state and ground truth, every pattern
        state published by the tick before)."""
        observer = self.observer
        if any(observer.pattern_sequences.get(name, -1) + 1 < published for name, published in states_published.items()):
            return False
        if self.record_legs and not (observer.legs and stamp_ns_of(observer.legs[-1].time) >= tick_ns):
            return False
        if self.record_poses and self._truth_period_ns is not None:
            if not observer.poses or stamp_ns_of(observer.poses[-1].time) <= tick_ns - self._truth_period_ns:
                return False
        return True

    def let_go(self) -> None:
        """Leave the barrier: the simulation runs on at the stack's own pace (a measurement over a
        wall-time window, a test that feeds the stack on wall time); waits and sim_time() go by
        what arrives from then on, until rejoin()."""
        if self._lockstep is not None:
            self._lockstep.leave()
            self._released, self._lockstep = self._lockstep, None
            self.orders.decided_at = self.orders.on_order_sent = None

    def rejoin(self, timeout: float = STARTUP_TIMEOUT_S) -> None:
        """In step again after let_go: the simulation waits for this robot from the next tick on."""
        if self._released is None:
            return
        driver, self._released = self._released, None
        driver.join(self.patterns, timeout, self._raise_if_dead)
        self._lockstep = driver
        self.orders.decided_at = lambda: driver.horizon_ns
        self.orders.on_order_sent = driver.order_sent

    def _raise_if_dead(self) -> None:
        dead = self.bringup.dead()
        if dead:
            raise RuntimeError("; ".join(self.bringup.describe_death(spec, code) for spec, code in dead))

    def estimates(self, topic: str) -> list[PoseSample]:
        """The leg odometry's estimates on a topic, up to the held tick in lockstep (waited for:
        the odometry is a participant a lease ahead, its last estimates may still be on the way)."""
        if self._lockstep is not None and self._lockstep.horizon_ns is not None:
            horizon = self._lockstep.horizon_ns
            # the odometry publishes once in each of its periods, counted from sim time 0
            if not self._wait_wall(lambda: any(stamp_ns_of(sample.time) > horizon - self._estimate_period_ns
                                               for sample in self.observer.odometry_samples(topic)[-3:]),
                                   ESTIMATES_TIMEOUT_S):
                raise TaskFailed(f"no {topic} estimate of the last {self._estimate_period_ns * 1e-9:g} s up to "
                                 f"{horizon * 1e-9:.3f} s within {ESTIMATES_TIMEOUT_S:g} s")
        return self.observer.odometry_samples(topic)

    # ----------------------------------------------------------------- tasks
    def start_pattern(self, pattern: str, args: str = "") -> float:
        """Start a pattern; the sim time of the order. Raises TaskFailed when it is refused."""
        result = self.orders.start(pattern, args)
        if not result.ok:
            raise TaskFailed(f"start {pattern} refused ({result.code}): {result.message}")
        return self.sim_time()

    def _settle_at(self, target: float, what: str, timeout: float, pattern: str) -> None:
        if not self.wait_until(lambda: self.legs_near(target, SETTLED_TOLERANCE_RAD)
                               and self.legs_still(SETTLED_SPEED_RAD_PER_S), timeout):
            raise TaskFailed(f"{what} not reached within {timeout:g} s ({self.describe(pattern)})")

    def stand_up(self, velocity: Optional[float] = None, timeout: float = TASK_TIMEOUT_S) -> float:
        """Stand up (stand_up pattern) and wait until every leg is at 0 and still; the start's sim time."""
        begin = self.start_pattern("stand_up", f"velocity: {velocity}" if velocity is not None else "")
        self._settle_at(0.0, "standing", timeout, "stand_up")
        return begin

    def walk(self, cycles: int, ground_angle: Optional[float] = None, ground_velocity: Optional[float] = None,
             timeout: float = TASK_TIMEOUT_S, args: Optional[str] = None) -> WalkResult:
        """Walk `cycles` tripod cycles with the alternating tripod, then stop (the legs halt);
        args: the whole args text instead of ground_angle and ground_velocity (a gait file's).

        Measured from the gait's first phase (TripodState.FIRST_PHASE) to `cycles` entries of it later."""
        if args is None:
            args = ", ".join(f"{name}: {value}" for name, value in (("ground_angle", ground_angle),
                                                                    ("ground_velocity", ground_velocity))
                             if value is not None)
        begin = self.start_pattern("alternating_tripod", args)
        entries = self.wait_for_state_entries("alternating_tripod", TripodState.FIRST_PHASE, cycles + 1, since=begin, timeout=timeout)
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
        return TurnResult(direction, begin, start, end,
                          unwrap_yaw_change([pose for pose in list(self.observer.poses) if begin <= pose.time <= end.time]))

    def lay_down(self, timeout: float = TASK_TIMEOUT_S, settle_s: float = 0.5) -> float:
        """Lay down (lay_down pattern) and wait until the legs rest at pi, still; the start's sim time."""
        begin = self.start_pattern("lay_down")
        self._settle_at(math.pi, "laying down", timeout, "lay_down")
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
        """Poll predicate until True or timeout [s of wall time]; raises if a process died.

        In lockstep the predicate is looked at on the held tick, then on the next tick that waits
        for this robot (every decision_period_s of sim time) until it holds; period is unused."""
        if self._lockstep is None:
            return self._wait_wall(predicate, timeout, period)
        deadline = time.monotonic() + timeout
        while not predicate():
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                return False
            try:
                self._lockstep.advance(remaining, self._raise_if_dead)
            except TimeoutError:
                self._raise_if_dead()
                return False
        return True

    def _wait_wall(self, predicate: Callable[[], bool], timeout: float, period: float = 0.02) -> bool:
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
        """The latest sim time seen (the held tick in lockstep; else ground truth, else the
        simulation's status) [s]."""
        if self._lockstep is not None and self._lockstep.horizon_ns is not None:
            return self._lockstep.horizon_s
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

    def entries(self, pattern: Optional[str], state: Optional[int] = None,
                since: float = -math.inf) -> list[StateEntry]:
        """A pattern's (None: every pattern's) state entries since a sim time (in lockstep: before
        the held tick, whose own entries may still be on the way). The held tick is compared in
        whole nanoseconds: as floats, an entry stamped at the tick itself comes out below the
        tick's own time in four ticks of ten (252 + 0.07 < 252070000000 * 1e-9), and whether it
        counted would depend on whether it had arrived."""
        horizon_ns = self._lockstep.horizon_ns if self._lockstep is not None else None
        return [entry for entry in list(self.observer.state_entries)
                if (pattern is None or entry.pattern == pattern) and (state is None or entry.state == state)
                and since <= entry.time and (horizon_ns is None or round(entry.time * 1e9) < horizon_ns)]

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
        at_stamp_ns = self._lockstep.horizon_ns if self._lockstep is not None else -1
        response = self.observer.reset_odometry(pose.x, pose.y, pose.yaw, at_stamp_ns)
        if response.ans != ResetOdometry.Response.SUCCESS:
            raise TaskFailed(f"odometry reset refused: {response.message}")
        self.wait_sim_time(ODOMETRY_RESET_SETTLE_S)
        return self.sim_time()

    def odometry_error(self, topic: str, begin: float, end: float) -> TrajectoryError:
        """How far a recorded odometry topic was from the truth between two sim times."""
        poses, _, _ = self.observer.snapshot()
        estimate = [sample for sample in self.estimates(topic) if begin <= sample.time <= end]
        return trajectory_error([pose for pose in poses if begin <= pose.time <= end], estimate)

    def whole_cycles(self, pattern: str, cycles: int, since: float,
                     timeout: float = TASK_TIMEOUT_S) -> tuple[PoseSample, PoseSample, list[PoseSample]]:
        """Ground truth over `cycles` whole gait cycles of a running pattern, walked without a break
        after `since` (sim_records.uninterrupted_cycles: the first cycle, from standing, is left
        out); (first pose, last pose, every pose between). Raises TaskFailed when they do not come."""
        def found() -> tuple[StateEntry, StateEntry] | None:
            entries = self.entries(None, since=since)
            return uninterrupted_cycles(entries, pattern, TripodState.FIRST_PHASE, PHASE_STATES, cycles)

        if not self.wait_until(lambda: found() is not None, timeout):
            raise TaskFailed(f"{cycles} {pattern} cycles without a break not seen within {timeout:g} s "
                             f"({self.describe(pattern)})")
        first, last = found()
        begin, end = self.pose_at(first.time), self.pose_at(last.time)
        return begin, end, [pose for pose in list(self.observer.poses) if begin.time <= pose.time <= end.time]

    def pose_at(self, sim_time: float) -> PoseSample:
        """The ground-truth sample nearest to a sim time. Not in step, a state entry may arrive
        before the ground truth stamped with its time (another stream): the nearest sample is
        chosen once one at or after that time has come (or POSE_ARRIVAL_TIMEOUT_S passed: a paused
        simulation), as a recording of the run would choose it. In step, the data up to the held
        tick are complete already."""
        if self._lockstep is None:
            self._wait_wall(lambda: bool(self.observer.poses) and self.observer.poses[-1].time >= sim_time,
                            POSE_ARRIVAL_TIMEOUT_S, POSE_ARRIVAL_POLL_S)
        poses = list(self.observer.poses)
        if not poses:
            raise RuntimeError("no ground truth received")
        return nearest_pose(poses, sim_time)
