"""The hardware-in-the-loop simulation, `hil_simulation` (node `sim_control_interface`): the MuJoCo
simulation of sim_control_interface whose drives are commanded over CAN by the emulated EPOS
drives instead of by `legs_command`: ground truth, IMU, joint states, /clock and the simulation
services stay as in the `sim` profile; its legs_state is not published (hw_control_interface
publishes it, from the CAN frames). Faults are injected as on `epos_emulator`.
"""

from __future__ import annotations

from typing import Any, Optional

from clhero_core.drive_law import Drive
from clhero_core.robot_geometry import NUMBER_OF_LEGS
from clhero_core.ros.spinning import run_node_main
from clhero_hw_control.can_bus import open_network
from clhero_hw_control.emulator_node import attach_fault_injection, declare_emulator_parameters
from clhero_hw_control.epos_emulator import EposEmulator

from .sim_control_interface import SimControlInterfaceNode
from .simulation import RobotSimulation

#: Period of the drives' bus timers beside the simulation [s].
BUS_TIMER_PERIOD_S = 0.005


class SimulationBackend:
    """The MuJoCo simulation as the emulated drives' motion (index = leg - 1)."""

    def __init__(self, simulation: RobotSimulation) -> None:
        self.simulation = simulation

    def drive(self, index: int) -> Drive:
        return self.simulation.drives.drives[index]

    def joint_state(self, index: int) -> tuple[float, float, float]:
        return self.simulation.leg_joint_state(index)


class HilSimulationNode(SimControlInterfaceNode):
    """The MuJoCo simulation with its drives behind emulated EPOS drives on a CAN bus."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__(actuator_interface=False, **node_kwargs)
        bus, wiring, settings, profile = declare_emulator_parameters(self)
        self.network = open_network(bus)
        self.emulator = EposEmulator(self.network, SimulationBackend(self.simulation), wiring, settings,
                                     profile=profile)
        attach_fault_injection(self, self.emulator)
        self.emulator.start_ticker(BUS_TIMER_PERIOD_S)
        self.get_logger().info(f"{NUMBER_OF_LEGS} emulated {profile.product_name} on {bus.describe()} (MuJoCo)")

    def _apply_latest_command(self) -> None:
        emulator: Optional[EposEmulator] = getattr(self, "emulator", None)
        if emulator is not None:  # the simulation thread runs before the constructor ends
            emulator.tick()

    def destroy_node(self) -> None:
        super().destroy_node()
        self.emulator.stop()
        self.network.disconnect()


def main(args: Optional[list[str]] = None) -> None:
    run_node_main(HilSimulationNode, args)
