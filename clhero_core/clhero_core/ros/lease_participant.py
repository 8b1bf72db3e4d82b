"""A node's place in a lockstep simulation's barrier a lease ahead (clhero_core.lockstep,
LeaseAcknowledger): for a node that follows the simulation's outputs without deciding anything
(the leg odometry, the SLAM). It acknowledges what it has worked on, on `lockstep_ack`, and says
when it leaves, so that the barrier stops waiting for it."""

from __future__ import annotations

from rclpy.node import Node

from clhero_msgs.msg import LockstepAck

from ..lockstep import LeaseAcknowledger, stamp_ns_of
from .messages import set_stamp_ns
from .qos import LOCKSTEP_QOS
from .topics import LOCKSTEP_ACK


class LeaseParticipant:
    def __init__(self, node: Node, lease_s: float) -> None:
        self._node = node
        self._publisher = node.create_publisher(LockstepAck, LOCKSTEP_ACK, LOCKSTEP_QOS)
        self._lease = LeaseAcknowledger(stamp_ns_of(lease_s), self._acknowledge)

    def done(self, stamp_ns: int) -> bool:
        """Everything up to this stamp is worked on; True when an acknowledgement went out."""
        return self._lease.state_done(stamp_ns)

    def leave(self) -> None:
        """The node stops (call before destroying it): the barrier stops waiting for it."""
        if self._node.context.ok():
            self._acknowledge(0, 0, leaving=True)

    def _acknowledge(self, stamp_ns: int, lease_until_ns: int, leaving: bool = False) -> None:
        acknowledgement = LockstepAck(participant=self._node.get_name(), lease_until_ns=lease_until_ns,
                                      leaving=leaving)
        set_stamp_ns(acknowledgement.header.stamp, stamp_ns)
        self._publisher.publish(acknowledgement)
