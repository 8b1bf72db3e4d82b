"""The master against emulated MCD EPOS drives on a bus that behaves like one: a finite transmit queue,
CAN-id arbitration, bus-off, a drive that reboots, SDO answers from the drive's own dictionary, each drive's stops."""

from __future__ import annotations

import math
import threading
import time
from dataclasses import replace

import can
import canopen
import pytest
from test_hw_bus import Rig, command, wait_for

from clhero_core.angles import signed_difference
from clhero_core.leg_commands import LegCommandSet
from clhero_hw_control import cia402, epos_objects as obj
from clhero_hw_control.can_bus import NOTIFIER_CYCLE_S, BusSettings, BusState, CanBusUnavailable, open_network
from clhero_hw_control.cia402 import DriveState
from clhero_hw_control.drive_cycle import Homing
from clhero_hw_control.drive_profiles import EPOS2, MCD_EPOS_60W
from clhero_hw_control.drive_startup import DriveStartError
from clhero_hw_control.epos_emulator import emulated_serial_number
from clhero_hw_control.epos_master import MasterSettings
from clhero_hw_control.epos_units import rad_per_s2_to_rpm_per_s
from clhero_hw_control.offset_store import SavedOffsets


#: Real-time emulations of a whole bus (a cycle thread, a controller thread, six drives at 1 kHz):
#: seconds each, out of the edit-test loop.
pytestmark = pytest.mark.slow

@pytest.fixture
def make_rig():
    rigs = []

    def make(**options) -> Rig:
        rig = Rig(**options)
        rigs.append(rig)
        return rig

    yield make
    for rig in rigs:
        rig.close()


def per_leg_command(position: bool, values, accelerations) -> LegCommandSet:
    result = LegCommandSet()
    for index, (value, acceleration) in enumerate(zip(values, accelerations)):
        if position:
            result.set_leg(index, position_command=True, pos=value, vel=2.0, acel=acceleration, decel=acceleration,
                           new_acel_profile=True)
        else:
            result.set_leg(index, position_command=False, pos=0.0, vel=value, acel=acceleration, decel=acceleration,
                           new_acel_profile=True)
    return result


# ----------------------------------------------------------------- a finite transmit queue
def test_a_queue_of_ten_loses_nothing_when_all_six_profiles_change_in_one_cycle(make_rig):
    rig = make_rig(controller={"tx_queue_length": 10, "arbitration_delay_s": 0.002})
    rig.master.start()
    rig.master.take_statistics()
    accelerations = [40.0 + 10.0 * index for index in range(6)]
    velocities = [0.5 + 0.25 * index for index in range(6)]
    assert rig.master.command(per_leg_command(False, velocities, accelerations))  # 6 profiles + 6 set-points at once
    assert wait_for(lambda: all(abs(velocity - wanted) < 0.02 for velocity, wanted in zip(
        [reading.velocity for reading in rig.latest()], velocities)))
    statistics = rig.master.take_statistics()
    assert statistics.sending.full_queue_retries > 0  # the queue was full: the case under test happened
    # A refused data frame never costs a SYNC: only a cycle that came late itself (its thread
    # scheduled out while the queue still held the cycle before) may find no room for one.
    assert statistics.cycle.syncs_skipped <= statistics.cycle.late_cycles
    for leg, acceleration in zip(range(1, 7), accelerations):
        drive = rig.emulator.drive_of_leg(leg)
        expected = rad_per_s2_to_rpm_per_s(acceleration)
        assert drive.value(obj.PROFILE_ACCELERATION) == expected and drive.value(obj.PROFILE_DECELERATION) == expected
    assert rig.master.links[0].sent_profile == rig.master.links[0].motion_profile


def test_a_full_queue_at_every_cycle_keeps_the_cycle_and_the_state_going(make_rig):
    rig = make_rig(controller={"tx_queue_length": 4, "arbitration_delay_s": 0.001})
    rig.master.start()
    rig.master.take_statistics()
    assert rig.master.command(command(False, 0.0, 1.5))
    assert wait_for(lambda: all(abs(reading.velocity - 1.5) < 0.02 for reading in rig.latest()))
    time.sleep(0.5)
    statistics = rig.master.take_statistics()
    assert statistics.cycle.cycles > 50  # the state kept coming
    assert statistics.sending.full_queue_retries > statistics.cycle.cycles  # every cycle met a full queue
    assert all(abs(velocity - 1.5) < 0.02 for velocity in rig.model.velocities)


# ----------------------------------------------------------------- CAN-id arbitration
@pytest.mark.parametrize("by_id", [True, False], ids=["by-id", "in-order"])
def test_frames_leaving_by_id_or_in_order_still_carry_each_set_point_right(make_rig, by_id):
    rig = make_rig(controller={"tx_queue_length": 1000, "arbitration_delay_s": 0.001, "by_id": by_id})
    rig.master.start()
    targets = [0.9 + 0.3 * index for index in range(6)]
    assert rig.master.command(per_leg_command(True, targets, [100.0] * 6))
    assert wait_for(lambda: all(abs(signed_difference(reading.position, target)) < 0.01
                                for reading, target in zip(rig.latest(), targets)))
    # a faster move: its new profile velocity (RxPDO1, id 0x200 + node) must leave before the
    # set-point (RxPDO4, 0x500 + node) that needs it, however long the queue
    peaks = [0.0] * 6
    done = threading.Event()

    def watch() -> None:
        while not done.is_set():
            for index, velocity in enumerate(rig.model.velocities):
                peaks[index] = max(peaks[index], abs(velocity))
            time.sleep(0.001)

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    fast = LegCommandSet()
    for index in range(6):
        fast.set_leg(index, position_command=True, pos=targets[index] + 2.5, vel=5.0, acel=100.0, decel=100.0,
                     new_acel_profile=False)
    assert rig.master.command(fast)
    assert wait_for(lambda: all(abs(signed_difference(reading.position, target + 2.5)) < 0.01
                                for reading, target in zip(rig.latest(), targets)))
    done.set()
    watcher.join()
    assert min(peaks) > 4.5, peaks  # each move ran at its own new speed
    assert [drive.set_points_accepted for drive in rig.emulator.drives.values()] == [2] * 6
    # the master queues legs 1..6 (nodes 6..1); by id they left lowest id first, else as queued
    ids = rig.controller.transmitted_ids
    pairs = set(zip(ids, ids[1:]))
    if by_id:
        assert (0x501, 0x502) in pairs and (0x502, 0x503) in pairs and (0x506, 0x505) not in pairs
    else:
        assert (0x506, 0x505) in pairs and (0x505, 0x504) in pairs and (0x501, 0x502) not in pairs


def test_a_set_point_right_after_another_gets_an_edge_of_its_own(make_rig):
    """As a gait's state that ends at once (legs already there) followed by the next one."""
    rig = make_rig(initial_angles=(0.0,) * 6)
    rig.master.start()
    target = 0.0
    for attempt, delay in enumerate((0.002, 0.004, 0.007, 0.011, 0.016)):
        assert rig.master.command(command(True, target + 0.001, 1.0))  # already there: a tiny move
        time.sleep(delay)
        target += 0.4
        assert rig.master.command(command(True, target, 1.0))
        assert wait_for(lambda: all(abs(signed_difference(reading.position, target)) < 0.01
                                    for reading in rig.latest())), (attempt, [r.position for r in rig.latest()])


# ----------------------------------------------------------------- error states and bus-off
def test_a_bus_off_halts_the_legs_and_the_bus_coming_back_recovers_them_holding(make_rig):
    rig = make_rig(controller={"tx_queue_length": 1000, "restart_ms": 200})
    rig.master.start()
    assert rig.master.command(command(False, 0.0, 2.0))
    assert wait_for(lambda: all(abs(velocity - 2.0) < 0.05 for velocity in rig.model.velocities))
    rig.controller.bus_off()
    assert wait_for(lambda: "CAN bus off" in rig.master.halt_reason, 2.0)
    assert not rig.master.command(command(False, 0.0, 3.0))  # deaf while off
    samples = len(rig.readings)
    time.sleep(0.05)
    if rig.controller.is_bus_off:  # (a loaded machine may have slept past the restart)
        assert len(rig.readings) - samples <= 1  # no SYNC, no state: nothing stale is published as new
    assert rig.master.supervisor.bus_health.state is BusState.BUS_OFF
    assert wait_for(lambda: rig.master.halt_reason == "", 3.0)  # the controller restarted by itself
    assert any("CAN bus back" in text for _, text in rig.events)
    assert wait_for(lambda: all(abs(velocity) < 0.05 for velocity in rig.model.velocities))  # halted, holding
    time.sleep(0.2)
    assert all(abs(velocity) < 0.05 for velocity in rig.model.velocities)  # nothing from before resumes
    assert all(link.state is DriveState.OPERATION_ENABLED for link in rig.master.links)  # 200 ms: no drive faulted
    health = rig.master.supervisor.bus_health
    assert (health.state, health.bus_off_count) == (BusState.ERROR_ACTIVE, 1)
    assert rig.master.command(command(False, 0.0, -1.0))
    assert wait_for(lambda: all(abs(velocity + 1.0) < 0.05 for velocity in rig.model.velocities))


def test_error_passive_is_reported_and_the_robot_keeps_going(make_rig):
    rig = make_rig(controller={"tx_queue_length": 1000})
    rig.master.start()
    assert rig.master.command(command(False, 0.0, 1.0))
    rig.controller.error_passive(tx_errors=130)
    assert wait_for(lambda: rig.master.supervisor.bus_health.state is BusState.ERROR_PASSIVE)
    assert rig.master.supervisor.bus_health.tx_error_counter == 130
    assert any(severity == "warning" and "error passive" in text for severity, text in rig.events)
    assert rig.master.halt_reason == ""
    assert wait_for(lambda: all(abs(velocity - 1.0) < 0.05 for velocity in rig.model.velocities))
    rig.controller.error_active()
    assert wait_for(lambda: rig.master.supervisor.bus_health.state is BusState.ERROR_ACTIVE)


def test_a_bus_that_cannot_be_opened_is_one_sentence_naming_it():
    with pytest.raises(CanBusUnavailable, match=r"cannot open the CAN bus socketcan clhero_test9: .*\("):
        open_network(BusSettings("socketcan", "clhero_test9"))


# ----------------------------------------------------------------- a drive that reboots
def test_a_drive_rebooting_mid_walk_halts_the_robot_is_reconfigured_and_waits_for_its_homing(make_rig):
    rig = make_rig(initial_angles=(1.0,) * 6)
    rig.master.start()
    assert rig.master.command(command(False, 0.0, 1.0))
    assert wait_for(lambda: all(abs(velocity - 1.0) < 0.05 for velocity in rig.model.velocities))
    drive = rig.emulator.drive_of_leg(3)
    drive.reboot()
    assert wait_for(lambda: "leg 3 (node 4) rebooted" in rig.master.halt_reason, 2.0)
    assert not rig.master.command(command(False, 0.0, 1.0))
    assert wait_for(lambda: all(abs(velocity) < 0.05 for velocity in rig.model.velocities))  # every leg halted
    assert wait_for(lambda: rig.master.halt_reason == "")  # configured, started and enabled again
    link = rig.master.links[2]
    assert link.homing is Homing.REBOOTED and link.configured and link.reboots == 1
    assert drive.nmt_state == 5 and drive.machine.state is DriveState.OPERATION_ENABLED
    # its encoder restarted from 0 (it coasted on a little, unpowered); the others kept counting from 1 rad
    assert abs(link.counts) < 10000 and all(abs(other.counts) > 20000 for other in rig.master.links
                                             if other is not link)
    before = link.angle_before_reboot
    # position commands to the unhomed leg are refused whole; velocity commands (homing) go through
    assert not rig.master.command(command(True, 2.0, 1.0))
    assert "leg 3 is homing lost" in rig.master.refusal
    assert rig.master.command(command(False, 0.0, 0.5))
    assert wait_for(lambda: abs(rig.model.velocities[2] - 0.5) < 0.05)
    assert rig.master.command(command(False, 0.0, 0.0))
    assert wait_for(lambda: all(abs(velocity) < 0.02 for velocity in rig.model.velocities))
    moved = (rig.model.angles[2] - 1.0) % (2 * math.pi) - (before - 1.0) % (2 * math.pi)
    assert rig.master.accept_homing() == [3]  # the operator: the leg keeps the angle it had before the reboot
    assert link.homing is Homing.HOMED
    assert wait_for(lambda: abs(signed_difference(rig.latest()[2].position, before)) < 0.01)
    assert abs(moved) > 0.05  # (it did move since: accepting is the operator's judgement, as documented)
    assert rig.master.command(command(True, 2.0, 1.0))
    assert rig.master.accept_homing() == []


def test_a_rebooted_leg_homed_again_reads_its_true_angle(make_rig):
    rig = make_rig(initial_angles=(1.0,) * 6)
    rig.master.start()
    rig.emulator.drive_of_leg(5).reboot()
    assert wait_for(lambda: rig.master.links[4].reboots == 1 and rig.master.halt_reason == "")
    assert abs(signed_difference(rig.latest()[4].position, 1.0)) > 0.1  # its angle is wrong now ...
    rig.master.declare_angle(5, 1.0)  # ... until the offset mode declares it
    assert rig.master.links[4].homing is Homing.HOMED
    assert wait_for(lambda: abs(signed_difference(rig.latest()[4].position, 1.0)) < 1e-3)
    assert rig.master.offsets()[4] is not None and rig.master.offsets()[0] is None  # only homed legs are saved


def test_a_reboot_after_the_counter_wrapped_starts_the_count_afresh(make_rig):
    rig = make_rig(initial_angles=(0.0,) * 6)
    drive = rig.emulator.drive_of_leg(1)  # node 6, not mirrored
    drive.zero_counts = 2**31 - 5000  # the 32-bit counter just short of its wrap
    rig.master.start()
    assert rig.master.command(command(False, 0.0, 2.0))
    link = rig.master.links[0]
    assert wait_for(lambda: link.counts > 2**31 + 5000)  # through the wrap, unwrapped
    assert rig.master.command(command(False, 0.0, 0.0))
    drive.reboot()
    assert wait_for(lambda: link.reboots == 1 and link.configured and rig.master.halt_reason == "")
    assert wait_for(lambda: abs(link.counts) < 20000)  # from 0 again, not 2^32 away


def test_offsets_of_another_drive_are_not_applied(make_rig):
    saved = SavedOffsets({1: 0.25, 2: 0.5}, {1: emulated_serial_number(6), 2: 0x12345678})  # leg 2: another drive
    rig = make_rig(saved_offsets=saved)
    rig.master.start()
    assert rig.master.links[0].homing is Homing.HOMED and rig.master.links[0].frame.offset == 0.25
    assert rig.master.links[1].homing is Homing.OTHER_DRIVE and rig.master.links[1].frame.offset == 0.0
    assert any("measured with drive serial 0x12345678" in text for text in rig.errors())
    assert not rig.master.command(command(True, 2.0, 1.0))


# ----------------------------------------------------------------- the drive's own dictionary answers
def test_every_sdo_the_master_sends_is_answered_without_an_abort(make_rig):
    rig = make_rig()
    answers, aborts = [], []

    class SdoWatch(can.Listener):
        def on_message_received(self, message: can.Message) -> None:
            if 0x581 <= message.arbitration_id <= 0x5FF:
                (aborts if message.data[0] == 0x80 else answers).append(bytes(message.data))

    rig.master_network.notifier.add_listener(SdoWatch())  # what the master receives
    rig.master.start()
    rig.master.read_errors()
    rig.emulator.drive_of_leg(2).reboot()  # the configuration again, after a reboot
    assert wait_for(lambda: rig.master.links[1].reboots == 1 and rig.master.halt_reason == "")
    assert len(answers) > 6 * 40 and aborts == []


@pytest.mark.parametrize("profile", [MCD_EPOS_60W, EPOS2])
def test_the_emulated_drive_answers_as_its_table_says(make_rig, profile):
    rig = make_rig(profile=profile)
    network = canopen.Network()
    network.NOTIFIER_CYCLE = NOTIFIER_CYCLE_S  # a disconnect waits this long, not 1 s
    network.connect(interface="virtual", channel=rig.channel, receive_own_messages=False)
    try:
        node = network.add_node(canopen.RemoteNode(4, canopen.ObjectDictionary()))

        def abort_of(index: int, subindex: int, data: bytes) -> int:
            try:
                node.sdo.download(index, subindex, data)
            except canopen.SdoAbortedError as error:
                return error.code
            return 0

        quick_stop_option = abort_of(obj.QUICK_STOP_OPTION_CODE, 0, (6).to_bytes(2, "little"))
        assert quick_stop_option == (0x06020000 if profile is MCD_EPOS_60W else 0)  # the MCD EPOS has no 0x605A
        assert abort_of(0x6007, 0, b"\x00\x00") == 0x06020000  # absent on both
        assert abort_of(obj.CONTROLWORD, 0, b"\x06\x00\x00\x00") == 0x06070010  # 4 bytes into a 16-bit object
        assert abort_of(obj.STATUSWORD, 0, b"\x00\x00") == 0x06010002  # read only
        assert abort_of(0x1003, 6, b"\x00\x00\x00\x00") == 0x06090011  # no such sub-index
        high = 7501 if profile is MCD_EPOS_60W else 2500001
        encoder_size = profile.dictionary.object(obj.ENCODER_PULSE_NUMBER, 1).bits // 8
        assert abort_of(obj.ENCODER_PULSE_NUMBER, 1, high.to_bytes(encoder_size, "little")) == 0x06090031
        assert abort_of(obj.ENCODER_PULSE_NUMBER, 1, (15).to_bytes(encoder_size, "little")) == 0x06090032
        assert abort_of(obj.ENCODER_PULSE_NUMBER, 1, (7500).to_bytes(encoder_size, "little")) == 0  # at the limit
        assert abort_of(obj.MAX_PROFILE_VELOCITY, 0, (25001).to_bytes(4, "little")) == 0x06090031
        assert abort_of(obj.MAX_PROFILE_VELOCITY, 0, (25000).to_bytes(4, "little")) == 0
        assert node.sdo.upload(0x1008, 0).decode() == profile.product_name
        assert int.from_bytes(node.sdo.upload(0x1018, 2), "little") == profile.product_code
    finally:
        network.disconnect()


def _spin_then_quick_stop(rig: Rig, node_id: int) -> DriveState:
    """A plain canopen client: enable one drive in profile velocity, spin it, quick stop, wait for rest."""
    network = canopen.Network()
    network.NOTIFIER_CYCLE = NOTIFIER_CYCLE_S  # a disconnect waits this long, not 1 s
    network.connect(interface="virtual", channel=rig.channel, receive_own_messages=False)
    try:
        dictionary = rig.emulator.drives[node_id].profile.dictionary.canopen_dictionary(node_id)
        node = network.add_node(canopen.RemoteNode(node_id, dictionary))
        node.sdo[0x6060].raw = cia402.PROFILE_VELOCITY_MODE
        for word in (0x06, 0x07, 0x0F):
            node.sdo[0x6040].raw = word
        assert wait_for(lambda: cia402.decode_state(node.sdo[0x6041].raw) is DriveState.OPERATION_ENABLED)
        node.sdo[0x60FF].raw = 2000
        assert wait_for(lambda: abs(node.sdo[0x606C].raw - 2000) <= 2)
        node.sdo[0x6040].raw = cia402.QUICK_STOP
        assert wait_for(lambda: abs(node.sdo[0x606C].raw) <= 2)
        time.sleep(0.05)
        return cia402.decode_state(node.sdo[0x6041].raw)
    finally:
        network.disconnect()


def test_the_mcd_epos_quick_stop_unpowers_and_the_epos2_with_option_6_holds(make_rig):
    assert _spin_then_quick_stop(make_rig(profile=MCD_EPOS_60W), 6) is DriveState.SWITCH_ON_DISABLED
    epos2 = make_rig(profile=EPOS2)
    epos2.emulator.drives[6].set_stored(obj.QUICK_STOP_OPTION_CODE, 0, 6)
    assert _spin_then_quick_stop(epos2, 6) is DriveState.QUICK_STOP_ACTIVE


@pytest.mark.parametrize("profile, held_state", [(MCD_EPOS_60W, DriveState.OPERATION_ENABLED),
                                                 (EPOS2, DriveState.QUICK_STOP_ACTIVE)])
def test_the_emergency_stop_holds_the_robot_standing_on_either_drive(make_rig, profile, held_state):
    rig = make_rig(profile=profile, settings=replace(MasterSettings(), drive_type="auto"))
    rig.master.start()
    assert all(link.profile is profile for link in rig.master.links)
    assert rig.master.command(command(False, 0.0, 3.0))
    assert wait_for(lambda: all(abs(velocity - 3.0) < 0.05 for velocity in rig.model.velocities))
    rig.master.set_quick_stop(True)
    assert wait_for(lambda: all(abs(velocity) < 0.05 for velocity in rig.model.velocities))
    time.sleep(0.1)
    assert all(drive.machine.state is held_state and drive.machine.power_on for drive in rig.emulator.drives.values())
    ramp = rad_per_s2_to_rpm_per_s(rig.settings.quick_stop_deceleration)
    if profile is MCD_EPOS_60W:  # its hold took the quick-stop ramp as its deceleration
        assert all(drive.value(obj.PROFILE_DECELERATION) == ramp for drive in rig.emulator.drives.values())
    assert not rig.master.command(command(False, 0.0, 3.0))
    rig.master.set_quick_stop(False)
    assert wait_for(lambda: all(link.state is DriveState.OPERATION_ENABLED for link in rig.master.links))
    assert rig.master.command(command(False, 0.0, -1.0))
    assert wait_for(lambda: all(abs(velocity + 1.0) < 0.05 for velocity in rig.model.velocities))


def test_a_drive_of_the_wrong_type_or_setting_is_refused_before_anything_is_enabled(make_rig):
    rig = make_rig(profile=EPOS2)  # the robot is configured for MCD EPOS drives
    with pytest.raises(DriveStartError, match="node 6: an EPOS2, the robot is configured for MCD EPOS 60W"):
        rig.master.start()
    rig = make_rig()
    drive = rig.emulator.drives[3]
    drive.set_stored(obj.ENCODER_PULSE_NUMBER, 1, 500)
    with pytest.raises(DriveStartError, match="node 3: encoder pulses 500, the robot has 1000"):
        rig.master.start()
    assert all(drive.machine.state is DriveState.SWITCH_ON_DISABLED for drive in rig.emulator.drives.values())
    assert all(drive.nmt_state == 127 for drive in rig.emulator.drives.values())  # never started


def test_an_sdo_abort_at_start_up_is_an_answer_not_silence(make_rig):
    rig = make_rig(settings=replace(MasterSettings(), discovery_timeout_s=0.3, sdo_timeout_s=0.05))
    drive = rig.emulator.drive_of_leg(2)

    def refuse_identity(index, subindex, od):
        if index == obj.IDENTITY:
            raise canopen.SdoAbortedError(0x08000020)  # data cannot be transferred
        return None

    drive.node._read_callbacks.insert(0, refuse_identity)
    with pytest.raises(DriveStartError, match=r"node 5: identity \(0x1018\): answered with SDO abort 0x08000020"):
        rig.master.start()


def test_faults_at_start_up_are_the_operators_unless_the_parameter_says_so(make_rig):
    rig = make_rig()
    rig.emulator.drive_of_leg(4).inject_fault(0x2310)
    rig.master.start()
    assert "leg 4 (node 3)" in rig.master.halt_reason and rig.master.links[3].state is DriveState.FAULT
    time.sleep(0.2)
    assert rig.master.links[3].state is DriveState.FAULT  # no automatic reset
    rig.close_master()
    rig.settings = replace(MasterSettings(), reset_faults_at_start=True)
    rig.master = rig.new_master()
    rig.master.start()
    assert rig.master.halt_reason == "" and all(link.was_enabled for link in rig.master.links)


def test_a_fault_whose_reset_does_not_take_halts_the_robot_again(make_rig):
    rig = make_rig(settings=replace(MasterSettings(), enable_timeout_s=0.3))
    rig.master.start()
    drive = rig.emulator.drive_of_leg(1)
    drive.inject_fault(0x2310)
    assert wait_for(lambda: "leg 1" in rig.master.halt_reason)
    original = drive.machine.controlword

    def stays_faulted(word, now):  # the cause is still there: the drive refuses to leave FAULT
        return original(word & ~cia402.CW_FAULT_RESET, now)

    drive.machine.controlword = stays_faulted
    rig.master.reset_faults()
    assert rig.master.halt_reason == ""
    assert wait_for(lambda: "still in fault after its fault reset" in rig.master.halt_reason, 3.0), \
        (rig.master.halt_reason, rig.events[-6:])
    assert not rig.master.command(command(False, 0.0, 1.0))
