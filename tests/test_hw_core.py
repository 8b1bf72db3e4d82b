"""The EPOS2 path's plain-Python core: units, counter wrap, CiA 402, PDOs, EMCY, set-points, offsets."""

from __future__ import annotations

import json
import math
import os

import pytest

from clhero_core.angles import signed_difference
from clhero_hw_control import cia402, epos_objects as obj
from clhero_hw_control.can_bus import BusSettings
from clhero_hw_control.cia402 import DriveState, DriveStateMachine, Goal, SetPointHandshake, controlword_towards
from clhero_hw_control.drive_commands import DriveWiring, LegFrame, leg_frames, plan_set_point
from clhero_hw_control.drive_profiles import MCD_EPOS_60W
from clhero_hw_control.epos_units import (COUNTS_PER_LEG_TURN, PositionUnwrapper, counts_to_rad, int32_difference,
    RPM_PER_RAD_PER_S, RAD_PER_COUNT, leg_torque_to_milliamperes, milliamperes_to_leg_torque, rad_per_s2_to_rpm_per_s,
    rad_per_s_to_rpm, rad_to_counts, rpm_per_s_to_rad_per_s2, rpm_to_rad_per_s, to_int32)
from clhero_hw_control.offset_store import OffsetFileError, load_offsets, save_offsets


# ----------------------------------------------------------------- units (figures of docs/design-notes.md §8)
def test_unit_conversions_match_the_drive_figures():
    assert COUNTS_PER_LEG_TURN == pytest.approx(132250)
    assert counts_to_rad(1) == pytest.approx(4.750991e-5, rel=1e-6)
    assert rad_to_counts(1.0) == 21048
    assert rad_per_s_to_rpm(1.0) == 316  # 315.72 rpm, rounded
    assert rad_per_s_to_rpm(0.5) == 158 and rad_per_s_to_rpm(2 * math.pi) == 1984
    assert rpm_to_rad_per_s(8000) == pytest.approx(25.34, abs=0.01)
    # accelerations go through the gear ratio too (the original forgot it)
    assert rad_per_s2_to_rpm_per_s(10.0) == 3157
    assert milliamperes_to_leg_torque(1000) == pytest.approx(0.0263 * 529 / 16)
    assert leg_torque_to_milliamperes(milliamperes_to_leg_torque(-750)) == -750


def test_conversions_round_to_the_nearest_and_a_profile_is_at_least_1_rpm_per_s():
    assert rad_to_counts(2.6 * RAD_PER_COUNT) == 3 and rad_to_counts(2.4 * RAD_PER_COUNT) == 2  # nearest, not floor
    assert rad_to_counts(-2.6 * RAD_PER_COUNT) == -3
    assert rpm_per_s_to_rad_per_s2(RPM_PER_RAD_PER_S) == pytest.approx(1.0)
    assert rpm_per_s_to_rad_per_s2(3157) == pytest.approx(10.0, abs=0.01)  # the drive's profile back in leg units
    assert rpm_per_s_to_rad_per_s2(-3157) == pytest.approx(-10.0, abs=0.01)
    assert rad_per_s2_to_rpm_per_s(1.0 / RPM_PER_RAD_PER_S) == 1  # exactly 1 rpm/s
    assert rad_per_s2_to_rpm_per_s(2.0 / RPM_PER_RAD_PER_S) == 2
    assert rad_per_s2_to_rpm_per_s(0.0) == 1 and rad_per_s2_to_rpm_per_s(0.4 / RPM_PER_RAD_PER_S) == 1  # 0 is no profile


def test_the_32_bit_counter_is_unwrapped():
    assert PositionUnwrapper().counts == 0  # nothing read yet
    assert to_int32(2**31) == -2**31 and to_int32(-2**31 - 1) == 2**31 - 1
    assert int32_difference(-2**31 + 5, 2**31 - 5) == 10
    unwrapper = PositionUnwrapper()
    raw = 2**31 - 1000
    counts = [unwrapper.update(to_int32(raw + step * 300)) for step in range(10)]
    assert counts == [raw + step * 300 for step in range(10)]  # straight through the wrap
    backwards = [unwrapper.update(to_int32(raw + 2700 - step * 500)) for step in range(10)]
    assert backwards[-1] == raw + 2700 - 9 * 500


# ----------------------------------------------------------------- CiA 402
def test_statuswords_decode_to_their_states():
    for state, word in cia402.EPOS_STATUSWORDS.items():
        assert cia402.decode_state(word | cia402.SW_REMOTE | cia402.SW_TARGET_REACHED) is state
    assert cia402.decode_state(0x4123) is DriveState.SWITCHED_ON  # the maxon enabling transient


def test_the_drive_side_walks_the_enable_sequence_with_its_delay():
    machine = DriveStateMachine(enable_delay=0.01)
    assert machine.controlword(cia402.ENABLE_OPERATION, 0.0).state is DriveState.SWITCH_ON_DISABLED  # not allowed
    assert machine.controlword(cia402.SHUTDOWN, 0.0).state is DriveState.READY_TO_SWITCH_ON
    assert machine.controlword(cia402.SWITCH_ON, 0.0).state is DriveState.SWITCHED_ON
    assert machine.controlword(cia402.ENABLE_OPERATION, 0.0).state is DriveState.SWITCHED_ON
    assert machine.statusword() & cia402.SW_REFRESH_POWER_STAGE
    assert machine.tick(0.005).state is DriveState.SWITCHED_ON
    assert machine.tick(0.011).state is DriveState.OPERATION_ENABLED and machine.statusword() == 0x0137
    assert machine.controlword(cia402.QUICK_STOP, 0.02).state is DriveState.QUICK_STOP_ACTIVE
    assert machine.stopped().state is DriveState.SWITCH_ON_DISABLED  # quick stop option 2


def test_a_fault_is_cleared_only_by_a_rising_edge_of_bit_7():
    machine = DriveStateMachine(enable_delay=0.0)
    for word in (cia402.SHUTDOWN, cia402.ENABLE_OPERATION):
        machine.controlword(word, 0.0)
    assert machine.fault().state is DriveState.FAULT_REACTION_ACTIVE
    assert machine.stopped().state is DriveState.FAULT
    assert machine.controlword(cia402.FAULT_RESET, 0.0).fault_reset
    assert machine.state is DriveState.SWITCH_ON_DISABLED
    machine.fault()
    assert machine.controlword(cia402.FAULT_RESET, 0.0).state is DriveState.FAULT  # bit 7 still high: no edge
    machine.controlword(0, 0.0)
    assert machine.controlword(cia402.FAULT_RESET, 0.0).state is DriveState.SWITCH_ON_DISABLED


def test_the_master_side_moves_each_state_towards_its_goal():
    towards = controlword_towards
    assert towards(DriveState.SWITCH_ON_DISABLED, Goal.ENABLED, 0) == cia402.SHUTDOWN
    assert towards(DriveState.READY_TO_SWITCH_ON, Goal.ENABLED, 0) == cia402.SWITCH_ON
    assert towards(DriveState.SWITCHED_ON, Goal.ENABLED, 0) == cia402.ENABLE_OPERATION
    assert towards(DriveState.OPERATION_ENABLED, Goal.ENABLED, 0, cia402.CW_NEW_SET_POINT) == 0x1F
    assert towards(DriveState.OPERATION_ENABLED, Goal.QUICK_STOP, 0x0F) == cia402.QUICK_STOP
    assert towards(DriveState.FAULT, Goal.ENABLED, 0) == cia402.DISABLE_VOLTAGE  # never reset on the way
    assert towards(DriveState.FAULT, Goal.ENABLED, 0, reset_fault=True) == cia402.FAULT_RESET
    assert towards(DriveState.FAULT, Goal.ENABLED, cia402.FAULT_RESET, reset_fault=True) == 0  # edge first
    assert towards(DriveState.OPERATION_ENABLED, Goal.DISABLED, 0x0F) == cia402.DISABLE_VOLTAGE


def test_the_set_point_bit_is_raised_held_until_acknowledged_then_lowered():
    handshake = SetPointHandshake()

    def cycle(statusword: int, sent: bool = True) -> int:
        bits = handshake.bits(statusword)
        if sent:
            handshake.sent(bits)
        return bits

    assert cycle(0) == 0
    handshake.request()
    assert cycle(0) & cia402.CW_NEW_SET_POINT  # raised
    assert cycle(0) & cia402.CW_NEW_SET_POINT  # held: no acknowledge yet
    handshake.request()  # a newer set-point while the bit is up
    assert cycle(cia402.SW_SET_POINT_ACKNOWLEDGE) == 0  # acknowledged: lowered
    assert cycle(cia402.SW_SET_POINT_ACKNOWLEDGE) == 0  # not raised before the drive drops its ack
    assert cycle(0) & cia402.CW_NEW_SET_POINT  # then raised again for the newer one


def test_a_set_point_requested_while_the_bit_is_held_high_waits_for_an_edge_of_its_own():
    handshake = SetPointHandshake()
    handshake.request()
    handshake.sent(handshake.bits(0))  # raised for the first set-point
    handshake.request()  # the next one, before the drive acknowledged the first
    handshake.sent(handshake.bits(0))  # the bit is still held high: no edge carries the new one
    assert handshake.pending
    handshake.sent(handshake.bits(cia402.SW_SET_POINT_ACKNOWLEDGE))  # the first acknowledged: lowered
    assert handshake.pending and not handshake.raised
    handshake.sent(handshake.bits(0))  # the acknowledge fell: the edge of the second
    assert handshake.raised and not handshake.pending


def test_a_set_point_frame_that_did_not_leave_changes_nothing():
    handshake = SetPointHandshake()
    handshake.request()
    assert handshake.bits(0) & cia402.CW_NEW_SET_POINT  # asked, but the frame was refused: not sent
    assert handshake.pending and not handshake.raised
    handshake.sent(handshake.bits(0))  # the next cycle's frame leaves
    assert handshake.raised and not handshake.pending
    lowered = handshake.bits(cia402.SW_SET_POINT_ACKNOWLEDGE)
    assert lowered == 0 and handshake.raised  # the lowered bit is not recorded until its frame leaves
    handshake.sent(lowered)
    assert not handshake.raised


# ----------------------------------------------------------------- PDOs and errors
def test_a_fault_reset_is_done_only_on_a_state_answering_a_sync_sent_after_it():
    """The drive reported its fault by EMCY, but the state answering the SYNC before the reset (which
    may come in a SYNC late) still shows it enabled: that state must not end the reset, or the drive
    is left in fault with the reset used up. A state RESET_SETTLE_SYNCS after the reset's SYNC ends it."""
    from clhero_hw_control.drive_cycle import RESET_SETTLE_SYNCS, DriveCycle, DriveLink

    link = DriveLink(1, 1, LegFrame(1))
    cycle = DriveCycle([link], sender=None, period_s=0.01, pc_node_id=127, pc_heartbeat_period_s=0.1,
                       profile_defaults=None)
    enabled = (cia402.EPOS_STATUSWORDS[DriveState.OPERATION_ENABLED], 0, 0)
    link.reset_fault, link.reset_sync = True, 40
    for sync in range(40, 40 + RESET_SETTLE_SYNCS):  # the answers to SYNC 40, delivered up to a SYNC late
        link.take_state(enabled, sync)
        cycle.note_enabling(link)
        assert link.reset_fault, sync
    link.take_state(enabled, 40 + RESET_SETTLE_SYNCS)
    cycle.note_enabling(link)
    assert not link.reset_fault


def test_pdo_layouts_pack_with_the_drives_own_types():
    dictionary = MCD_EPOS_60W.dictionary
    state = obj.STATE_PDO.codec(dictionary)
    assert state.size == 8 and obj.COMMAND_PDO.codec(dictionary).size == 7
    assert obj.SET_POINT_PDO.codec(dictionary).size == 7 and obj.MOTION_PDO.codec(dictionary).size == 7
    data = state.pack((0x0637, -123456, -1500))
    assert state.unpack(data) == (0x0637, -123456, -1500)
    assert data[:2] == b"\x37\x06"  # little-endian statusword first
    assert obj.STATE_PDO.cob_id(3) == 0x183 and obj.SET_POINT_PDO.cob_id(6) == 0x506
    # the controlword is each set-point frame's last entry: a drive applying in mapping order acts on the new target
    assert obj.COMMAND_PDO.entries[-1] == obj.SET_POINT_PDO.entries[-1] == (obj.CONTROLWORD, 0)
    # any drive's profile wins the arbitration against any drive's set-point: queued a cycle
    # earlier, it leaves first whether the adapter sends its queue in order or by CAN-id
    nodes = range(1, 128)
    assert max(layout.cob_id(node) for layout in (obj.PROFILE_PDO, obj.DECELERATION_PDO) for node in nodes) < \
        min(layout.cob_id(node) for layout in (obj.COMMAND_PDO, obj.SET_POINT_PDO) for node in nodes)
    with pytest.raises(ValueError, match="not PDO-mappable"):
        obj.PdoLayout("tx", 3, ((obj.ERROR_REGISTER, 0),)).codec(dictionary)
    with pytest.raises(ValueError, match="more than 8"):
        obj.PdoLayout("rx", 3, ((obj.TARGET_POSITION, 0), (obj.TARGET_VELOCITY, 0), (obj.CONTROLWORD, 0))
                      ).codec(dictionary)


def test_emcy_frames_and_registers_are_decoded():
    message = obj.EmergencyMessage.from_frame(bytes([0x11, 0x86, 0x81, 0, 0, 0, 0, 0]))
    assert (message.code, message.register, message.text) == (0x8611, 0x81, "following error")
    assert obj.describe_error_register(0x81) == ["generic error", "motion error (maxon)"]
    assert obj.describe_error_register(0x12) == ["current error", "communication error"]
    assert obj.describe_emcy(0x8130) == "CAN life guard / heartbeat error"
    assert obj.describe_emcy(0x3999) == "unknown voltage error 0x3999"
    assert obj.EmergencyMessage.from_frame(b"\x01") is None
    assert obj.error_register_for(0x2310) == 0x03
    assert obj.error_register_for(0x8611) == 0x81 and obj.error_register_for(0x8130) == 0x11


# ----------------------------------------------------------------- set-points
def test_position_commands_turn_in_the_commanded_sense_across_the_wrap():
    frame = LegFrame(sense=1)
    here = rad_to_counts(math.radians(350.0))
    forward = plan_set_point(frame, here, True, math.radians(10.0), 2.0, 0.0, 0.0, False)
    assert forward.mode == cia402.PROFILE_POSITION_MODE
    assert counts_to_rad(forward.target_position - here) == pytest.approx(math.radians(20.0), abs=1e-4)
    backward = plan_set_point(frame, here, True, math.radians(10.0), -2.0, 0.0, 0.0, False)
    assert counts_to_rad(backward.target_position - here) == pytest.approx(math.radians(-340.0), abs=1e-4)
    # a mirrored motor turns its counter the other way for the same leg motion
    mirrored = plan_set_point(LegFrame(sense=-1), -here, True, math.radians(10.0), 2.0, 0.0, 0.0, False)
    assert counts_to_rad(mirrored.target_position + here) == pytest.approx(-math.radians(20.0), abs=1e-4)
    assert mirrored.profile_velocity_rpm == 631


def test_a_target_just_behind_the_leg_is_reached_the_short_way_not_by_a_full_turn():
    frame = LegFrame(sense=1)
    here = rad_to_counts(0.3)
    set_point = plan_set_point(frame, here, True, 0.3 - math.radians(0.5), 1.0, 0.0, 0.0, False)
    assert counts_to_rad(set_point.target_position - here) == pytest.approx(-math.radians(0.5), abs=1e-4)


def test_velocity_commands_and_profiles_in_motor_units():
    set_point = plan_set_point(LegFrame(sense=-1), 0, False, 0.0, 1.0, 10.0, 20.0, True)
    assert set_point.mode == cia402.PROFILE_VELOCITY_MODE and set_point.target_velocity_rpm == -316
    assert (set_point.acceleration_rpm_per_s, set_point.deceleration_rpm_per_s) == (3157, 6314)
    halt = plan_set_point(LegFrame(sense=1), 0, False, 0.0, 0.0, 0.0, 0.0, True)  # an actuator's own halt
    assert halt.acceleration_rpm_per_s == rad_per_s2_to_rpm_per_s(1200.0)
    keep = plan_set_point(LegFrame(sense=1), 0, False, 0.0, 0.5, 0.0, 0.0, False)
    assert keep.acceleration_rpm_per_s is None  # no new profile: the drive keeps its own


def test_leg_frames_map_counts_to_the_suites_angle_convention():
    frames = leg_frames(DriveWiring(), [0.0, 0.1, 0.0, 0.0, 0.0, 0.0])
    assert [frame.sense for frame in frames] == [1, -1, 1, -1, 1, -1]  # nodes 1, 3, 5 drive legs 6, 4, 2
    assert frames[1].angle(-rad_to_counts(0.5)) == pytest.approx(0.6, abs=1e-4)
    offset = frames[0].offset_for(12345, 1.81)
    frames[0].offset = offset
    assert frames[0].angle(12345) == pytest.approx(1.81)
    assert signed_difference(frames[0].angle(12345 + rad_to_counts(0.2)), 2.01) == pytest.approx(0.0, abs=1e-4)


def test_wiring_is_checked():
    with pytest.raises(ValueError, match="6 node ids"):
        DriveWiring((1, 2, 3))
    with pytest.raises(ValueError, match="different node ids"):
        DriveWiring((1, 1, 2, 3, 4, 5))
    with pytest.raises(ValueError, match="drive no leg"):
        DriveWiring((1, 2, 3, 4, 5, 6), (7,))
    assert DriveWiring().node_of(1) == 6 and DriveWiring().leg_of(1) == 6


# ----------------------------------------------------------------- offsets on disk
SERIALS = [0x60002998 + leg for leg in range(6)]


def test_offsets_round_trip_and_refuse_another_wiring(tmp_path):
    path = tmp_path / "state" / "offsets.json"
    wiring = DriveWiring()
    assert load_offsets(path, wiring) is None  # no file yet
    save_offsets(path, [0.1, 0.2, 0.3, 0.4, 0.5, 0.6], SERIALS, wiring)
    saved = load_offsets(path, wiring)
    assert [saved.offset_for(leg, SERIALS[leg - 1])[0] for leg in range(1, 7)] == [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
    with pytest.raises(OffsetFileError, match="not this wiring"):  # other nodes, same mirrored ones
        load_offsets(path, DriveWiring((1, 2, 3, 4, 5, 6), (1, 3, 5)))
    with pytest.raises(OffsetFileError, match="not this wiring"):  # same nodes, other mirrored ones
        load_offsets(path, DriveWiring(DriveWiring().leg_nodes, (2, 4, 6)))
    path.write_text(json.dumps({"format": 2, "leg_nodes": [6, 5, 4, 3, 2, 1], "mirrored_nodes": [1, 3, 5],
                                "offsets_rad": {"1": "nan"}, "serial_numbers": {"1": 5}}))
    with pytest.raises(OffsetFileError, match="leg 1"):
        load_offsets(path, wiring)
    path.write_text(json.dumps({"format": 1, "leg_nodes": [6, 5, 4, 3, 2, 1], "mirrored_nodes": [1, 3, 5],
                                "offsets_rad": {"1": 0.5}}))
    with pytest.raises(OffsetFileError, match="serial numbers"):  # the format before serial numbers
        load_offsets(path, wiring)


def test_an_offset_is_applied_only_to_the_drive_it_was_measured_with(tmp_path):
    path = tmp_path / "offsets.json"
    save_offsets(path, [0.1, None, 0.3, 0.4, 0.5, 0.6], SERIALS, DriveWiring())  # leg 2 not homed: left out
    saved = load_offsets(path, DriveWiring())
    assert saved.offset_for(1, SERIALS[0]) == (0.1, "")
    offset, why = saved.offset_for(3, SERIALS[0])  # another drive on leg 3
    assert offset is None and f"0x{SERIALS[2]:08X}" in why and f"0x{SERIALS[0]:08X}" in why
    assert saved.offset_for(2, SERIALS[1]) == (None, "no saved offset")


def test_a_crash_mid_write_leaves_the_previous_offsets(tmp_path, monkeypatch):
    path = tmp_path / "offsets.json"
    wiring = DriveWiring()
    save_offsets(path, [0.1] * 6, SERIALS, wiring)

    def crash(*_args):
        raise OSError("power cut")

    monkeypatch.setattr(os, "replace", crash)  # the new file is written but never renamed over the old
    with pytest.raises(OSError):
        save_offsets(path, [0.9] * 6, SERIALS, wiring)
    monkeypatch.undo()
    assert load_offsets(path, wiring).offsets_rad == {leg: 0.1 for leg in range(1, 7)}
    assert [entry.name for entry in tmp_path.iterdir()] == ["offsets.json"]  # no half-written leftovers
    path.write_text('{"format": 1, "offsets')  # a file cut short (not by us): refused, never half-used
    with pytest.raises(OffsetFileError, match="unreadable"):
        load_offsets(path, wiring)


def test_only_can_adapter_and_local_interfaces_are_accepted():
    assert BusSettings("virtual", "bus0").bus_kwargs() == {"interface": "virtual", "channel": "bus0",
                                                           "receive_own_messages": False}
    assert BusSettings("socketcand", "can0").bus_kwargs()["host"] == "127.0.0.1"
    assert BusSettings("pcan", "PCAN_USBBUS1").bus_kwargs()["bitrate"] == 1_000_000
    with pytest.raises(ValueError, match="'ip_tunnel' is not one of socketcan"):
        BusSettings("ip_tunnel", "239.0.0.1").bus_kwargs()
