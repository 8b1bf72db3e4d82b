"""hw_control_interface as a ROS node (real DDS, in-process) against six emulated drives on a virtual bus:
legs_command in, legs_state out, /diagnostics, the services, homing offsets, the e-stop, the watchdog."""

from __future__ import annotations

import json
import math
import threading
import time

import can
import pytest
import rclpy
from chain_helpers import wait_until
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from emulated_drives import EmulatedDrives
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from clhero_core.leg_commands import LegCommandSet
from clhero_core.ros.messages import command_message, stamp_seconds
from clhero_core.ros.qos import COMMAND_QOS, LATCHED_QOS, STATE_QOS
from clhero_core.ros.services import call_blocking
from clhero_core.ros.spinning import SpinThread, make_executor
from clhero_core.ros.topics import EMERGENCY_STOP_ACTIVE, LEGS_COMMAND, LEGS_STATE, OFFSET_SETTING
from clhero_hw_control.can_bus import CAN_ERR_CNT, CAN_ERR_CRTL, CAN_ERR_CRTL_TX_PASSIVE
from clhero_hw_control.cia402 import DriveState
from clhero_hw_control.drive_startup import DriveStartError
from clhero_hw_control.hw_control_interface import HwControlInterfaceNode
from clhero_msgs.msg import LegCommand, LegState, OffsetSetting
from clhero_msgs.srv import GetDriveErrors

WAIT_S = 5.0


class NodeRig:
    """The node, its emulated drives (motor model) and a probe node, in one rclpy context."""

    def __init__(self, context, tmp_path, parameters=()) -> None:
        self.drives = EmulatedDrives("hw_node", initial_angles=[1.0] * 6)
        self.channel, self.model, self.emulator = self.drives.channel, self.drives.model, self.drives.emulator
        self.offsets_file = tmp_path / "offsets.json"
        self.node = HwControlInterfaceNode(context=context, parameter_overrides=[
            Parameter("interface", value="virtual"), Parameter("channel", value=self.channel),
            Parameter("offsets_file", value=str(self.offsets_file)), Parameter("diagnostics_rate_hz", value=5.0),
            *parameters])
        self.probe = rclpy.create_node("hw_probe", context=context)
        self.lock = threading.Lock()
        self.states: list[LegState] = []
        self.diagnostics: list[DiagnosticArray] = []
        self.probe.create_subscription(LegState, LEGS_STATE, self._on_state, STATE_QOS)
        self.probe.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 10)
        self.commands = self.probe.create_publisher(LegCommand, LEGS_COMMAND, COMMAND_QOS)
        self.offsets = self.probe.create_publisher(OffsetSetting, OFFSET_SETTING, 10)
        self.estop = self.probe.create_publisher(Bool, EMERGENCY_STOP_ACTIVE, LATCHED_QOS)
        self.errors = self.probe.create_client(GetDriveErrors, "/hw_control_interface/get_drive_errors")
        self.reset = self.probe.create_client(Trigger, "/hw_control_interface/reset_faults")
        self.accept = self.probe.create_client(Trigger, "/hw_control_interface/accept_offsets")
        self.spinner = SpinThread([self.node, self.probe], make_executor(context))

    def _on_state(self, message: LegState) -> None:
        with self.lock:
            self.states.append(message)

    def _on_diagnostics(self, message: DiagnosticArray) -> None:
        with self.lock:
            self.diagnostics.append(message)

    def latest(self) -> LegState:
        with self.lock:
            return self.states[-1]

    def velocity(self, value: float) -> None:
        command = LegCommandSet()
        for index in range(6):
            command.set_leg(index, position_command=False, pos=0.0, vel=value, acel=100.0, decel=100.0,
                            new_acel_profile=True)
        self.commands.publish(command_message(command, "probe", self.probe.get_clock().now().to_msg()))

    def status(self, name: str) -> DiagnosticStatus:
        with self.lock:
            return next(status for status in self.diagnostics[-1].status if status.name == name)

    def close(self) -> None:
        self.spinner.stop()
        self.node.destroy_node()
        self.probe.destroy_node()
        self.drives.close()


@pytest.fixture
def rig(ros_context, tmp_path):
    rig = NodeRig(ros_context, tmp_path)
    yield rig
    rig.close()


def wait_for(predicate, timeout: float = WAIT_S) -> bool:
    """wait_until, counting a predicate that finds no message yet as False."""
    def guarded() -> bool:
        try:
            return bool(predicate())
        except (IndexError, StopIteration):
            return False

    return wait_until(guarded, timeout)


def test_legs_state_carries_si_values_and_the_current(rig):
    assert wait_for(lambda: len(rig.states) > 20)
    state = rig.latest()
    assert list(state.pos) == pytest.approx([1.0] * 6, abs=1e-3) and len(state.current) == 6
    rig.velocity(2.0)
    assert wait_for(lambda: all(abs(v - 2.0) < 0.03 for v in rig.latest().vel))
    # mirrored legs turn the right way too (the model's legs, sampled apart from legs_state, may be
    # mid-transient on a loaded machine: wait for them as well)
    assert wait_for(lambda: rig.model.velocities == pytest.approx([2.0] * 6, abs=0.03))
    stamps = [stamp_seconds(message.header.stamp) for message in rig.states[-10:]]
    assert all(later > earlier for earlier, later in zip(stamps, stamps[1:]))


def test_joint_states_carry_the_legs_angles_for_the_robots_frames(ros_context, tmp_path):
    """joint_states at joint_state_rate_hz (the robot description's joints: each leg's angle, its
    compression 0, stamped as legs_state); none at 0 (hardware in the loop)."""
    heard: list[JointState] = []
    rig = NodeRig(ros_context, tmp_path, [Parameter("joint_state_rate_hz", value=20.0)])
    try:
        rig.probe.create_subscription(JointState, "joint_states", heard.append, 10)
        assert wait_for(lambda: len(heard) > 5)
        message = heard[-1]
        assert list(message.name) == [f"leg_{leg}" for leg in range(1, 7)] + \
            [f"leg_{leg}_compliance" for leg in range(1, 7)]
        assert list(message.position) == pytest.approx([1.0] * 6 + [0.0] * 6, abs=1e-3)
        state_stamps = {stamp_seconds(state.header.stamp) for state in list(rig.states)}
        assert stamp_seconds(message.header.stamp) in state_stamps
    finally:
        rig.close()
    silent: list[JointState] = []
    rig = NodeRig(ros_context, tmp_path, [Parameter("joint_state_rate_hz", value=0.0)])
    try:
        rig.probe.create_subscription(JointState, "joint_states", silent.append, 10)
        assert wait_for(lambda: len(rig.states) > 50)
        assert silent == [] and rig.node.count_publishers("joint_states") == 0
    finally:
        rig.close()


def test_silent_legs_command_halts_every_leg(rig):
    rig.velocity(2.0)
    assert wait_for(lambda: all(abs(v - 2.0) < 0.03 for v in rig.model.velocities))
    silent_since = time.monotonic()  # no keep-alive: the watchdog must act
    assert wait_for(lambda: all(abs(v) < 0.03 for v in rig.model.velocities))
    assert time.monotonic() - silent_since > 0.2  # not before command_timeout_s (0.25 s)
    assert rig.node.command_timeouts == 1


def test_diagnostics_report_the_cycle_and_each_drive_and_a_fault(rig):
    # The first report may cover the enabling: wait for one with every drive enabled. Its level
    # is checked against its own figures, not against this machine's speed: a loaded machine may
    # keep a slower cycle, which the report then calls a WARN.
    assert wait_for(lambda: len(rig.diagnostics) >= 2 and all(
        rig.status(f"clhero/drive/leg_{leg}").level == DiagnosticStatus.OK for leg in range(1, 7)))
    bus = rig.status("clhero/can_bus")
    values = {entry.key: entry.value for entry in bus.values}
    rate, target = float(values["cycle rate [Hz]"]), float(values["target cycle rate [Hz]"])
    assert target == 200.0 and 0.0 < rate <= 1.1 * target and float(values["bus load [%]"]) > 0.0
    steady = rate >= 0.9 * target and float(values["complete cycles [%]"]) >= 95.0 and \
        values["frames deferred to the next cycle"] == "0" and values["SYNCs not sent"] == "0"
    assert bus.level == (DiagnosticStatus.OK if steady else DiagnosticStatus.WARN), (bus.message, values)
    rig.emulator.drive_of_leg(3).inject_fault(0x2310)
    count = len(rig.diagnostics)
    assert wait_for(lambda: len(rig.diagnostics) > count + 1)
    drive = rig.status("clhero/drive/leg_3")
    assert drive.level == DiagnosticStatus.ERROR and "over current" in drive.message
    assert rig.status("clhero/can_bus").level == DiagnosticStatus.ERROR
    assert rig.status("clhero/drive/leg_2").level == DiagnosticStatus.OK
    response = call_blocking(rig.errors, GetDriveErrors.Request(), timeout=10.0)
    by_leg = {entry.leg_id: entry for entry in response.drives}
    assert response.ans == GetDriveErrors.Response.SUCCESS and "leg 3: over current" in response.message
    assert list(by_leg[3].history) == [0x2310] and by_leg[3].history_texts == ["over current"]
    rig.velocity(1.0)
    time.sleep(0.3)
    assert all(abs(v) < 0.03 for v in rig.model.velocities)  # halted: commands ignored until the reset
    reset = call_blocking(rig.reset, Trigger.Request(), timeout=10.0)
    assert reset.success, reset.message
    assert wait_for(lambda: all(link.was_enabled for link in rig.node.master.links))
    rig.velocity(1.0)
    assert wait_for(lambda: all(abs(v - 1.0) < 0.03 for v in rig.model.velocities))

    def set_point(leg: int) -> str:
        return {entry.key: entry.value for entry in rig.status(f"clhero/drive/leg_{leg}").values}["set-point"]

    assert wait_for(lambda: set_point(1) == "velocity 316 rpm" and set_point(2) == "velocity -316 rpm")  # 2: mirrored


def test_homing_offsets_are_applied_saved_and_bad_ones_dropped(rig):
    assert wait_for(lambda: len(rig.states) > 5)
    rig.offsets.publish(OffsetSetting(leg_id=[2, 5], actual_pos=[0.4]))  # sizes differ: dropped
    rig.offsets.publish(OffsetSetting(leg_id=[7], actual_pos=[0.4]))  # no leg 7: dropped
    time.sleep(0.3)
    assert not rig.offsets_file.exists()
    rig.offsets.publish(OffsetSetting(leg_id=[2, 5], actual_pos=[0.4, 2.5]))
    assert wait_for(lambda: rig.offsets_file.exists())
    assert wait_for(lambda: abs(rig.latest().pos[1] - 0.4) < 1e-3 and abs(rig.latest().pos[4] - 2.5) < 1e-3)
    assert [rig.latest().pos[index] for index in (0, 2, 3, 5)] == pytest.approx([1.0] * 4, abs=1e-3)  # untouched
    saved = json.loads(rig.offsets_file.read_text())
    assert saved["offsets_rad"]["2"] == pytest.approx((0.4 - 1.0) % (2 * math.pi), abs=1e-3)
    assert set(saved["offsets_rad"]) == {"2", "5"}  # only the homed legs, each with its drive's serial number
    assert saved["serial_numbers"]["2"] == rig.emulator.drive_of_leg(2).serial_number
    assert list(rig.latest().homed) == [False, True, False, False, True, False]


def test_the_emergency_stop_topic_quick_stops_and_its_release_holds(rig):
    rig.velocity(3.0)
    assert wait_for(lambda: all(abs(v - 3.0) < 0.03 for v in rig.model.velocities))
    rig.estop.publish(Bool(data=True))
    assert wait_for(lambda: all(abs(v) < 0.03 for v in rig.model.velocities))
    rig.velocity(3.0)
    time.sleep(0.2)
    assert all(abs(v) < 0.03 for v in rig.model.velocities)  # commands are ignored while it is active
    rig.estop.publish(Bool(data=False))
    assert wait_for(lambda: all(link.was_enabled for link in rig.node.master.links))
    rig.velocity(-1.0)
    assert wait_for(lambda: all(abs(v + 1.0) < 0.03 for v in rig.model.velocities))


def test_reset_faults_answers_at_once_while_a_drive_stays_down(ros_context, tmp_path):
    rig = NodeRig(ros_context, tmp_path, [Parameter("enable_timeout_s", value=10.0)])
    try:
        assert wait_for(lambda: len(rig.states) > 5)
        rig.emulator.drive_of_leg(4).set_silent(True)  # it will not come back by a fault reset
        assert wait_for(lambda: "fell silent" in rig.node.master.halt_reason)
        asked = time.monotonic()
        reset = call_blocking(rig.reset, Trigger.Request(), timeout=10.0)
        answered_after = time.monotonic() - asked
        assert reset.success and "fault reset sent" in reset.message
        assert answered_after < 3.0  # not the 10 s it would take to wait for the silent drive
        rig.estop.publish(Bool(data=True))  # the executor serves the emergency stop meanwhile
        assert wait_for(lambda: rig.node.master.quick_stop_active)
    finally:
        rig.close()


def test_a_rebooted_drive_is_reported_unhomed_until_its_homing_is_accepted(rig):
    assert wait_for(lambda: len(rig.states) > 5)
    nothing = call_blocking(rig.accept, Trigger.Request(), timeout=10.0)
    assert not nothing.success and "no leg" in nothing.message
    rig.emulator.drive_of_leg(3).reboot()
    assert wait_for(lambda: rig.node.master.links[2].reboots == 1 and rig.node.master.halt_reason == "")
    assert wait_for(lambda: list(rig.latest().homed) == [False] * 6 and rig.node.master.links[2].configured)
    count = len(rig.diagnostics)
    assert wait_for(lambda: len(rig.diagnostics) > count + 1)
    drive = rig.status("clhero/drive/leg_3")
    assert drive.level == DiagnosticStatus.WARN and "homing lost" in drive.message
    assert {entry.key: entry.value for entry in drive.values}["reboots"] == "1"
    accepted = call_blocking(rig.accept, Trigger.Request(), timeout=10.0)
    assert accepted.success and "[3]" in accepted.message
    assert wait_for(lambda: rig.latest().homed[2] and abs(rig.latest().pos[2] - 1.0) < 1e-3)
    assert json.loads(rig.offsets_file.read_text())["serial_numbers"]["3"] == rig.emulator.drive_of_leg(3).serial_number


def test_no_can_support_is_one_line_not_a_traceback(tmp_path):
    import subprocess
    import sys

    result = subprocess.run([sys.executable, "-m", "clhero_hw_control.hw_control_interface", "--ros-args",
                             "-p", "interface:=socketcan", "-p", "channel:=clhero_none0",
                             "-p", f"offsets_file:={tmp_path / 'offsets.json'}"],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 1
    assert "Traceback" not in result.stderr
    line = [text for text in result.stderr.splitlines() if text.startswith("hw_control_interface:")]
    assert len(line) == 1 and "cannot open the CAN bus socketcan clhero_none0" in line[0]


def test_the_bus_state_from_socketcan_error_frames_reaches_diagnostics(rig):
    assert wait_for(lambda: len(rig.diagnostics) >= 1)
    reporter = can.Bus(interface="virtual", channel=rig.channel, receive_own_messages=False)
    try:  # what a SocketCAN controller reports when its transmit error counter passes 127
        reporter.send(can.Message(arbitration_id=CAN_ERR_CRTL | CAN_ERR_CNT, is_error_frame=True, is_extended_id=False,
                                  data=bytes([0, CAN_ERR_CRTL_TX_PASSIVE, 0, 0, 0, 0, 136, 4])))
    finally:
        reporter.shutdown()
    assert wait_for(lambda: {entry.key: entry.value for entry in rig.status("clhero/can_bus").values}["bus state"]
                    == "error passive")
    bus = rig.status("clhero/can_bus")
    values = {entry.key: entry.value for entry in bus.values}
    assert (values["transmit error counter"], values["receive error counter"], values["error frames"]) == \
        ("136", "4", "1")
    assert bus.level == DiagnosticStatus.WARN and "error passive" in bus.message


def test_a_drive_set_up_for_another_motor_stops_the_node_before_anything_is_enabled(ros_context, tmp_path):
    drives = EmulatedDrives("hw_node_mismatch")
    emulator = drives.emulator
    emulator.drives[2].set_stored(0x6410, 1, 2000)  # a continuous current limit of another motor
    try:
        with pytest.raises(DriveStartError, match="node 2: continuous current limit 2000 mA, the robot has 2600 mA"):
            HwControlInterfaceNode(context=ros_context, parameter_overrides=[
                Parameter("interface", value="virtual"), Parameter("channel", value=drives.channel),
                Parameter("offsets_file", value=str(tmp_path / "offsets.json"))])
        assert all(drive.machine.state is DriveState.SWITCH_ON_DISABLED for drive in emulator.drives.values())
    finally:
        drives.close()
