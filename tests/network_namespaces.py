"""Two hosts on one machine: Linux network namespaces joined by a veth pair, made and removed by
the test (root needed; skipped where namespaces cannot be made).

Each namespace has only its loopback and its end of the veth, with addresses on a private /24
that exists nowhere else, so discovery on SUBNET (multicast included) inside them never reaches a
real network. The root namespace keeps LOCALHOST. `link(False)` takes the veth down on the
robot's side, as a laptop leaving Wi-Fi range; the namespaces go at the end, also on failure.
"""

from __future__ import annotations

import os
import subprocess
from dataclasses import dataclass
from typing import Mapping, Sequence

#: The subnet's third octet comes from the pid, so two runs side by side get two subnets.
SUBNET_PREFIX = "10.231"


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
