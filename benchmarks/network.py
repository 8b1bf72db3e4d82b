"""The robot and its operator on two hosts: order latency, discovery time and link traffic.

Two Linux network namespaces joined by a veth pair (clhero_harness.network_namespaces; root),
the `sim` stack at 1x in the robot's, an operator's GaitCommander (netns_operator probe) and the
control terminal (in tmux) in the operator's; plain discovery (SUBNET, multicast on the veth)
and Fast DDS's discovery server. Per mode:

- discovery: from the probe's launch, and from its node being up, to the robot's status on
  the operator's side, and to the robot hearing the probe's heartbeat (orders that move the
  robot are refused before: the probe waits for it, as the terminal's status line shows it);
- an order's latency: the probe's `start` sent -> a leg turning (seen in the robot's namespace,
  on the machine's one monotonic clock), and the service answer's round trip, over ORDERS orders;
- the link back: the veth down for LINK_DOWN_S, then up -> the robot's operator_link fresh
  again on the operator's side and listing it;
- traffic: bytes per second on the veth (both directions) over TRAFFIC_S while the robot walks
  (ordered from the robot itself) with the control terminal attached on the operator's side.

    ./scripts/bench.sh net [--output-dir output]

Writes network.json. Skips (exit 0, saying why) where network namespaces cannot be made.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import shutil
import statistics
import sys
import tempfile
import time

from clhero_bringup.discovery_server import DEFAULT_PORT as DISCOVERY_PORT
from clhero_core.atomic_files import write_json_atomically
from clhero_core.ros_domains import run_domain
from clhero_harness.network_namespaces import RobotSide, TwoHosts, answer, operator_environment, operator_stream, say
from clhero_harness.terminal_session import Tmux, control_terminal_path

ORDERS = 5
LINK_DOWN_S = 5.0
TRAFFIC_S = 10.0
#: How long the terminal gets to come up and be discovered before the traffic is measured [s].
TERMINAL_UP_S = 5.0


def measure_mode(hosts: TwoHosts, mode: str, log_dir: pathlib.Path) -> dict:
    port = DISCOVERY_PORT if mode == "discovery_server" else None
    robot = RobotSide(hosts, log_dir / mode, port)
    try:
        launched = time.monotonic()
        operator = operator_stream(hosts, robot, "probe", answers=True)
        node_up = answer(operator)["node_up"]
        discovered = answer(operator)["discovered"]
        heard = answer(operator)["heard"]
        latencies, round_trips, failures = [], [], []
        for _ in range(ORDERS):
            say(robot.process, "await_motion")  # its answer comes once a leg turns
            say(operator, "start")
            sent = answer(operator)
            motion = answer(robot.process)
            if not sent["ok"] or motion["timed_out"]:
                failures.append(sent["message"] if not sent["ok"] else "ordered, but no leg moved within 30 s")
            else:
                latencies.append(motion["moving"] - sent["sent"])
                round_trips.append(sent["answered"] - sent["sent"])
            time.sleep(1.0)
            say(operator, "stop")
            answer(operator)
            robot.ask("stand")
        hosts.link(False)
        time.sleep(LINK_DOWN_S)
        hosts.link(True)
        up = time.monotonic()
        say(operator, "await_link")
        back = answer(operator)["back"] - up
        say(operator, "quit")
        operator.wait(timeout=30)

        environment = " ".join(f"{name}={value}" for name, value in operator_environment(hosts, robot).items())
        terminal = Tmux(f"ip netns exec {hosts.operator} env {environment} {control_terminal_path()}")
        try:
            time.sleep(TERMINAL_UP_S)
            robot.ask("walk")
            time.sleep(2.0)
            before, started = hosts.veth_bytes(), time.monotonic()
            time.sleep(TRAFFIC_S)
            traffic = (hosts.veth_bytes() - before) / (time.monotonic() - started)
            robot.ask("stand")
        finally:
            terminal.close()
        return {"discovery_from_launch_s": discovered - launched, "discovery_from_node_s": discovered - node_up,
                "heard_by_robot_from_node_s": heard - node_up,
                "order_to_legs_ms": [1000.0 * value for value in latencies],
                "order_answer_ms": [1000.0 * value for value in round_trips],
                "orders_failed": failures, "link_back_s": back, "veth_bytes_per_s_walking_with_terminal": traffic}
    finally:
        robot.close()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--output-dir", default="output")
    options = parser.parse_args()
    run_domain()
    output = pathlib.Path(options.output_dir)
    output.mkdir(parents=True, exist_ok=True)
    if os.geteuid() != 0 or shutil.which("tmux") is None:
        print("network benchmark skipped: it needs root (network namespaces) and tmux")
        return 0
    try:
        hosts = TwoHosts.create()
    except OSError as error:
        print(f"network benchmark skipped: {error}")
        return 0
    results = {}
    try:
        with tempfile.TemporaryDirectory(prefix="clhero_net_") as logs:
            for mode in ("multicast", "discovery_server"):
                results[mode] = measure_mode(hosts, mode, pathlib.Path(logs))
    finally:
        hosts.remove()
    print("Two hosts (network namespaces, a veth pair), the sim stack at 1x on the robot's:")
    for mode, figures in results.items():
        latency = figures["order_to_legs_ms"]
        print(f"  {mode:<16} discovery {figures['discovery_from_launch_s']:.2f} s from launch "
              f"({figures['discovery_from_node_s']:.2f} s from the node, heard by the robot after "
              f"{figures['heard_by_robot_from_node_s']:.2f} s); order -> legs median "
              f"{statistics.median(latency):.0f} ms (max {max(latency):.0f}; answer median "
              f"{statistics.median(figures['order_answer_ms']):.0f} ms; {len(latency)} of {ORDERS} orders moved the "
              f"legs{': ' + '; '.join(figures['orders_failed']) if figures['orders_failed'] else ''}); link back after "
              f"{LINK_DOWN_S:g} s down: {figures['link_back_s']:.2f} s; walking with the terminal attached: "
              f"{figures['veth_bytes_per_s_walking_with_terminal'] / 1000:.1f} kB/s on the veth")
    write_json_atomically(output / "network.json", results)
    print(f"written to {output / 'network.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
