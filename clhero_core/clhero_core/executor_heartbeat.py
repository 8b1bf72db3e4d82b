"""Whether a node process still runs its executor, told to the process that started it.

A process can be alive and scheduled and still answer nothing: a callback that never returns, a
deadlock between two of its threads. Its silence already halts the legs (every input that keeps
them moving has a freshness timeout), but a person must learn which process and why. So the
bring-up gives each child the write end of a pipe (its number in HEARTBEAT_FD_VARIABLE) and the
child's executor writes a byte on it every HEARTBEAT_PERIOD_S from a timer of its own
(clhero_core.ros.spinning.run_node_groups): the byte comes only while the executor runs callbacks.
A pipe, not a topic: it needs no discovery and is private to the two processes.
"""

from __future__ import annotations

import contextlib
import os
import time
from typing import Optional

#: The environment variable that carries the pipe's write end to a child.
HEARTBEAT_FD_VARIABLE = "CLHERO_HEARTBEAT_FD"
#: How often a child's executor writes its byte [s].
HEARTBEAT_PERIOD_S = 0.5


def heartbeat_fd_from_environment() -> Optional[int]:
    """The pipe this process was given to beat on, None when started without one (ros2 run)."""
    value = os.environ.get(HEARTBEAT_FD_VARIABLE, "")
    return int(value) if value.isdigit() else None


def beat(fd: int) -> None:
    """One byte: the executor ran this callback. A full pipe means the reader is behind, and the
    bytes already in it say the same, so this one is not needed; a closed pipe means the parent
    is gone, and this process gets SIGTERM for that (clhero_bringup.processes)."""
    with contextlib.suppress(BlockingIOError, BrokenPipeError):
        os.write(fd, b".")


class HeartbeatPipe:
    """The parent's side: the pipe, the number to hand the child, and when it last beat."""

    def __init__(self) -> None:
        self._read_fd, self.child_fd = os.pipe2(os.O_NONBLOCK | os.O_CLOEXEC)
        #: When the last byte was read (time.monotonic), None before the first.
        self.last_beat_monotonic: Optional[float] = None

    def environment(self) -> dict[str, str]:
        return {HEARTBEAT_FD_VARIABLE: str(self.child_fd)}

    def child_started(self) -> None:
        """The child holds its own copy of the write end now: the parent closes its one."""
        os.close(self.child_fd)

    def silent_for(self, now: Optional[float] = None) -> Optional[float]:
        """Seconds since the child last beat (reading what it wrote meanwhile); None when it never
        has (still starting, or not a node process)."""
        now = time.monotonic() if now is None else now
        while True:
            try:
                data = os.read(self._read_fd, 4096)
            except BlockingIOError:
                break  # nothing more written
            if not data:
                break  # the child closed it: ended (its exit status says how)
            self.last_beat_monotonic = now
        return None if self.last_beat_monotonic is None else max(0.0, now - self.last_beat_monotonic)

    def close(self) -> None:
        os.close(self._read_fd)
