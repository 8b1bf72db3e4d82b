"""Lockstep simulation: the physics advances past a tick only once every participant has acted on it.

Plain Python, no ROS (docs/simulation.md "Lockstep"). A *tick* is a leg state on the decision
grid: its sim-time stamp [ns] is a whole multiple of the tick period (the simulation's
`lockstep_rate_hz`, the command interface's `state_relay_rate_hz`: the bring-up profile sets both
from one value). The simulation publishes the tick's state and waits; the command interface relays
it to the patterns, waits until every participant has acknowledged it (`TickBarrier`) and answers
with the tick's `legs_command`; only then does the physics go on. A participant acknowledges once
it has acted on the tick: a pattern process once every FSM thread waits for a later tick or an
order (`TickAcknowledger`), a script once it has decided (it may lease ticks ahead: it needs none
until its next decision). Orders act at the first tick after the one they were decided on
(`OrderQueue`), so that a pattern never sees an order half-way through a tick's work. Wall time
only guards the processes: a participant silent for the barrier's timeout is named, dropped and
the legs halted.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any, Callable, Optional, Sequence

#: act_after_ns of an order that acts as soon as it arrives (not in step with the simulation).
ACT_ON_ARRIVAL = -1
#: lease_until_ns of a participant that needs every tick.
NO_LEASE = -1
#: While a tick waits for its participants, the command interface announces it again this often
#: [s of wall time]: the simulation, waiting for the tick's answer, hears from it that it lives and
#: waits for a participant that lives (a script deciding for as long as it needs).
ANNOUNCE_PERIOD_S = 0.25


def tick_period_ns(rate_hz: float) -> int:
    """The tick period of a decision rate [ns]; ValueError for a rate that is not positive."""
    if not rate_hz > 0.0:
        raise ValueError(f"a tick rate must be positive, got {rate_hz!r}")
    return int(round(1e9 / rate_hz))


def on_tick_grid(stamp_ns: int, period_ns: int) -> bool:
    """True when a leg state's stamp is a tick (a whole multiple of the tick period)."""
    return stamp_ns >= 0 and stamp_ns % period_ns == 0


def stamp_ns_of(sim_time_s: float) -> int:
    """A sim time as the integer stamp every message of the simulation carries [ns]."""
    return int(round(sim_time_s * 1e9))


# ===================================================================== the command interface's barrier


@dataclass
class Participant:
    """What the barrier knows of one participant: its latest acknowledgement and when it was heard."""

    name: str
    pattern_process: bool = False
    acknowledged_ns: int = -1
    lease_until_ns: int = NO_LEASE
    order_id: int = 0
    states_published: dict[str, int] = field(default_factory=dict)
    heard_wall_s: Optional[float] = None  # None: expected, never heard yet

    def done_with(self, tick_ns: int) -> bool:
        return self.acknowledged_ns >= tick_ns or self.lease_until_ns >= tick_ns


@dataclass(frozen=True)
class Acknowledgement:
    """One LockstepAck, as the barrier reads it."""

    participant: str
    tick_ns: int
    pattern_process: bool = False
    order_id: int = 0
    lease_until_ns: int = NO_LEASE
    leaving: bool = False
    #: Pattern processes: pattern name -> how many pattern_state messages it has published.
    states_published: tuple[tuple[str, int], ...] = ()


class TickBarrier:
    """Which participants a tick waits for, and when it is complete (the command interface's core).

    Participants join with their first acknowledgement; `expected` ones (a script that drives the
    simulation, named by the bring-up) are waited for from the first tick on. A tick is complete
    once every participant has acknowledged it (or leased past it), and every pattern process has
    received every order the other participants issued before acknowledging (their order_id):
    an order decided on a tick is then sure to act on the next one.
    """

    def __init__(self, expected: Sequence[str] = (), timeout_s: float = 5.0, join_timeout_s: float = 60.0) -> None:
        self.timeout_s = timeout_s
        self.join_timeout_s = join_timeout_s
        self.participants: dict[str, Participant] = {name: Participant(name) for name in expected if name}
        self.pending_ns: Optional[int] = None
        self.completed_ns: Optional[int] = None
        self._pending_since_wall_s = 0.0
        self._first_tick_wall_s: Optional[float] = None
        self._announced_wall_s = -float("inf")

    # ----------------------------------------------------------------- inputs
    def tick(self, stamp_ns: int, wall_s: float) -> bool:
        """A tick was relayed; True when it is complete at once (nobody to wait for)."""
        if self._first_tick_wall_s is None:
            self._first_tick_wall_s = wall_s
        if stamp_ns == self.pending_ns:
            return False  # the same tick again (the simulation repeats a tick nobody answered)
        if self.completed_ns is not None and stamp_ns <= self.completed_ns:
            return stamp_ns == self.completed_ns  # answered before: answer again
        self.pending_ns = stamp_ns
        self._pending_since_wall_s = wall_s
        return self._complete_pending()

    def acknowledge(self, ack: Acknowledgement, wall_s: float) -> bool:
        """A participant's acknowledgement; True when it completed the pending tick."""
        if ack.leaving:
            self.participants.pop(ack.participant, None)
            return self._complete_pending()
        participant = self.participants.get(ack.participant)
        if participant is None:
            participant = self.participants[ack.participant] = Participant(ack.participant)
        participant.pattern_process = ack.pattern_process
        participant.acknowledged_ns = max(participant.acknowledged_ns, ack.tick_ns)
        participant.lease_until_ns = ack.lease_until_ns
        participant.order_id = max(participant.order_id, ack.order_id)
        for name, sequence in ack.states_published:
            participant.states_published[name] = max(sequence, participant.states_published.get(name, -1))
        participant.heard_wall_s = wall_s
        return self._complete_pending()

    def drop(self, names: Sequence[str]) -> bool:
        """Give up on participants (overdue); True when that completed the pending tick."""
        for name in names:
            self.participants.pop(name, None)
        return self._complete_pending()

    # ----------------------------------------------------------------- queries
    def awaited_order_id(self) -> int:
        """The highest order id another participant needs every pattern process to have received."""
        return max((p.order_id for p in self.participants.values() if not p.pattern_process), default=0)

    def received_order_id(self) -> int:
        """The highest order id every pattern process has received (0 without pattern processes)."""
        return min((p.order_id for p in self.participants.values() if p.pattern_process), default=0)

    def runs_pattern(self, name: str) -> bool:
        """True when a pattern process in the barrier runs this pattern (it named it in its
        acknowledgements): every tick waits for it, and it is dropped when it falls silent."""
        return name in self.states_published()

    def states_published(self) -> dict[str, int]:
        """Every pattern of the pattern processes in the barrier -> how many pattern_state messages
        it had published by their latest acknowledgements."""
        sequences: dict[str, int] = {}
        for participant in self.participants.values():
            sequences.update(participant.states_published)
        return dict(sorted(sequences.items()))

    def waiting_for(self) -> list[str]:
        """Who the pending tick still waits for (sorted; empty when none is pending)."""
        tick = self.pending_ns
        if tick is None:
            return []
        waiting = {p.name for p in self.participants.values() if not p.done_with(tick)}
        patterns = [p for p in self.participants.values() if p.pattern_process]
        awaited = self.awaited_order_id()
        waiting.update(p.name for p in patterns if p.order_id < awaited)
        return sorted(waiting)

    def waits_for_others(self) -> bool:
        """True when the pending tick waits for a participant that is not a pattern process."""
        return any(not self.participants[name].pattern_process for name in self.waiting_for())

    def announcement_due(self, wall_s: float) -> bool:
        """True when the pending tick is to be announced again (ANNOUNCE_PERIOD_S since the last)."""
        return self.pending_ns is not None and wall_s - self._announced_wall_s >= ANNOUNCE_PERIOD_S

    def announced(self, wall_s: float) -> None:
        """The pending tick (or the fault) was announced."""
        self._announced_wall_s = wall_s

    def overdue(self, wall_s: float) -> list[str]:
        """The participants the pending tick has waited for too long: timeout_s since the tick
        came or since they were last heard (a participant holding a tick re-sends its
        acknowledgement to show it lives), join_timeout_s for an expected one never heard; a
        pattern process that acknowledged it but lacks an order another participant issued (lost
        on its way) timeout_s since the tick came, however often it acknowledges."""
        if self.pending_ns is None:
            return []
        late = []
        for name in self.waiting_for():
            participant = self.participants[name]
            if participant.heard_wall_s is None:
                since = self._first_tick_wall_s if self._first_tick_wall_s is not None else wall_s
                if wall_s - since > self.join_timeout_s:
                    late.append(name)
            elif participant.done_with(self.pending_ns):  # it acknowledged, but an order it awaits never came:
                if wall_s - self._pending_since_wall_s > self.timeout_s:  # its repeats do not show it lives on
                    late.append(name)
            elif wall_s - max(self._pending_since_wall_s, participant.heard_wall_s) > self.timeout_s:
                late.append(name)
        return late

    def _complete_pending(self) -> bool:
        if self.pending_ns is None or self.waiting_for():
            return False
        self.completed_ns, self.pending_ns = self.pending_ns, None
        return True


# ===================================================================== a follower: a lease ahead

class LeaseAcknowledger:
    """A participant that follows the leg states without deciding anything (the leg odometry):
    it acknowledges the newest state it has worked on with a lease `lease_ns` beyond it, so the
    simulation runs on without waiting for it while it keeps within the lease, and waits (nothing
    lost, nothing skipped) when it falls further behind. An acknowledgement goes out at the first
    state and then once half the lease is used up: a few a second, not one per tick. A state seen
    again (the simulation repeats a tick nobody answered yet) repeats the last acknowledgement: one
    sent before the command interface listened is not lost for good."""

    def __init__(self, lease_ns: int, send: Callable[[int, int], None]) -> None:
        if lease_ns <= 0:
            raise ValueError(f"a lease must be positive, got {lease_ns} ns")
        self.lease_ns = lease_ns
        self._send = send  # send(acknowledged stamp [ns], lease until [ns])
        self._last: Optional[tuple[int, int]] = None  # the last acknowledgement sent
        self._newest_ns: Optional[int] = None  # the newest state seen

    def state_done(self, stamp_ns: int) -> bool:
        """A leg state is worked on; True when an acknowledgement went out for it."""
        last, newest = self._last, self._newest_ns
        self._newest_ns = stamp_ns if newest is None else max(newest, stamp_ns)
        if last is not None and newest is not None and stamp_ns <= newest:  # seen again: the stack waits
            self._send(*last)
            return True
        if last is not None and stamp_ns < last[0] + self.lease_ns // 2:
            return False
        self._last = (stamp_ns, stamp_ns + self.lease_ns)
        self._send(*self._last)
        return True

    def join(self) -> None:
        """Join the barrier before any input came (a follower waited for from the first tick whose
        input does not come with every tick, as the SLAM's scans): nothing before sim time 0 to
        work on, the simulation may run a lease ahead of it; the inputs it then misses come from
        their publishers' history (the scans' and the odometry's are transient local)."""
        if self._last is None:
            self._last = (0, self.lease_ns)
            self._send(*self._last)

    def waited_for(self, tick_ns: int) -> bool:
        """The barrier announced that a tick waits for this follower: when the last acknowledgement
        covers that tick, it was lost (sent before the command interface listened) and goes out
        again (True); when it does not, the follower is behind and the barrier's timeout is its
        to run out."""
        last = self._last
        if last is None or last[1] < tick_ns:
            return False
        self._send(*last)
        return True


# ===================================================================== a pattern process
class OrderQueue:
    """Orders that act at the first tick stamped after their act_after_ns (thread-safe)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._waiting: list[tuple[int, int, Any]] = []  # (act_after_ns, arrival index, order)
        self._arrivals = 0

    def put(self, act_after_ns: int, order: Any) -> None:
        with self._lock:
            self._waiting.append((act_after_ns, self._arrivals, order))
            self._arrivals += 1

    def due(self, tick_ns: Optional[int]) -> list[Any]:
        """The orders that act at a tick stamped tick_ns (None: no tick yet), in arrival order."""
        with self._lock:
            ready = [entry for entry in self._waiting
                     if entry[0] == ACT_ON_ARRIVAL or (tick_ns is not None and tick_ns > entry[0])]
            if ready:
                self._waiting = [entry for entry in self._waiting if entry not in ready]
        return [order for _, _, order in sorted(ready, key=lambda entry: entry[1])]

    def __len__(self) -> int:
        with self._lock:
            return len(self._waiting)


@dataclass
class _Member:
    name: str
    quiescent: Callable[[], bool]
    orders_received: Callable[[], int]
    states_published: Callable[[], int]


@dataclass(frozen=True)
class AcknowledgementContent:
    tick_ns: int
    order_id: int
    states_published: tuple[tuple[str, int], ...]


class TickAcknowledger:
    """When a pattern process has finished acting on its latest tick, and what it acknowledges.

    Each pattern of the process is a member: `quiescent()` is True when its FSM thread waits for a
    later tick or for an order (fsm.StateMachine.quiescent), `orders_received()` the highest order
    id it has received, `states_published()` how many pattern_state messages it has published. The process acknowledges its latest tick once every member is quiescent and
    no fire-and-forget command request is still unanswered (its effect must be in the tick).
    `maybe_acknowledge` is called whenever that may have become true: a tick, an order, an FSM
    thread going to wait, an answer arriving. Each content is acknowledged once.

    A new tick is acted on whole before anyone may acknowledge it (`on_tick`): its orders are given
    to every member while no FSM thread can look. Otherwise a thread that goes to wait meanwhile
    (a pattern stopped by one of the tick's orders) acknowledges the tick while a member that a
    later order of it starts still looks quiescent, and that member's first command comes a tick
    late, on some runs and not others.
    """

    def __init__(self, publish: Callable[[AcknowledgementContent], None]) -> None:
        self._publish = publish
        self._lock = threading.RLock()
        self._members: list[_Member] = []
        self.tick_ns: Optional[int] = None
        self._outstanding_requests = 0
        self._last: Optional[AcknowledgementContent] = None

    def add_member(self, name: str, quiescent: Callable[[], bool], orders_received: Callable[[], int],
                   states_published: Callable[[], int]) -> None:
        with self._lock:
            self._members.append(_Member(name, quiescent, orders_received, states_published))

    def new_tick(self, stamp_ns: int) -> bool:
        """A leg state arrived; True when it is a new tick (a repeated one changes nothing)."""
        with self._lock:
            if self.tick_ns is not None and stamp_ns <= self.tick_ns:
                if stamp_ns == self.tick_ns:
                    self._last = None  # the tick came again: its answer may have been lost, acknowledge again
                return False
            self.tick_ns = stamp_ns
            return True

    def on_tick(self, stamp_ns: int, act: Callable[[int], None]) -> None:
        """A leg state arrived: a new tick is acted on (act(stamp_ns): the members' orders due at
        it, their threads woken) before any acknowledgement, then acknowledged if the process is
        done with it; a repeated one is acknowledged again."""
        with self._lock:
            if self.new_tick(stamp_ns):
                act(stamp_ns)
            self.maybe_acknowledge()

    def request_sent(self) -> None:
        with self._lock:
            self._outstanding_requests += 1

    def request_answered(self) -> None:
        with self._lock:
            self._outstanding_requests = max(0, self._outstanding_requests - 1)
        self.maybe_acknowledge()

    def maybe_acknowledge(self) -> bool:
        """Acknowledge the latest tick if the process is done with it; True when it did."""
        with self._lock:
            if self.tick_ns is None or self._outstanding_requests or not self._members:
                return False
            if not all(member.quiescent() for member in self._members):
                return False
            content = AcknowledgementContent(self.tick_ns, min(member.orders_received() for member in self._members),
                                             tuple((member.name, member.states_published()) for member in self._members))
            if content == self._last:
                return False
            self._last = content
            self._publish(content)
            return True
