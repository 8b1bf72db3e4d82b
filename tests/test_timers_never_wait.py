"""The gait pattern interface's timers never wait for the command interface: with the command
interface frozen (SIGSTOP) and orders waiting for its answer back to back, the operator check and
operator_link go on at their rates and the lost-operator stop comes on time (the orders wait on
a thread of their own: gait_pattern_interface's module docstring). Real processes for the two
interfaces, real DDS."""

from __future__ import annotations

import os
import signal
import threading
import time

import pytest
import rclpy
from chain_helpers import PatternRunner, Spinner, wait_until

from clhero_bringup.profiles import Bringup, load_profile
from clhero_core.ros.qos import ORDER_HISTORY_QOS, STREAM_QOS
from clhero_core.ros.topics import OPERATOR_LINK, PATTERN_COMMAND
from clhero_gait_controller.commander import GaitCommander
from clhero_msgs.msg import OperatorLink, PatternCommand
from clhero_msgs.srv import GaitPatternControl

from test_chain_in_process import make_spinner

#: The gait pattern interface's defaults (clhero_gait_controller/config/gait_controller.yaml).
OPERATOR_TIMEOUT_S = 1.0
OPERATOR_CHECK_PERIOD_S = 1.0 / 20.0
LINK_PERIOD_S = 1.0 / 2.0
COMMAND_INTERFACE_TIMEOUT_S = 1.0
#: Scheduling and DDS on a loaded 2-core machine [s].
MARGIN_S = 0.3
FROZEN_S = 4.0

PROFILE = """processes:
  - {name: command_interface, package: clhero_gait_controller, executable: command_interface,
     parameter_files: [clhero_gait_controller/config/gait_controller.yaml]}
  - {name: gait_pattern_interface, package: clhero_gait_controller, executable: gait_pattern_interface,
     parameter_files: [clhero_gait_controller/config/gait_controller.yaml]}
"""


@pytest.mark.slow
def test_a_frozen_command_interface_stops_neither_the_operator_check_nor_operator_link(ros_context, tmp_path):
    (tmp_path / "two.yaml").write_text(PROFILE)
    bringup = Bringup(load_profile(str(tmp_path / "two.yaml")), tmp_path / "logs")
    listener = rclpy.create_node("timers_listener", context=ros_context)
    #: When the gait pattern interface's timer sent each operator_link: its header stamp, on the
    #: robot's clock (wall time here), so the listener's own scheduling does not count.
    link_sent_s: list[float] = []
    stops: list[float] = []
    listener.create_subscription(OperatorLink, OPERATOR_LINK,
                                 lambda m: link_sent_s.append(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec),
                                 STREAM_QOS)
    listener.create_subscription(PatternCommand, PATTERN_COMMAND, lambda m: stops.append(time.monotonic())
                                 if m.pattern_name == "spinner" and m.order == "stop" else None, ORDER_HISTORY_QOS)
    spinner = Spinner([listener])
    bringup.start()
    runner = PatternRunner([make_spinner(ros_context, "spinner", 1.0), make_spinner(ros_context, "other", 2.0)])
    operator = GaitCommander("frozen_ci_operator", context=ros_context, operator_id="op1")
    orderer = GaitCommander("frozen_ci_orderer", context=ros_context)
    command_interface = bringup.process_of("command_interface")
    frozen = threading.Event()
    answers: list[tuple[float, int]] = []

    def order_back_to_back() -> None:
        """Orders that wait for the frozen command interface, one after another."""
        while frozen.is_set():
            started = time.monotonic()
            result = orderer.order("other", "start", timeout=10.0)
            answers.append((time.monotonic() - started, result.code))

    ordering = threading.Thread(target=order_back_to_back, daemon=True)
    operator_closed = False
    try:
        assert operator.wait_for_patterns(["spinner", "other"], 30.0)
        assert wait_until(lambda: operator.link().heard_by_robot, 10.0)
        assert operator.start("spinner").ok
        os.kill(command_interface.pid, signal.SIGSTOP)
        frozen.set()
        ordering.start()
        time.sleep(0.5)  # an order is waiting now
        operator.close()  # op1 falls silent: its last heartbeat is at most one period before this
        operator_closed = True
        silent_since = time.monotonic()
        silent_since_wall_s = time.time()
        time.sleep(FROZEN_S)
        frozen.clear()
        during = [sent for sent in link_sent_s if silent_since_wall_s <= sent <= silent_since_wall_s + FROZEN_S]
        gaps = [later - earlier for earlier, later in zip(during, during[1:])]
        assert len(during) >= FROZEN_S / LINK_PERIOD_S - 2, during
        assert max(gaps) < LINK_PERIOD_S + MARGIN_S, gaps
        assert stops, "no stop of the lost operator's walk"
        assert stops[0] - silent_since < OPERATOR_TIMEOUT_S + OPERATOR_CHECK_PERIOD_S + MARGIN_S, \
            stops[0] - silent_since
        assert answers and all(code == GaitPatternControl.Response.COMMAND_INTERFACE_UNAVAILABLE
                               for _, code in answers), answers
        assert all(waited < COMMAND_INTERFACE_TIMEOUT_S + MARGIN_S for waited, _ in answers), answers
    finally:
        frozen.clear()
        os.kill(command_interface.pid, signal.SIGCONT)
        if ordering.is_alive():
            ordering.join(timeout=5.0)
        orderer.close()
        if not operator_closed:
            operator.close()
        runner.stop()
        bringup.stop()
        spinner.stop()
        listener.destroy_node()
