"""The main job's run as data: what walk_report measures from (the simulation's ground truth,
the leg states, the leg odometry's estimates) and its task events (which task ran when, what the
walk counted), taken from the live observer or from a recording of the run.

The events go out on `walk_report/events` while the run goes on (std_msgs/String, one JSON object
each, latched), so the run's recording holds them beside the messages: `walk_report --from`
measures the same steps again from the recorded messages.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from clhero_core.recording.reader import Recording
from clhero_core.ros.recorded import decoded_on

from .recorded_run import RecordedRun
from .sim_records import LegSample, PoseSample, nearest_pose

EVENTS_TOPIC = "walk_report/events"
EVENTS_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)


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
        return nearest_pose(self.poses, sim_time)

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


def walk_run_from_recording(recording: Recording, odometry_topics: list[str]) -> WalkRun:
    """The run as the recording holds it; LookupError naming what it lacks."""
    if f"/{EVENTS_TOPIC}" not in recording.topics:
        raise LookupError(f"{recording.path.name} has no /{EVENTS_TOPIC}: not a recording of walk_report")
    events = [json.loads(message.data) for _, message in decoded_on(recording, f"/{EVENTS_TOPIC}")]
    run_settings = next((event for event in events if event.get("event") == "run"), {})
    run = RecordedRun(recording, wall_stamps=bool(run_settings.get("wall_stamps")))
    return WalkRun(run.poses, run.legs(), {topic: run.odometry(f"/{topic}") for topic in odometry_topics}, events)
