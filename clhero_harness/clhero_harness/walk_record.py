"""The main job's run as data: what walk_report measures from (the simulation's ground truth,
the leg states, the leg odometry's estimates) and its task events (which task ran when, what the
walk counted), taken from the live observer or from a recording of the run.

The events go out on `walk_report/events` while the run goes on (std_msgs/String, one JSON object
each, latched), so the run's recording holds them beside the messages: `walk_report --from`
measures the same steps again from the recorded messages.
"""

from __future__ import annotations

import bisect
import json
from dataclasses import dataclass, field, replace
from typing import Any, Optional

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from clhero_core.recording.reader import Recording
from clhero_core.ros.messages import has_six_legs, stamp_seconds
from clhero_core.ros.recorded import decoded_on

from .sim_records import LegSample, PoseSample, pose_from_odometry

EVENTS_TOPIC = "walk_report/events"
EVENTS_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
GROUND_TRUTH_TOPIC = "/ground_truth/odom"
LEGS_STATE_TOPIC = "/legs_state"


@dataclass
class WalkRun:
    """Samples (sim time) and task events of one run of the main job."""

    poses: list[PoseSample]
    legs: list[LegSample]
    estimates: dict[str, list[PoseSample]]  # odometry topic -> samples
    events: list[dict[str, Any]] = field(default_factory=list)

    def event(self, kind: str) -> dict[str, Any]:
        found = [event for event in self.events if event.get("event") == kind]
        if not found:
            raise LookupError(f"the run has no {kind!r} event (events: "
                              f"{', '.join(sorted({event.get('event', '?') for event in self.events})) or 'none'})")
        return found[-1]

    def tasks(self) -> list[tuple[str, float, float]]:
        """(task, begin, end) in order."""
        return [(event["name"], event["begin"], event["end"]) for event in self.events if event.get("event") == "task"]

    def pose_at(self, sim_time: float) -> PoseSample:
        """The ground-truth sample nearest to a sim time."""
        if not self.poses:
            raise LookupError("no ground truth in the run")
        return min(self.poses, key=lambda sample: abs(sample.time - sim_time))

    def poses_between(self, begin: float, end: float) -> list[PoseSample]:
        return [pose for pose in self.poses if begin <= pose.time <= end]


class EventLog:
    """The live run's events: kept here and published on EVENTS_TOPIC for the recording."""

    def __init__(self, node) -> None:
        self.events: list[dict[str, Any]] = []
        self._publisher = node.create_publisher(String, EVENTS_TOPIC, EVENTS_QOS)

    def add(self, kind: str, **values: Any) -> None:
        event = {"event": kind, **values}
        self.events.append(event)
        self._publisher.publish(String(data=json.dumps(event)))


class WallToSimTime:
    """Wall-clock stamps (hardware in the loop) as sim time, from the recorded ground truth's
    reception times: as the live observer turns them (sim_observer.SimObserver.sim_time_of)."""

    def __init__(self, recording: Recording) -> None:
        self._pairs = [(record.log_time_ns * 1e-9, stamp_seconds(message.header.stamp))
                       for record, message in decoded_on(recording, GROUND_TRUTH_TOPIC)]

        self._walls = [wall for wall, _ in self._pairs]

    def sim_time(self, log_time_ns: int, stamp_s: float) -> Optional[float]:
        """None before the first ground truth (as the observer drops them)."""
        index = bisect.bisect_right(self._walls, log_time_ns * 1e-9) - 1
        if index < 0:
            return None
        wall, sim = self._pairs[index]
        return sim + (stamp_s - wall)


def walk_run_from_recording(recording: Recording, odometry_topics: list[str]) -> WalkRun:
    """The run as the recording holds it; LookupError naming what it lacks."""
    missing = [topic for topic in (GROUND_TRUTH_TOPIC, LEGS_STATE_TOPIC, f"/{EVENTS_TOPIC}")
               if topic not in recording.topics]
    if missing:
        raise LookupError(f"{recording.path.name} has no {', '.join(missing)}: not a recording of walk_report")
    events = [json.loads(message.data) for _, message in decoded_on(recording, f"/{EVENTS_TOPIC}")]
    run_settings = next((event for event in events if event.get("event") == "run"), {})
    poses = [pose_from_odometry(message) for _, message in decoded_on(recording, GROUND_TRUTH_TOPIC)]
    to_sim = WallToSimTime(recording) if run_settings.get("wall_stamps") else None

    def when(record, message) -> Optional[float]:
        stamp = stamp_seconds(message.header.stamp)
        return stamp if to_sim is None else to_sim.sim_time(record.log_time_ns, stamp)

    legs = []
    for record, message in decoded_on(recording, LEGS_STATE_TOPIC):
        time = when(record, message)
        if time is not None and has_six_legs(message):
            legs.append(LegSample(time, tuple(message.pos), tuple(message.vel), tuple(message.torq)))
    estimates: dict[str, list[PoseSample]] = {}
    for topic in odometry_topics:
        samples = []
        for record, message in decoded_on(recording, f"/{topic}"):
            time = when(record, message)
            if time is not None:
                samples.append(replace(pose_from_odometry(message), time=time))
        estimates[topic] = samples
    return WalkRun(poses, legs, estimates, events)

