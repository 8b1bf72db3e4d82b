"""odometry_replay: the leg odometry run again over a recording's leg states, faster than real time.

    ros2 run clhero_odom odometry_replay run.mcap                       # as the node ran it
    ros2 run clhero_odom odometry_replay run.mcap --set leg_stiffness=6000 --set compare_methods=arc,thesis

Every recorded legs_state goes, in the order the recorder got them, through the estimator the
node runs (estimator.OdometryEstimator) with the parameters the node had (the recording's
`clhero.parameters/legs_odometry`; --set changes any of them: another method, another stiffness),
and every recorded reset (legs_odometry/resets) is applied right after the leg state it
followed. Unchanged, the replay reproduces the recorded legs_odom messages (compared here, to the
float); changed, it tells what the change would have given on the same steps. Where the
recording has the simulation's ground truth, each method's error against it is printed too
(clhero_odom.accuracy, from the first reset on).
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from clhero_core.angles import yaw_from_quaternion
from clhero_core.recording.reader import Recording, read_recording
from clhero_core.ros.messages import stamp_seconds
from clhero_core.ros.recorded import decoded_on

from .accuracy import trajectory_error
from .dead_reckoning import Pose2D
from .estimator import OdometryEstimator, OdometryParameters

LEGS_STATE_TOPIC = "/legs_state"
RESETS_TOPIC = "/legs_odometry/resets"
PARAMETERS_RECORD = "clhero.parameters/legs_odometry"
GROUND_TRUTH_TOPIC = "/ground_truth/odom"


@dataclass(frozen=True)
class PlanarPose:
    time: float  # the leg state's stamp [s]
    x: float
    y: float
    yaw: float


def recorded_parameters(recording: Recording) -> OdometryParameters:
    """The node's parameters as recorded (defaults where the recording has none)."""
    return OdometryParameters.from_texts(recording.metadata.get(PARAMETERS_RECORD, {}))


def pose_of(message) -> PlanarPose:
    """An Odometry's or PoseStamped's planar pose at its stamp."""
    pose = message.pose.pose if hasattr(message.pose, "pose") else message.pose
    q = pose.orientation
    return PlanarPose(stamp_seconds(message.header.stamp), pose.position.x, pose.position.y,
                      yaw_from_quaternion(q.w, q.x, q.y, q.z))


def replay(recording: Recording, parameters: OdometryParameters) -> dict[str, list[PlanarPose]]:
    """Each method's published estimates over the recorded leg states (resets applied in place)."""
    estimator = OdometryEstimator(parameters)
    resets = sorted((pose_of(message) for _, message in decoded_on(recording, RESETS_TOPIC)),
                    key=lambda reset: reset.time)
    published: dict[str, list[PlanarPose]] = {name: [] for name in parameters.method_names}
    pending = list(resets)
    while pending and pending[0].time <= 0.0:  # reset before any state
        reset = pending.pop(0)
        estimator.reset(Pose2D(reset.x, reset.y, reset.yaw))
    for _, state in decoded_on(recording, LEGS_STATE_TOPIC):
        stamp = stamp_seconds(state.header.stamp)
        for name, estimate in estimator.leg_state(stamp, state.pos, state.vel).items():
            published[name].append(PlanarPose(estimate.stamp_s, estimate.pose.x, estimate.pose.y, estimate.pose.yaw))
        while pending and pending[0].time == stamp:
            reset = pending.pop(0)
            estimator.reset(Pose2D(reset.x, reset.y, reset.yaw))
    return published


def odometry_topic(parameters: OdometryParameters, name: str) -> str:
    return "/legs_odom" if name == parameters.method else f"/legs_odom/{name}"


def recorded_estimates(recording: Recording, topic: str) -> list[PlanarPose]:
    return [pose_of(message) for _, message in decoded_on(recording, topic)]


def first_reset_time(recording: Recording) -> float:
    """The stamp after which the first reset took effect (-inf: none recorded)."""
    resets = [pose_of(message).time for _, message in decoded_on(recording, RESETS_TOPIC)]
    return min(resets) if resets else -math.inf


@dataclass(frozen=True)
class Agreement:
    """A replayed method against what the node published (from the first reset on)."""

    compared: int  # estimates with the same stamp in both
    only_replayed: int
    only_recorded: int
    max_position_difference_m: float
    max_yaw_difference_rad: float


def agreement(replayed: list[PlanarPose], recorded: list[PlanarPose], since: float) -> Agreement:
    """Over the span both cover: from `since` to the last recorded estimate (a recorder stopped
    with the stack may have the last leg states and not the estimates they gave)."""
    theirs = {pose.time: pose for pose in recorded if pose.time > since}
    until = max(theirs, default=-math.inf)
    ours = {pose.time: pose for pose in replayed if since < pose.time <= until}
    common = sorted(set(ours) & set(theirs))
    position = max((math.hypot(ours[t].x - theirs[t].x, ours[t].y - theirs[t].y) for t in common), default=0.0)
    yaw = max((abs(math.remainder(ours[t].yaw - theirs[t].yaw, 2.0 * math.pi)) for t in common), default=0.0)
    return Agreement(len(common), len(set(ours) - set(theirs)), len(set(theirs) - set(ours)), position, yaw)


def main(argv: Optional[list[str]] = None) -> None:
    parser = argparse.ArgumentParser(prog="odometry_replay", description=__doc__.split("\n")[0])
    parser.add_argument("recording", type=Path)
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="NAME=VALUE",
                        help="change one of the node's parameters for the replay (repeatable)")
    options = parser.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        recording = read_recording(options.recording)
    except OSError as error:
        parser.exit(2, f"odometry_replay: {error}\n")
    if LEGS_STATE_TOPIC not in recording.topics:
        parser.exit(2, f"odometry_replay: {options.recording} has no {LEGS_STATE_TOPIC}\n")
    parameters = recorded_parameters(recording)
    changes = {}
    for override in options.overrides:
        name, separator, value = override.partition("=")
        if not separator or name not in OdometryParameters.__dataclass_fields__:
            parser.exit(2, f"odometry_replay: --set {override!r}: NAME=VALUE with NAME one of "
                           f"{', '.join(OdometryParameters.__dataclass_fields__)}\n")
        changes[name] = value
    try:
        if changes:
            parameters = OdometryParameters.from_texts({**{key: str(value) for key, value in vars(parameters).items()},
                                                        **changes})
        replayed = replay(recording, parameters)
    except ValueError as error:
        parser.exit(2, f"odometry_replay: {error}\n")
    since = first_reset_time(recording)
    states = recording.topics[LEGS_STATE_TOPIC].count
    print(f"Replayed {states} leg states of {options.recording.name}"
          + (f" with {', '.join(options.overrides)}" if changes else " with the node's parameters"))
    truth = recorded_estimates(recording, GROUND_TRUTH_TOPIC) if GROUND_TRUTH_TOPIC in recording.topics else []
    for name, estimates in replayed.items():
        topic = odometry_topic(parameters, name)
        line = f"  {name:<7} {len(estimates)} estimates"
        if topic in recording.topics and not changes:
            match = agreement(estimates, recorded_estimates(recording, topic), since)
            line += (f"; against the recorded {topic}: {match.compared} compared, largest difference "
                     f"{match.max_position_difference_m:.3g} m, {match.max_yaw_difference_rad:.3g} rad "
                     f"({match.only_replayed} only replayed, {match.only_recorded} only recorded)")
        window = [pose for pose in truth if pose.time > since]
        after = [pose for pose in estimates if pose.time > since]
        if window and after:
            error = trajectory_error(window, after)
            line += (f"; against the ground truth: final error {1000 * error.final_position_error_m:.0f} mm = "
                     f"{100 * error.final_error_share_of_path:.2f} % of {error.path_length_m:.2f} m")
        print(line)


if __name__ == "__main__":
    main()
