"""The chain as separate processes, started where `ros2 run` finds the executables."""

from __future__ import annotations

import math
import pathlib
import time

import pytest
from chain_helpers import Recorder, Spinner, wait_until

from clhero_bringup.processes import NodeProcess
from clhero_core.ros.messages import stamp_seconds
from clhero_core.ros.qos import ORDER_QOS
from clhero_core.ros.topics import PATTERN_STATE
from clhero_gait_controller.commander import GaitCommander
from clhero_msgs.msg import PatternState

pytestmark = pytest.mark.slow

#: The pattern this test kills announces a 2 s DDS lease, so that it leaves the graph 2 s after the
#: kill instead of Fast DDS's default 20 s (the gait pattern interface unregisters a pattern only
#: once it is gone from the graph and silent).
SHORT_LEASE = {"FASTRTPS_DEFAULT_PROFILES_FILE": str(pathlib.Path(__file__).with_name("short_lease_fastdds.xml"))}


def test_start_order_does_not_matter_and_a_killed_active_pattern_halts_the_legs(ros_context, tmp_path):
    processes: list[NodeProcess] = []
    commander = GaitCommander("process_test_commander", context=ros_context)
    recorder_node = __import__("rclpy").create_node("process_test_recorder", context=ros_context)
    recorder = Recorder()
    recorder.attach(recorder_node)
    heartbeats: list[float] = []  # stamps of check_mode's pattern_state messages
    recorder_node.create_subscription(PatternState, PATTERN_STATE,
                                      lambda m: heartbeats.append(stamp_seconds(m.header.stamp))
                                      if m.pattern_name == "check_mode" else None, ORDER_QOS)
    spinner = Spinner([recorder_node])
    try:
        # the pattern first, the manager last
        pattern = NodeProcess.executable("clhero_gait_controller", "check_mode", log_path=tmp_path / "check_mode.log",
                                         environment=SHORT_LEASE)
        processes.append(pattern)
        processes.append(NodeProcess.executable("clhero_sim_control", "ideal_actuator_interface",
                                     log_path=tmp_path / "actuator.log"))
        processes.append(NodeProcess.executable("clhero_gait_controller", "command_interface",
                                                log_path=tmp_path / "ci.log"))
        time.sleep(1.0)
        processes.append(NodeProcess.executable("clhero_gait_controller", "gait_pattern_interface",
                                     log_path=tmp_path / "gpi.log"))
        assert commander.wait_for_patterns(["check_mode"], timeout=30.0)
        assert commander.start("check_mode", "velocity: 3.0").ok
        assert commander.wait_for_status(lambda s: s.active_state == 2, 20.0)
        assert wait_until(lambda: recorder.last_state() is not None and
                          any(abs(v) > 1.0 for v in recorder.last_state().vel), 10.0)
        assert wait_until(lambda: len(heartbeats) >= 2, 10.0), "no pattern_state heard from check_mode"
        killed_at, killed_wall = time.monotonic(), time.time()
        pattern.kill()  # a crash: no goodbye, no stop order

        def halt():
            return next((message for stamp, message in list(recorder.commands)
                         if stamp >= killed_at and message.source_pattern == ""), None)

        assert wait_until(lambda: halt() is not None, 10.0), "no halt on legs_command"
        # Judged by stamps (system time, one machine): 0.5 s after the last thing the command
        # interface heard of the pattern, so no earlier than 0.5 s after its last heartbeat, and
        # no later than 0.5 s + one 50 Hz check after the kill; the margin is for the timer of a
        # process starved by the whole suite on two cores (1.08 and 1.65 s seen in full runs, 0.50-0.52 s
        # alone; the exact timing is proved with a fake clock in test_core_manager_gate).
        halt_stamp = stamp_seconds(halt().header.stamp)
        print(f"halted {halt_stamp - killed_wall:.3f} s after the kill")
        assert halt_stamp - max(heartbeats) >= 0.5 - 0.001, halt_stamp - max(heartbeats)
        assert halt_stamp - killed_wall < 0.5 + 0.02 + 1.5, halt_stamp - killed_wall
        assert wait_until(lambda: recorder.last_state().vel.tolist() == [0.0] * 6, 5.0)
        status = commander.wait_for_status(lambda s: "check_mode" not in s.registered_patterns, 20.0)
        assert status is not None and status.active_pattern == "" and "disappeared" in status.last_event
        # and once the command interface confirmed the halt (its answer comes on its own)
        status = commander.wait_for_status(lambda s: "halted" in s.last_event, 10.0)
        assert status is not None and "disappeared" in status.last_event and status.active_pattern == ""
        frozen = list(recorder.last_state().pos)
        time.sleep(0.5)
        assert list(recorder.last_state().pos) == pytest.approx(frozen, abs=math.radians(0.01))
        # a restarted pattern registers again and works
        processes.append(NodeProcess.executable("clhero_gait_controller", "check_mode",
                                                log_path=tmp_path / "check_mode2.log"))
        assert commander.wait_for_patterns(["check_mode"], timeout=30.0)
        assert commander.start("check_mode").ok
        assert commander.wait_for_status(lambda s: s.active_state in (1, 2) and s.active_pattern == "check_mode",
                                         20.0)
        assert commander.stop("check_mode").ok
        assert all(process.alive() for process in processes[1:])
    finally:
        for process in reversed(processes):
            process.stop()
        spinner.stop()
        recorder_node.destroy_node()
        commander.close()
