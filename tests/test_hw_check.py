"""hw_check against six emulated MCD EPOS drives on a virtual bus: the table, the mismatches, the exit status."""

from __future__ import annotations


import pytest
from emulated_drives import EmulatedDrives

from clhero_hw_control import epos_objects as obj
from clhero_hw_control.cia402 import DriveState
from clhero_hw_control.drive_commands import DriveWiring
from clhero_hw_control.hw_check import main, parse_nodes
from clhero_hw_control.offset_store import save_offsets

@pytest.fixture
def drives():
    emulated = EmulatedDrives("hw_check")
    yield emulated.channel, emulated.emulator
    emulated.close()


def run(channel: str, capsys, *extra: str) -> tuple[int, str]:
    with pytest.raises(SystemExit) as ended:
        main(["--interface", "virtual", "--channel", channel, "--listen-s", "0.3", *extra])
        raise SystemExit(0)
    return ended.value.code, capsys.readouterr().out


def test_drives_as_the_robot_has_them_pass_and_nothing_is_written(drives, capsys, tmp_path):
    channel, emulator = drives
    offsets = tmp_path / "offsets.json"
    save_offsets(offsets, [0.5, None, None, None, None, None],
                 [emulator.drives[node].serial_number for node in DriveWiring().leg_nodes], DriveWiring())
    code, out = run(channel, capsys, "--offsets-file", str(offsets))
    assert code == 0, out
    assert "every drive matches the robot's configuration" in out
    assert "node 6 (leg 1): MCD EPOS 60W 'MCD EPOS 60W', firmware 0x2033, serial 0x6000299D" in out
    assert "encoder pulses 1000, velocity notation index 0, velocity dimension index (0xA4 = rpm) 164" in out
    assert "continuous current limit 2600 mA, output current limit 9000 mA" in out
    assert "offsets: leg 1 homed (0.5000 rad)" in out and "offsets: leg 2: no saved offset" in out
    assert "NMT unknown (no heartbeat heard), heartbeat off (0x1017 = 0)" in out
    assert "switch on disabled (statusword 0x0140)" in out
    for drive in emulator.drives.values():  # SDO reads only: nothing started, enabled or changed
        assert drive.nmt_state == 127 and drive.machine.state is DriveState.SWITCH_ON_DISABLED
        assert not any(index in drive.node.data_store for index in (0x1017, 0x1400, 0x1A00, 0x6060))


def test_one_wrong_setting_is_named_and_fails_the_check(drives, capsys, tmp_path):
    channel, emulator = drives
    emulator.drives[3].set_stored(obj.ENCODER_PULSE_NUMBER, 1, 500)  # as EPOS Studio left it
    code, out = run(channel, capsys, "--offsets-file", str(tmp_path / "none.json"))
    assert code == 1
    assert "1 mismatch with the robot's configuration:\n  node 3: encoder pulses 500, the robot has 1000" in out
    assert "no offsets file: home the legs" in out


def test_a_fault_a_silent_drive_and_a_heartbeat_are_reported(drives, capsys, tmp_path):
    channel, emulator = drives
    emulator.drives[2].inject_fault(0x8611)
    emulator.drives[5].set_silent(True)
    emulator.drives[4].set_stored(obj.PRODUCER_HEARTBEAT_TIME, 0, 50)  # node 4 sends heartbeats
    code, out = run(channel, capsys, "--offsets-file", str(tmp_path / "none.json"))
    assert code == 1
    assert "node 2: in fault (last error 0x8611 following error)" in out
    assert "node 5 (leg 2): identity (0x1018): did not answer" in out
    assert "NMT pre-operational, heartbeat 50 ms" in out
    assert "error register 0x81 (generic error, motion error (maxon)); last errors: 0x8611 following error" in out


def test_the_nodes_and_a_wrong_drive_type(drives, capsys, tmp_path):
    channel, emulator = drives
    code, out = run(channel, capsys, "--nodes", "1-2", "--drive-type", "epos2", "--offsets-file",
                    str(tmp_path / "none.json"))
    assert code == 1 and "2 nodes" in out
    assert "node 1: an MCD EPOS 60W, the robot is configured for EPOS2" in out and "node 3" not in out
    assert parse_nodes("2-4,6") == [2, 3, 4, 6]
    for bad in ("0-3", "x", "128"):
        with pytest.raises(Exception, match="node ids"):
            parse_nodes(bad)


def test_a_bus_that_cannot_be_opened_exits_2_with_one_line(capsys):
    with pytest.raises(SystemExit) as ended:
        main(["--interface", "socketcan", "--channel", "clhero_none0"])
    assert ended.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hw_check: cannot open the CAN bus socketcan clhero_none0")
