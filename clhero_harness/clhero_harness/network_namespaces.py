"""Two hosts on one machine: Linux network namespaces joined by a veth pair, made and removed by
the two-host tests and the network benchmark (root needed; no ROS here).

Each namespace has only its loopback and its end of the veth, with addresses on a private /24
that exists nowhere else, so discovery on SUBNET (multicast included) inside them never reaches a
real network. The root namespace keeps LOCALHOST. `link(False)` takes the veth down on the
robot's side, as a laptop leaving Wi-Fi range; the namespaces go at the end, also on failure.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Optional, Sequence

#: The subnet's third octet comes from the pid, so two runs side by side get two subnets.
SUBNET_PREFIX = "10.231"
#: How long the robot side may take to walk a distance asked for [s of wall time].
WALK_TIMEOUT_S = 90.0
#: How often a wait of simulation time asks for the latest pose [s of wall time].
SIM_TIME_POLL_S = 0.05


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=10, check=check)


@dataclass
class TwoHosts:
    robot: str
    operator: str
    robot_link: str
    operator_link: str
    robot_address: str
    operator_address: str

    @classmethod
    def create(cls) -> "TwoHosts":
        """Both namespaces up and joined; raises OSError (with ip's words) where they cannot be made."""
        tag = os.getpid() % 100000
        octet = 1 + os.getpid() % 250
        hosts = cls(f"clhero_robot_{tag}", f"clhero_operator_{tag}", f"clr{tag}", f"clo{tag}",
                    f"{SUBNET_PREFIX}.{octet}.1", f"{SUBNET_PREFIX}.{octet}.2")
        try:
            for namespace in (hosts.robot, hosts.operator):
                _ip("netns", "add", namespace)
            _ip("link", "add", hosts.robot_link, "type", "veth", "peer", "name", hosts.operator_link)
            for namespace, link, address in ((hosts.robot, hosts.robot_link, hosts.robot_address),
                                             (hosts.operator, hosts.operator_link, hosts.operator_address)):
                _ip("link", "set", link, "netns", namespace)
                _ip("-n", namespace, "addr", "add", f"{address}/24", "dev", link)
                _ip("-n", namespace, "link", "set", "lo", "up")
                _ip("-n", namespace, "link", "set", link, "up")
        except (subprocess.CalledProcessError, FileNotFoundError) as error:
            hosts.remove()
            words = error.stderr.strip() if isinstance(error, subprocess.CalledProcessError) else str(error)
            raise OSError(f"cannot make network namespaces: {words}") from None
        return hosts

    def remove(self) -> None:
        """Both namespaces (and with them the veth pair) removed; nothing is left if already gone."""
        for namespace in (self.robot, self.operator):
            _ip("netns", "del", namespace, check=False)
        _ip("link", "del", self.robot_link, check=False)

    def link(self, up: bool) -> None:
        _ip("-n", self.robot, "link", "set", self.robot_link, "up" if up else "down")

    def veth_bytes(self) -> int:
        """Bytes received + sent on the robot's end of the veth so far."""
        statistics = "/sys/class/net/{}/statistics/{}_bytes"
        command = f"cat {statistics.format(self.robot_link, 'rx')} {statistics.format(self.robot_link, 'tx')}"
        output = subprocess.run(["ip", "netns", "exec", self.robot, "sh", "-c", command], capture_output=True,
                                text=True, timeout=10, check=True).stdout.split()
        return sum(int(value) for value in output)

    @staticmethod
    def command(namespace: str, command: Sequence[str], environment: Mapping[str, str]) -> list[str]:
        """`command` run in a namespace with these variables set (on top of this process' own)."""
        return ["ip", "netns", "exec", namespace, "env", *(f"{name}={value}" for name, value in environment.items()),
                *command]


def discovery_environment(domain: int, server: str = "") -> dict[str, str]:
    """Inside a namespace: SUBNET discovery (only the veth is there), the run's domain, and the
    discovery server where one is used."""
    environment = {"ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}
    if server:
        environment["ROS_DISCOVERY_SERVER"] = server
    return environment


def answer(process: subprocess.Popen, timeout: float = 60.0) -> dict:
    """The next JSON line a side writes (other output passed over); raises if it ends or stays silent."""
    side = process.args[process.args.index("-m") + 1]
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = process.stdout.readline()
        if not line:
            raise RuntimeError(f"{side} ended (status {process.poll()})")
        if line.startswith("{"):
            return json.loads(line)
    raise RuntimeError(f"{side} did not answer within {timeout:g} s")


def say(process: subprocess.Popen, line: str) -> None:
    """One request line to a side."""
    process.stdin.write(line + "\n")
    process.stdin.flush()


class RobotSide:
    """clhero_harness.netns_robot in the robot's namespace, asked over its stdin."""

    def __init__(self, hosts: TwoHosts, log_dir: Path, server_port: Optional[int], profile: str = "sim") -> None:
        environment = discovery_environment(int(os.environ["ROS_DOMAIN_ID"]))
        command = [sys.executable, "-m", "clhero_harness.netns_robot", "--log-dir", str(log_dir), "--profile", profile]
        if server_port is not None:
            command += ["--discovery-server", str(server_port)]
        self.process = subprocess.Popen(TwoHosts.command(hosts.robot, command, environment), stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE, text=True, start_new_session=True)
        #: ROS_DISCOVERY_SERVER for the operator's side ("" with plain discovery).
        self.server = f"{hosts.robot_address}:{server_port}" if server_port is not None else ""
        ready = answer(self.process, 180.0)
        if not ready.get("ready"):
            raise RuntimeError(f"the robot side did not come up: {ready}")

    def ask(self, request: str) -> dict:
        say(self.process, request)
        return answer(self.process)

    def position(self) -> tuple[float, float]:
        pose = self.ask("pose")
        return pose["x"], pose["y"]

    def sim_time(self) -> float:
        """The simulation's time of its latest ground truth [s]."""
        return self.ask("pose")["time"]

    def wait_sim_time(self, until: float, timeout: float = WALK_TIMEOUT_S) -> dict:
        """The first pose at or after simulation time `until`: what a wait of sim time is whatever
        the machine's load makes the simulation's pace (it runs below 1x on a loaded machine)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            pose = self.ask("pose")
            if pose["time"] >= until:
                return pose
            time.sleep(SIM_TIME_POLL_S)
        raise RuntimeError(f"the simulation did not reach {until:.3f} s within {timeout:g} s of wall time")

    def moved_over(self, seconds: float) -> float:
        """How far the chassis went over the next `seconds` of simulation time [m]."""
        before = self.ask("pose")
        after = self.wait_sim_time(before["time"] + seconds)
        return math.dist((before["x"], before["y"]), (after["x"], after["y"]))

    def wait_walked(self, metres: float, timeout: float = WALK_TIMEOUT_S) -> float:
        start, deadline = self.position(), time.monotonic() + timeout
        while time.monotonic() < deadline:
            walked = math.dist(start, self.position())
            if walked > metres:
                return walked
            time.sleep(0.2)
        raise RuntimeError(f"the robot did not walk {metres} m within {timeout:g} s ({self.ask('status')})")

    def close(self) -> None:
        try:
            self.process.stdin.write("quit\n")
            self.process.stdin.flush()
            self.process.wait(timeout=60)
        except (OSError, subprocess.TimeoutExpired):
            os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait()


def operator_environment(hosts: TwoHosts, robot: RobotSide) -> dict[str, str]:
    """The operator's side: SUBNET in its namespace, the robot's discovery server where it has one."""
    return discovery_environment(int(os.environ["ROS_DOMAIN_ID"]), robot.server)


def operator_stream(hosts: TwoHosts, robot: RobotSide, *arguments: str, answers: bool = False) -> subprocess.Popen:
    """clhero_harness.netns_operator in the operator's namespace (a pad, a cmd_vel source, or with
    answers read back, the probe)."""
    command = [sys.executable, "-m", "clhero_harness.netns_operator", *arguments]
    return subprocess.Popen(TwoHosts.command(hosts.operator, command, operator_environment(hosts, robot)),
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE if answers else subprocess.DEVNULL,
                            text=True, start_new_session=True)


def end(stream: subprocess.Popen) -> None:
    stream.terminate()
    try:
        stream.wait(timeout=10)
    except subprocess.TimeoutExpired:
        os.killpg(stream.pid, signal.SIGKILL)
