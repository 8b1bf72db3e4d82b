"""sim_control_interface node: the CLHeRo in MuJoCo behind `legs_command` / `legs_state`.

The actuator interface of the simulation (thesis 6.9, in place of Gazebo). A thread of its own
steps the physics (simulation.py) at `real_time_factor` (0 = as fast as possible) and publishes:

| topic                 | type                        | rate (sim time)          |
|-----------------------|-----------------------------|--------------------------|
| /clock                | rosgraph_msgs/Clock         | clock_rate_hz            |
| legs_state            | clhero_msgs/LegState        | legs_state_rate_hz       |
| joint_states          | sensor_msgs/JointState      | joint_state_rate_hz      |
| ground_truth/odom     | nav_msgs/Odometry           | ground_truth_rate_hz     |
| imu                   | sensor_msgs/Imu             | imu_rate_hz              |
| scan                  | sensor_msgs/LaserScan       | scan_rate_hz             |
| ~/status              | clhero_msgs/SimulationStatus| status_rate_hz (wall)    |

Like every actuator interface it halts every leg when `legs_command` has been silent for
`command_timeout_s` (of sim time: a paused simulation does not trip it) and drops commands whose
arrays do not hold six values. When the patterns' leg states (legs_state_com) lag more than
`max_relay_lag_s` of sim time behind, the physics waits for them (simulation.RelayThrottle).

With `lockstep` (docs/simulation.md "Lockstep") the physics waits at every tick (a legs_state on
the `lockstep_rate_hz` grid) for the command interface's answer, the tick's legs_command stamped
with the tick, which acts `command_delay_s` later: the same orders give the same run at any speed
and load. The physics waits at the tick itself, so that whatever a script in step asks of it
while it holds the tick is served at the tick's time. Until the first answer the waiting tick's
outputs are published again now and then (for the nodes that matched after them). A tick may wait
as long as a participant needs (a script deciding): the command interface announces it again on
`lockstep_tick` while it waits. One unanswered for `lockstep_timeout_s` of wall time with no such
word (a command interface that died or hangs) halts the legs, says so (log, ~/status) and lets the
simulation run free until the answers come back.

Services (under the node's name): ~/pause (std_srvs/SetBool), ~/step (StepSimulation, while
paused), ~/reset (std_srvs/Trigger: the robot back to its initial pose at the origin; sim time
runs on, so that no node sees time go backwards), ~/set_pose (SetRobotPose). Optional: a live viewer
(`viewer`), offscreen PNG frames every `render_period_s` of sim time into `render_folder`, and an
animated GIF of them (`render_video_file`) written when the node shuts down.

One concept: the node around one running simulation. Its physics thread, publishers and services
share that simulation's state and schedule; the parameters are sim_parameters.py's, the physics
simulation.py's.
"""

from __future__ import annotations

import math
import queue
import threading
import time
from array import array
from pathlib import Path
from typing import Any, Callable, Optional

import numpy as np
from builtin_interfaces.msg import Time as TimeMessage
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState, LaserScan
from std_srvs.srv import SetBool, Trigger

from clhero_core.actuator import LegStateSample
from clhero_core.leg_commands import LegCommandSet
from clhero_core.lockstep import on_tick_grid, stamp_ns_of, tick_period_ns
from clhero_core.robot_geometry import JOINT_STATE_NAMES, NUMBER_OF_LEGS
from clhero_core.ros.actuator_node import ActuatorNodeShell
from clhero_core.ros.messages import header_stamp_ns, set_stamp_ns, stamp_ns
from clhero_core.ros.qos import LOCKSTEP_QOS, MEASUREMENT_HISTORY_QOS, MEASUREMENT_QOS, STATE_QOS
from clhero_core.ros.spinning import THREAD_JOIN_TIMEOUT_S, process_failure, run_node_main, steady_clock
from clhero_core.ros.topics import LEGS_COMMAND, LEGS_ODOM, LEGS_STATE_COM, LOCKSTEP_TICK, SCAN
from clhero_core.threads import start_guarded
from clhero_msgs.msg import LegState, LockstepTick, SimulationStatus
from clhero_msgs.srv import SetRobotPose, StepSimulation

from .laser import SimulatedLaser
from .rendering import FrameRecorder
from .sim_bench import SimulatedBench
from .sim_parameters import declare_parameters
from .simulation import CommandDelayLine, OutputSchedule, RealTimePacer, RelayThrottle, RobotSimulation
from .terrain import parse_world

GROUND_TRUTH_TOPIC = "ground_truth/odom"
JOINT_STATES_TOPIC = "joint_states"
IMU_TOPIC = "imu"
SCAN_TOPIC = SCAN
#: How long the physics waits at its start for an expected scan listener [s of wall time], and how
#: often it looks.
LISTENER_START_TIMEOUT_S, LISTENER_POLL_S = 60.0, 0.01
#: Most steps one ~/step call may ask for (10 s at 1 ms).
MAX_STEPS_PER_CALL = 10000
#: When the simulation falls this far behind its real-time schedule it stops trying to catch up [s].
MAX_SCHEDULE_LAG_S = 0.1
#: How long a service waits for the simulation thread [s].
REQUEST_TIMEOUT_S = 30.0
#: How often a simulation held back for the relay looks again [s of wall time].
THROTTLE_POLL_S = 0.0002
#: How often a paused simulation looks for requests [s].
PAUSED_POLL_S = 0.05
#: How often a lockstep tick waiting for its answer looks at the services' requests [s of wall time].
ANSWER_POLL_S = 0.02
#: How often a simulation that waits for its first answer says so [s of wall time].
FIRST_ANSWER_NOTICE_PERIOD_S = 10.0
#: Live viewer refresh period [s of wall time].
VIEWER_SYNC_PERIOD_S = 1.0 / 60.0


def _set_stamp(stamp: TimeMessage, seconds: float) -> TimeMessage:
    set_stamp_ns(stamp, stamp_ns_of(seconds))
    return stamp


def _stamp(seconds: float) -> TimeMessage:
    return _set_stamp(TimeMessage(), seconds)


class SimControlInterfaceNode(Node):
    """Owns the MuJoCo simulation; translates leg commands, publishes state, serves the sim services."""

    def __init__(self, actuator_interface: bool = True, **node_kwargs: Any) -> None:
        """actuator_interface False: the drives are commanded by another path (hardware in the
        loop: emulated EPOS drives on CAN); no legs_command in, no legs_state out, no relay throttle."""
        super().__init__("sim_control_interface", **node_kwargs)
        settings = declare_parameters(self)
        self._actuator_interface = actuator_interface
        self._frame_id, self._base_frame = settings.frame_id, settings.base_frame
        self._viewer_enabled, self._video_file = settings.viewer, settings.video_file
        try:
            world = parse_world(settings.world)
        except ValueError as error:
            self.get_logger().fatal(f"parameter world: {error}")
            raise SystemExit(f"sim_control_interface: parameter world: {error}") from None
        self.simulation = RobotSimulation(settings.model, settings.drive, settings.initial_pose,
                                          settings.control_period, settings.command_timeout, world)
        self._pacer = RealTimePacer(settings.real_time_factor, MAX_SCHEDULE_LAG_S)
        lockstep = settings.lockstep
        self._lockstep = lockstep.enabled and actuator_interface  # hardware in the loop runs on wall time
        self._lockstep_settings = lockstep
        self._throttle = RelayThrottle(settings.max_relay_lag if actuator_interface and not self._lockstep else 0.0)
        self._tick_period_ns = tick_period_ns(lockstep.rate_hz)
        legs_state_rate = settings.rates["legs_state"]
        if self._lockstep and (legs_state_rate <= 0.0
                               or self._tick_period_ns % tick_period_ns(legs_state_rate) != 0
                               or tick_period_ns(legs_state_rate) % stamp_ns_of(settings.control_period) != 0):
            problem = (f"lockstep_rate_hz {lockstep.rate_hz:g} needs a legs_state on every tick: legs_state_rate_hz "
                       f"({legs_state_rate:g}) a whole multiple of it, and a whole number of control periods "
                       f"({settings.control_period:g} s) per legs_state")
            self.get_logger().fatal(problem)
            raise SystemExit(f"sim_control_interface: {problem}")
        self._delay_line = CommandDelayLine(stamp_ns_of(lockstep.command_delay_s))
        self._answer_condition = threading.Condition()
        self._lockstep_ticks = 0
        self._owed_tick_ns: Optional[int] = None  # the tick whose answer the physics waits for next
        self._lockstep_wait_s = 0.0
        self._lockstep_fault = ""
        self._running_free = False  # lockstep given up on until the answers come back
        #: (tick [ns], CLOCK_MONOTONIC [s]) of the command interface's latest announcement of the
        #: tick it holds for its participants: it lives, so the wait for its answer goes on.
        self._tick_announced = (-1, 0.0)

        # Everything that changes the simulation runs on its thread: services queue requests.
        self._requests: queue.Queue = queue.Queue()
        # (sequence number, message, arrival time), replaced whole by the executor thread (one reference
        # assignment is atomic) and never cleared by the physics thread, which remembers the last
        # sequence number it took: a command arriving while it takes one is never lost.
        self._latest_command: Optional[tuple[int, LegCommandSet, Any, float]] = None
        self._taken_sequence = 0
        self._commands_applied = 0
        self._reported_timeouts = 0
        self._last_command_stamp = TimeMessage()
        self._last_command_monotonic = 0.0
        self._last_command_received = 0.0
        self._paused = bool(settings.start_paused)
        self._running = True
        self._legs_state_count = 0
        self._rtf_window = (time.monotonic(), 0.0)
        self._measured_rtf = 0.0
        self._schedules = {name: OutputSchedule(rate) for name, rate in settings.rates.items()}
        self._published: set[str] = set()  # the streams published at least once (a repeat sends their last)
        self._skipped: set[str] = set()  # optional streams due at this sim time that nobody listened to
        self._recorder = (FrameRecorder(Path(settings.render_folder), settings.render_period, settings.render_size,
                                        settings.render_view)
                          if settings.render_folder else None)
        self._clock_message = Clock()
        self._joint_state_message = JointState(name=list(JOINT_STATE_NAMES))
        self._odometry_message = Odometry(child_frame_id=self._base_frame)
        self._odometry_message.header.frame_id = self._frame_id
        self._imu_message = Imu()
        self._imu_message.header.frame_id = self._base_frame
        self._laser = SimulatedLaser(self.simulation.model, settings.laser)
        laser = settings.laser
        self._scan_message = LaserScan(angle_min=laser.angle_min_rad, angle_max=laser.angle_max_rad,
                                       angle_increment=laser.angle_increment_rad,
                                       time_increment=laser.time_increment_s, scan_time=laser.scan_period_s,
                                       range_min=laser.range_min_m, range_max=laser.range_max_m)
        self._scan_message.header.frame_id = settings.laser_frame
        self._scan_listeners_expected = [name for name in settings.scan_listeners_expected if name]

        self._clock_pub = self.create_publisher(Clock, "/clock", 10)
        # The simulation is its own back end: commands wait in _latest_command for the physics
        # thread, whose watchdog runs in sim-time steps (simulation.py).
        self._shell = ActuatorNodeShell(self, self, watchdog_rate_hz=None) if actuator_interface else None
        self._joint_pub = self.create_publisher(JointState, JOINT_STATES_TOPIC, 10)
        self._truth_pub = self.create_publisher(Odometry, GROUND_TRUTH_TOPIC, MEASUREMENT_QOS)
        self._imu_pub = self.create_publisher(Imu, IMU_TOPIC, 10)
        self._scan_pub = self.create_publisher(LaserScan, SCAN_TOPIC, MEASUREMENT_HISTORY_QOS)
        #: The streams published only while someone listens: name -> (publisher, how to publish one
        #: at a sim time, the message it refills).
        self._optional_streams = {
            "joint_state": (self._joint_pub, self._publish_joint_state, self._joint_state_message),
            "ground_truth": (self._truth_pub, self._publish_ground_truth, self._odometry_message),
            "imu": (self._imu_pub, self._publish_imu, self._imu_message),
            "scan": (self._scan_pub, self._publish_scan, self._scan_message)}
        self._status_pub = self.create_publisher(SimulationStatus, "~/status", 10)
        self._bench = SimulatedBench(self, self.simulation, settings.bench, self._lockstep)
        if self._lockstep:
            self.create_subscription(LockstepTick, LOCKSTEP_TICK, self._on_tick_announced, LOCKSTEP_QOS)
        if self._throttle.enabled:  # raw: only the stamp is read, from the CDR bytes
            self.create_subscription(LegState, LEGS_STATE_COM, self._on_relayed_state, STATE_QOS, raw=True)
        self.create_service(SetBool, "~/pause", self._on_pause)
        self.create_service(StepSimulation, "~/step", self._on_step)
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(SetRobotPose, "~/set_pose", self._on_set_pose)
        self.create_timer(1.0 / settings.status_rate, self._publish_status, clock=steady_clock())
        # Its death ends the process (clhero_core.threads): /clock and every node on sim time would
        # freeze behind a node that still answers.
        self._thread = start_guarded(self._run, "mujoco", process_failure(self))

    # ================================================================= ROS callbacks
    def command(self, command: LegCommandSet) -> bool:
        """A legs_command (ActuatorBackEnd), for the physics thread to take at its next control period
        (in lockstep: the answer to the tick its stamp names)."""
        previous = self._latest_command
        sequence = previous[0] + 1 if previous is not None else 1
        with self._answer_condition:
            self._latest_command = (sequence, command, self._shell.latest_stamp, self._shell.latest_received)
            self._answer_condition.notify_all()
        return True

    def _on_tick_announced(self, message: LockstepTick) -> None:
        """The command interface holds a tick for a participant (a script deciding): it lives."""
        self._tick_announced = (stamp_ns(message.header.stamp), time.monotonic())

    def halt(self) -> None:
        self.command(LegCommandSet.halt(default_profile=True))

    def leg_state(self) -> LegStateSample:
        return self.simulation.leg_state()

    def _on_relayed_state(self, raw: bytes) -> None:
        stamp_ns = header_stamp_ns(raw)
        if stamp_ns is not None:
            self._throttle.relayed(stamp_ns * 1e-9, time.monotonic())

    def _submit(self, request: Callable[[], str]) -> tuple[bool, str]:
        """Run request() on the simulation thread; (True, its text) or (False, the error)."""
        done, outcome = threading.Event(), {}

        def run() -> None:
            try:
                outcome["text"] = request()
            except ValueError as error:
                outcome["error"] = str(error)
            done.set()

        self._requests.put(run)
        if not done.wait(REQUEST_TIMEOUT_S):
            return False, f"the simulation thread did not answer within {REQUEST_TIMEOUT_S:g} s"
        return ("error" not in outcome), outcome.get("text", outcome.get("error", ""))

    def _on_pause(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        def pause() -> str:
            self._paused = bool(request.data)
            return f"{'paused' if self._paused else 'running'} at t = {self.simulation.time:.3f} s"

        response.success, response.message = self._submit(pause)
        return response

    def _on_step(self, request: StepSimulation.Request,
                 response: StepSimulation.Response) -> StepSimulation.Response:
        def step() -> str:
            if not self._paused:
                raise ValueError("pause the simulation first")
            if not 0 < request.steps <= MAX_STEPS_PER_CALL:
                raise ValueError(f"steps must be in 1..{MAX_STEPS_PER_CALL}")
            for _ in range(request.steps):
                self._apply_latest_command()
                self.simulation.step(1)
                self._report_command_timeouts()
                self._publish_outputs()
            return f"stepped {request.steps}"

        ok, response.message = self._submit(step)
        response.ans = StepSimulation.Response.SUCCESS if ok else StepSimulation.Response.REFUSED
        response.sim_time = self.simulation.time
        return response

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        def reset() -> str:
            self.simulation.reset_world()  # re-sends of the latched command stay ignored: only new ones act
            return f"robot reset to the {self.simulation.initial_pose} pose at the origin (time runs on)"

        response.success, response.message = self._submit(reset)
        return response

    def _on_set_pose(self, request: SetRobotPose.Request,
                     response: SetRobotPose.Response) -> SetRobotPose.Response:
        legs = list(request.leg_positions) or None
        z = None if math.isnan(request.z) else request.z

        def set_pose() -> str:
            self.simulation.set_pose(request.x, request.y, request.yaw, legs, z)
            return "pose set"

        ok, response.message = self._submit(set_pose)
        response.ans = SetRobotPose.Response.SUCCESS if ok else SetRobotPose.Response.INVALID_POSE
        return response

    def set_real_time_factor(self, factor: float) -> None:
        """real_time_factor set at run time (the pacer is read by the simulation thread; the schedule
        starts again from now, so a change does not try to catch up or wait out the past)."""
        self._pacer.real_time_factor = float(factor)
        self._anchor_schedule()

    # ================================================================= simulation thread
    def _anchor_schedule(self) -> None:
        self._pacer.anchor(time.monotonic(), self.simulation.time)

    def _run(self) -> None:
        viewer = self._open_viewer()
        last_viewer_sync = 0.0
        self._wait_for_the_scan_listeners()
        self._anchor_schedule()
        self._publish_outputs(everything=True)
        try:
            while self._running and self.context.ok():
                self._serve_requests(wait=self._paused)
                if self._paused:
                    self._anchor_schedule()
                else:
                    in_step = self._lockstep and not self._running_free
                    if in_step:
                        self._settle_owed_answer()
                    else:
                        self._hold_back_for_the_relay()
                    self._step_the_bench()
                    if self._paused:  # by a request served while waiting: paused means not one step more
                        continue
                    if in_step:
                        self._apply_due_command()
                    else:
                        self._apply_latest_command()
                    self.simulation.step(self.simulation.control_steps)
                    self._report_command_timeouts()
                    if self._publish_outputs() and self._lockstep:
                        self._owe_answer()
                if viewer is not None and time.monotonic() - last_viewer_sync > VIEWER_SYNC_PERIOD_S:
                    if viewer.is_running():
                        viewer.sync()
                        last_viewer_sync = time.monotonic()
                    else:
                        viewer = None
                ahead = 0.0 if self._paused else self._pacer.sleep_needed(time.monotonic(), self.simulation.time)
                if ahead > 0.0:  # never sleep(0): it would hand the GIL away at every step for nothing
                    time.sleep(ahead)
        except Exception:
            if self._running and self.context.ok():  # not a normal shutdown (context gone mid-publish)
                raise  # to start_guarded: the process ends, naming this thread
        finally:
            if viewer is not None:
                viewer.close()
            if self._recorder is not None:
                self._recorder.close()  # on this thread: the renderer's GL context belongs to it
            self._serve_requests(wait=False)

    def _wait_for_the_scan_listeners(self) -> None:
        """In lockstep with scan listeners expected (scan_listeners_expected): before the first
        step, until each of them subscribes to scan and to the leg odometry and the scan's publisher
        has matched a subscription (a scan nobody listens to is not cast). Wall time, before the
        simulation starts: the graph, not the simulation; the node's requests are served meanwhile."""
        names = self._scan_listeners_expected
        if not names or not self._lockstep:
            return
        topics = [self._scan_pub.topic_name, self.resolve_topic_name(LEGS_ODOM)]

        def missing() -> list[str]:
            if not self._scan_pub.get_subscription_count():
                return list(names)
            return [name for name in names if not all(
                any(info.node_name == name for info in self.get_subscriptions_info_by_topic(topic)) for topic in topics)]

        deadline = time.monotonic() + LISTENER_START_TIMEOUT_S
        while self._running and self.context.ok() and missing():
            if time.monotonic() > deadline:
                self.get_logger().warning(f"{', '.join(missing())} not listening to {' and '.join(topics)} after "
                                          f"{LISTENER_START_TIMEOUT_S:g} s: their scans start when they do")
                return
            self._serve_requests(wait=False)
            time.sleep(LISTENER_POLL_S)
        self.get_logger().info(f"lockstep: {', '.join(names)} listening to {' and '.join(topics)}")

    def _step_the_bench(self) -> None:
        """The test bench's belt before the next control period (sim_bench.py)."""
        simulation = self.simulation
        self._bench.before_step(simulation.time + simulation.control_steps * simulation.timestep,
                                self._lockstep_settings.timeout_s, lambda: self._running and self.context.ok(),
                                self._lockstep and not self._running_free, lambda: self._serve_requests(wait=False))

    def _serve_requests(self, wait: bool) -> None:
        if not wait and self._requests.empty():
            return
        try:
            request = self._requests.get(timeout=PAUSED_POLL_S) if wait else self._requests.get_nowait()
        except queue.Empty:
            return
        request()
        while True:
            try:
                self._requests.get_nowait()()
            except queue.Empty:
                return

    def _apply_latest_command(self) -> None:
        latest = self._latest_command
        if latest is None or latest[0] == self._taken_sequence:
            return
        self._taken_sequence, command, stamp, received = latest
        if self.simulation.take_command(command):  # not a re-send of the command being executed
            self._commands_applied += 1
            self._last_command_stamp = stamp
            self._last_command_received = received
            self._last_command_monotonic = time.monotonic()

    # ----------------------------------------------------------------- lockstep
    def _answer_stamp_ns(self) -> int:
        """The stamp of the newest legs_command [ns] (-1 when none came)."""
        latest = self._latest_command
        if latest is None or latest[2] is None:
            return -1
        return stamp_ns(latest[2])

    def _owe_answer(self) -> None:
        """A legs_state just went out: if it is a tick, its answer is owed (_settle_owed_answer)."""
        tick_ns = stamp_ns_of(self.simulation.time)
        if not on_tick_grid(tick_ns, self._tick_period_ns):
            return
        if self._running_free:
            if self._answer_stamp_ns() < tick_ns - self._tick_period_ns:
                return  # still unanswered: keep running free (the legs are halted)
            self._running_free = False
            self.get_logger().info(f"lockstep: the command interface answers again at tick {tick_ns * 1e-9:.3f} s")
        self._owed_tick_ns = tick_ns
        if self._lockstep_ticks == 0:  # the first: waited for here, its outputs repeated as they were
            self._await_answer(tick_ns)

    def _settle_owed_answer(self) -> None:
        """Before the next control period: wait for the owed answer. The physics waits at the
        tick itself, not a step further: every request a script in step makes while it holds the
        tick (a pose set, the leg odometry reset on the tick's state) is served at the tick's own
        time and before any later output, so it has the same effect on every run."""
        owed = self._owed_tick_ns
        if owed is not None:
            self._await_answer(owed)

    def _await_answer(self, tick_ns: int) -> None:
        """Wait until the command interface answers the tick (its legs_command stamped with it),
        serving the services meanwhile; see the module's docstring."""
        self._owed_tick_ns = None
        settings = self._lockstep_settings
        first = self._lockstep_ticks == 0
        started = time.monotonic()
        next_repeat = started + settings.repeat_period_s
        next_notice = started + FIRST_ANSWER_NOTICE_PERIOD_S
        while self._running and self.context.ok():
            with self._answer_condition:
                if self._answer_stamp_ns() < tick_ns:
                    self._answer_condition.wait(ANSWER_POLL_S)
            if self._answer_stamp_ns() >= tick_ns:
                self._delay_line.put(tick_ns, self._latest_command[1])
                self._lockstep_ticks += 1
                break
            self._serve_requests(wait=False)
            now = time.monotonic()
            if first:  # nothing answered yet: repeat the tick for nodes that matched after it
                if now >= next_repeat:
                    self._republish_outputs()
                    next_repeat = now + settings.repeat_period_s
                if now >= next_notice:
                    self.get_logger().warning(f"lockstep: waiting for the command interface to answer tick "
                                              f"{tick_ns * 1e-9:.3f} s (is it running, with lockstep on?)")
                    next_notice = now + FIRST_ANSWER_NOTICE_PERIOD_S
            elif now - self._heard_waiting_since(tick_ns, started) > settings.timeout_s:
                self._give_up_lockstep(tick_ns)
                break
        self._lockstep_wait_s += time.monotonic() - started
        self._anchor_schedule()  # a real-time schedule does not try to catch the wait up

    def _heard_waiting_since(self, tick_ns: int, started: float) -> float:
        """Since when the wait for the tick's answer counts [s of CLOCK_MONOTONIC]: the command
        interface's latest announcement that it holds this tick for a participant that lives
        (it re-announces it while it waits: lockstep.ANNOUNCE_PERIOD_S), else the wait's start."""
        announced_ns, announced_at = self._tick_announced
        return max(started, announced_at) if announced_ns == tick_ns else started

    def _give_up_lockstep(self, tick_ns: int) -> None:
        self._lockstep_fault = (f"the command interface did not answer tick {tick_ns * 1e-9:.3f} s within "
                                f"{self._lockstep_settings.timeout_s:g} s of wall time: every leg halted, the "
                                "simulation runs free until it answers again")
        self.get_logger().error(f"lockstep: {self._lockstep_fault}")
        self._delay_line.clear()
        self.simulation.take_command(LegCommandSet.halt(default_profile=True))
        self._taken_sequence = self._latest_command[0] if self._latest_command is not None else 0
        self._running_free = True

    def _apply_due_command(self) -> None:
        command = self._delay_line.due(stamp_ns_of(self.simulation.time))
        if command is None:
            return
        latest = self._latest_command
        self._taken_sequence = latest[0] if latest is not None else 0
        if self.simulation.take_command(command):
            self._commands_applied += 1
            self._last_command_stamp = latest[2] if latest is not None else TimeMessage()
            self._last_command_received = latest[3] if latest is not None else 0.0
            self._last_command_monotonic = time.monotonic()

    def _hold_back_for_the_relay(self) -> None:
        """Wait while the patterns' leg states lag too far behind (RelayThrottle)."""
        before = time.monotonic()
        if not self._throttle.must_wait(self.simulation.time, before):
            return
        while self._running and self._throttle.must_wait(self.simulation.time, before):
            time.sleep(THROTTLE_POLL_S)
            now = time.monotonic()
            self._throttle.waited_s += now - before  # counted as it goes: the status shows a long wait
            before = now
        self._anchor_schedule()  # a real-time schedule does not try to catch the wait up

    def _report_command_timeouts(self) -> None:
        timeouts = self.simulation.command_timeouts
        if timeouts != self._reported_timeouts:
            self._reported_timeouts = timeouts
            self.get_logger().warning(
                f"no {LEGS_COMMAND} for {self.simulation.command_watchdog.timeout:g} s of sim time: every leg "
                f"halted (command timeout {timeouts}); the next command is obeyed")

    def _publish_outputs(self, everything: bool = False) -> bool:
        """Publish what is due at this sim time (everything: the optional streams too, listened to
        or not: the first outputs, which a lockstep simulation repeats until its first answer);
        True when a legs_state went out."""
        sim_time = self.simulation.time
        schedules = self._schedules

        def due(name: str) -> bool:
            return schedules[name].due(sim_time)

        self._skipped.clear()

        if due("clock"):
            _set_stamp(self._clock_message.clock, sim_time)
            self._clock_pub.publish(self._clock_message)
            self._published.add("clock")
        legs_state = due("legs_state") and self._actuator_interface
        if legs_state:
            self._publish_legs_state(sim_time)
        # The optional streams are built only when someone listens (a message no one reads costs
        # the physics thread as much as one that is read).
        for name, (publisher, publish, _) in self._optional_streams.items():
            if due(name):
                if everything or publisher.get_subscription_count():
                    publish(sim_time)
                else:
                    self._skipped.add(name)
        if self._bench.active:
            self._bench.publish(sim_time)
        if self._recorder is not None:
            self._recorder.maybe_record(self.simulation)
        return legs_state

    def _republish_outputs(self) -> None:
        """Every stream's last message again, as it was (stamp and payload), and those due at this
        tick that nobody listened to then: a lockstep tick that nobody answered yet, for the nodes
        that matched after the messages went out."""
        streams = self._optional_streams
        for name in sorted(self._skipped):
            streams[name][1](self.simulation.time)
        self._skipped.clear()
        if "clock" in self._published:
            self._clock_pub.publish(self._clock_message)
        if "legs_state" in self._published:
            self._shell.republish()
        for name, (publisher, _, message) in streams.items():
            if name in self._published:
                publisher.publish(message)

    # Messages are built once and refilled: constructing an Odometry costs more than publishing it.
    def _publish_legs_state(self, sim_time: float) -> None:
        self._shell.publish(self.simulation.leg_state(), int(round(sim_time * 1e9)))
        self._legs_state_count += 1
        self._published.add("legs_state")

    def _publish_joint_state(self, sim_time: float) -> None:
        simulation, message = self.simulation, self._joint_state_message
        message.position = array("d", np.concatenate((simulation.leg_joint_angles(), simulation.leg_compressions())))
        message.velocity = array("d", np.concatenate((simulation.leg_velocities(), simulation.leg_compression_rates())))
        message.effort = array("d", np.concatenate((simulation.leg_efforts(), np.zeros(NUMBER_OF_LEGS))))
        message.header.stamp = _stamp(sim_time)
        self._joint_pub.publish(message)
        self._published.add("joint_state")

    def _publish_ground_truth(self, sim_time: float) -> None:
        base, message = self.simulation.base_state(), self._odometry_message
        message.header.stamp = _stamp(sim_time)
        pose = message.pose.pose
        pose.position.x, pose.position.y, pose.position.z = base.position
        pose.orientation.w, pose.orientation.x, pose.orientation.y, pose.orientation.z = base.orientation
        twist = message.twist.twist
        twist.linear.x, twist.linear.y, twist.linear.z = base.linear_velocity
        twist.angular.x, twist.angular.y, twist.angular.z = base.angular_velocity
        self._truth_pub.publish(message)
        self._published.add("ground_truth")

    def _publish_imu(self, sim_time: float) -> None:
        reading, message = self.simulation.imu(), self._imu_message
        message.header.stamp = _stamp(sim_time)
        orientation = message.orientation
        orientation.w, orientation.x, orientation.y, orientation.z = reading.orientation
        message.angular_velocity.x, message.angular_velocity.y, message.angular_velocity.z = reading.angular_velocity
        acceleration = message.linear_acceleration
        acceleration.x, acceleration.y, acceleration.z = reading.linear_acceleration
        self._imu_pub.publish(message)
        self._published.add("imu")

    def _publish_scan(self, sim_time: float) -> None:
        message = self._scan_message
        message.header.stamp = _stamp(sim_time)
        message.ranges = array("f", self._laser.scan(self.simulation.data, stamp_ns_of(sim_time)).tobytes())
        self._scan_pub.publish(message)
        self._published.add("scan")

    def _publish_status(self) -> None:
        now = time.monotonic()
        sim_time = self.simulation.time
        wall_start, sim_start = self._rtf_window
        if now > wall_start:
            self._measured_rtf = max(0.0, (sim_time - sim_start) / (now - wall_start))
        self._rtf_window = (now, sim_time)
        message = SimulationStatus(sim_time=sim_time, real_time_factor=self._measured_rtf,
                                   target_real_time_factor=float(self._pacer.real_time_factor), paused=self._paused,
                                   physics_steps=int(round(sim_time / self.simulation.timestep)),
                                   last_command_stamp=self._last_command_stamp,
                                   last_command_received_monotonic_s=self._last_command_received,
                                   last_command_applied_monotonic_s=self._last_command_monotonic,
                                   commands_applied=self._commands_applied,
                                   command_timeouts=self.simulation.command_timeouts,
                                   relay_wait_wall_s=self._throttle.waited_s,
                                   legs_state_count=self._legs_state_count, lockstep=self._lockstep,
                                   lockstep_wait_wall_s=self._lockstep_wait_s, lockstep_ticks=self._lockstep_ticks,
                                   lockstep_fault=self._lockstep_fault)
        message.header.stamp = _stamp(sim_time)
        self._status_pub.publish(message)

    def _open_viewer(self):
        if not self._viewer_enabled:
            return None
        try:
            import mujoco.viewer

            return mujoco.viewer.launch_passive(self.simulation.model, self.simulation.data)
        except Exception as error:  # no display, no GL: run headless
            self.get_logger().error(f"viewer unavailable ({type(error).__name__}: {error}); running headless")
            return None

    # ================================================================= shutdown
    def destroy_node(self) -> None:
        self._running = False
        self._thread.join(timeout=THREAD_JOIN_TIMEOUT_S)
        if self._recorder is not None:
            if self._video_file:
                written = self._recorder.write_gif(Path(self._video_file))
                if written:
                    self.get_logger().info(f"wrote {written}")
        super().destroy_node()


def main(args: Optional[list[str]] = None) -> None:
    run_node_main(SimControlInterfaceNode, args)


if __name__ == "__main__":
    main()
