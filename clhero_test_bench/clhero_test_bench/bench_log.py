"""bench_log: the test bench's log (thesis 11.3.1, Fig. 11.16): the robot's and the belt's
velocities, written to a text file as the thesis' log node did.

| topic                          | type                       | what                                     |
| /vrpn_mocap/<robot>/pose (in)  | geometry_msgs/PoseStamped  | the robot's trackable                    |
| /vrpn_mocap/<bench>/pose (in)  | geometry_msgs/PoseStamped  | the bench's trackable                    |
| belt/state (in)                | clhero_msgs/BeltSpeed      | the belt's speed                         |

One line per capture frame: its time, the robot's place on the bench, the robot's speed over
the belt (its place's rate of change plus the belt's speed: what it walks), the belt's speed and
the PID's error. Columns are named, with units, in the header. The file is written as
<log_folder>/<log_name>.txt.partial and renamed to .txt when the node ends, so a .txt is always
whole (docs/test-bench.md "The log"); put log_folder beside the run's MCAP recording.

With `lockstep` (a lockstep simulation, docs/simulation.md) it is a participant a lease ahead, as
the leg odometry is: the simulation never runs more than `lockstep_lease_s` beyond the newest
capture frame it has taken, so no frame is lost however fast the simulation runs or however
loaded the machine is (the pose subscriptions hold several seconds of frames).
"""

from __future__ import annotations

import os
from collections import deque
from pathlib import Path
from typing import Any, Optional, TextIO

from geometry_msgs.msg import PoseStamped
from rclpy.node import Node

from clhero_core.lockstep import stamp_ns_of
from clhero_core.ros.lease_participant import LeaseParticipant
from clhero_core.ros.messages import stamp_seconds
from clhero_core.ros.parameters import parameter_declarer
from clhero_core.ros.qos import MEASUREMENT_QOS
from clhero_core.ros.spinning import NodeGroup, run_node_groups
from clhero_core.ros.topics import BELT_STATE, mocap_pose_topic
from clhero_msgs.msg import BeltSpeed

from .bench_control import tracked_pose
from .centring import CapturePairing, position_on_bench

COLUMNS = ("time_s", "robot_x_m", "robot_y_m", "robot_speed_mps", "belt_speed_mps", "error_m")
HEADER = ("# clhero test bench log (thesis Fig. 11.16): robot_x_m, robot_y_m: the robot on the bench (its "
          "frame); robot_speed_mps: its speed over the belt (d robot_x / dt + belt speed); belt_speed_mps: the "
          "belt's; error_m: robot_x_m - target_x_m\n" + " ".join(COLUMNS) + "\n")


class SpeedOverWindow:
    """A position's rate of change over the last `window_s` of samples [m/s] (a difference over a
    window, not sample to sample: the capture noise over 8 ms would swamp it)."""

    def __init__(self, window_s: float) -> None:
        if not window_s > 0.0:
            raise ValueError(f"a speed window must be positive, got {window_s}")
        self.window_s = window_s
        self._samples: deque[tuple[float, float]] = deque()

    def add(self, stamp: float, position: float) -> Optional[float]:
        """The rate over the window ending at this sample; None until the window has two samples."""
        if self._samples and stamp <= self._samples[-1][0]:
            return None  # a repeated or reordered sample
        self._samples.append((stamp, position))
        while len(self._samples) > 2 and stamp - self._samples[1][0] >= self.window_s:
            self._samples.popleft()
        first_stamp, first_position = self._samples[0]
        return None if stamp == first_stamp else (position - first_position) / (stamp - first_stamp)


class BeltAtCapture:
    """The belt's speed at each capture's time, interpolated between the belt states around it: a
    frame waits until a belt state stamped at or after it has come (then no nearer one can), so the
    log does not depend on which of the two topics is delivered first."""

    def __init__(self) -> None:
        self._previous: Optional[tuple[float, float]] = None  # (stamp, speed) of the last belt state
        self._frames: deque[tuple[float, tuple[float, ...]]] = deque()  # (stamp, the row without the belt)

    def frame(self, stamp: float, row: tuple[float, ...]) -> None:
        self._frames.append((stamp, row))

    def belt(self, stamp: float, speed: float) -> list[tuple[tuple[float, ...], float]]:
        """A belt state: the frames it settles, each with its belt speed."""
        previous, settled = self._previous, []
        while self._frames and self._frames[0][0] <= stamp:
            frame_stamp, row = self._frames.popleft()
            if previous is None or stamp <= previous[0]:
                settled.append((row, speed))
            else:
                share = max(0.0, (frame_stamp - previous[0]) / (stamp - previous[0]))
                settled.append((row, previous[1] + share * (speed - previous[1])))
        self._previous = (stamp, speed)
        return settled

    def rest(self) -> list[tuple[tuple[float, ...], float]]:
        """At the end: the frames no belt state came after, with the last belt speed."""
        speed = self._previous[1] if self._previous is not None else 0.0
        rows = [(row, speed) for _, row in self._frames]
        self._frames.clear()
        return rows


class LogFile:
    """A text file written whole or not at all: lines go to <path>.partial, finish() renames it."""

    def __init__(self, path: Path, header: str) -> None:
        self.path = path
        self.partial = path.with_name(path.name + ".partial")
        path.parent.mkdir(parents=True, exist_ok=True)
        self._file: Optional[TextIO] = open(self.partial, "w", encoding="utf-8")
        self._file.write(header)
        self.lines = 0

    def write(self, values: tuple[float, ...]) -> None:
        self._file.write(" ".join(f"{value:.6f}" for value in values) + "\n")
        self.lines += 1

    def finish(self) -> None:
        if self._file is None:
            return
        self._file.flush()
        os.fsync(self._file.fileno())
        self._file.close()
        self._file = None
        os.replace(self.partial, self.path)


#: The lease's bounds [s of sim time]: over a few capture frames, well under what the pose
#: subscriptions' queues hold (MEASUREMENT_QOS: 500 frames, over 4 s at 120 Hz).
LEASE_MIN_S, LEASE_MAX_S = 0.05, 3.0


class BenchLogNode(Node):
    def __init__(self, **node_arguments: Any) -> None:
        super().__init__("bench_log", **node_arguments)
        declare = parameter_declarer(self)
        robot_tracker = declare("robot_tracker", "clhero", "The robot's trackable (vrpn_mocap tracker name)")
        bench_tracker = declare("bench_tracker", "test_bench", "The bench's trackable: its centre")
        folder = declare("log_folder", "bench_logs", "Where the log goes (beside the run's recording)")
        name = declare("log_name", "bench", "The log's file name, without .txt")
        self.target_x = declare("target_x_m", 0.0, "bench_control's target_x_m, for the error column [m]", -2.0, 2.0)
        window_s = declare("speed_window_s", 0.25, "The robot's speed is its place's change over this long [s]",
                           0.01, 10.0)
        tolerance_s = declare("pairing_tolerance_s", 0.002, "Two trackables' poses this close in time belong to "
                              "one capture frame [s]", 0.0, 0.1)
        lockstep = declare("lockstep", False, "Lockstep simulation: a participant a lease ahead, so that no capture "
                           "frame is lost at any speed and load")
        lease_s = declare("lockstep_lease_s", 1.0, "How far the simulation may run ahead of the newest capture "
                          "frame taken in lockstep [s of sim time]", LEASE_MIN_S, LEASE_MAX_S)
        self._lease = LeaseParticipant(self, lease_s) if lockstep else None
        #: The newest capture of each trackable taken [ns of sim time]: frames are taken up to the older.
        self._taken_ns = {robot_tracker: -1, bench_tracker: -1}
        self.log = LogFile(Path(folder) / f"{name}.txt", HEADER)
        self.pairing = CapturePairing(tolerance_s)
        self.speed = SpeedOverWindow(window_s)
        self.belt_at_capture = BeltAtCapture()
        self.create_subscription(PoseStamped, mocap_pose_topic(robot_tracker),
                                 lambda message: self._frames(self.pairing.robot, message, robot_tracker),
                                 MEASUREMENT_QOS)
        self.create_subscription(PoseStamped, mocap_pose_topic(bench_tracker),
                                 lambda message: self._frames(self.pairing.bench, message, bench_tracker),
                                 MEASUREMENT_QOS)
        self.create_subscription(BeltSpeed, BELT_STATE, self._on_belt, MEASUREMENT_QOS)  # a log loses nothing
        self.get_logger().info(f"bench log: {self.log.path}")

    def _on_belt(self, message: BeltSpeed) -> None:
        self._write(self.belt_at_capture.belt(stamp_seconds(message.header.stamp), message.speed))

    def _write(self, rows: list[tuple[tuple[float, ...], float]]) -> None:
        for (stamp, x, y, rate), belt_speed in rows:
            self.log.write((stamp, x, y, rate + belt_speed, belt_speed, x - self.target_x))

    def _frames(self, pair, message: PoseStamped, tracker: str) -> None:
        try:
            pose = tracked_pose(message)
        except ValueError as error:
            self.get_logger().warning(f"a refused pose is not logged: {error}", throttle_duration_sec=1.0)
            return
        for robot, bench in pair(pose):
            x, y, _ = position_on_bench(robot, bench)
            rate = self.speed.add(robot.stamp, x)
            if rate is not None:
                self.belt_at_capture.frame(robot.stamp, (robot.stamp, x, y, rate))
        if self._lease is not None:  # the frames up to both trackables' newest are taken
            self._taken_ns[tracker] = stamp_ns_of(pose.stamp)
            self._lease.done(min(self._taken_ns.values()))

    def finish(self) -> None:
        if self._lease is not None:
            self._lease.leave()
        self._write(self.belt_at_capture.rest())
        self.log.finish()
        self.get_logger().info(f"bench log: {self.log.lines} lines in {self.log.path}")


def build(groups: list[NodeGroup], **node_arguments: Any) -> None:
    node = BenchLogNode(**node_arguments)
    groups.append(NodeGroup([node], stop=node.finish))


def main(args=None) -> None:
    run_node_groups(build, args)
