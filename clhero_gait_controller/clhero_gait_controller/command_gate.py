"""The command interface's core: which pattern may command the legs, and what they are told.

Plain Python, used by the command_interface node from a single thread. It latches a per-leg
command table, accepts requests only from the active pattern, refuses invalid requests whole,
and halts every leg (velocity 0) on a change of pattern, on an emergency stop and when the active
pattern stops talking for longer than `pattern_timeout`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Optional

from clhero_core.leg_commands import (CommandLimits, LegCommandSet, latched_limit_violation, normalised,
    validate_command)
from clhero_core.silence_watchdog import SilenceWatchdog

from .response_codes import CommandAnswer


@dataclass
class Published:
    """A command table to publish on legs_command and the pattern it comes from ('' = a halt)."""

    table: LegCommandSet
    source_pattern: str


class CommandGate:
    """Arbitration, validation and safety halts of leg commands."""

    def __init__(self, limits: CommandLimits, pattern_timeout: float,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.limits = limits
        self._clock = clock
        self.active_pattern = ""
        self.emergency_stop = False
        self._table = LegCommandSet.halt()
        self._source = ""
        self._silence = SilenceWatchdog(pattern_timeout)

    @property
    def pattern_timeout(self) -> float:
        return self._silence.timeout

    def set_pattern_timeout(self, timeout_s: float) -> None:
        """A new silence timeout for the active pattern, judged from its last heartbeat."""
        self._silence.set_timeout(timeout_s)

    def set_limits(self, limits: CommandLimits) -> Optional[Published]:
        """New limits for the requests to come; when the latched table breaks them, every leg
        halts (returned to publish): a lowered limit is obeyed at once, not at the next command."""
        self.limits = limits
        if latched_limit_violation(self._table, limits):
            return self._halt()
        return None

    # ----------------------------------------------------------------- inputs
    def set_active(self, name: str) -> Published:
        """A new active pattern (or none): halt every leg before it may command them."""
        self.active_pattern = name
        if name:
            self._silence.feed(self._clock())
        else:
            self._silence.disarm()
        return self._halt()

    def heard_from(self, pattern_name: str, running: bool = True) -> None:
        """A heartbeat of a pattern; keeps the active one from being declared silent.

        Only a running (active or paused) pattern counts: a restarted process that reuses the
        name reports stopped, and must not keep the dead one's last command alive.
        """
        if running and pattern_name and pattern_name == self.active_pattern:
            self._silence.feed(self._clock())

    def request(self, pattern_name: str, command: LegCommandSet) -> tuple[CommandAnswer, str, Optional[Published]]:
        """Handle a leg_command_request; return the answer and what to publish (if accepted)."""
        if self.emergency_stop:
            return CommandAnswer.EMERGENCY_STOP, "emergency stop engaged: every command is refused", None
        if not self.active_pattern or pattern_name != self.active_pattern:
            active = self.active_pattern or "none"
            return (CommandAnswer.NOT_ACTIVE_PATTERN,
                    f"{pattern_name!r} is not the active pattern (active: {active})", None)
        problem = validate_command(command, self.limits)
        if problem:
            return CommandAnswer.INVALID_COMMAND, problem, None
        self.heard_from(pattern_name)
        self._table.merge(normalised(command))  # onto the halt table every change of pattern starts from
        self._source = pattern_name
        return CommandAnswer.ACCEPTED, "accepted", Published(self._table.copy(), pattern_name)

    def engage_emergency_stop(self) -> Published:
        self.emergency_stop = True
        return self._halt()

    def release_emergency_stop(self) -> None:
        """Commands are accepted again; the legs stay halted until the active pattern commands."""
        self.emergency_stop = False
        if self.active_pattern:
            self._silence.feed(self._clock())

    # ----------------------------------------------------------------- periodic
    def check_silence(self) -> Optional[Published]:
        """Halt once when the active pattern has been silent longer than the timeout."""
        if not self.active_pattern or not self._silence.expired(self._clock()):
            return None
        return self._halt()

    @property
    def silence_halted(self) -> bool:
        return self._silence.tripped


    def repeat(self) -> Published:
        """The latched table for a periodic re-send: new_acel_profile only rides the first message."""
        self._table.new_acel_profile = [False] * len(self._table.new_acel_profile)
        return Published(self._table.copy(), self._source)

    def halt(self) -> Published:
        """Halt every leg (a lockstep participant given up on); the active pattern stays active."""
        return self._halt()

    def _halt(self) -> Published:
        self._table = LegCommandSet.halt()
        self._source = ""
        return Published(self._table.copy(), "")


class RelayRateLimiter:
    """Thins a stream to at most `rate_hz` on fixed time slots (times in ns, any clock).

    Fixed slots keep the average at the limit despite arrival jitter (a "time since the last one"
    rule loses rate to jitter); a message arriving up to `early_fraction` of a period before its
    slot counts; a long gap, or a clock that went backwards (sim reset), restarts the slots.
    """

    def __init__(self, rate_hz: float, early_fraction: float = 0.1) -> None:
        if rate_hz <= 0.0:
            raise ValueError("the relay rate must be positive")
        self.period_ns = int(1e9 / rate_hz)
        self._early_ns = int(early_fraction * self.period_ns)
        self._last_ns: Optional[int] = None
        self._next_ns = 0

    def due(self, now_ns: int) -> bool:
        if self._last_ns is None or now_ns < self._last_ns:
            return True
        return now_ns >= self._next_ns - self._early_ns

    def relayed(self, now_ns: int) -> None:
        on_schedule = self._last_ns is not None and self._last_ns <= now_ns < self._next_ns + self.period_ns
        self._next_ns = (self._next_ns if on_schedule else now_ns) + self.period_ns
        self._last_ns = now_ns
