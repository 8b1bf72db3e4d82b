"""Freshness of an input that keeps the robot moving: silence longer than a timeout is a fault.

Plain Python, on whatever clock the caller passes in (steady for the command interface and the
hardware, the simulation's own time for the simulation). Used by the command interface (the
active pattern's heartbeat and commands) and by every actuator interface (legs_command).
"""

from __future__ import annotations


class SilenceWatchdog:
    """Trips once when `timeout` [s] passes without a `feed`; disarmed until the first feed."""

    def __init__(self, timeout: float) -> None:
        self.set_timeout(timeout)
        self._last_fed: float | None = None
        self._tripped = False
        self.trips = 0

    def set_timeout(self, timeout: float) -> None:
        """A new timeout, from the last feed on (a parameter set at run time)."""
        if not timeout > 0.0:
            raise ValueError(f"a silence timeout must be positive, got {timeout}")
        self.timeout = timeout

    def feed(self, now: float) -> None:
        """The input was heard at `now`: arm (again) and restart the timeout."""
        self._last_fed = now
        self._tripped = False

    def disarm(self) -> None:
        """Nothing to watch (e.g. no active pattern): never trips until fed again."""
        self._last_fed = None
        self._tripped = False

    def expired(self, now: float) -> bool:
        """True once, at the first check after more than `timeout` of silence."""
        if self._last_fed is None or self._tripped or now - self._last_fed <= self.timeout:
            return False
        self._tripped = True
        self.trips += 1
        return True

    @property
    def tripped(self) -> bool:
        """The input is silent and its halt was issued (until the next feed)."""
        return self._tripped

    @property
    def last_fed(self) -> float | None:
        return self._last_fed
