"""The control terminal as a person uses it: a tmux server of its own, one pane running a command,
keys sent as typed and the screen read back (the terminal tests and the network benchmark; no ROS)."""

from __future__ import annotations

import itertools
import os
import re
import signal
import subprocess
import time

from clhero_bringup.processes import executable_path

#: How long the screen is watched for a pattern by default [s].
SCREEN_TIMEOUT_S = 60.0
#: Pause after each key, as a person types (the terminal reads keys one by one) [s].
KEY_INTERVAL_S = 0.15
_SESSIONS = itertools.count()


def control_terminal_path() -> str:
    """The control terminal's executable, where `ros2 run clhero_gait_controller control_terminal` finds it."""
    return str(executable_path("clhero_gait_controller", "control_terminal"))


class Tmux:
    """One tmux server of this process' own, one pane running `command` (a shell line)."""

    def __init__(self, command: str) -> None:
        self.socket = f"clhero_terminal_{os.getpid()}_{next(_SESSIONS)}"
        self._tmux("new-session", "-d", "-s", "terminal", "-x", "160", "-y", "50", command)

    def _tmux(self, *args: str) -> str:
        return subprocess.run(["tmux", "-L", self.socket, *args], check=True, capture_output=True,
                              text=True, timeout=10).stdout

    def keys(self, *keys: str) -> None:
        for key in keys:
            self._tmux("send-keys", "-t", "terminal", key)
            time.sleep(KEY_INTERVAL_S)

    def screen(self) -> str:
        return self._tmux("capture-pane", "-p", "-t", "terminal", "-S", "-200")

    def wait_for(self, pattern: str, timeout: float = SCREEN_TIMEOUT_S) -> re.Match:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            found = re.search(pattern, self.screen())
            if found:
                return found
            time.sleep(0.2)
        raise AssertionError(f"{pattern!r} not on the screen:\n{self.screen()}")

    def start_tripod(self) -> None:
        """Key 1, the alternating tripod from the list, its current args (Enter): the order is sent."""
        self.keys("1")
        number = self.wait_for(r"\[(\d+)\] alternating_tripod").group(1)
        self.keys(number, "Enter")
        self.wait_for(r"Enter = current\)")
        self.keys("Enter")

    def kill_pane(self) -> None:
        """SIGKILL to the pane's process group (the terminal and what exec'd it): a crash, no goodbye."""
        pane = int(self._tmux("display-message", "-p", "-t", "terminal", "#{pane_pid}").strip())
        os.killpg(os.getpgid(pane), signal.SIGKILL)

    def close(self) -> None:
        subprocess.run(["tmux", "-L", self.socket, "kill-server"], capture_output=True, timeout=10)
