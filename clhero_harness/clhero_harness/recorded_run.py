"""A run of the simulated robot as its recording holds it, in the observer's records (sim_records):
ground truth, leg states, pattern state entries, orders and cmd_vel, on sim time.

The analyses that measure a live run from SimObserver's records (walk_report, the cmd_vel
tracking, the gait study) measure a recorded one from these, with the same functions. Stamps of
wall-clock topics (hardware in the loop) and unstamped messages (cmd_vel, orders' reception) are
put on sim time through the recorded ground truth: its sim stamp against the wall clock at which
the recorder received it, as the observer does at reception.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, replace
from typing import Optional, Sequence

from clhero_core.recording.reader import Recording
from clhero_core.ros.messages import has_six_legs, stamp_seconds
from clhero_core.ros.recorded import decoded_on

from .sim_records import LegSample, PoseSample, StateChanges, StateEntry, nearest_pose, pose_from_odometry

GROUND_TRUTH_TOPIC = "/ground_truth/odom"
LEGS_STATE_TOPIC = "/legs_state"
PATTERN_STATE_TOPIC = "/pattern_state"
PATTERN_COMMAND_TOPIC = "/pattern_command"
CMD_VEL_TOPIC = "/cmd_vel"
#: A stamp past this is of the wall clock (since 1970), one below it of sim time (since the
#: simulation started) [s]: three years of simulation apart.
WALL_CLOCK_AFTER_S = 1e8


@dataclass(frozen=True)
class RecordedOrder:
    time: float  # sim time when the gait pattern interface sent it [s]
    pattern: str
    order: str  # PatternCommand.ORDER_*
    args: str


@dataclass(frozen=True)
class RecordedTwist:
    time: float  # sim time when the recorder received it [s]
    linear: float
    angular: float


def unheard_streams(recording: Recording, streams: Sequence[str], patterns: Sequence[str]) -> list[str]:
    """The streams (topic names) with no message in the recording, and, where pattern_state is
    among them, each pattern with no pattern_state of its own in it (a publisher each): what a
    stack that starts recording waits for before it is ready, since a subscription in the graph
    is not yet a matched one (what a publisher sends before it and the recorder have found each
    other is not recorded)."""
    unheard = [topic for topic in streams if topic not in recording.topics or recording.topics[topic].count == 0]
    if PATTERN_STATE_TOPIC in streams and PATTERN_STATE_TOPIC not in unheard:
        heard = {message.pattern_name for _, message in decoded_on(recording, PATTERN_STATE_TOPIC)}
        unheard += [f"{PATTERN_STATE_TOPIC} of {pattern}" for pattern in patterns if pattern not in heard]
    return unheard


class RecordedRun:
    """The records of one recording (see the module's docstring)."""

    def __init__(self, recording: Recording, wall_stamps: bool = False) -> None:
        """wall_stamps: the stack stamped its messages with wall time (hil); sim time otherwise."""
        missing = [topic for topic in (GROUND_TRUTH_TOPIC, LEGS_STATE_TOPIC) if topic not in recording.topics]
        if missing:
            raise LookupError(f"{recording.path.name} has no {', '.join(missing)} (a recording of the simulated "
                              "robot has both)")
        self.recording = recording
        self._wall_stamps = wall_stamps
        self.poses: list[PoseSample] = []
        self._receptions: list[float] = []  # wall clock [s] of each ground truth's reception
        for record, message in decoded_on(recording, GROUND_TRUTH_TOPIC):
            self.poses.append(pose_from_odometry(message))
            self._receptions.append(record.log_time_ns * 1e-9)

    def sim_time_at(self, log_time_ns: int, stamp_s: Optional[float] = None) -> Optional[float]:
        """The sim time of a reception (and of a wall-clock stamp): from the latest ground truth
        received before it; None before the first."""
        index = bisect.bisect_right(self._receptions, log_time_ns * 1e-9) - 1
        if index < 0:
            return None
        if stamp_s is None:
            return self.poses[index].time
        return self.poses[index].time + (stamp_s - self._receptions[index])

    def _stamp_time(self, record, message) -> Optional[float]:
        stamp = stamp_seconds(message.header.stamp)
        return self.sim_time_at(record.log_time_ns, stamp) if self._wall_stamps else stamp

    def legs(self) -> list[LegSample]:
        samples = []
        for record, message in decoded_on(self.recording, LEGS_STATE_TOPIC):
            time = self._stamp_time(record, message)
            if time is not None and has_six_legs(message):
                samples.append(LegSample(time, tuple(message.pos), tuple(message.vel), tuple(message.torq)))
        return samples

    def odometry(self, topic: str) -> list[PoseSample]:
        """An Odometry topic's samples on sim time."""
        samples = []
        for record, message in decoded_on(self.recording, topic):
            time = self._stamp_time(record, message)
            if time is not None:
                samples.append(replace(pose_from_odometry(message), time=time))
        return samples

    def state_entries(self) -> list[StateEntry]:
        """Each pattern's FSM state changes, as SimObserver records them (a repeated state is a heartbeat)."""
        entries, changes = [], StateChanges()
        for record, message in decoded_on(self.recording, PATTERN_STATE_TOPIC):
            if not changes.is_entry(message.pattern_name, message.active_state):
                continue
            time = self._stamp_time(record, message)
            entries.append(StateEntry(0.0 if time is None else time, message.pattern_name, message.active_state))
        return entries

    def orders(self) -> list[RecordedOrder]:
        """The orders on sim time, from their stamps (the gait pattern interface's clock): a late
        joiner gets the latest orders on subscribing (ORDER_HISTORY_QOS), so the reception says
        nothing of when they were sent. An order on the wall clock sent before the first ground
        truth the recording holds is put at that first pose (in effect when the recording began)."""
        orders = []
        first_pose_time = self.poses[0].time if self.poses else None
        for record, message in decoded_on(self.recording, PATTERN_COMMAND_TOPIC):
            stamp = stamp_seconds(message.header.stamp)
            time = self.sim_time_at(int(stamp * 1e9)) if stamp > WALL_CLOCK_AFTER_S else stamp
            if time is None:
                time = first_pose_time
            if time is not None:
                orders.append(RecordedOrder(time, message.pattern_name, message.order, message.args))
        return sorted(orders, key=lambda order: order.time)

    def twists(self) -> list[RecordedTwist]:
        twists = []
        for record, message in decoded_on(self.recording, CMD_VEL_TOPIC):
            time = self.sim_time_at(record.log_time_ns)
            if time is not None:
                twists.append(RecordedTwist(time, message.linear.x, message.angular.z))
        return twists

    def pose_at(self, sim_time: float) -> PoseSample:
        """The ground-truth sample nearest to a sim time."""
        return nearest_pose(self.poses, sim_time)
