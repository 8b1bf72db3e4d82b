"""slam_replay: the SLAM run again over a recording's scans and leg odometry, faster than real time.

    ros2 run clhero_mapping slam_replay tour.mcap -f tour_map                # as the node ran it
    ros2 run clhero_mapping slam_replay tour.mcap -f tour_map --set keyframe_distance_m=0.3

Every recorded scan and leg-odometry estimate goes, in the order the recorder got them, through
the same feed and SLAM the slam node runs (scan_feed.ScanFeed, slam.ScanMatchingSlam) with the
parameters the node had (the recording's `clhero.parameters/slam`; --set changes any of them), and
the map is written as map_saver writes it (pgm + yaml). Where the recording holds the node's own
maps, the replay's is compared with the last of them cell by cell: unchanged, a recording of a
lockstep run gives the same map again; changed, it tells what the change would have mapped.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Optional

import gtsam
import numpy as np

from clhero_core.recording.reader import Recording, read_recording
from clhero_core.ros.messages import stamp_ns
from clhero_core.ros.recorded import decoded_on
from clhero_core.ros.topics import LEGS_ODOM, SCAN

from .occupancy_grid import OccupancyMap, save_map
from .scan_feed import ScanFeed
from .slam import ScanMatchingSlam, settings_from_parameters
from .slam_node import MAP_TOPIC, occupancy_of, pose_of_odometry, scan_of

PARAMETERS_RECORD = "clhero.parameters/slam"
#: The node's defaults where the recording has no parameters (clhero_mapping/config/slam.yaml).
DEFAULT_TOPICS = {"scan_topic": SCAN, "odom_topic": LEGS_ODOM}
#: What the replay's feed keeps of the odometry with no scan waiting [s] (the node's
#: odometry_buffer_s; the result does not depend on it).
ODOMETRY_KEEP_S = 10.0


@dataclass(frozen=True)
class Replayed:
    occupancy: OccupancyMap
    map_from_odom: gtsam.Pose2
    scans: int
    keyframes: int
    loop_closures: int
    dropped: int


def recorded_parameters(recording: Recording) -> dict[str, str]:
    return dict(recording.metadata.get(PARAMETERS_RECORD, {}))


def topic(name: str) -> str:
    return name if name.startswith("/") else "/" + name


def replay(recording: Recording, parameters: Mapping[str, str], until_ns: Optional[int] = None) -> Replayed:
    """The SLAM over the recording's scans and odometry, in their recorded order (the scans up
    to until_ns, when given)."""
    numbers = {}
    for name, value in parameters.items():
        try:
            numbers[name] = float(value)
        except ValueError:
            continue  # a text parameter (a frame, a topic)
    settings, sensor = settings_from_parameters(numbers)
    slam = ScanMatchingSlam(settings, sensor)
    feed = ScanFeed(slam, ODOMETRY_KEEP_S)
    scan_topic = topic(parameters.get("scan_topic", DEFAULT_TOPICS["scan_topic"]))
    odom_topic = topic(parameters.get("odom_topic", DEFAULT_TOPICS["odom_topic"]))
    for record, message in decoded_on(recording, scan_topic, odom_topic):
        if record.topic == scan_topic:
            scan = scan_of(message)
            if until_ns is None or scan.stamp_ns <= until_ns:
                feed.scan(scan)
        else:
            feed.odometry(stamp_ns(message.header.stamp), pose_of_odometry(message))
        feed.work()
    if not slam.keyframes:
        raise ValueError(f"no scan of {scan_topic} could be mapped on {odom_topic}")
    counts = slam.counts
    return Replayed(slam.occupancy(), slam.map_from_odom, counts.scans, counts.keyframes, counts.loop_closures,
                    feed.dropped)


def last_recorded_map(recording: Recording) -> Optional[tuple[int, OccupancyMap]]:
    """The node's last map in the recording and its stamp (that of the newest scan in it) [ns]."""
    maps = [message for _, message in decoded_on(recording, topic(MAP_TOPIC))]
    return (stamp_ns(maps[-1].header.stamp), occupancy_of(maps[-1])) if maps else None


def cells_differing(first: OccupancyMap, second: OccupancyMap) -> Optional[int]:
    """How many cells differ (None: the grids do not cover the same cells; a map message carries
    its resolution as a 32-bit float)."""
    if first.cells.shape != second.cells.shape or not np.allclose(first.origin_xy_m, second.origin_xy_m) or \
            not math.isclose(first.resolution_m, second.resolution_m, rel_tol=1e-6):
        return None
    return int(np.count_nonzero(first.cells != second.cells))


def main(argv: Optional[list[str]] = None) -> None:
    parser = argparse.ArgumentParser(prog="slam_replay", description=__doc__.split("\n")[0])
    parser.add_argument("recording", type=Path)
    parser.add_argument("-f", dest="stem", type=Path, default=Path("map"),
                        help="where the map goes: STEM.pgm and STEM.yaml (default: map)")
    parser.add_argument("--until", type=float, metavar="SECONDS",
                        help="map the scans up to this stamp only [s] (the node's last map's, to compare with it)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="NAME=VALUE",
                        help="change one of the node's parameters for the replay (repeatable)")
    options = parser.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        recording = read_recording(options.recording)
    except OSError as error:
        parser.exit(2, f"slam_replay: {error}\n")
    parameters = recorded_parameters(recording)
    for override in options.overrides:
        name, separator, value = override.partition("=")
        if not separator or not name:
            parser.exit(2, f"slam_replay: --set {override!r} is not NAME=VALUE\n")
        parameters[name] = value
    try:
        replayed = replay(recording, parameters, None if options.until is None else round(options.until * 1e9))
    except ValueError as error:
        parser.exit(2, f"slam_replay: {error}\n")
    image, description = save_map(replayed.occupancy, options.stem)
    correction = replayed.map_from_odom
    print(f"{replayed.scans} scans, {replayed.keyframes} keyframes, {replayed.loop_closures} loop closures, "
          f"{replayed.dropped} scans before any odometry; map -> odom at the end: x {correction.x():+.3f} m, "
          f"y {correction.y():+.3f} m, yaw {np.degrees(correction.theta()):+.2f} deg")
    recorded = last_recorded_map(recording)
    if recorded is not None:
        stamp, occupancy = recorded
        differing = cells_differing(replayed.occupancy, occupancy)
        print(f"the node's last map (of the scans up to {stamp * 1e-9:.3f} s; --until {stamp * 1e-9:.3f} maps "
              "the same span): " + ("another extent" if differing is None else
                                    f"{differing} of {occupancy.cells.size} cells differ"))
    print(f"written: {image}, {description}")


if __name__ == "__main__":
    main()
