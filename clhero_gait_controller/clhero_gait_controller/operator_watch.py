"""Who a walk belongs to, and whether the robot still hears them (plain Python, no ROS).

An operator on another machine (the control terminal over Wi-Fi, thesis 8.3.2) orders a walk and
then says nothing until the next order; if its link dies, nothing on the robot would notice.
So every front end that orders from afar names itself (GaitPatternControl.operator_id) and
publishes a heartbeat; the robot notes each heartbeat's arrival on its own steady clock (the two
machines' clocks are not compared). The walk belongs to the operator that started or continued
it, and when that operator has been silent for `timeout_s` the manager stops the walk. Orders
from the robot itself (operator_id "") tie the walk to nobody: a navigation stack or script on
the robot keeps its own freshness timeouts (cmd_vel, Joy).

Why a heartbeat and not DDS liveliness: automatic liveliness is asserted by the DDS threads of the
front end's process, so a terminal whose own loop hangs would still look alive, and its lease
travels with discovery traffic whose timing a lossy link stretches; a heartbeat sent by the
front end's own timer, timed where the robot acts on it, says exactly what matters.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

#: Operators silent this many timeouts are dropped from the list of those heard.
FORGET_AFTER_TIMEOUTS = 30.0


@dataclass
class OperatorWatch:
    """Heartbeat arrivals per operator, and the operator the current walk is tied to."""

    timeout_s: float
    last_heard: dict[str, float] = field(default_factory=dict)
    walk_operator: str = ""

    def heard(self, operator_id: str, now: float) -> None:
        if operator_id:
            self.last_heard[operator_id] = now

    def silence(self, operator_id: str, now: float) -> float:
        """Seconds since the operator's last heartbeat (infinite if never heard)."""
        heard = self.last_heard.get(operator_id)
        return float("inf") if heard is None else max(0.0, now - heard)

    def is_heard(self, operator_id: str, now: float) -> bool:
        """The robot itself ("") always is; an operator while its silence is within the timeout."""
        return not operator_id or self.silence(operator_id, now) <= self.timeout_s

    def tie(self, operator_id: str) -> None:
        """The walk now belongs to this operator ("" = to nobody)."""
        self.walk_operator = operator_id

    def release(self) -> None:
        self.walk_operator = ""

    def lost(self, now: float) -> Optional[str]:
        """The walk's operator when it has gone silent past the timeout, else None."""
        if self.walk_operator and not self.is_heard(self.walk_operator, now):
            return self.walk_operator
        return None

    def heard_lately(self, now: float) -> list[tuple[str, float]]:
        """(operator, silence) of every operator heard within FORGET_AFTER_TIMEOUTS timeouts, the
        others forgotten (the walk's own operator stays listed while the walk is tied to it)."""
        horizon = FORGET_AFTER_TIMEOUTS * self.timeout_s
        for operator_id in [name for name in self.last_heard
                            if name != self.walk_operator and self.silence(name, now) > horizon]:
            del self.last_heard[operator_id]
        return sorted((name, self.silence(name, now)) for name in self.last_heard)
