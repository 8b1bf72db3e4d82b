"""A script in step with a lockstep simulation: it holds a tick while it decides, and says when it
will decide again (docs/simulation.md "Lockstep").

`LockstepDriver` is a participant of the command interface's barrier (clhero_core.lockstep). It
holds one tick, its *horizon*: the simulation waits there while the script looks at what happened
up to it and gives its orders (they name the horizon and act at the next tick). `advance()` lets
the simulation run `decision_period_s` of sim time without the script (a lease) and returns once
the next tick that waits for it has come and everything up to it has arrived here: the leg state
and the ground truth of that tick, and every pattern state the patterns had published by the
tick before. What the script then sees is the same on every run, at any speed and on any load.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import Callable, Optional, Sequence

from rclpy.node import Node

from clhero_core.lockstep import tick_period_ns
from clhero_core.ros.messages import set_stamp_ns
from clhero_core.ros.messages import stamp_ns as stamp_ns_of_message  # the name stamp_ns is a local here
from clhero_core.ros.qos import LOCKSTEP_QOS
from clhero_core.ros.spinning import steady_clock
from clhero_core.ros.topics import LOCKSTEP_ACK, LOCKSTEP_TICK
from clhero_msgs.msg import LockstepAck, LockstepTick

#: The name a harness joins the barrier with (the bring-up names it in lockstep_participants).
HARNESS_PARTICIPANT = "sim_session"
#: In the barrier the script re-sends its latest acknowledgement this often [s of wall time]: holding
#: a tick it says it lives (the barrier drops a participant silent for its lockstep_timeout_s), and
#: one sent before the command interface's subscription matched this script's publisher (the first
#: ticks: a volatile topic drops it) still arrives.
KEEP_ALIVE_PERIOD_S = 0.25
#: How often a wait for the next tick looks whether the stack is still there [s of wall time].
WAIT_POLL_S = 0.05
#: How often a tick that has come looks whether its data has arrived too [s of wall time].
DATA_POLL_S = 0.001


#: How long the script waits for a tick before it says what it waits for [s of wall time].
WAIT_NOTICE_S = 10.0


class LockstepFault(RuntimeError):
    """The barrier gave up on a participant (it did not acknowledge a tick in time)."""


class LockstepDriver:
    """The script's side of the barrier, on a node of the script's (spun elsewhere)."""

    def __init__(self, node: Node, decision_period_s: float, ready: Callable[[int, dict[str, int]], bool],
                 participant: str = HARNESS_PARTICIPANT) -> None:
        """ready(tick_ns, states_published): True once the script has received everything up to a
        tick (its leg state, its ground truth, as many pattern_state messages of each pattern as it
        had published: the one of sequence one less)."""
        self.participant = participant
        self.decision_period_ns = tick_period_ns(1.0 / decision_period_s)
        self._ready = ready
        self._condition = threading.Condition()
        self._tick: Optional[LockstepTick] = None  # the newest tick that waits for this script
        self._fault = ""
        #: The tick the script holds [ns of sim time] (None before the first).
        self.horizon_ns: Optional[int] = None
        self._awaited_order_id = 0
        self._in_barrier = False  # its latest acknowledgement is re-sent now and then
        self._publisher = node.create_publisher(LockstepAck, LOCKSTEP_ACK, LOCKSTEP_QOS)
        self._ack = LockstepAck(participant=participant, lease_until_ns=-1)
        node.create_subscription(LockstepTick, LOCKSTEP_TICK, self._on_tick, LOCKSTEP_QOS)
        node.create_timer(KEEP_ALIVE_PERIOD_S, self._keep_alive, clock=steady_clock())

    @property
    def horizon_s(self) -> float:
        return (self.horizon_ns or 0) * 1e-9

    def order_sent(self, order_id: int) -> None:
        """An order the script sent: the tick it holds completes only once every pattern has it."""
        self._awaited_order_id = max(self._awaited_order_id, order_id)

    def _on_tick(self, message: LockstepTick) -> None:
        with self._condition:
            if message.fault:
                self._fault = message.fault
            if self.participant in message.waiting_for:
                self._tick = message
            self._condition.notify_all()

    def _keep_alive(self) -> None:
        with self._condition:  # never a half-changed acknowledgement (advance changes it)
            if self._in_barrier:
                self._publisher.publish(self._ack)

    def wait_for_first_tick(self, patterns: Sequence[str], timeout: float,
                            alive: Callable[[], None] = lambda: None) -> None:
        """Hold the first tick that waits for this script once every one of these patterns is in
        the barrier (the stack is then in its first state, complete)."""
        self._wait_for_tick_after(-1, timeout, alive, set(patterns))

    def advance(self, timeout: float, alive: Callable[[], None] = lambda: None) -> None:
        """Let the simulation run one decision period, and hold the next tick that waits for this
        script once everything up to it has arrived. alive() raises when the stack died."""
        if self.horizon_ns is None:
            raise RuntimeError("no tick held yet: wait_for_first_tick first")
        with self._condition:
            ack = self._ack
            set_stamp_ns(ack.header.stamp, self.horizon_ns)
            ack.lease_until_ns = self.horizon_ns + self.decision_period_ns - 1
            ack.order_id = self._awaited_order_id
            self._publisher.publish(ack)
        self._wait_for_tick_after(self.horizon_ns, timeout, alive)

    def _wait_for_tick_after(self, after_ns: int, timeout: float, alive: Callable[[], None],
                             patterns: frozenset[str] | set[str] = frozenset()) -> None:
        started = time.monotonic()
        deadline = started + timeout
        notice_at = started + WAIT_NOTICE_S
        while True:
            if time.monotonic() > notice_at:  # say what the script waits for, once a notice period
                notice_at = time.monotonic() + WAIT_NOTICE_S
                with self._condition:
                    newest = self._tick
                print(f"lockstep: the script has waited {time.monotonic() - started:.0f} s for a tick after "
                      f"{after_ns * 1e-9:.3f} s; the newest waiting for it: "
                      f"{'none' if newest is None else f'{stamp_ns_of_message(newest.header.stamp) * 1e-9:.3f} s'}"
                      + ("" if newest is None else f", its data in: {self._ready(stamp_ns_of_message(newest.header.stamp), dict(zip(newest.patterns, newest.states_published)))}"
                         f", patterns {dict(zip(newest.patterns, newest.states_published))}"), file=sys.stderr, flush=True)
            with self._condition:
                if self._fault:
                    raise LockstepFault(self._fault)
                tick = self._tick
                stamp_ns = None if tick is None else stamp_ns_of_message(tick.header.stamp)
                if stamp_ns is None or stamp_ns <= after_ns:
                    self._condition.wait(WAIT_POLL_S)
                    stamp_ns = None
            if stamp_ns is not None and patterns <= set(tick.patterns) and self._ready(
                    stamp_ns, dict(zip(tick.patterns, tick.states_published))):
                with self._condition:  # held: the keep-alive says "done up to the tick before"
                    self.horizon_ns = stamp_ns
                    ack = self._ack
                    set_stamp_ns(ack.header.stamp, stamp_ns - 1)
                    ack.lease_until_ns = -1
                    self._in_barrier = True
                return
            alive()
            if time.monotonic() > deadline:
                raise TimeoutError(f"no lockstep tick after {after_ns * 1e-9:.3f} s of sim time came within "
                                   f"{timeout:g} s" + (f" (waiting for {', '.join(tick.waiting_for)})" if tick else ""))
            if stamp_ns is not None:
                time.sleep(DATA_POLL_S)  # the tick is here, its data still on the way

    def leave(self) -> None:
        """The script stops driving: the simulation runs on without it."""
        with self._condition:
            self._in_barrier, self._tick, self.horizon_ns = False, None, None
        self._publisher.publish(LockstepAck(participant=self.participant, leaving=True))

    def join(self, patterns: Sequence[str], timeout: float, alive: Callable[[], None] = lambda: None) -> None:
        """Join the barrier again (after leave) and hold the first tick that then waits for it."""
        with self._condition:
            ack = self._ack
            ack.header.stamp.sec = ack.header.stamp.nanosec = 0
            ack.lease_until_ns, ack.order_id = -1, self._awaited_order_id
            self._publisher.publish(ack)
            self._in_barrier = True
        self._wait_for_tick_after(-1, timeout, alive, set(patterns))
