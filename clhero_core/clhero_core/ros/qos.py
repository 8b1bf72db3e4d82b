"""The QoS profiles of the clhero topics: which stream may lose what, and how deep each queue is."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: Leg commands and orders: reliable, a short queue (never replay a backlog of stale commands).
COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
#: Leg state streams: reliable (lost nothing up to 2-5 kHz here), the newest sample matters.
STATE_QOS = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
#: The command interface's legs_state input: deep enough to hold 100 ms of 200 Hz states, so that a
#: relay that falls behind for a moment (a simulation running ahead, held back only at 50 ms of
#: lag) thins a backlog on its stamps instead of losing relay slots to a full queue.
RELAY_INPUT_QOS = QoSProfile(depth=20, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
#: Status topics: latched, a late subscriber gets the last value.
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
#: Streams whose newest sample is all that matters and whose freshness timeout on the robot does
#: the safety (operator heartbeats, cmd_vel, Joy): best effort, so a lossy link never holds new
#: samples back behind retransmissions of stale ones; a short queue keeps a pad's press and
#: release that arrive together. A best-effort subscription matches reliable publishers too
#: (navigation stacks, joy_node).
STREAM_QOS = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)
#: Orders to patterns: reliable and deep enough for bursts of orders.
ORDER_QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
#: The manager's publisher of orders: as ORDER_QOS, and its last 50 orders kept for a late joiner
#: that asks for them (a recorder, which subscribes transient local where every publisher offers
#: it: a run's recording has its first order even when the recorder matched after it). The
#: patterns subscribe to the history too (an order is not lost to a late match) and drop those of
#: their name from before their registration (RegisterGaitPattern.last_order_id).
ORDER_HISTORY_QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                               durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Measuring streams (the simulation's ground truth; the harness' observer of every sample): a
#: reader held up for a moment must lose nothing, and a reliable writer drops what its history no
#: longer holds: 2.5 s of 200 Hz on either side.
MEASUREMENT_QOS = QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
#: The streams a lockstep follower maps from their first sample (the laser's scans, the leg
#: odometry): as MEASUREMENT_QOS, and what the writer holds is offered to a late joiner that asks
#: for it (a follower whose subscription matched after the first samples went out: the SLAM, a
#: recorder). A volatile subscription matches it as well.
MEASUREMENT_HISTORY_QOS = QoSProfile(depth=MEASUREMENT_QOS.depth, reliability=ReliabilityPolicy.RELIABLE,
                                     history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Lockstep acknowledgements and waiting ticks: reliable, none may be lost (a lost one costs a
#: tick a timeout), deep enough for every participant's acknowledgements of a burst of ticks.
LOCKSTEP_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
