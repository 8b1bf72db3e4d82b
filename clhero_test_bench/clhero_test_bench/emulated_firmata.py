"""An Arduino running StandardFirmata 2.5, emulated on a pseudo-terminal: the belt drive's test
peer. It speaks the real protocol (the bytes pyfirmata2 or any Firmata client sends and reads):
the version and firmware reports at start and on query, pin modes, PWM (analog) and digital
writes, reporting and sampling settings, the capability query, and a system reset. It records
every PWM value with the time it came, and can vanish (its side of the terminal closed) as a
board unplugged mid-run does.
"""

from __future__ import annotations

import os
import select
import threading
import time
import tty
from dataclasses import dataclass
from typing import Optional

from clhero_core.threads import start_guarded

ANALOG_MESSAGE, DIGITAL_MESSAGE, REPORT_ANALOG, REPORT_DIGITAL = 0xE0, 0x90, 0xC0, 0xD0
START_SYSEX, END_SYSEX, SET_PIN_MODE, REPORT_VERSION, SYSTEM_RESET = 0xF0, 0xF7, 0xF4, 0xF9, 0xFF
REPORT_FIRMWARE, CAPABILITY_QUERY, CAPABILITY_RESPONSE = 0x79, 0x6B, 0x6C
FIRMATA_VERSION = (2, 5)
FIRMWARE_NAME = "StandardFirmata.ino"
#: An Uno's pins: 14 digital (0 and 1 the serial port), PWM on 3, 5, 6, 9, 10, 11, 6 analog.
DIGITAL_PINS, PWM_PINS, ANALOG_PINS = 14, (3, 5, 6, 9, 10, 11), 6
PWM_MODE, OUTPUT_MODE, INPUT_MODE, ANALOG_MODE = 3, 1, 0, 2


@dataclass(frozen=True)
class PwmWrite:
    monotonic: float
    pin: int
    value: int  # 0..255

    @property
    def duty(self) -> float:
        return self.value / 255.0


class EmulatedFirmataBoard:
    """Open with `port` (the terminal's path) as if it were /dev/ttyACM0."""

    def __init__(self, answers: bool = True) -> None:
        """answers=False: a board that takes bytes but never replies (no Firmata on it)."""
        self._master, slave = os.openpty()
        tty.setraw(slave)
        self.port = os.ttyname(slave)
        self._slave = slave  # held open so that the terminal exists before the client opens it
        self.answers = answers
        self.modes: dict[int, int] = {}
        self.pwm_writes: list[PwmWrite] = []
        self.firmware_queries = 0
        self.resets = 0
        self._lock = threading.Lock()
        self._running = True
        self._vanished = False
        self.failure: Optional[BaseException] = None
        if answers:
            self._send(bytes([REPORT_VERSION, *FIRMATA_VERSION]))
            self._send_firmware()
        self._thread = start_guarded(self._serve, "emulated-firmata", self._on_failure)

    def _on_failure(self, name: str, error: BaseException) -> None:
        self.failure = error

    # ------------------------------------------------------------------ what the tests read
    def duty(self, pin: int) -> Optional[float]:
        """The pin's last PWM duty, None before the first write."""
        with self._lock:
            values = [write for write in self.pwm_writes if write.pin == pin]
        return values[-1].duty if values else None

    def writes(self, pin: int) -> list[PwmWrite]:
        with self._lock:
            return [write for write in self.pwm_writes if write.pin == pin]

    def vanish(self) -> None:
        """Unplugged: the board's side closes; the client's next write or read fails."""
        self._vanished = True
        self._running = False
        self._thread.join(timeout=2.0)
        os.close(self._master)
        os.close(self._slave)

    def close(self) -> None:
        if not self._vanished:
            self.vanish()

    # ------------------------------------------------------------------ the protocol
    def _send(self, data: bytes) -> None:
        if self.answers and not self._vanished:
            os.write(self._master, data)

    def _send_firmware(self) -> None:
        name = b"".join(bytes([ord(char) & 0x7F, ord(char) >> 7]) for char in FIRMWARE_NAME)
        self._send(bytes([START_SYSEX, REPORT_FIRMWARE, *FIRMATA_VERSION]) + name + bytes([END_SYSEX]))

    def _send_capabilities(self) -> None:
        body = bytearray([START_SYSEX, CAPABILITY_RESPONSE])
        for pin in range(DIGITAL_PINS + ANALOG_PINS):
            if pin >= DIGITAL_PINS:
                body += bytes([ANALOG_MODE, 10])
            elif pin > 1:
                body += bytes([INPUT_MODE, 1, OUTPUT_MODE, 1])
                if pin in PWM_PINS:
                    body += bytes([PWM_MODE, 8])
            body.append(0x7F)
        body.append(END_SYSEX)
        self._send(bytes(body))

    def _serve(self) -> None:
        buffer = bytearray()
        while self._running:
            ready, _, _ = select.select([self._master], [], [], 0.05)
            if not ready:
                continue
            try:
                buffer += os.read(self._master, 4096)
            except OSError:
                if not self._running:
                    return  # vanished meanwhile
                raise
            buffer = self._handle(buffer)

    def _handle(self, buffer: bytearray) -> bytearray:
        """Act on every whole message at the buffer's start; the rest (a message cut short) waits."""
        while buffer:
            command = buffer[0]
            if command == START_SYSEX:
                if END_SYSEX not in buffer:
                    return buffer
                end = buffer.index(END_SYSEX)
                self._sysex(buffer[1], bytes(buffer[2:end]))
                del buffer[:end + 1]
            elif command in (REPORT_VERSION, SYSTEM_RESET):
                del buffer[:1]
                if command == REPORT_VERSION:
                    self._send(bytes([REPORT_VERSION, *FIRMATA_VERSION]))
                else:
                    with self._lock:
                        self.modes.clear()
                        self.resets += 1
            elif command == SET_PIN_MODE or command & 0xF0 in (ANALOG_MESSAGE, DIGITAL_MESSAGE):
                if len(buffer) < 3:
                    return buffer
                if command == SET_PIN_MODE:
                    with self._lock:
                        self.modes[buffer[1]] = buffer[2]
                elif command & 0xF0 == ANALOG_MESSAGE:
                    pin, value = command & 0x0F, buffer[1] | (buffer[2] << 7)
                    with self._lock:
                        if self.modes.get(pin) == PWM_MODE:
                            self.pwm_writes.append(PwmWrite(time.monotonic(), pin, min(value, 255)))
                del buffer[:3]
            elif command & 0xF0 in (REPORT_ANALOG, REPORT_DIGITAL):
                if len(buffer) < 2:
                    return buffer
                del buffer[:2]
            else:
                del buffer[:1]  # a data byte out of place: Firmata skips it too
        return buffer

    def _sysex(self, command: int, data: bytes) -> None:
        if command == REPORT_FIRMWARE:
            with self._lock:
                self.firmware_queries += 1
            self._send_firmware()
        elif command == CAPABILITY_QUERY:
            self._send_capabilities()
