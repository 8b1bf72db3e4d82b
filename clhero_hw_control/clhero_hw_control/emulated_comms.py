"""An emulated EPOS drive's communication objects (CiA 301): its PDOs, from the configuration
written to it, and its heartbeat consumer (0x1016), which faults the drive when the PC falls silent.

Both belong to one EmulatedEpos (emulated_epos.py) and read its dictionary through it.
"""

from __future__ import annotations

import struct
from typing import Any, Callable, Optional

from canopen.sdo import SdoAbortedError

from . import epos_objects as obj
from .drive_dictionary import DriveDictionary

#: The longest PDO payload [bits].
PDO_BITS = 64


def is_mapping_object(index: int) -> bool:
    """An RxPDO or TxPDO mapping object (0x1600-0x1603, 0x1A00-0x1A03)."""
    return 0x1600 <= index <= 0x1603 or 0x1A00 <= index <= 0x1A03


def is_pdo_object(index: int) -> bool:
    """A PDO communication or mapping object: writing one changes the PDOs."""
    return 0x1400 <= index <= 0x1403 or 0x1800 <= index <= 0x1803 or is_mapping_object(index)


def mappable(dictionary: DriveDictionary, index: int, subindex: int, bits: int, rx: bool) -> bool:
    """An object this drive maps into a PDO of that direction, with its own size."""
    if not dictionary.has(index, subindex):
        return False
    entry = dictionary.object(index, subindex)
    writable = "w" in entry.access
    return entry.mappable and entry.numeric and entry.bits == bits and (writable if rx else entry.access != "wo")


def check_mapping_write(dictionary: DriveDictionary, value_of: Callable[[int, int], int], index: int, subindex: int,
                        value: int) -> None:
    """The PDO mapping rules of a write to a mapping object; raises SdoAbortedError as the drive aborts."""
    if not value_of(index - 0x200, 1) & obj.PDO_NOT_VALID:
        raise SdoAbortedError(0x08000022)  # mapping of a valid PDO: invalidate it first
    if subindex >= 1:
        mapped_index, mapped_sub, bits = obj.parse_mapping(value)
        if value and not mappable(dictionary, mapped_index, mapped_sub, bits, rx=index < 0x1A00):
            raise SdoAbortedError(0x06040041)  # object cannot be mapped
    elif value:
        bits = sum(obj.parse_mapping(value_of(index, sub))[2] for sub in range(1, value + 1))
        if bits > PDO_BITS:
            raise SdoAbortedError(0x06040042)  # mapped objects exceed the PDO length


class EmulatedPdos:
    """The drive's RxPDOs (applied on reception, in mapping order with the controlword last) and
    TxPDOs (sent on every n-th SYNC), rebuilt from its PDO objects whenever one is written."""

    def __init__(self, drive: Any) -> None:  # the EmulatedEpos it belongs to
        self._drive = drive
        self._rx_subscriptions: dict[int, Callable] = {}
        self._tx_pdos: list[tuple[int, int, str, tuple[tuple[int, int], ...]]] = []
        self._sync_count = 0

    def rebuild(self) -> None:
        drive, network = self._drive, self._drive.network
        for cob, callback in self._rx_subscriptions.items():
            network.unsubscribe(cob, callback)
        self._rx_subscriptions, self._tx_pdos = {}, []
        for number in range(4):
            for communication in (0x1400 + number, 0x1800 + number):
                cob = drive.value(communication, 1)
                count = drive.value(communication + 0x200, 0)
                if cob & obj.PDO_NOT_VALID or not count:
                    continue
                entries = tuple(obj.parse_mapping(drive.value(communication + 0x200, sub))[:2]
                                for sub in range(1, count + 1))
                layout = "<" + "".join(drive.dictionary.struct_code(*entry) for entry in entries)
                cob &= 0x7FF
                if communication < 0x1800:
                    callback = self._rpdo_handler(layout, entries)
                    self._rx_subscriptions[cob] = callback
                    network.subscribe(cob, callback)
                else:
                    self._tx_pdos.append((cob, drive.value(communication, 2), layout, entries))

    def _rpdo_handler(self, layout: str, entries: tuple[tuple[int, int], ...]) -> Callable:
        size = struct.calcsize(layout)
        drive = self._drive

        def on_rpdo(can_id: int, data: bytes, timestamp: float) -> None:
            if drive.silent or drive.nmt_state != obj.NMT_OPERATIONAL:
                return
            if len(data) < size:
                drive.inject_fault(0x8210)  # PDO length error
                return
            values = struct.unpack_from(layout, data)
            with drive.lock:
                ordered = sorted(zip(entries, values), key=lambda item: item[0] == (obj.CONTROLWORD, 0))
                for (index, subindex), value in ordered:
                    drive.node.data_store.setdefault(index, {})[subindex] = drive.dictionary.encode(index, subindex,
                                                                                                     value)
                    drive.apply_write(index, subindex, value)

        return on_rpdo

    def on_sync(self) -> None:
        drive = self._drive
        if drive.silent or drive.nmt_state != obj.NMT_OPERATIONAL:
            return
        self._sync_count += 1
        frames = []
        with drive.lock:
            for cob, transmission_type, layout, entries in self._tx_pdos:
                if 1 <= transmission_type <= 240 and self._sync_count % transmission_type == 0:
                    frames.append((cob, struct.pack(layout, *(drive.value(*entry) for entry in entries))))
        for cob, data in frames:
            drive.send(cob, data)


class HeartbeatConsumer:
    """The drive's watch on a producer's heartbeat (0x1016: the PC's): silent past its time, it trips once."""

    def __init__(self, drive: Any) -> None:  # the EmulatedEpos it belongs to
        self._drive = drive
        self._subscriptions: dict[int, Callable] = {}
        self._last_seen: Optional[float] = None
        self._faulted = False

    def forget(self) -> None:
        """Nothing heard yet (start-up, reset communication)."""
        self._last_seen, self._faulted = None, False

    def unsubscribe(self) -> None:
        for cob, callback in self._subscriptions.items():
            self._drive.network.unsubscribe(cob, callback)
        self._subscriptions = {}

    def restart(self) -> None:
        """0x1016 was written: watch the producer it names (nothing when none)."""
        self.forget()
        self.unsubscribe()
        producer, _ = self.producer()
        if producer:
            cob = obj.HEARTBEAT_COB_BASE + producer
            self._subscriptions[cob] = self._on_heartbeat
            self._drive.network.subscribe(cob, self._on_heartbeat)

    def producer(self) -> tuple[int, float]:
        """(producer node id, timeout [s]) of the first active consumer entry (0, 0 when none)."""
        for subindex in (1, 2):
            value = self._drive.value(obj.CONSUMER_HEARTBEAT_TIME, subindex)
            producer, milliseconds = (value >> 16) & 0x7F, value & 0xFFFF
            if producer and milliseconds:
                return producer, milliseconds * 1e-3
        return 0, 0.0

    def _on_heartbeat(self, can_id: int, data: bytes, timestamp: float) -> None:
        drive = self._drive
        if not drive.silent:
            with drive.lock:
                self._last_seen = drive.clock()
                self._faulted = False

    def timed_out(self, now: float) -> bool:
        """True once when the producer, heard before, has been silent past its time."""
        producer, timeout = self.producer()
        if producer and self._last_seen is not None and not self._faulted and now - self._last_seen > timeout:
            self._faulted = True
            return True
        return False
