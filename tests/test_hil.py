"""Hardware in the loop, separate processes: gait patterns -> command interface -> hw_control_interface
-> CAN hub (socketcand protocol on 127.0.0.1) -> emulated MCD EPOS -> MuJoCo: homing and drive reboots.
The walk, orders and stops on hil (and the hil walk against the sim walk) are in test_sim_end_to_end."""

from __future__ import annotations

import math
import random
import threading
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from robot_checks import free_port, hil_overrides
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from clhero_core.angles import signed_difference
from clhero_core.ros.services import call_blocking
from clhero_harness.sim_session import SimulatedRobot
from clhero_msgs.srv import InjectDriveFault

pytestmark = pytest.mark.slow


def test_the_offset_mode_homes_legs_started_at_random_angles(tmp_path):
    port = free_port()
    overrides = hil_overrides(port, ["sim_control_interface.encoders_referenced=false",
                                     f"hw_control_interface.offsets_file={tmp_path / 'offsets.json'}"])
    patterns = ("stand_up", "offset_setting")
    with SimulatedRobot(real_time_factor=1.0, profile="hil", overrides=overrides, log_dir=tmp_path / "hil",
                        patterns=patterns) as robot:
        truth: dict = {}
        lock = threading.Lock()

        def on_joints(message: JointState) -> None:
            with lock:
                truth.update(zip(message.name, message.position))

        robot.observer.node.create_subscription(JointState, "joint_states", on_joints, 10)
        rng = random.Random(7)
        start = [rng.uniform(math.radians(125.0), math.radians(235.0)) for _ in range(6)]
        assert robot.observer.set_pose(0.0, 0.0, 0.0, start).ans == 0  # chassis on the floor, legs anywhere up
        posed = robot.sim_time()
        assert robot.wait_until(lambda: robot.latest_legs() is not None and robot.latest_legs().time > posed + 0.5,
                                30.0), "no legs_state after the pose was set"
        before = robot.latest_legs().positions
        assert max(abs(signed_difference(a, b)) for a, b in zip(before, start)) > 0.3  # unhomed: the legs read wrong
        result = robot.orders.start("offset_setting", "fine_velocity: 0.1")
        assert result.ok, result.message
        assert robot.wait_until(lambda: robot.entries("offset_setting", 4), timeout=90.0)
        assert robot.wait_until(lambda: robot.legs_near(math.pi, math.radians(3.0)) and robot.legs_still(0.05),
                                timeout=30.0)
        time.sleep(0.3)
        reported = robot.latest_legs().positions
        with lock:
            actual = [truth[f"leg_{leg}"] for leg in range(1, 7)]
        errors = [math.degrees(abs(signed_difference(r, a))) for r, a in zip(reported, actual)]
        assert max(errors) < 2.0, errors
        assert (tmp_path / "offsets.json").exists()


def test_a_drive_rebooting_mid_walk_halts_the_robot_until_its_homing_is_accepted(tmp_path):
    port = free_port()
    overrides = hil_overrides(port, [f"hw_control_interface.offsets_file={tmp_path / 'offsets.json'}"])
    with SimulatedRobot(real_time_factor=1.0, profile="hil", overrides=overrides, log_dir=tmp_path / "hil") as robot:
        node = robot.observer.node
        leg_3: dict = {}
        lock = threading.Lock()

        def on_diagnostics(message: DiagnosticArray) -> None:
            with lock:
                for status in message.status:
                    if status.name == "clhero/drive/leg_3":
                        leg_3["message"] = status.message

        node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, 10)
        inject = node.create_client(InjectDriveFault, "/sim_control_interface/inject_fault")
        accept = node.create_client(Trigger, "/hw_control_interface/accept_offsets")
        robot.stand_up()
        begin = robot.start_pattern("alternating_tripod")
        assert robot.wait_for_state_entries("alternating_tripod", 3, 2, since=begin, timeout=60.0), \
            (begin, robot.observer.state_entries[-8:], robot.describe("alternating_tripod"))
        rebooted = call_blocking(inject, InjectDriveFault.Request(leg_id=3, kind=InjectDriveFault.Request.REBOOT),
                                    10.0)
        assert rebooted is not None and rebooted.ans == InjectDriveFault.Response.SUCCESS, rebooted
        assert robot.wait_until(lambda: "homing lost" in leg_3.get("message", ""), 15.0), leg_3
        time.sleep(1.0)  # the halt, and the rebooted leg's drive enabled again
        before = robot.latest_pose()
        time.sleep(2.0)
        after = robot.latest_pose()
        along, across = before.moved_to(after)
        assert math.hypot(along, across) < 0.03  # stopped, though the tripod goes on ordering its phases
        # refused until the rebooted drive is configured again (SDO writes on a worker: seconds on a busy machine)
        deadline = time.monotonic() + 15.0
        while True:
            accepted = call_blocking(accept, Trigger.Request(), 10.0)
            if (accepted is not None and accepted.success) or time.monotonic() > deadline:
                break
            time.sleep(0.5)
        assert accepted is not None and accepted.success and "[3]" in accepted.message, accepted
        assert robot.wait_until(lambda: "homing lost" not in leg_3.get("message", "homing lost"), 10.0)
        resumed = robot.latest_pose()
        assert robot.wait_until(lambda: resumed.moved_to(robot.latest_pose())[0] > 0.1, 30.0)  # it walks again
        robot.orders.stop("alternating_tripod")
