"""A node's place in a lockstep simulation's barrier a lease ahead (clhero_core.lockstep,
LeaseAcknowledger): for a node that follows the simulation's outputs without deciding anything
(the leg odometry, the SLAM). It acknowledges what it has worked on, on `lockstep_ack`, and says
when it leaves, so that the barrier stops waiting for it."""

from __future__ import annotations

from rclpy.node import Node

from clhero_msgs.msg import LockstepAck, LockstepTick

from ..lockstep import LeaseAcknowledger, stamp_ns_of
from .messages import set_stamp_ns, stamp_ns
from .qos import LOCKSTEP_QOS
from .topics import LOCKSTEP_ACK, LOCKSTEP_TICK


class LeaseParticipant:
    """The acknowledgements of one follower node. When the command interface announces that a
    tick waits for it although its last acknowledgement covers the tick, that one was lost (sent
    before the command interface listened) and goes out again (LeaseAcknowledger.waited_for),
    whether or not the follower's input repeats while a tick waits (the leg states of a first
    tick do, the SLAM's scans do not)."""

    def __init__(self, node: Node, lease_s: float) -> None:
        self._node = node
        self._leaving = False
        self._publisher = node.create_publisher(LockstepAck, LOCKSTEP_ACK, LOCKSTEP_QOS)
        self._lease = LeaseAcknowledger(stamp_ns_of(lease_s), self._acknowledge)
        node.create_subscription(LockstepTick, LOCKSTEP_TICK, self._on_waiting_tick, LOCKSTEP_QOS)

    def done(self, stamp_ns: int) -> bool:
        """Everything up to this stamp is worked on; True when an acknowledgement went out."""
        return self._lease.state_done(stamp_ns)

    def join(self) -> None:
        """Join before the first input (LeaseAcknowledger.join): a follower waited for from the
        first tick whose input does not come with it."""
        self._lease.join()

    def leave(self) -> None:
        """The node stops (call before destroying it): the barrier stops waiting for it."""
        self._leaving = True
        if self._node.context.ok():
            self._acknowledge(0, 0, leaving=True)

    def _on_waiting_tick(self, message: LockstepTick) -> None:
        if not self._leaving and self._node.get_name() in message.waiting_for:
            self._lease.waited_for(stamp_ns(message.header.stamp))

    def _acknowledge(self, stamp_ns: int, lease_until_ns: int, leaving: bool = False) -> None:
        acknowledgement = LockstepAck(participant=self._node.get_name(), lease_until_ns=lease_until_ns,
                                      leaving=leaving)
        set_stamp_ns(acknowledgement.header.stamp, stamp_ns)
        self._publisher.publish(acknowledgement)
