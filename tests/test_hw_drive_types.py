"""The drives as data (no bus): the object tables, the drive profiles, the settings check, the bus' error frames."""

from __future__ import annotations

import pytest

from clhero_hw_control import cia402, epos_objects as obj
from clhero_hw_control.can_bus import (CAN_ERR_BUSOFF, CAN_ERR_CNT, CAN_ERR_CRTL, CAN_ERR_CRTL_ACTIVE,
    CAN_ERR_CRTL_RX_OVERFLOW, CAN_ERR_CRTL_TX_PASSIVE, CAN_ERR_CRTL_TX_WARNING, CAN_ERR_RESTARTED, BusHealth,
    BusState)
from clhero_hw_control.drive_check import ROBOT_SETTINGS, check_report, read_drive_report
from clhero_hw_control.drive_dictionary import DriveDictionary
from clhero_hw_control.drive_profiles import EPOS2, MCD_EPOS_60W, choose_profile, profile_for_identity


def test_the_mcd_epos_table_is_maxons_dictionary_of_the_drive():
    table = MCD_EPOS_60W.dictionary
    assert len(table.objects) == 297
    assert not table.has(obj.QUICK_STOP_OPTION_CODE)  # the drive has none: its quick stop is fixed
    for absent in (0x6007, 0x1006, 0x1029):
        assert not table.has(absent)
    encoder = table.object(obj.ENCODER_PULSE_NUMBER, 1)
    assert (encoder.bits, encoder.low_limit, encoder.high_limit, encoder.default_value(3)) == (16, 16, 7500, 1000)
    assert table.object(obj.PRODUCER_HEARTBEAT_TIME).bits == 16
    assert table.object(obj.CONSUMER_HEARTBEAT_TIME, 2).access == "rw"
    assert table.object(obj.STATUSWORD).access == "ro" and table.object(obj.CONTROLWORD).mappable
    assert table.object(0x1800, 1).default_value(3) == 0x40000183  # $NODEID resolved, no-RTR bit kept
    assert table.object(0x6502).access == "const"
    # the EPOS2's own table: the quick stop option exists, the encoder lines are 32 bit
    assert EPOS2.dictionary.has(obj.QUICK_STOP_OPTION_CODE)
    assert EPOS2.dictionary.object(obj.ENCODER_PULSE_NUMBER, 1).bits == 32
    assert table.encode(obj.ENCODER_PULSE_NUMBER, 1, 1000) == b"\xe8\x03"
    assert EPOS2.dictionary.encode(obj.ENCODER_PULSE_NUMBER, 1, 1000) == b"\xe8\x03\x00\x00"


def test_a_table_with_an_unknown_type_is_refused(tmp_path):
    path = tmp_path / "drive.csv"
    path.write_text("index,subindex,name,data_type,access,pdo_mappable,default,low_limit,high_limit\n"
                    "0x6040,0,ControlWord,REAL128,rww,1,,,\n")
    with pytest.raises(ValueError, match="unknown data type 'REAL128'"):
        DriveDictionary.from_csv(path)


def test_a_canopen_dictionary_holds_exactly_the_tables_sub_indices():
    dictionary = MCD_EPOS_60W.dictionary.canopen_dictionary(2, MCD_EPOS_60W.identity_values(0x1234))
    assert dictionary[0x1018][4].default == 0x1234 and dictionary[0x1008].default == "MCD EPOS 60W"
    assert 6 not in dictionary[0x1003] and 5 in dictionary[0x1003]
    assert 0x605A not in dictionary


def test_the_profile_is_picked_by_identity_or_refused():
    assert profile_for_identity(0xFB, 0x66100000) is MCD_EPOS_60W
    assert profile_for_identity(0xFB, 0x66100001) is MCD_EPOS_60W  # a variant of the same hardware
    assert profile_for_identity(0xFB, 0x63500000) is EPOS2
    assert profile_for_identity(0xFC, 0x66100000) is None  # another vendor
    assert choose_profile("auto", 0xFB, 0x63500000) == (EPOS2, "")
    profile, why = choose_profile("mcd_epos_60w", 0xFB, 0x63500000)
    assert profile is None and why == "an EPOS2, the robot is configured for MCD EPOS 60W"
    profile, why = choose_profile("auto", 0xFB, 0x12340000)
    assert profile is None and "0x12340000 is not a drive this software knows" in why


def test_each_drive_stops_by_its_own_means():
    assert MCD_EPOS_60W.quick_stop_option_code is None and not MCD_EPOS_60W.emergency_stop_by_quick_stop
    assert EPOS2.quick_stop_option_code == 6 and EPOS2.emergency_stop_by_quick_stop
    assert "chassis sits down" in MCD_EPOS_60W.describe_stops() and "holds" in EPOS2.describe_stops()


def _reader(profile, values: dict, aborts: tuple = ()):
    """An SDO reader over a drive's identity and table defaults, with some values changed."""
    dictionary = profile.dictionary
    identity = profile.identity_values(0x60002998)

    class Abort(Exception):
        code = 0x06020000

    def upload(index: int, subindex: int) -> bytes:
        if (index, subindex) in aborts:
            raise Abort("object does not exist")
        entry = dictionary.object(index, subindex)
        value = values.get((index, subindex), identity.get((index, subindex), entry.default_value(1)))
        if isinstance(value, str):
            return value.encode("ascii")
        return dictionary.encode(index, subindex, value)

    return upload


def test_a_drive_as_the_robot_has_it_passes_the_check():
    report = read_drive_report(3, _reader(MCD_EPOS_60W, {(obj.STATUSWORD, 0): 0x0140}))
    assert report.profile is MCD_EPOS_60W and report.serial_number == 0x60002998
    assert report.device_name == "MCD EPOS 60W" and report.software_version == 0x2033
    assert check_report(report) == []
    assert {setting.name for setting in ROBOT_SETTINGS} == set(report.settings)


@pytest.mark.parametrize("index, subindex, value, sentence", [
    (obj.ENCODER_PULSE_NUMBER, 1, 500, "node 3: encoder pulses 500, the robot has 1000"),
    (obj.ENCODER_PULSE_NUMBER, 1, 1001, "node 3: encoder pulses 1001, the robot has 1000"),
    (obj.VELOCITY_DIMENSION_INDEX, 0, 0xA5, "node 3: velocity dimension index (0xA4 = rpm) 165, the robot has 164"),
    (obj.MOTOR_DATA, 1, 2599, "node 3: continuous current limit 2599 mA, the robot has 2600 mA"),
    (obj.MOTOR_DATA, 2, 9001 - 2, "node 3: output current limit 8999 mA, the robot has 9000 mA"),
])
def test_each_setting_that_differs_is_named(index, subindex, value, sentence):
    report = read_drive_report(3, _reader(MCD_EPOS_60W, {(index, subindex): value}))
    assert check_report(report) == [sentence]


def test_a_faulted_drive_and_an_unknown_one_fail_the_check_and_an_abort_is_an_answer():
    faulted = read_drive_report(2, _reader(MCD_EPOS_60W, {(obj.STATUSWORD, 0): 0x0108, (obj.ERROR_HISTORY, 0): 1,
                                                          (obj.ERROR_HISTORY, 1): 0x8611}))
    assert faulted.state is cia402.DriveState.FAULT
    assert check_report(faulted) == ["node 2: in fault (last error 0x8611 following error); clear it "
                                     "(hw_control_interface ~/reset_faults) once its cause is found"]
    assert check_report(faulted, fault_is_a_mismatch=False) == []  # the start-up leaves faults to the operator
    unknown = read_drive_report(4, _reader(MCD_EPOS_60W, {(obj.IDENTITY, 2): 0x12340000}))
    assert check_report(unknown)[0].startswith("node 4: vendor 0x000000FB product 0x12340000 is not a drive")
    aborted = read_drive_report(5, _reader(MCD_EPOS_60W, {}, aborts=((obj.IDENTITY, 1),)))
    assert aborted.answered and "answered with SDO abort 0x06020000" in check_report(aborted)[0]
    silent = read_drive_report(6, lambda index, subindex: (_ for _ in ()).throw(TimeoutError("no response")))
    assert not silent.answered and "did not answer (no response)" in check_report(silent)[0]


def test_socketcan_error_frames_give_the_bus_state_counters_and_lost_frames():
    health = BusHealth()
    assert health.take_error_frame(CAN_ERR_CRTL | CAN_ERR_CNT, bytes([0, CAN_ERR_CRTL_TX_WARNING, 0, 0, 0, 0, 97, 3])) \
        == (BusState.ERROR_ACTIVE, BusState.ERROR_WARNING)
    assert (health.tx_error_counter, health.rx_error_counter) == (97, 3)
    passive = bytes([0, CAN_ERR_CRTL_TX_PASSIVE, 0, 0, 0, 0, 128, 0])
    assert health.take_error_frame(CAN_ERR_CRTL | CAN_ERR_CNT, passive) == (BusState.ERROR_WARNING,
                                                                            BusState.ERROR_PASSIVE)
    assert health.take_error_frame(CAN_ERR_CRTL, bytes([0, CAN_ERR_CRTL_TX_PASSIVE])) is None  # no change
    assert health.take_error_frame(CAN_ERR_BUSOFF, b"") == (BusState.ERROR_PASSIVE, BusState.BUS_OFF)
    assert health.bus_off_count == 1
    assert health.take_error_frame(CAN_ERR_RESTARTED, b"") == (BusState.BUS_OFF, BusState.ERROR_ACTIVE)
    assert health.take_error_frame(CAN_ERR_CRTL, bytes([0, CAN_ERR_CRTL_RX_OVERFLOW])) is None
    assert health.lost_frames == 1 and "frames lost" in health.last_error
    assert health.take_error_frame(CAN_ERR_CRTL, bytes([0, CAN_ERR_CRTL_ACTIVE])) is None
    assert health.error_frames == 7
