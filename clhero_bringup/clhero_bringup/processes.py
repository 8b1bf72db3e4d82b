"""Starting clhero executables as processes, exactly where `ros2 run <pkg> <exe>` finds them.

Used by the bring-up command, the multi-process tests and the benchmarks.
"""

from __future__ import annotations

import ctypes
import os
import pathlib
import signal
import subprocess
import sys
from typing import Callable, Mapping, Optional, Sequence

from ament_index_python.packages import get_package_prefix

from clhero_core.executor_heartbeat import HeartbeatPipe


def executable_path(package: str, executable: str) -> pathlib.Path:
    """<prefix>/lib/<package>/<executable>, the place ros2 run looks in."""
    path = pathlib.Path(get_package_prefix(package)) / "lib" / package / executable
    if not path.exists():
        raise FileNotFoundError(f"{package} has no executable {executable} ({path})")
    return path


_PR_SET_PDEATHSIG = 1


def _child_setup(cpus: Optional[frozenset[int]]) -> Callable[[], None]:
    """What the child does before exec: SIGTERM when the parent dies (Linux), and its CPU set."""

    def setup() -> None:
        if sys.platform.startswith("linux"):
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
        if cpus:
            os.sched_setaffinity(0, cpus)

    return setup


class NodeProcess:
    """One command in a process of its own; stopped with SIGINT, then SIGKILL.

    Output goes to log_path, or is discarded, or (inherit_output) shares this process' terminal.
    new_session puts the child in a session of its own, so that a terminal's Ctrl-C reaches only
    the parent, which forwards it once (the bring-up does). On Linux every child also gets SIGTERM
    when its parent dies, however it dies: no orphaned node keeps running on the domain. cpus
    restricts it (every thread it will start) to those CPUs. With heartbeat, a node process beats
    on a pipe while its executor runs (clhero_core.executor_heartbeat): silent_for says since when
    it has not.
    """

    def __init__(self, name: str, command: Sequence[str], log_path: Optional[pathlib.Path] = None,
                 inherit_output: bool = False, environment: Optional[Mapping[str, str]] = None,
                 new_session: bool = False, cpus: Optional[frozenset[int]] = None, heartbeat: bool = False) -> None:
        self.name = name
        self.log_path = log_path
        self._log = open(log_path, "wb") if log_path else (None if inherit_output else subprocess.DEVNULL)
        self._heartbeat = HeartbeatPipe() if heartbeat else None
        heartbeat_environment = self._heartbeat.environment() if self._heartbeat else {}
        self.process = subprocess.Popen(list(command), stdout=self._log, stderr=subprocess.STDOUT,
                                        env={**os.environ, **(environment or {}), **heartbeat_environment},
                                        start_new_session=new_session, preexec_fn=_child_setup(cpus),
                                        pass_fds=(self._heartbeat.child_fd,) if self._heartbeat else ())
        if self._heartbeat:
            self._heartbeat.child_started()

    def silent_for(self, now: Optional[float] = None) -> Optional[float]:
        """Seconds since the child's executor last beat; None without a heartbeat or before its first."""
        return self._heartbeat.silent_for(now) if self._heartbeat else None

    @classmethod
    def executable(cls, package: str, executable: str, ros_args: Sequence[str] = (),
                   log_path: Optional[pathlib.Path] = None,
                   environment: Optional[Mapping[str, str]] = None) -> "NodeProcess":
        """The executable `ros2 run <package> <executable> --ros-args <ros_args>` would start
        (`environment`: variables to set for it, beside this process' own)."""
        command = [str(executable_path(package, executable))]
        if ros_args:
            command += ["--ros-args", *ros_args]
        return cls(executable, command, log_path, environment=environment)

    @property
    def pid(self) -> int:
        return self.process.pid

    def alive(self) -> bool:
        return self.process.poll() is None

    def stopped(self) -> bool:
        """Running no more without having ended: stopped by a signal (SIGSTOP, SIGTSTP) or held
        by a debugger (Linux /proc state T or t); it answers nothing until continued."""
        try:
            state = pathlib.Path(f"/proc/{self.pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except (OSError, IndexError):
            return False  # ended meanwhile: alive() and returncode say so
        return state in ("T", "t")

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
        if self._log not in (None, subprocess.DEVNULL):
            self._log.close()
        if self._heartbeat:
            self._heartbeat.close()
            self._heartbeat = None

    def interrupt(self) -> None:
        """SIGINT (a clean shutdown request), if still running."""
        if self.alive():
            self.process.send_signal(signal.SIGINT)

    @property
    def returncode(self) -> Optional[int]:
        return self.process.poll()

    def cpu_seconds(self) -> float:
        """User + system CPU time used so far (Linux /proc)."""
        fields = pathlib.Path(f"/proc/{self.pid}/stat").read_text().rsplit(")", 1)[1].split()
        ticks = os.sysconf("SC_CLK_TCK")
        return (int(fields[11]) + int(fields[12])) / ticks
