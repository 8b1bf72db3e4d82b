"""The belt drive against an emulated StandardFirmata board on a pseudo-terminal (the real
protocol through pyfirmata2): the duty written for each set-point, the ramp, the stop on silence
and at shutdown, a board that is not there, that does not speak Firmata, or that vanishes."""

from __future__ import annotations

import subprocess
import time

import pytest
from chain_helpers import Spinner, wait_until

from clhero_test_bench.belt import MAX_BELT_ACCELERATION
from clhero_test_bench.emulated_firmata import PWM_MODE, EmulatedFirmataBoard
from clhero_test_bench.firmata_board import BoardError, FirmataBelt

PIN = 9


@pytest.fixture
def board():
    emulated = EmulatedFirmataBoard()
    yield emulated
    emulated.close()
    assert emulated.failure is None


def test_the_belt_opens_a_firmata_board_and_writes_its_duty_on_the_pwm_pin(board):
    belt = FirmataBelt(board.port, PIN, reset_wait_s=0.0, answer_timeout_s=2.0)
    assert belt.firmware == "StandardFirmata.ino 2.5"
    assert wait_until(lambda: board.modes.get(PIN) == PWM_MODE, 2.0)
    for duty, value in ((0.5, 128), (1.0, 255), (0.0, 0), (0.002, 1)):
        belt.write_duty(duty)
        assert wait_until(lambda: board.writes(PIN) and board.writes(PIN)[-1].value == value, 2.0), duty
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        belt.write_duty(1.0001)
    belt.close()
    assert wait_until(lambda: board.duty(PIN) == 0.0, 2.0)
    belt.close()  # again: nothing


def test_no_serial_port_is_a_clear_error():
    with pytest.raises(BoardError, match="no serial port /dev/clhero-no-such-port"):
        FirmataBelt("/dev/clhero-no-such-port", PIN, reset_wait_s=0.0, answer_timeout_s=0.5)


def test_a_port_without_firmata_is_named_within_the_answer_timeout():
    silent = EmulatedFirmataBoard(answers=False)
    try:
        started = time.monotonic()
        with pytest.raises(BoardError, match="did not answer a Firmata firmware query within 0.3 s"):
            FirmataBelt(silent.port, PIN, reset_wait_s=0.0, answer_timeout_s=0.3)
        assert time.monotonic() - started < 2.0
    finally:
        silent.close()


def test_a_pin_without_pwm_is_refused(board):
    with pytest.raises(BoardError, match="pin 8 .* cannot give PWM"):
        FirmataBelt(board.port, 8, reset_wait_s=0.0, answer_timeout_s=2.0)


def test_a_board_that_vanishes_is_named_at_the_next_write_or_check(board):
    belt = FirmataBelt(board.port, PIN, reset_wait_s=0.0, answer_timeout_s=0.5)
    belt.write_duty(0.3)
    belt.check_alive(0.1)
    board.vanish()
    with pytest.raises(BoardError, match="is gone"):
        for _ in range(50):  # the terminal's buffer may take a write or two
            belt.write_duty(0.3)
            belt.check_alive(0.1)
            time.sleep(0.02)


def test_a_board_that_stops_answering_is_named_after_the_answer_timeout(board):
    belt = FirmataBelt(board.port, PIN, reset_wait_s=0.0, answer_timeout_s=0.3)
    belt.check_alive(0.05)
    board.answers = False  # takes bytes, replies nothing: a hung board
    deadline = time.monotonic() + 3.0
    with pytest.raises(BoardError, match="has not answered for"):
        while time.monotonic() < deadline:
            belt.check_alive(0.05)
            time.sleep(0.02)
    assert board.firmware_queries >= 2


# ------------------------------------------------------------------ the node
def _drive_node(ros_context, board, **parameters):
    from rclpy.parameter import Parameter

    from clhero_test_bench.belt_drive import BeltDriveNode

    values = {"port": board.port, "board_reset_wait_s": 0.0, "calibration_speeds": [0.0, 0.5, 2.0],
              "calibration_duties": [0.01, 0.2, 1.0], **parameters}
    return BeltDriveNode(context=ros_context, parameter_overrides=[Parameter(name, value=value)
                                                                    for name, value in values.items()])


def _publisher(ros_context):
    import rclpy

    from clhero_core.ros.topics import BELT_SET_POINT
    from clhero_msgs.msg import BeltSpeed

    node = rclpy.create_node("belt_test", context=ros_context)
    return node, node.create_publisher(BeltSpeed, BELT_SET_POINT, 10), BeltSpeed


@pytest.mark.slow
def test_the_node_ramps_to_the_calibrated_duty_stops_on_silence_and_at_shutdown(ros_context, board):
    drive = _drive_node(ros_context, board, set_point_timeout_s=0.3)
    sender, publisher, BeltSpeed = _publisher(ros_context)
    spinner = Spinner([drive, sender])
    try:
        assert wait_until(lambda: board.duty(PIN) == 0.0, 5.0)  # stopped until told
        started = time.monotonic()
        deadline = started + 5.0
        while time.monotonic() < deadline and not (board.duty(PIN) or 0.0) >= 0.2 - 1 / 255:
            publisher.publish(BeltSpeed(speed=0.5))
            time.sleep(0.02)
        reached = time.monotonic() - started
        assert (board.duty(PIN) or 0.0) == pytest.approx(0.2, abs=1 / 255)  # 0.5 m/s by the table
        assert reached >= 0.5 / MAX_BELT_ACCELERATION - 0.05  # ramped at 2 m/s^2, not stepped
        writes = [write for write in board.writes(PIN) if write.monotonic >= started]
        steps = [later.value - earlier.value for earlier, later in zip(writes, writes[1:])]
        assert max(steps) <= 0.2 * 255 / 0.5 * MAX_BELT_ACCELERATION * 0.1  # no jump between writes
        silent_at = time.monotonic()  # no more set-points
        assert wait_until(lambda: board.duty(PIN) == 0.0, 3.0)
        assert time.monotonic() - silent_at >= 0.3 - 0.05  # not before the timeout
        publisher.publish(BeltSpeed(speed=-0.1))  # refused: the belt runs one way
        time.sleep(0.2)
        assert board.duty(PIN) == 0.0
        for _ in range(20):
            publisher.publish(BeltSpeed(speed=0.5))
            time.sleep(0.02)
        assert (board.duty(PIN) or 0.0) > 0.0
    finally:
        spinner.stop()
    drive.stop_belt()  # what the process does at shutdown
    assert wait_until(lambda: board.duty(PIN) == 0.0, 2.0)
    drive.destroy_node()
    sender.destroy_node()


@pytest.mark.slow
@pytest.mark.parametrize("name, value, ok", [("max_acceleration", 1.0, True), ("max_acceleration", 2.0, True),
                                             ("max_acceleration", 2.001, False), ("set_point_timeout_s", 0.01, True),
                                             ("set_point_timeout_s", 0.009, False), ("calibration_speeds", [0.0, 1.0], False),
                                             ("port", "/dev/ttyUSB0", False)])
def test_its_parameters_take_effect_or_are_refused(ros_context, board, name, value, ok):
    from rclpy.parameter import Parameter

    drive = _drive_node(ros_context, board)
    try:
        result = drive.set_parameters([Parameter(name, value=value)])[0]
        assert result.successful == ok, result.reason
        if ok and name == "max_acceleration":
            assert drive.drive.ramp.acceleration == value
        if ok and name == "set_point_timeout_s":
            assert drive.drive.watchdog.timeout == value
    finally:
        drive.stop_belt()
        drive.destroy_node()


@pytest.mark.slow
def test_the_node_process_ends_naming_the_board_when_it_vanishes(board, tmp_path):
    from clhero_bringup.processes import executable_path

    process = subprocess.Popen([str(executable_path("clhero_test_bench", "belt_drive")), "--ros-args", "-p",
                                f"port:={board.port}", "-p", "board_reset_wait_s:=0.0", "-p", "answer_timeout_s:=0.3"],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert wait_until(lambda: board.modes.get(PIN) == PWM_MODE, 20.0)
        time.sleep(0.5)
        board.vanish()
        output, _ = process.communicate(timeout=20.0)
        assert process.returncode == 1, output
        assert "thread belt-drive died: BoardError: the belt's Firmata board on" in output
    finally:
        if process.poll() is None:
            process.kill()


@pytest.mark.slow
def test_the_node_process_refuses_to_start_without_its_port():
    from clhero_bringup.processes import executable_path

    result = subprocess.run([str(executable_path("clhero_test_bench", "belt_drive")), "--ros-args", "-p",
                             "port:=/dev/clhero-no-such-port", "-p", "board_reset_wait_s:=0.0"],
                            capture_output=True, text=True, timeout=30.0)
    assert result.returncode != 0
    assert "belt_drive: no serial port /dev/clhero-no-such-port" in result.stderr
