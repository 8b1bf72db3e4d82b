"""The emulated drives as a ROS node, `epos_emulator`: six emulated EPOS drives
(epos_emulator.EposEmulator; the robot's MCD EPOS 60 W, or the EPOS2 by `drive_type`) on a
python-can bus, moved by the plain motor model: the hardware interface's test peer without MuJoCo.

Faults are injected by parameter at start (`silent_legs`, `weak_legs` + `weak_factor`,
`lost_frame_share`) and by the service `~/inject_fault` (clhero_msgs/InjectDriveFault: a fault,
a silent drive, a weak motor, lost frames, a reboot). The hardware-in-the-loop simulation
(clhero_sim_control.hil_simulation) puts the same drives in front of MuJoCo.
"""

from __future__ import annotations

from typing import Any, Optional

from rclpy.node import Node

from clhero_core.robot_geometry import LEG_IDS, NUMBER_OF_LEGS
from clhero_core.ros.parameters import declare_parameter, parameter_declarer
from clhero_core.ros.spinning import run_node_main
from clhero_msgs.srv import InjectDriveFault

from .can_bus import BusSettings, open_network
from .drive_commands import DriveWiring
from .drive_profiles import DriveProfile, profile_named
from .epos_emulator import EmulatorSettings, EposEmulator, MotorModel
from .hw_control_interface import declare_bus_and_wiring

#: Period of the motor model's integration and of the drives' timers [s].
MOTOR_MODEL_PERIOD_S = 0.001


def declare_emulator_parameters(node: Node) -> tuple[BusSettings, DriveWiring, EmulatorSettings, DriveProfile]:
    declare = parameter_declarer(node)

    bus, wiring = declare_bus_and_wiring(node, "socketcand")
    settings = EmulatorSettings(
        enable_delay_s=declare("enable_delay_s", 0.01, "Switched on -> operation enabled delay [s]", 0.0, 1.0),
        encoders_referenced=declare("encoders_referenced", True,
                                    "Encoders count the true leg angle (else from 0 at power-up: home the legs)"),
        seed=declare("seed", 1, "Random seed of lost frames", 0, 1 << 30))
    profile = profile_named(declare("drive_type", "mcd_epos_60w", "The emulated drives' type: mcd_epos_60w, epos2"))
    return bus, wiring, settings, profile


def attach_fault_injection(node: Node, emulator: EposEmulator) -> None:
    """Faults by parameter (at start) and by the ~/inject_fault service."""
    silent = declare_parameter(node, "silent_legs", [0], "Legs whose drive is off the bus (0 = none)")
    weak = declare_parameter(node, "weak_legs", [0], "Legs whose motor is weak (0 = none)")
    weak_factor = declare_parameter(node, "weak_factor", 0.2, "Torque limit scale of a weak motor", 0.0, 1.0)
    lost = declare_parameter(node, "lost_frame_share", 0.0, "Share of every drive's frames lost", 0.0, 1.0)
    for leg in LEG_IDS:
        drive = emulator.drive_of_leg(leg)
        drive.set_silent(leg in silent)
        drive.lost_frame_share = lost
        if leg in weak:
            drive.set_weak(weak_factor)

    def inject(request: InjectDriveFault.Request, response: InjectDriveFault.Response) -> InjectDriveFault.Response:
        response.ans = InjectDriveFault.Response.INVALID_REQUEST
        if request.leg_id not in LEG_IDS:
            response.message = f"leg_id must be 1..{NUMBER_OF_LEGS}, got {request.leg_id}"
            return response
        drive = emulator.drive_of_leg(request.leg_id)
        kind, value = request.kind, request.value
        if kind == InjectDriveFault.Request.FAULT:
            if request.code == 0:
                response.message = "a fault needs a nonzero EMCY code"
                return response
            drive.inject_fault(request.code)
            text = f"fault 0x{request.code:04X}"
        elif kind == InjectDriveFault.Request.SILENT:
            drive.set_silent(value != 0.0)
            text = "off the bus" if value else "back on the bus"
        elif kind == InjectDriveFault.Request.WEAK and 0.0 <= value <= 1.0:
            drive.set_weak(value)
            text = f"torque limits x {value:g}"
        elif kind == InjectDriveFault.Request.LOST_FRAMES and 0.0 <= value <= 1.0:
            drive.lost_frame_share = value
            text = f"{100 * value:g} % of its frames lost"
        elif kind == InjectDriveFault.Request.REBOOT:
            drive.reboot()
            text = "rebooted"
        else:
            response.message = f"kind {kind} with value {value} is not a fault this emulator knows (see the .srv)"
            return response
        response.ans = InjectDriveFault.Response.SUCCESS
        response.message = f"leg {request.leg_id} (node {drive.node_id}): {text}"
        node.get_logger().warning(f"injected: {response.message}")
        return response

    node.create_service(InjectDriveFault, "~/inject_fault", inject)


class EposEmulatorNode(Node):
    """Six emulated drives on the motor model."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("epos_emulator", **node_kwargs)
        bus, wiring, settings, profile = declare_emulator_parameters(self)
        initial = declare_parameter(self, "initial_positions", [0.0] * NUMBER_OF_LEGS,
                                       "Leg angles at start-up [rad], index = leg - 1")
        self.model = MotorModel(initial_angles=list(initial))
        self.network = open_network(bus)
        self.emulator = EposEmulator(self.network, self.model, wiring, settings, profile=profile)
        attach_fault_injection(self, self.emulator)
        self.emulator.start_ticker(MOTOR_MODEL_PERIOD_S, self.model.advance)
        self.get_logger().info(f"{NUMBER_OF_LEGS} emulated {profile.product_name} on {bus.describe()} (motor model)")

    def destroy_node(self) -> None:
        self.emulator.stop()
        self.network.disconnect()
        super().destroy_node()


def main(args: Optional[list[str]] = None) -> None:
    run_node_main(EposEmulatorNode, args)
