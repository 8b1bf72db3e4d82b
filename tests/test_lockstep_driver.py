"""A script's side of the lockstep barrier (clhero_harness/lockstep_driver.py) on real DDS, against a
stand-in for the command interface: an acknowledgement sent before the command interface's
subscription matched the script's publisher (the first ticks of a stack) still arrives, because the
script re-sends its latest one while it is in the barrier, holding a tick or waiting for the next;
once it has left, it sends nothing more."""

from __future__ import annotations

import threading
import time

from clhero_core.lockstep import ANNOUNCE_PERIOD_S
from clhero_core.ros.messages import set_stamp_ns, stamp_ns
from clhero_core.ros.qos import LOCKSTEP_QOS
from clhero_core.ros.topics import LOCKSTEP_ACK, LOCKSTEP_TICK

MS = 1_000_000
DECISION_PERIOD_S = 0.01
TIMEOUT_S = 10.0


def wait_for(predicate, timeout: float = TIMEOUT_S) -> bool:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)
    return True


def test_an_acknowledgement_lost_to_late_matching_is_sent_again_until_the_script_leaves(ros_context):
    import rclpy

    from clhero_core.ros.spinning import SpinThread
    from clhero_harness.lockstep_driver import HARNESS_PARTICIPANT, KEEP_ALIVE_PERIOD_S, LockstepDriver
    from clhero_msgs.msg import LockstepAck, LockstepTick

    script = rclpy.create_node("script", context=ros_context)
    barrier = rclpy.create_node("barrier", context=ros_context)
    driver = LockstepDriver(script, DECISION_PERIOD_S, ready=lambda tick_ns, states: True)
    tick_pub = barrier.create_publisher(LockstepTick, LOCKSTEP_TICK, LOCKSTEP_QOS)
    spinner = SpinThread([script, barrier])
    try:
        def announce(tick_ns: int) -> None:
            message = LockstepTick(waiting_for=[HARNESS_PARTICIPANT], participants=[HARNESS_PARTICIPANT])
            set_stamp_ns(message.header.stamp, tick_ns)
            tick_pub.publish(message)

        holding = threading.Thread(target=driver.wait_for_first_tick, args=([], TIMEOUT_S))
        holding.start()
        while holding.is_alive():
            announce(10 * MS)
            holding.join(ANNOUNCE_PERIOD_S)
        assert driver.horizon_ns == 10 * MS
        advancing = threading.Thread(target=driver.advance, args=(TIMEOUT_S,))
        advancing.start()  # its acknowledgement of 10 ms goes out now, to nobody
        time.sleep(2 * KEEP_ALIVE_PERIOD_S)
        heard: list[LockstepAck] = []
        barrier.create_subscription(LockstepAck, LOCKSTEP_ACK, heard.append, LOCKSTEP_QOS)  # matched late
        assert wait_for(lambda: any(stamp_ns(ack.header.stamp) == 10 * MS for ack in heard)), \
            "the acknowledgement of the tick held was never sent again"
        ack = next(ack for ack in heard if stamp_ns(ack.header.stamp) == 10 * MS)
        assert ack.participant == HARNESS_PARTICIPANT and ack.lease_until_ns == 20 * MS - 1 and not ack.leaving
        assert advancing.is_alive()  # still waiting for the next tick
        while advancing.is_alive():
            announce(20 * MS)
            advancing.join(ANNOUNCE_PERIOD_S)
        assert driver.horizon_ns == 20 * MS
        driver.leave()
        assert wait_for(lambda: heard and heard[-1].leaving)
        count = len(heard)
        time.sleep(3 * KEEP_ALIVE_PERIOD_S)
        assert len(heard) == count  # left: nothing more
    finally:
        spinner.stop()
        script.destroy_node()
        barrier.destroy_node()
