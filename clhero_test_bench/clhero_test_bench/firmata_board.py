"""The belt motor's set-point through an Arduino running the standard Firmata firmware
(StandardFirmata; thesis 11.1.3, Fig. 11.12: the XY-14AS driver takes a PWM duty on its speed
input). pyfirmata2 speaks the protocol; this module opens the board, checks that Firmata answers,
writes the duty on one PWM pin and tells when the board has gone (docs/test-bench.md "Wiring").

Every call is short and never waits for the board beyond reading what it has already sent, so
the belt drive's timer can call them (docs/design-notes.md §5). Opening waits: for the board's
reset after the port opens (an Arduino resets when its USB serial port is opened) and for its
firmware's answer.
"""

from __future__ import annotations

import os
import time
from typing import Callable, Optional

import pyfirmata2
import pyfirmata2.pyfirmata2 as firmata_protocol
import serial

#: How long a read of the serial port waits for a byte that is not there yet [s].
READ_TIMEOUT_S = 0.01


class BoardError(RuntimeError):
    """The board cannot be used (no port, no Firmata, gone): the message says which and why."""


class FirmataBelt:
    """A PWM pin of a Firmata board: the belt driver's speed input."""

    def __init__(self, port: str, pwm_pin: int, reset_wait_s: float, answer_timeout_s: float,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.port, self.pwm_pin, self.answer_timeout_s, self._clock = port, pwm_pin, answer_timeout_s, clock
        # pyfirmata2 waits this long after opening the port for the Arduino's auto-reset; it reads
        # the module's constant at the call, so the wait is the parameter's.
        firmata_protocol.BOARD_SETUP_WAIT_TIME = reset_wait_s
        if not os.path.exists(port):  # before pyfirmata2, whose half-made board complains when collected
            raise BoardError(f"no serial port {port} for the belt's Firmata board: it does not exist (plugged in?)")
        try:
            self._board = pyfirmata2.Arduino(port, timeout=READ_TIMEOUT_S)
        except (serial.SerialException, OSError) as error:
            raise BoardError(f"no serial port {port} for the belt's Firmata board: {error}") from error
        try:
            self._pin = self._board.get_pin(f"d:{pwm_pin}:p")
        except (pyfirmata2.pyfirmata2.InvalidPinDefError, pyfirmata2.pyfirmata2.PinAlreadyTakenError, IOError) as error:
            self._board.sp.close()
            raise BoardError(f"pin {pwm_pin} of the board on {port} cannot give PWM: {error}") from error
        self._asked_at: Optional[float] = None
        self.last_answer: Optional[float] = None
        self.firmware = ""
        self._board.add_cmd_handler(firmata_protocol.REPORT_FIRMWARE, self._on_firmware)
        self._ask()
        deadline = clock() + answer_timeout_s
        while self.last_answer is None and clock() < deadline:
            self._read()
            time.sleep(READ_TIMEOUT_S)
        if self.last_answer is None:
            self._board.sp.close()
            raise BoardError(f"the board on {port} did not answer a Firmata firmware query within "
                             f"{answer_timeout_s:.1f} s: is StandardFirmata on it?")

    def _on_firmware(self, *data: int) -> None:
        self.firmware = f"{pyfirmata2.util.two_byte_iter_to_str(data[2:])} {data[0]}.{data[1]}"
        self.last_answer = self._clock()

    def _ask(self) -> None:
        self._asked_at = self._clock()
        self._write(lambda: self._board.send_sysex(firmata_protocol.REPORT_FIRMWARE, []))

    def _read(self) -> None:
        try:
            while self._board.bytes_available():
                self._board.iterate()
        except (serial.SerialException, OSError, TypeError) as error:  # TypeError: a message cut short
            raise BoardError(f"the belt's Firmata board on {self.port} is gone: {error}") from error

    def _write(self, send: Callable[[], None]) -> None:
        try:
            send()
        except (serial.SerialException, OSError) as error:
            raise BoardError(f"the belt's Firmata board on {self.port} is gone: {error}") from error

    def write_duty(self, duty: float) -> None:
        """The PWM duty [0..1] on the pin (8 bits on an Arduino: steps of 1/255)."""
        if not 0.0 <= duty <= 1.0:
            raise ValueError(f"a PWM duty lies in [0, 1], got {duty}")
        self._write(lambda: self._pin.write(float(duty)))

    def check_alive(self, query_period_s: float) -> None:
        """Read what the board sent; ask its firmware again every query_period_s; BoardError when
        no answer came within answer_timeout_s of a question (the board hangs or is gone)."""
        self._read()
        now = self._clock()
        waiting_since = self._asked_at if self._asked_at is not None and (
            self.last_answer is None or self.last_answer < self._asked_at) else None
        if waiting_since is not None and now - waiting_since > self.answer_timeout_s:
            raise BoardError(f"the belt's Firmata board on {self.port} has not answered for "
                             f"{now - waiting_since:.2f} s")
        if waiting_since is None and now - (self._asked_at or now) >= query_period_s:
            self._ask()

    def close(self) -> None:
        """Duty 0 (the belt stops), then the port closed; a board already gone is only closed.
        Closing again does nothing."""
        if not self._board.sp.is_open:
            return
        try:
            self._write(lambda: self._pin.write(0.0))
        finally:
            self._board.sp.close()
