"""map_saver: the SLAM's map (`map`, nav_msgs/OccupancyGrid) as the pgm + yaml pair Nav2's
map_server loads (occupancy_grid.save_map; the same files as Nav2's map_saver_cli writes).

    ros2 run clhero_mapping map_saver -f maps/indoor      # maps/indoor.pgm and maps/indoor.yaml

Exit status 0 once written, 1 when no map came within --timeout (seconds of wall time).
"""

from __future__ import annotations

import argparse
import sys
import threading
from pathlib import Path
from typing import Optional

import rclpy
from nav_msgs.msg import OccupancyGrid

from clhero_core.ros.qos import LATCHED_QOS
from clhero_core.ros.spinning import SpinThread, make_executor

from .occupancy_grid import save_map
from .slam_node import MAP_TOPIC, occupancy_of

DEFAULT_TIMEOUT_S = 10.0


def main(args: Optional[list[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog="map_saver", description=__doc__.split("\n")[0])
    parser.add_argument("-f", "--file", type=Path, default=Path("map"), help="path without suffix (default: map)")
    parser.add_argument("--topic", default=MAP_TOPIC, help=f"the map's topic (default: {MAP_TOPIC})")
    parser.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S, help="seconds to wait for a map")
    options, ros_arguments = parser.parse_known_args(sys.argv[1:] if args is None else args)
    rclpy.init(args=[sys.argv[0], *ros_arguments])
    node = rclpy.create_node("map_saver")
    received: list[OccupancyGrid] = []
    arrived = threading.Event()

    def on_map(message: OccupancyGrid) -> None:
        received.append(message)
        arrived.set()

    node.create_subscription(OccupancyGrid, options.topic, on_map, LATCHED_QOS)
    spinner = SpinThread([node], make_executor(node.context))
    try:
        if not arrived.wait(options.timeout):
            print(f"map_saver: no map on {node.resolve_topic_name(options.topic)} within {options.timeout:g} s",
                  file=sys.stderr)
            return 1
        options.file.parent.mkdir(parents=True, exist_ok=True)
        pgm, description = save_map(occupancy_of(received[-1]), options.file)
        print(f"map_saver: {pgm} and {description} ({received[-1].info.width} x {received[-1].info.height} cells "
              f"of {received[-1].info.resolution:g} m)")
        return 0
    finally:
        spinner.stop()
        node.destroy_node()
        rclpy.shutdown()


if __name__ == "__main__":
    sys.exit(main())
