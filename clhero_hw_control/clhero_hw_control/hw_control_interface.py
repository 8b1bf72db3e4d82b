"""hw_control_interface node: the real robot's six EPOS drives behind `legs_command` / `legs_state`.

The actuator interface of the hardware (thesis 6.9.3), the same contract as the simulation's:

| in / out                  | type                              | what                                        |
|---------------------------|-----------------------------------|---------------------------------------------|
| legs_command (in)         | clhero_msgs/LegCommand            | six-leg commands; silent command_timeout_s -> halt |
| offset_setting (in)       | clhero_msgs/OffsetSetting         | homing: a leg is at this angle now            |
| emergency_stop_active (in)| std_msgs/Bool (latched)           | the command interface's e-stop: stop, hold  |
| legs_state (out)          | clhero_msgs/LegState              | at the cycle rate: rad, rad/s, N m, A, homed |
| joint_states (out)        | sensor_msgs/JointState            | `joint_state_rate_hz`: the legs' joints of the robot description (docs/mapping.md) |
| /diagnostics (out)        | diagnostic_msgs/DiagnosticArray   | the bus (load, state, errors), each drive    |
| ~/get_drive_errors        | clhero_msgs/GetDriveErrors        | error register and history, decoded          |
| ~/reset_faults            | std_srvs/Trigger                  | clear the faults (answers at once), hold     |
| ~/accept_offsets          | std_srvs/Trigger                  | rebooted drives' legs keep their angle       |

The CANopen work is epos_master's; this node translates. The bus is any python-can interface
(`interface`, `channel`, `bitrate`, `host`/`port` for socketcand). A bus that cannot be opened, a
drive that does not answer at start-up, one of a type this software does not know (`drive_type`)
or whose settings differ from the robot's (drive_check) ends the node with one line that names
it: the node never pretends a robot is there, and never enables a drive it has not checked.
Offsets from homing are kept in `offsets_file` (offset_store, with each drive's serial number)
and reloaded at start-up.
"""

from __future__ import annotations

import sys
import threading
import time
from pathlib import Path
from typing import Any, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from clhero_core.actuator import LegStateSample
from clhero_core.robot_geometry import JOINT_STATE_NAMES, LEG_IDS
from clhero_core.ros.actuator_node import ActuatorNodeShell
from clhero_core.ros.messages import set_stamp_ns
from clhero_core.ros.parameters import declare_parameter, parameter_declarer
from clhero_core.ros.qos import LATCHED_QOS
from clhero_core.ros.spinning import process_failure, run_node_main, steady_clock
from clhero_core.ros.topics import DIAGNOSTICS, EMERGENCY_STOP_ACTIVE, OFFSET_SETTING
from clhero_msgs.msg import DriveError, OffsetSetting
from clhero_msgs.srv import GetDriveErrors

from .can_bus import BusSettings, BusState, CanBusUnavailable, open_network
from .can_hub import DEFAULT_PORT
from .cia402 import DriveState
from .drive_commands import DriveWiring, ProfileDefaults
from .drive_profiles import DRIVE_TYPES, profile_named
from .drive_startup import DriveNotFound, DriveStartError
from .epos_master import EposMaster, MasterSettings
from .offset_store import OffsetFileError, default_offsets_path, load_offsets, save_offsets

JOINT_STATES = "joint_states"
#: How often the command watchdog is checked [Hz].
WATCHDOG_RATE_HZ = 50.0


def declare_bus_and_wiring(node: Node, default_interface: str) -> tuple[BusSettings, DriveWiring]:
    """The CAN bus and the leg -> drive wiring, as ROS parameters (the interface and the emulator alike)."""
    declare = parameter_declarer(node)

    defaults, wiring = BusSettings(), DriveWiring()
    bus = BusSettings(
        interface=declare("interface", default_interface, "python-can interface: socketcan, pcan, kvaser, slcan, "
                          "socketcand, virtual, ..."),
        channel=declare("channel", defaults.channel, "CAN channel (can0, PCAN_USBBUS1, /dev/ttyACM0, ...)"),
        bitrate=declare("bitrate", defaults.bitrate, "Bit rate [bit/s] (socketcan: set on the link instead)", 10000,
                        1000000),
        host=declare("host", "127.0.0.1", "socketcand server address"),
        port=declare("port", DEFAULT_PORT, "socketcand server port", 1, 65535))
    wiring = DriveWiring(
        tuple(declare("leg_nodes", list(wiring.leg_nodes), "CANopen node id of each leg's drive, index = leg - 1")),
        tuple(declare("mirrored_nodes", list(wiring.mirrored_nodes), "Nodes whose motor turns opposite to its leg")))
    return bus, wiring


def declare_settings(node: Node) -> tuple[BusSettings, MasterSettings, DriveWiring]:
    declare = parameter_declarer(node)

    bus, wiring = declare_bus_and_wiring(node, BusSettings().interface)
    drive_type = declare("drive_type", "mcd_epos_60w", f"The drives' type: {', '.join(DRIVE_TYPES)} (auto: by "
                         "their identity 0x1018)")
    if drive_type != "auto":
        profile_named(drive_type)  # a ValueError names the types there are
    settings = MasterSettings(
        drive_type=drive_type,
        reset_faults_at_start=declare("reset_faults_at_start", False, "Clear the drives' faults at start-up (else "
                                      "they are the operator's to clear: ~/reset_faults)"),
        cycle_rate_hz=declare("cycle_rate_hz", 200.0, "SYNC + PDO cycle rate (and legs_state rate) [Hz]", 1.0, 1000.0),
        pc_node_id=declare("pc_node_id", 100, "Node id of the PC's heartbeat", 1, 127),
        pc_heartbeat_period_s=declare("pc_heartbeat_period_s", 0.05, "Period of the PC's heartbeat [s]", 0.01, 1.0),
        drive_heartbeat_period_s=declare("drive_heartbeat_period_s", 0.1, "Period of the drives' heartbeats [s]",
                                         0.01, 10.0),
        drive_heartbeat_timeout_s=declare("drive_heartbeat_timeout_s", 0.25,
                                          "A drive silent this long is lost and the robot halted [s]", 0.02, 30.0),
        pc_heartbeat_timeout_s=declare("pc_heartbeat_timeout_s", 0.25,
                                       "The drives quick-stop by themselves when the PC is silent this long [s]",
                                       0.02, 30.0),
        sdo_timeout_s=declare("sdo_timeout_s", 0.3, "SDO response timeout [s]", 0.01, 5.0),
        discovery_timeout_s=declare("discovery_timeout_s", 10.0, "Start-up: time for every drive to answer [s]",
                                    0.1, 120.0),
        enable_timeout_s=declare("enable_timeout_s", 2.0, "Start-up: time for every drive to enable [s]", 0.1, 30.0),
        max_following_error=declare("max_following_error", 0.35, "The drives fault beyond this following error "
                                    "[rad at the leg]", 0.01, 10.0),
        quick_stop_deceleration=declare("quick_stop_deceleration", 200.0, "Quick-stop ramp [rad/s^2 at the leg]",
                                        1.0, 10000.0),
        max_profile_velocity_rpm=declare("max_profile_velocity_rpm", 12000, "Motor speed limit 0x607F [rpm]",
                                         1, 25000),
        profile=ProfileDefaults(
            acceleration=declare("default_acceleration", 1200.0,
                                 "Profile acceleration when a command gives none [rad/s^2]", 1.0, 1e5)))
    return bus, settings, wiring


class HwControlInterfaceNode(Node):
    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("hw_control_interface", **node_kwargs)
        bus, settings, self._wiring = declare_settings(self)
        offsets_file = declare_parameter(self, "offsets_file", "",
                                            f"Homing offsets file ('' = {default_offsets_path()})")
        diagnostics_rate = declare_parameter(self, "diagnostics_rate_hz", 1.0, "Rate of /diagnostics [Hz]",
                                                0.1, 50.0)
        self._offsets_path = Path(offsets_file).expanduser() if offsets_file else default_offsets_path()
        try:
            saved = load_offsets(self._offsets_path, self._wiring)
            self.get_logger().info(f"homing offsets from {self._offsets_path}" if saved is not None
                                   else f"no homing offsets yet ({self._offsets_path}): run offset_setting")
        except OffsetFileError as error:
            self.get_logger().error(f"{error}; starting unhomed (the file is kept until the next homing)")
            saved = None
        joint_state_rate = declare_parameter(self, "joint_state_rate_hz", 50.0,
                                             "Rate of joint_states [Hz]; 0 = none (hardware in the loop: the "
                                             "simulation publishes them, with the legs' compressions)", 0.0, 200.0)
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)
        #: The latest leg state and its stamp [ns], replaced whole by the cycle thread.
        self._latest_state: Optional[tuple[LegStateSample, int]] = None
        # The robot description's joints: each leg's angle, and its compression, which the robot
        # does not measure (0: the C as built).
        self._joint_state = JointState(name=list(JOINT_STATE_NAMES))
        self._joint_state_pub = self.create_publisher(JointState, JOINT_STATES, 10) if joint_state_rate > 0 else None
        self.network = open_network(bus)  # raises CanBusUnavailable: main() reports and exits
        # A dead worker thread of the master (cycle, reconfiguration, notifier) ends the process, named.
        self.master = EposMaster(self.network, bus, settings, self._wiring, saved, self._publish_state,
                                 self._log_event, process_failure(self))
        self.get_logger().info(f"starting {len(LEG_IDS)} drives ({settings.drive_type}) on {bus.describe()}")
        try:
            self.master.start()  # raises DriveNotFound / DriveStartError: main() reports and exits
        except Exception:
            self.network.disconnect()
            raise
        self._shell = ActuatorNodeShell(self, self.master, watchdog_rate_hz=WATCHDOG_RATE_HZ)
        self._offsets_lock = threading.Lock()
        self.create_subscription(OffsetSetting, OFFSET_SETTING, self._on_offset_setting, 10)
        self.create_subscription(Bool, EMERGENCY_STOP_ACTIVE, self._on_emergency_stop, LATCHED_QOS)
        self.create_service(GetDriveErrors, "~/get_drive_errors", self._on_get_drive_errors)
        self.create_service(Trigger, "~/reset_faults", self._on_reset_faults)
        self.create_service(Trigger, "~/accept_offsets", self._on_accept_offsets)
        self.create_timer(1.0 / diagnostics_rate, self._publish_diagnostics, clock=steady_clock())
        if self._joint_state_pub is not None:
            self.create_timer(1.0 / joint_state_rate, self._publish_joint_state, clock=steady_clock())

    # ================================================================= master -> ROS
    def _publish_state(self, sync_monotonic: float, sample: LegStateSample) -> None:
        """A leg state sample of the cycle thread, stamped with the node clock at its SYNC."""
        if not self.context.ok():  # shutting down: the cycle thread outlives the publisher by a cycle
            return
        shell: Optional[ActuatorNodeShell] = getattr(self, "_shell", None)
        if shell is None:  # the cycle runs before the constructor ends
            return
        now_ns = self.get_clock().now().nanoseconds
        stamp_ns = now_ns - int((time.monotonic() - sync_monotonic) * 1e9)
        shell.publish(sample, stamp_ns)
        self._latest_state = (sample, stamp_ns)

    def _publish_joint_state(self) -> None:
        latest = self._latest_state
        if latest is None:
            return
        sample, stamp_ns = latest
        message = self._joint_state
        message.position = list(sample.positions) + [0.0] * len(LEG_IDS)
        message.velocity = list(sample.velocities) + [0.0] * len(LEG_IDS)
        message.effort = list(sample.torques) + [0.0] * len(LEG_IDS)
        set_stamp_ns(message.header.stamp, stamp_ns)
        self._joint_state_pub.publish(message)

    @property
    def command_timeouts(self) -> int:
        """How often the command watchdog has halted the legs."""
        return self._shell.command_timeouts

    def _log_event(self, severity: str, text: str) -> None:
        # One call site per severity: rclpy refuses a call site whose severity changes.
        logger = self.get_logger()
        if severity == "info":
            logger.info(text)
        elif severity == "warning":
            logger.warning(text)
        else:
            logger.error(text)

    # ================================================================= ROS -> master
    def _on_offset_setting(self, message: OffsetSetting) -> None:
        if len(message.leg_id) != len(message.actual_pos) or not message.leg_id:
            self.get_logger().error(f"dropping an {OFFSET_SETTING}: {len(message.leg_id)} leg ids, "
                                    f"{len(message.actual_pos)} angles")
            return
        bad = [leg for leg in message.leg_id if leg not in LEG_IDS]
        if bad:
            self.get_logger().error(f"dropping an {OFFSET_SETTING}: leg ids {bad} are not 1..6")
            return
        with self._offsets_lock:
            for leg, angle in zip(message.leg_id, message.actual_pos):
                self.master.declare_angle(int(leg), float(angle))
            saved = self._save_offsets()
        legs = ", ".join(f"{leg} at {angle:.4f} rad" for leg, angle in zip(message.leg_id, message.actual_pos))
        self.get_logger().info(f"homing: leg {legs}" + (f"; offsets saved to {self._offsets_path}" if saved else ""))

    def _save_offsets(self) -> bool:
        try:
            save_offsets(self._offsets_path, self.master.offsets(), self.master.serial_numbers(), self._wiring)
        except OSError as error:
            self.get_logger().error(f"homing offsets applied but not saved to {self._offsets_path}: {error}")
            return False
        return True

    def _on_emergency_stop(self, message: Bool) -> None:
        if bool(message.data) != self.master.quick_stop_active:
            self.master.set_quick_stop(bool(message.data))
            self.get_logger().warning("emergency stop: every drive stops on its quick-stop ramp and holds"
                                      if message.data else "emergency stop released: drives enabled, holding")

    def _on_get_drive_errors(self, request: GetDriveErrors.Request,
                             response: GetDriveErrors.Response) -> GetDriveErrors.Response:
        errors = self.master.read_errors()
        response.drives = [DriveError(leg_id=entry.leg, node_id=entry.node_id, error_register=entry.error_register,
                                      error_register_texts=entry.register_texts, history=entry.history,
                                      history_texts=entry.history_texts, problem=entry.problem)
                           for entry in errors]
        silent = [entry for entry in errors if entry.problem]
        response.ans = GetDriveErrors.Response.SOME_DRIVES_SILENT if silent else GetDriveErrors.Response.SUCCESS
        faulted = [f"leg {entry.leg}: " + ", ".join(entry.history_texts[:1] or entry.register_texts)
                   for entry in errors if entry.error_register]
        response.message = ("; ".join([f"leg {entry.leg} silent" for entry in silent] + faulted)
                            or "no errors")
        return response

    def _on_reset_faults(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """Answers at once (the executor also serves the emergency stop); /diagnostics shows the drives enable."""
        faulted = self.master.reset_faults()
        response.success = True
        response.message = (f"fault reset sent ({faulted} of {len(LEG_IDS)} drives in fault); the drives re-enable "
                            "and hold: /diagnostics shows each drive's state")
        return response

    def _on_accept_offsets(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        with self._offsets_lock:
            legs = self.master.accept_homing()
            if legs:
                self._save_offsets()
        response.success = bool(legs)
        response.message = (f"legs {legs} keep the angles they had before their drives rebooted (homed again)"
                            if legs else "no leg whose drive rebooted is waiting (see /diagnostics)")
        if legs:
            self.get_logger().warning(response.message)
        return response

    # ================================================================= diagnostics
    def _publish_diagnostics(self) -> None:
        master = self.master
        statistics = master.take_statistics()
        cycle, sending, health = statistics.cycle, statistics.sending, master.supervisor.bus_health
        elapsed = statistics.elapsed_s
        bus = DiagnosticStatus(name="clhero/can_bus", hardware_id=master.bus_settings.describe())
        rate = cycle.cycles / elapsed
        complete = cycle.complete / cycle.cycles if cycle.cycles else 0.0
        load = statistics.bits / elapsed / master.bus_settings.bitrate
        bus.values = [KeyValue(key=key, value=value) for key, value in (
            ("cycle rate [Hz]", f"{rate:.1f}"), ("target cycle rate [Hz]", f"{master.settings.cycle_rate_hz:g}"),
            ("complete cycles [%]", f"{100.0 * complete:.1f}"), ("late cycles", str(cycle.late_cycles)),
            ("frames sent per s", f"{sending.frames_sent / elapsed:.0f}"),
            ("frames received per s", f"{cycle.frames_received / elapsed:.0f}"),
            ("bus load [%]", f"{100.0 * load:.1f}"), ("bus state", health.state.value),
            ("transmit error counter", str(health.tx_error_counter)),
            ("receive error counter", str(health.rx_error_counter)),
            ("error frames", str(health.error_frames)), ("bus-off count", str(health.bus_off_count)),
            ("frames lost by the controller", str(health.lost_frames)),
            ("full transmit queue retries", str(sending.full_queue_retries)),
            ("frames deferred to the next cycle", str(sending.frames_deferred)),
            ("SYNCs not sent", str(cycle.syncs_skipped)), ("last bus error", health.last_error or "none"),
            ("halted", master.halt_reason or "no"), ("quick stop", "active" if master.quick_stop_active else "no"))]
        slow = rate < 0.9 * master.settings.cycle_rate_hz or complete < 0.95
        troubled = health.state is not BusState.ERROR_ACTIVE or sending.frames_deferred or cycle.syncs_skipped
        bus.level = DiagnosticStatus.ERROR if master.halt_reason else (
            DiagnosticStatus.WARN if slow or troubled or master.quick_stop_active else DiagnosticStatus.OK)
        bus.message = master.halt_reason or (f"{rate:.0f} Hz, {100 * complete:.0f} % complete cycles, "
                                             f"{100 * load:.0f} % bus load, {health.state.value}")
        statuses = [bus]
        now = time.monotonic()
        for link in master.links:
            state = link.state
            status = DiagnosticStatus(name=f"clhero/drive/leg_{link.leg}",
                                      hardware_id=f"node {link.node_id} serial 0x{link.identity.serial_number:08X}")
            emcy = link.emergencies[-1] if link.emergencies else None
            age = "never" if link.heartbeat_seen is None else f"{now - link.heartbeat_seen:.3f}"
            status.values = [KeyValue(key=key, value=value) for key, value in (
                ("drive", link.identity.device_name or "unknown"), ("state", state.value),
                ("statusword", f"0x{link.statusword:04X}"), ("homing", link.homing.value),
                ("reboots", str(link.reboots)), ("heartbeat age [s]", age),
                ("following error [counts]", str(link.following_error)),
                ("current [A]", f"{link.current_ma * 1e-3:.3f}"),
                ("last EMCY", f"0x{emcy.code:04X} {emcy.text}" if emcy else "none"),
                ("set-point", link.describe_set_point()))]
            faulted = state in (DriveState.FAULT, DriveState.FAULT_REACTION_ACTIVE) or link.lost
            status.level = DiagnosticStatus.ERROR if faulted or not link.configured else (
                DiagnosticStatus.WARN if state is not DriveState.OPERATION_ENABLED or link.homing.refuses_positions
                else DiagnosticStatus.OK)
            status.message = ("silent" if link.lost else state.value if link.configured else "rebooted: configuring") \
                + (f", {emcy.text}" if emcy and faulted else "") \
                + (f", {link.homing.value}" if link.homing.refuses_positions else "")
            statuses.append(status)
        message = DiagnosticArray(status=statuses)
        message.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics_pub.publish(message)

    def destroy_node(self) -> None:
        self.master.stop()
        self.network.disconnect()
        super().destroy_node()


def main(args: Optional[list[str]] = None) -> None:
    try:
        run_node_main(HwControlInterfaceNode, args)
    except (CanBusUnavailable, DriveNotFound, DriveStartError, ValueError) as error:
        print(f"hw_control_interface: {error}", file=sys.stderr, flush=True)
        sys.exit(1)


if __name__ == "__main__":
    main()
