"""A process of gait patterns in a lockstep simulation: its ticks and its acknowledgements.

One per process, beside the shared LegStateCache (whose leg states are the ticks): every pattern
of the process is a member; the process acknowledges a tick on `lockstep_ack` once every member's
FSM thread has finished acting on it (clhero_core.lockstep.TickAcknowledger), under the name of
its first pattern node. docs/simulation.md "Lockstep".
"""

from __future__ import annotations

from typing import Callable

from rclpy.node import Node

from clhero_core.lockstep import AcknowledgementContent, TickAcknowledger
from clhero_core.ros.messages import set_stamp_ns
from clhero_core.ros.qos import LOCKSTEP_QOS
from clhero_core.ros.topics import LOCKSTEP_ACK
from clhero_msgs.msg import LockstepAck


class PatternTicks:
    """The ticks a pattern process sees and the acknowledgements it sends."""

    def __init__(self, node: Node) -> None:
        self.participant = node.get_name()
        self._context = node.context
        self._publisher = node.create_publisher(LockstepAck, LOCKSTEP_ACK, LOCKSTEP_QOS)
        self._message = LockstepAck(participant=self.participant, pattern_process=True)
        self.acknowledger = TickAcknowledger(self._publish)
        self._tick_hooks: list[Callable[[int], None]] = []

    @property
    def now_ns(self) -> int:
        """The latest tick [ns of sim time] (-1 before the first)."""
        tick = self.acknowledger.tick_ns
        return -1 if tick is None else tick

    def add_member(self, pattern_name: str, on_tick: Callable[[int], None], quiescent: Callable[[], bool],
                   orders_received: Callable[[], int], states_published: Callable[[], int]) -> None:
        """A pattern of the process: on_tick(stamp_ns) applies its orders due at a new tick and wakes
        its FSM thread; the rest as TickAcknowledger.add_member."""
        self._message.patterns = [*self._message.patterns, pattern_name]
        self._tick_hooks.append(on_tick)
        self.acknowledger.add_member(pattern_name, quiescent, orders_received, states_published)

    def on_leg_state(self, stamp_ns: int) -> None:
        """A leg state arrived (executor thread): a new tick, or a repeated one answered again."""
        self.acknowledger.on_tick(stamp_ns, self._act_on_tick)

    def _act_on_tick(self, stamp_ns: int) -> None:
        for on_tick in self._tick_hooks:
            on_tick(stamp_ns)

    def _publish(self, content: AcknowledgementContent) -> None:
        message = self._message
        set_stamp_ns(message.header.stamp, content.tick_ns)
        message.order_id = content.order_id
        message.states_published = [sequence for _, sequence in content.states_published]
        try:
            self._publisher.publish(message)
        except RuntimeError:  # rclpy's RCLError: the context went while an FSM thread acknowledged
            if self._context.ok():
                raise  # not a shutdown: the thread dies loudly and the barrier names the process
            # shutting down: the barrier goes with the stack, nothing waits for this acknowledgement
