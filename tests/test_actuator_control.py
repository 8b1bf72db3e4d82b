"""The simulated drives' control law, on a one-leg plant (the PD applied as MuJoCo's actuator does)."""

from __future__ import annotations

import math

import pytest

from clhero_core.drive_law import Drive, DriveParameters, LegDrives
from clhero_core.leg_commands import LegCommandSet

INERTIA = 0.0016  # kg m^2: leg + reflected rotor
STEP = 0.001
TOLERANCE = math.radians(1.0)


class Plant:
    """One leg: J qdd = tau - load, tau = kp (u - q) - kv qd (clamped), the drive updated every 2 ms."""

    def __init__(self, drive: Drive, angle: float = 0.0, load: float = 0.0) -> None:
        self.drive, self.angle, self.velocity, self.load = drive, angle, 0.0, load
        self.drive.reference = angle
        self.blocked_above: float = math.inf
        self.log: list[tuple[float, float, float, float, float]] = []  # time, angle, ref. velocity, torque, ref.
        self.time = 0.0

    def run(self, seconds: float) -> None:
        parameters = self.drive.parameters
        for index in range(int(round(seconds / STEP))):
            if index % 2 == 0:
                control = self.drive.update(2 * STEP, self.angle, self.velocity)
            torque = parameters.position_gain * (control - self.angle) - parameters.velocity_gain * self.velocity
            torque = max(-parameters.peak_torque, min(parameters.peak_torque, torque))
            self.velocity += (torque - self.load) / INERTIA * STEP
            self.angle += self.velocity * STEP
            if self.angle > self.blocked_above:
                self.angle, self.velocity = self.blocked_above, 0.0
            self.time += STEP
            self.log.append((self.time, self.angle, self.drive.reference_velocity, self.drive.torque,
                             self.drive.reference))

    def command(self, position: float, velocity: float, position_command: bool = True,
                acceleration: float = 1200.0) -> None:
        self.drive.command(position, velocity, acceleration, acceleration, True, position_command)


def wrapped_error(angle: float, target: float) -> float:
    return abs((angle - target + math.pi) % (2 * math.pi) - math.pi)


def test_velocity_command_ramps_at_the_acceleration_and_tracks():
    plant = Plant(Drive(DriveParameters()))
    plant.command(0.0, 5.0, position_command=False, acceleration=100.0)
    plant.run(0.02)
    assert plant.drive.reference_velocity == pytest.approx(2.0, abs=0.25)  # 100 rad/s^2 for 20 ms
    plant.run(1.0)
    start = plant.angle
    plant.run(0.5)
    assert (plant.angle - start) / 0.5 == pytest.approx(5.0, abs=0.05)


def test_position_command_honours_the_sense_and_stops_on_the_target():
    forward = Plant(Drive(DriveParameters()), angle=0.0)
    forward.command(math.radians(90), +3.0)
    forward.run(1.5)
    assert wrapped_error(forward.angle, math.radians(90)) < TOLERANCE
    assert forward.angle == pytest.approx(math.radians(90), abs=TOLERANCE)  # the short way: +90
    backward = Plant(Drive(DriveParameters()), angle=0.0)
    backward.command(math.radians(90), -3.0)
    backward.run(2.5)
    assert backward.angle == pytest.approx(math.radians(90) - 2 * math.pi, abs=TOLERANCE)  # the long way: -270
    assert min(entry[2] for entry in backward.log) == pytest.approx(-3.0)


def test_deceleration_ramp_brakes_at_the_commanded_deceleration():
    plant = Plant(Drive(DriveParameters()), angle=0.0)
    deceleration, target = 50.0, math.radians(180)
    plant.command(target, 6.0, acceleration=deceleration)
    plant.run(3.0)
    assert plant.drive.holding and plant.drive.reference == pytest.approx(target)
    assert max(velocity for _, _, velocity, _, _ in plant.log) == pytest.approx(6.0)
    peak = max(index for index, entry in enumerate(plant.log) if entry[2] == pytest.approx(6.0))
    braking = [entry for entry in plant.log[peak:] if entry[2] > 0.0]
    period = 0.002
    for _, _, velocity, _, reference in braking:  # never faster than the ramp (two periods of slack)
        remaining = max(0.0, target - reference) + velocity * period
        assert velocity <= math.sqrt(2 * deceleration * remaining) + 2 * deceleration * period + 1e-9
    duration = braking[-1][0] - braking[0][0]
    assert duration == pytest.approx(6.0 / deceleration, abs=0.02)  # 0.12 s from 6 rad/s at 50 rad/s^2


def test_a_resent_command_does_not_restart_and_a_reached_target_is_no_full_turn():
    plant = Plant(Drive(DriveParameters()), angle=0.0)
    plant.command(math.radians(60), 2.0)
    plant.run(0.3)
    progress = plant.angle
    plant.command(math.radians(60), 2.0)  # the command interface's re-send
    plant.run(0.5)
    assert plant.angle == pytest.approx(math.radians(60), abs=TOLERANCE) and progress < math.radians(60)
    plant.command(math.radians(60.5), 2.0)  # a new command for where the leg already is
    plant.run(1.0)
    assert plant.angle == pytest.approx(math.radians(60.5), abs=TOLERANCE)


def test_switching_modes_keeps_the_reference_continuous():
    plant = Plant(Drive(DriveParameters()), angle=0.0)
    plant.command(0.0, 4.0, position_command=False)
    plant.run(0.5)
    plant.command(math.radians(30), 4.0)  # to position mode while turning at 4 rad/s
    before = plant.drive.reference
    plant.run(0.002)
    assert abs(plant.drive.reference - before) < 0.02
    plant.run(2.0)
    assert wrapped_error(plant.angle, math.radians(30)) < TOLERANCE


def test_holding_under_load_removes_the_sag():
    plant = Plant(Drive(DriveParameters()), angle=0.0, load=3.0)  # about a stance leg's torque
    plant.command(math.radians(20), 1.0)
    plant.run(2.0)
    assert wrapped_error(plant.angle, math.radians(20)) < math.radians(0.3)
    no_integral = Plant(Drive(DriveParameters(hold_integral_gain=0.0)), angle=0.0, load=3.0)
    no_integral.command(math.radians(20), 1.0)
    no_integral.run(2.0)
    assert wrapped_error(no_integral.angle, math.radians(20)) > math.radians(1.0)  # 3 N m / 100 N m/rad


def test_torque_limits_peak_then_continuous_and_no_wind_up_when_blocked():
    parameters = DriveParameters()
    plant = Plant(Drive(parameters), angle=0.0)
    plant.blocked_above = 0.1  # the leg hits an obstacle
    plant.command(0.0, 3.0, position_command=False)
    plant.run(0.2)
    assert max(abs(entry[3]) for entry in plant.log) <= parameters.peak_torque + 1e-9
    assert plant.drive.reference - plant.angle <= parameters.max_following_error + 1e-9
    plant.run(10.0)  # sustained stall: the I^2 t estimate falls back to the continuous torque
    assert abs(plant.drive.torque) <= parameters.continuous_torque + 1e-9
    plant.blocked_above = math.inf
    plant.command(0.0, 0.0, position_command=False)
    plant.run(1.0)
    assert abs(plant.velocity) < 0.05  # released: it stops instead of catching up the lost travel


def test_no_torque_beyond_the_top_speed_and_bad_values_change_nothing():
    drive = Drive(DriveParameters(max_velocity=10.0))
    drive.command(0.0, 50.0, 1000.0, 1000.0, True, False)
    assert drive.commanded_velocity == 10.0  # clamped to the motor limit
    for _ in range(20):  # the reference reaches the top speed
        drive.update(0.002, 0.0, 0.0)
    assert drive.reference_velocity == pytest.approx(10.0)
    # The leg lags its reference by the whole following error: the PD alone asks for the peak
    # torque forward (kp * 0.5 rad = 50 N m, no velocity error), which the leg gets below top speed...
    drive.update(0.002, drive.reference - 1.0, 9.9)
    assert drive.torque == pytest.approx(drive.parameters.peak_torque)
    # ...and not at it: no torque that would speed the leg up beyond the motor's top speed.
    drive.update(0.002, drive.reference - 1.0, 10.0)
    assert drive.torque == 0.0
    drive.update(0.002, drive.reference - 1.0, -10.0)  # at top speed backwards, torque that brakes is fine
    assert drive.torque == pytest.approx(drive.parameters.peak_torque)
    drive.command(math.nan, 1.0, 1.0, 1.0, True, True)
    assert not drive.position_mode and drive.commanded_velocity == 10.0
    drive.command(1.0, 1.0, 0.0, -5.0, True, True)  # a halt gives no profile: the default applies
    assert drive.acceleration == drive.deceleration == DriveParameters().default_acceleration
    with pytest.raises(ValueError):
        DriveParameters(position_gain=-1.0)
    with pytest.raises(ValueError):
        DriveParameters(continuous_torque=9.0, peak_torque=8.0)


def test_leg_drives_give_each_drive_its_own_legs_command():
    drives = LegDrives()
    drives.reset([0.0, 1.0, 2.0, 3.0, 4.0, 5.0])
    command = LegCommandSet(pos=[0.5, 1.5, 2.5, 3.5, 4.5, 5.5], vel=[1.0, -2.0, 3.0, -4.0, 5.0, -6.0],
                            acel=[100.0, 200.0, 300.0, 400.0, 500.0, 600.0],
                            decel=[110.0, 210.0, 310.0, 410.0, 510.0, 610.0], new_acel_profile=[True] * 6,
                            position_command=[True, False, True, False, True, False])
    drives.command(command)
    assert [drive.position_mode for drive in drives.drives] == [True, False] * 3
    assert [drive.commanded_velocity for drive in drives.drives] == command.vel
    assert [drive.acceleration for drive in drives.drives] == command.acel
    assert [drive.deceleration for drive in drives.drives] == command.decel
    assert [drives.drives[index].target for index in (0, 2, 4)] == pytest.approx([0.5, 2.5, 4.5])
    controls = drives.update(0.002, [0.0, 1.0, 2.0, 3.0, 4.0, 5.0], [0.0] * 6)
    assert len(controls) == 6 and len(drives.torques) == 6
