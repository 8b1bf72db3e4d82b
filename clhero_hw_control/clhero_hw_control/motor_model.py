"""Where the emulated drives' motion comes from: the MotionBackend interface, and MotorModel (six
rotors moved by the drive law, for tests and the `epos_emulator` node without MuJoCo). The MuJoCo
simulation is the other backend (clhero_sim_control.hil_simulation)."""


from __future__ import annotations

from typing import Protocol, Sequence


from clhero_core.drive_law import Drive, DriveParameters, LegDrives
from clhero_core.robot_geometry import NUMBER_OF_LEGS




class MotionBackend(Protocol):
    """Where the six drives' motion comes from (index = leg - 1)."""

    def drive(self, index: int) -> Drive: ...

    def joint_state(self, index: int) -> tuple[float, float, float]:
        """(unwrapped angle [rad], velocity [rad/s], torque [N m]) of a leg."""
        ...


class MotorModel:
    """Six rotors moved by the drive law: inertia, viscous friction and an optional load torque.

    Integrated with the drive's PD implicit (as MuJoCo does): stable at a 1 ms step.
    """

    def __init__(self, parameters: DriveParameters = DriveParameters(), initial_angles: Sequence[float] = (0.0,) * 6,
                 inertia: float = 3e-3, friction: float = 0.01) -> None:
        self.drives = LegDrives(parameters)
        self.drives.reset(initial_angles)
        self.angles = [float(angle) for angle in initial_angles]
        self.velocities = [0.0] * NUMBER_OF_LEGS
        self.load_torques = [0.0] * NUMBER_OF_LEGS  # external torque on each leg [N m]
        self.inertia, self.friction = inertia, friction

    def drive(self, index: int) -> Drive:
        return self.drives.drives[index]

    def joint_state(self, index: int) -> tuple[float, float, float]:
        return self.angles[index], self.velocities[index], self.drives.drives[index].torque

    def advance(self, dt: float) -> None:
        for index, drive in enumerate(self.drives.drives):
            angle, velocity = self.angles[index], self.velocities[index]
            u = drive.update(dt, angle, velocity)
            load = self.load_torques[index]
            if drive.enabled:
                kp, kv = drive.parameters.position_gain, drive.parameters.velocity_gain
                velocity = ((self.inertia * velocity + dt * (kp * (u - angle) + load))
                            / (self.inertia + dt * (kp * dt + kv + self.friction)))
            else:
                velocity = (self.inertia * velocity + dt * load) / (self.inertia + dt * self.friction)
            self.velocities[index] = velocity
            self.angles[index] = angle + dt * velocity
