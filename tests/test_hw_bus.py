"""The EPOS2 master against six emulated drives on python-can's virtual bus (real CANopen frames)."""

from __future__ import annotations

import math
import threading
import time
from dataclasses import replace
from typing import Optional

import can
import canopen
import pytest
from chain_helpers import wait_until
from emulated_drives import EmulatedDrives

from clhero_core.angles import TWO_PI, signed_difference
from clhero_core.leg_commands import LegCommandSet
from clhero_hw_control import cia402
from clhero_hw_control.can_bus import NOTIFIER_CYCLE_S, BusSettings, open_network
from clhero_hw_control.cia402 import DriveState
from clhero_hw_control.drive_commands import LegReading
from clhero_hw_control.drive_profiles import EPOS2, MCD_EPOS_60W
from clhero_hw_control.drive_startup import DriveNotFound
from clhero_hw_control.emulated_can import EmulatedController
from clhero_hw_control.epos_master import EposMaster, MasterSettings

#: Wall-time limits of the waits: generous for a slow, loaded machine.
WAIT_S = 5.0


def wait_for(predicate, timeout: float = WAIT_S) -> bool:
    return wait_until(predicate, timeout, period=0.005)


class Rig:
    """Six emulated drives (motor model) and a master on one virtual bus; with `controller`, the
    master sends through an emulated CAN controller (a finite queue, arbitration, error states)."""

    def __init__(self, initial_angles=(0.5,) * 6, settings: MasterSettings = MasterSettings(),
                 profile=MCD_EPOS_60W, controller: Optional[dict] = None, saved_offsets=None) -> None:
        self.drives = EmulatedDrives("hw_bus", initial_angles, profile)
        self.channel, self.network = self.drives.channel, self.drives.network
        self.model, self.emulator = self.drives.model, self.drives.emulator
        self.settings, self.controller_options, self.saved_offsets = settings, controller, saved_offsets
        self.controller: Optional[EmulatedController] = None
        self.events: list[tuple[str, str]] = []
        self.readings: list = []
        self.master_network: Optional[canopen.Network] = None
        self.master = self.new_master()

    def new_master(self) -> EposMaster:
        bus = BusSettings("virtual", self.channel)
        can_bus = None
        if self.controller_options is not None:
            inner = can.Bus(**bus.bus_kwargs())
            can_bus = self.controller = EmulatedController(inner, **self.controller_options)
        self.master_network = open_network(bus, can_bus)
        return EposMaster(self.master_network, bus, self.settings, saved_offsets=self.saved_offsets,
                          on_state=lambda stamp, sample: self.readings.append(
                              [LegReading(*leg) for leg in zip(sample.positions, sample.velocities, sample.torques,
                                                               sample.currents)]),
                          on_event=lambda severity, text: self.events.append((severity, text)))

    def latest(self):
        return self.readings[-1]

    def errors(self) -> list[str]:
        return [text for severity, text in self.events if severity == "error"]

    def close_master(self) -> None:
        self.master.stop()
        self.master_network.disconnect()

    def close(self) -> None:
        self.close_master()
        self.drives.close()


@pytest.fixture
def rig():
    rig = Rig()
    yield rig
    rig.close()


def command(position: bool, pos: float, vel: float, legs=range(6), acceleration: float = 100.0) -> LegCommandSet:
    result = LegCommandSet()
    for index in legs:
        result.set_leg(index, position_command=position, pos=pos, vel=vel, acel=acceleration, decel=acceleration,
                       new_acel_profile=True)
    return result


def test_six_drives_enable_and_report_the_legs_in_the_suites_convention(rig):
    rig.master.start()
    assert all(link.state is DriveState.OPERATION_ENABLED for link in rig.master.links)
    assert sum("MCD EPOS 60W vendor 0x000000FB product 0x66100000" in text for _, text in rig.events) == 6
    assert wait_for(lambda: len(rig.readings) > 5)
    # referenced encoders: every leg (mirrored ones included) reads the model's angle
    assert [reading.position for reading in rig.latest()] == pytest.approx([0.5] * 6, abs=1e-3)


def test_positions_in_both_senses_across_the_wrap_and_velocities(rig):
    rig.master.start()
    rig.master.command(command(True, math.radians(350.0), -3.0))  # 0.5 rad -> 350 deg backwards
    assert wait_for(lambda: all(abs(signed_difference(r.position, math.radians(350.0))) < 0.01
                                for r in rig.latest()))
    assert all(angle < 0.5 - 0.3 for angle in rig.model.angles)  # went backwards through 0, not forwards
    rig.master.command(command(True, math.radians(20.0), 3.0))  # forwards across the wrap
    assert wait_for(lambda: all(abs(signed_difference(r.position, math.radians(20.0))) < 0.01
                                for r in rig.latest()))
    assert rig.model.angles == pytest.approx([math.radians(20.0)] * 6, abs=0.01)  # 0.5 -> -10 deg -> 20 deg
    rig.master.command(command(False, 0.0, 1.5))  # switch to velocity mode at once
    assert wait_for(lambda: all(abs(r.velocity - 1.5) < 0.02 for r in rig.latest()))
    # the motor model settles in the emulator's own steps: a loaded machine takes them later, so
    # the model is waited for too (a reading within 0.02 can precede the model's last overshoot)
    assert wait_for(lambda: rig.model.velocities == pytest.approx([1.5] * 6, abs=0.02)), rig.model.velocities
    assert [link.mode_display for link in rig.master.links] == [cia402.PROFILE_VELOCITY_MODE] * 6
    rig.master.command(_mixed())
    assert wait_for(lambda: abs(rig.latest()[0].position - 1.0) < 0.01 and abs(rig.latest()[1].velocity + 0.5) < 0.02)


def _mixed() -> LegCommandSet:
    """Leg 1 to 1 rad forwards, the others at -0.5 rad/s (modes differ per drive)."""
    mixed = command(False, 0.0, -0.5)
    mixed.set_leg(0, position_command=True, pos=1.0, vel=2.0, acel=100.0, decel=100.0, new_acel_profile=True)
    return mixed


def test_a_re_sent_command_changes_nothing(rig):
    rig.master.start()
    move = command(True, 2.0, 1.0)
    rig.master.command(move)
    assert wait_for(lambda: rig.master.links[0].mode_display == cia402.PROFILE_POSITION_MODE)
    time.sleep(0.2)
    halfway = list(rig.model.angles)
    resend = move.copy()
    resend.new_acel_profile = [False] * 6  # what the command interface's keep-alive sends
    for _ in range(5):
        rig.master.command(resend)
        time.sleep(0.02)
    assert wait_for(lambda: all(abs(r.position - 2.0) < 0.01 for r in rig.latest()))
    assert all(angle > start for angle, start in zip(rig.model.angles, halfway))  # never restarted or reversed
    assert [drive.set_points_accepted for drive in rig.emulator.drives.values()] == [1] * 6  # one set-point each


def test_an_injected_fault_is_reported_halts_the_robot_and_is_reset_on_request(rig):
    rig.master.start()
    rig.master.command(command(False, 0.0, 2.0))
    assert wait_for(lambda: all(abs(r.velocity - 2.0) < 0.05 for r in rig.latest()))
    rig.emulator.drive_of_leg(3).inject_fault(0x2310)
    assert wait_for(lambda: any("EMCY 0x2310 over current" in text for text in rig.errors()))
    assert wait_for(lambda: all(abs(velocity) < 0.05 for velocity in rig.model.velocities))
    assert "leg 3" in rig.master.halt_reason
    assert not rig.master.command(command(False, 0.0, 2.0))  # deaf until the faults are reset
    errors = {entry.leg: entry for entry in rig.master.read_errors()}
    assert errors[3].history == [0x2310] and errors[3].history_texts == ["over current"]
    assert "current error" in errors[3].register_texts and errors[1].error_register == 0
    rig.master.reset_faults()
    assert not rig.master.command(command(False, 0.0, 1.0))  # it would be lost to the re-enabling drive's hold
    assert "leg 3 (node 4) is re-enabling after its fault reset" in rig.master.refusal
    assert wait_for(lambda: all(link.was_enabled for link in rig.master.links))
    assert rig.master.command(command(False, 0.0, 1.0))
    assert wait_for(lambda: all(abs(r.velocity - 1.0) < 0.05 for r in rig.latest()))


def test_a_fault_reset_asked_while_the_cycle_looks_at_the_fault_is_not_undone_by_it(rig):
    """The cycle's watch sees a drive in fault and halts for it; a reset asked at that moment (the
    operator, another thread) must not be undone by that halt: the drive re-enables and the robot
    takes commands again."""
    rig.master.start()
    rig.emulator.drive_of_leg(2).inject_fault(0x2310)
    assert wait_for(lambda: any("EMCY 0x2310" in text for text in rig.errors()))  # from here only the watch halts
    assert wait_for(lambda: "leg 2" in rig.master.halt_reason)
    halts = rig.master.halts
    halt_for_the_fault = halts.set
    reset = threading.Thread(target=rig.master.reset_faults)

    def reset_asked_meanwhile(cause: str, reason: str, *args, **kwargs) -> None:
        if cause.startswith("fault:") and reset.ident is None:  # the first halt the watch decides
            reset.start()
            reset.join(0.1)  # time for it to come between, were it let (within the drives' 0.25 s heartbeat)
        halt_for_the_fault(cause, reason, *args, **kwargs)

    halts.set = reset_asked_meanwhile
    assert wait_for(lambda: reset.ident is not None)
    reset.join(5.0)
    assert wait_for(lambda: all(link.was_enabled for link in rig.master.links)), rig.master.halt_reason
    assert wait_for(lambda: rig.master.halt_reason == "", 1.0), rig.master.halt_reason
    assert rig.master.command(command(False, 0.0, 1.0))


def test_a_silent_drive_is_found_within_three_heartbeats_and_halts_the_robot(rig):
    rig.master.start()
    rig.master.command(command(False, 0.0, 2.0))
    assert wait_for(lambda: all(abs(r.velocity - 2.0) < 0.05 for r in rig.latest()))
    silenced = time.monotonic()
    rig.emulator.drive_of_leg(5).set_silent(True)
    assert wait_for(lambda: any("fell silent" in text for text in rig.errors())), rig.events[-4:]
    found_after = time.monotonic() - silenced
    assert found_after < 3 * rig.settings.drive_heartbeat_period_s + 0.15  # scheduling slack of a loaded machine
    others = [index for index in range(6) if index != 4]
    assert wait_for(lambda: all(abs(rig.model.velocities[index]) < 0.05 for index in others))
    # the silent drive no longer hears the PC either: its own heartbeat watch stops it
    assert wait_for(lambda: abs(rig.model.velocities[4]) < 0.05)
    assert rig.emulator.drive_of_leg(5).error_history[0] == 0x8130


def test_when_the_pc_dies_the_drives_quick_stop_and_a_new_interface_reconnects(rig):
    rig.master.start()
    rig.master.command(command(False, 0.0, 2.0))
    assert wait_for(lambda: all(abs(velocity - 2.0) < 0.05 for velocity in rig.model.velocities))
    rig.master._running = False  # the cycle (and the PC's heartbeat) stops dead, as in a kill -9
    rig.master._thread.join()
    assert wait_for(lambda: all(abs(velocity) < 0.05 for velocity in rig.model.velocities))
    assert all(drive.machine.state is DriveState.FAULT and drive.error_history[0] == 0x8130
               for drive in rig.emulator.drives.values())
    rig.close_master()
    rig.master = rig.new_master()  # the interface restarts: the faults are the operator's to clear
    rig.master.start()
    assert "leg 1 (node 6)" in rig.master.halt_reason and "in fault" in rig.master.halt_reason
    assert all(link.state is DriveState.FAULT for link in rig.master.links)
    assert not rig.master.command(command(False, 0.0, -1.0))
    rig.master.reset_faults()
    assert wait_for(lambda: all(link.was_enabled for link in rig.master.links))
    assert rig.master.command(command(False, 0.0, -1.0))
    assert wait_for(lambda: all(abs(r.velocity + 1.0) < 0.05 for r in rig.latest()))


def test_a_drive_that_does_not_answer_is_named_and_nothing_pretends_it_is_there():
    rig = Rig(settings=replace(MasterSettings(), discovery_timeout_s=0.3, sdo_timeout_s=0.05))
    try:
        rig.emulator.drive_of_leg(4).set_silent(True)
        with pytest.raises(DriveNotFound, match=r"1 of 6 drives did not answer.*leg 4 \(node 3, mirrored\)"):
            rig.master.start()
        assert not rig.readings and not rig.master._running
    finally:
        rig.close()


@pytest.mark.parametrize("profile", [MCD_EPOS_60W, EPOS2], ids=lambda profile: profile.key)
def test_the_emergency_quick_stop_halts_and_its_release_holds_on_each_drive_type(profile):
    """Each type stops by its own means (drive_profiles) and, released, holds the legs until the
    next command: no old command resumes."""
    rig = Rig(settings=MasterSettings(drive_type=profile.key), profile=profile)
    try:
        _quick_stop_then_release(rig)
        rig.master.command(command(False, 0.0, 1.0))  # the next command is obeyed
        assert wait_for(lambda: all(abs(velocity - 1.0) < 0.05 for velocity in rig.model.velocities))
    finally:
        rig.close()


def _quick_stop_then_release(rig: Rig) -> None:
    rig.master.start()
    rig.master.command(command(False, 0.0, 3.0))
    assert wait_for(lambda: all(abs(velocity - 3.0) < 0.05 for velocity in rig.model.velocities))
    rig.master.set_quick_stop(True)
    assert wait_for(lambda: all(abs(velocity) < 0.05 for velocity in rig.model.velocities))
    assert not rig.master.command(command(False, 0.0, 3.0))
    rig.master.set_quick_stop(False)
    assert wait_for(lambda: all(link.was_enabled for link in rig.master.links))
    time.sleep(0.2)
    assert all(abs(velocity) < 0.05 for velocity in rig.model.velocities)  # holds: no old command resumes


def test_a_weak_motor_trips_the_following_error_and_it_is_reported(rig):
    rig.master.start()
    rig.model.load_torques[1] = -3.0  # a leg that is held back ...
    rig.emulator.drive_of_leg(2).set_weak(0.1)  # ... by a motor too weak to pull it
    rig.master.command(command(True, 3.0, 3.0))
    assert wait_for(lambda: any("EMCY 0x8611 following error" in text for text in rig.errors()))
    assert "leg 2" in rig.master.halt_reason


def test_a_plain_canopen_client_drives_an_emulated_drive(rig):
    """A user's tool: canopen's RemoteNode and SDO only, none of the suite's master."""
    network = canopen.Network()
    network.NOTIFIER_CYCLE = NOTIFIER_CYCLE_S  # a disconnect waits this long, not 1 s
    network.connect(interface="virtual", channel=rig.channel, receive_own_messages=False)
    try:
        node = network.add_node(canopen.RemoteNode(6, MCD_EPOS_60W.dictionary.canopen_dictionary(6)))  # leg 1's
        assert node.sdo[0x1018][1].raw == MCD_EPOS_60W.vendor_id
        assert node.sdo[0x1008].raw == "MCD EPOS 60W"

        def state() -> DriveState:
            return cia402.decode_state(node.sdo[0x6041].raw)

        node.sdo[0x6060].raw = cia402.PROFILE_POSITION_MODE
        assert node.sdo[0x6061].raw == cia402.PROFILE_POSITION_MODE
        for word, expected in ((0x06, DriveState.READY_TO_SWITCH_ON), (0x07, DriveState.SWITCHED_ON),
                               (0x0F, DriveState.OPERATION_ENABLED)):
            node.sdo[0x6040].raw = word
            assert wait_for(lambda: state() is expected)
        start = node.sdo[0x6064].raw
        node.sdo[0x6081].raw = 1000  # rpm
        node.sdo[0x607A].raw = start + 20000  # counts, absolute
        node.sdo[0x6040].raw = 0x3F  # new set-point, immediately
        assert wait_for(lambda: node.sdo[0x6041].raw & cia402.SW_SET_POINT_ACKNOWLEDGE)
        node.sdo[0x6040].raw = 0x0F
        assert wait_for(lambda: node.sdo[0x6041].raw & cia402.SW_TARGET_REACHED
                        and abs(node.sdo[0x6064].raw - start - 20000) < 30)
        assert rig.model.angles[0] == pytest.approx(0.5 + 20000 * TWO_PI / 132250, abs=0.003)
        node.sdo[0x6060].raw = cia402.PROFILE_VELOCITY_MODE
        node.sdo[0x60FF].raw = -500
        assert wait_for(lambda: abs(node.sdo[0x606C].raw + 500) <= 2)
        node.sdo[0x6040].raw = 0x010F  # halt
        assert wait_for(lambda: abs(node.sdo[0x606C].raw) <= 2)
        node.tpdo.read()  # the emulator's PDO configuration, read back through canopen's PDO tools
        assert node.tpdo[1].enabled and node.tpdo[1].cob_id == 0x186
    finally:
        network.disconnect()
