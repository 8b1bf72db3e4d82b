"""A pattern process' acknowledgements (clhero_gait_controller/pattern_ticks.py) at shutdown: an
FSM thread that acknowledges after the context went says nothing (the barrier is gone with the
stack), and a publish that fails while the context lives raises."""

from __future__ import annotations

import pytest

from clhero_core.lockstep import AcknowledgementContent


def _ticks(ros_context):
    import rclpy

    from clhero_gait_controller.pattern_ticks import PatternTicks

    node = rclpy.create_node("tripod_ticks", context=ros_context)
    return node, PatternTicks(node)


CONTENT = AcknowledgementContent(10_000_000, 0, (("tripod", 1),))


def test_an_acknowledgement_after_shutdown_is_dropped_without_a_traceback(ros_context):
    import rclpy

    node, ticks = _ticks(ros_context)
    ticks._publish(CONTENT)  # while the context lives: published
    rclpy.shutdown(context=ros_context)
    ticks._publish(CONTENT)  # the FSM thread late at shutdown: nothing raised
    node.destroy_node()


def test_a_failed_acknowledgement_while_the_context_lives_raises(ros_context):
    node, ticks = _ticks(ros_context)

    class Failing:
        def publish(self, message):
            raise RuntimeError("the publisher failed")

    ticks._publisher = Failing()
    with pytest.raises(RuntimeError, match="publisher failed"):
        ticks._publish(CONTENT)
    node.destroy_node()
