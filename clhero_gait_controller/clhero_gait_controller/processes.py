"""Starting clhero executables as processes, exactly where `ros2 run <pkg> <exe>` finds them.

Used by the multi-process tests and the benchmarks (and the seed of the bring-up command).
"""

from __future__ import annotations

import os
import pathlib
import signal
import subprocess
from typing import Optional, Sequence

from ament_index_python.packages import get_package_prefix


def executable_path(package: str, executable: str) -> pathlib.Path:
    """<prefix>/lib/<package>/<executable>, the place ros2 run looks in."""
    path = pathlib.Path(get_package_prefix(package)) / "lib" / package / executable
    if not path.exists():
        raise FileNotFoundError(f"{package} has no executable {executable} ({path})")
    return path


class NodeProcess:
    """One command in a process of its own; stopped with SIGINT, then SIGKILL."""

    def __init__(self, name: str, command: Sequence[str], log_path: Optional[pathlib.Path] = None) -> None:
        self.name = name
        self._log = open(log_path, "wb") if log_path else subprocess.DEVNULL
        self.process = subprocess.Popen(list(command), stdout=self._log, stderr=subprocess.STDOUT,
                                        env=os.environ.copy())

    @classmethod
    def executable(cls, package: str, executable: str, ros_args: Sequence[str] = (),
                   log_path: Optional[pathlib.Path] = None) -> "NodeProcess":
        """The executable `ros2 run <package> <executable> --ros-args <ros_args>` would start."""
        command = [str(executable_path(package, executable))]
        if ros_args:
            command += ["--ros-args", *ros_args]
        return cls(executable, command, log_path)

    @property
    def pid(self) -> int:
        return self.process.pid

    def alive(self) -> bool:
        return self.process.poll() is None

    def kill(self) -> None:
        """SIGKILL: the process vanishes without any clean-up (a crash)."""
        self.process.kill()
        self.process.wait(timeout=10.0)

    def stop(self, timeout: float = 5.0) -> None:
        if self.alive():
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout=timeout)
        if self._log is not subprocess.DEVNULL:
            self._log.close()

    def cpu_seconds(self) -> float:
        """User + system CPU time used so far (Linux /proc)."""
        fields = pathlib.Path(f"/proc/{self.pid}/stat").read_text().rsplit(")", 1)[1].split()
        ticks = os.sysconf("SC_CLK_TCK")
        return (int(fields[11]) + int(fields[12])) / ticks
