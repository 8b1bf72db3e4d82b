"""The CAN bus as the master sees it: which bus, opening it, sending into a finite queue, its health (no ROS).

* `BusSettings` / `open_network`: a python-can interface of an allow-list, opened into a canopen
  Network; a bus that cannot be opened (no kernel CAN support, no such device, a link that is
  down, an unplugged adapter) is one sentence naming the interface and what to check
  (`CanBusUnavailable`), never a traceback.
* `FrameSender`: a CAN netdev holds few frames (SocketCAN: 10 by default); a full queue makes
  `send` fail. The sender retries a frame until its deadline and says whether it left, so that
  the cycle records only what was sent and sends the rest again (docs/design-notes.md §8).
* `BusHealth`: SocketCAN reports the controller's state as error frames (canopen drops them);
  they are decoded here into error-active / warning / passive / bus-off, the error counters and
  lost frames.
"""

from __future__ import annotations

import enum
import errno
import logging
import time
from dataclasses import dataclass, field
from typing import Callable, Optional

import can
import canopen

#: python-can interfaces that reach a CAN adapter, or stay in this machine (virtual; socketcand, on
#: the loopback hub by default). Any other is refused before a bus is opened: some of python-can's
#: interfaces carry frames as IP datagrams to the whole network.
CAN_INTERFACES = ("socketcan", "socketcand", "virtual", "pcan", "kvaser", "slcan", "ixxat", "vector", "neovi",
                  "nican", "nixnet", "iscan", "systec", "usb2can", "canalystii", "cantact", "gs_usb",
                  "seeedstudio", "serial", "robotell", "etas")
DEFAULT_SOCKETCAND_PORT = 29536


class CanBusUnavailable(RuntimeError):
    """The CAN bus could not be opened (the message names the interface and what to check)."""


@dataclass(frozen=True)
class BusSettings:
    """Which CAN bus: a python-can interface of CAN_INTERFACES (socketcan, pcan, kvaser, slcan,
    socketcand, virtual, ...)."""

    interface: str = "socketcan"
    channel: str = "can0"
    bitrate: int = 1_000_000
    host: str = ""  # socketcand
    port: int = 0  # socketcand

    def bus_kwargs(self) -> dict:
        if self.interface not in CAN_INTERFACES:  # refused first: nothing is opened
            raise ValueError(f"CAN interface {self.interface!r} is not one of {', '.join(CAN_INTERFACES)} "
                             "(for separate processes on this machine: socketcand on 127.0.0.1)")
        kwargs: dict = {"interface": self.interface, "channel": self.channel}
        if self.interface == "socketcand":
            kwargs.update(host=self.host or "127.0.0.1", port=self.port or DEFAULT_SOCKETCAND_PORT, tcp_tune=True)
        elif self.interface == "virtual":
            kwargs.update(receive_own_messages=False)
        elif self.interface != "socketcan":  # socketcan's bitrate is the link's (ip link set ... bitrate)
            kwargs.update(bitrate=self.bitrate)
        return kwargs

    def describe(self) -> str:
        where = f"{self.host or '127.0.0.1'}:{self.port or DEFAULT_SOCKETCAND_PORT} " \
            if self.interface == "socketcand" else ""
        return f"{self.interface} {where}{self.channel}"


#: What to check, by the errno an opening bus fails with.
_OPEN_HINTS = {
    errno.EAFNOSUPPORT: "this kernel has no SocketCAN support (load it: sudo modprobe can_raw; a kernel built "
                        "without CONFIG_CAN cannot), or pick the adapter's own interface (pcan, kvaser, slcan ...)",
    errno.ENODEV: "no such CAN device: is the adapter plugged in and its driver loaded? (ip -details link show)",
    errno.ENETDOWN: "the link is down: sudo ip link set {channel} up type can bitrate 1000000 restart-ms 100",
    errno.ECONNREFUSED: "nothing listens there: is the CAN hub (can_hub) running?",
}


#: How long the bus reader waits for a frame before it looks whether it should stop [s]: a
#: disconnect waits at most this long (canopen's default, 1 s, made every shutdown a second longer).
NOTIFIER_CYCLE_S = 0.1


def quiet_socketcand_client() -> None:
    """python-can's socketcand client warns of every TCP read that ends mid-frame (normal on a
    stream): its logger is turned down to errors."""
    logging.getLogger("can.interfaces.socketcand.socketcand").setLevel(logging.ERROR)


def open_network(bus: BusSettings, can_bus: Optional[can.BusABC] = None) -> canopen.Network:
    """A canopen network on the bus (or on `can_bus`, already open); CanBusUnavailable when it
    cannot be opened."""
    quiet_socketcand_client()
    kwargs = bus.bus_kwargs()
    network = canopen.Network(can_bus)
    network.NOTIFIER_CYCLE = NOTIFIER_CYCLE_S
    try:
        if can_bus is None:
            network.bus = can.Bus(**kwargs)
        network.connect()
    except (OSError, can.CanError, ImportError) as error:
        code = getattr(error, "errno", None) or getattr(error, "error_code", None)
        hint = _OPEN_HINTS.get(code, "check that the adapter is plugged in, its driver installed and the "
                                     "interface name right").format(channel=bus.channel)
        raise CanBusUnavailable(f"cannot open the CAN bus {bus.describe()}: {error} ({hint})") from error
    return network


def frame_bits(size: int) -> int:
    """Bits of one CAN 2.0A frame with `size` data bytes: worst-case stuffing, 3-bit interframe space."""
    return 8 * size + 47 + (34 + 8 * size - 1) // 4


@dataclass
class SendStatistics:
    frames_sent: int = 0
    bits_sent: int = 0
    full_queue_retries: int = 0  # sends refused by a full transmit queue, then tried again
    frames_deferred: int = 0  # frames not sent by their deadline: sent again by the next cycle
    last_error: str = ""


class FrameSender:
    """Sends frames into the bus' transmit queue, retrying a full queue until a deadline."""

    #: Pause between two tries of a refused frame [s] (a frame takes about 0.13 ms at 1 Mbit/s).
    RETRY_PAUSE_S = 0.0002

    def __init__(self, network: canopen.Network, clock: Callable[[], float] = time.monotonic) -> None:
        self.network, self.clock = network, clock
        self.statistics = SendStatistics()

    def send(self, cob_id: int, data: bytes, deadline: float) -> bool:
        """True once the frame is in the transmit queue; False when it was refused until `deadline`."""
        while True:
            try:
                self.network.send_message(cob_id, data)
            except (can.CanError, OSError) as error:
                self.statistics.last_error = str(error)
                if self.clock() >= deadline:
                    self.statistics.frames_deferred += 1
                    return False
                self.statistics.full_queue_retries += 1
                time.sleep(self.RETRY_PAUSE_S)
                continue
            self.statistics.frames_sent += 1
            self.statistics.bits_sent += frame_bits(len(data))
            return True

    def take_statistics(self) -> SendStatistics:
        taken, self.statistics = self.statistics, SendStatistics()
        return taken


# ================================================================= the controller's health (SocketCAN error frames)
#: Error classes in an error frame's id (linux/can/error.h).
CAN_ERR_TX_TIMEOUT = 0x001
CAN_ERR_LOSTARB = 0x002
CAN_ERR_CRTL = 0x004
CAN_ERR_PROT = 0x008
CAN_ERR_TRX = 0x010
CAN_ERR_ACK = 0x020
CAN_ERR_BUSOFF = 0x040
CAN_ERR_BUSERROR = 0x080
CAN_ERR_RESTARTED = 0x100
CAN_ERR_CNT = 0x200
#: Controller problems (data[1] of a CAN_ERR_CRTL frame).
CAN_ERR_CRTL_RX_OVERFLOW = 0x01
CAN_ERR_CRTL_TX_OVERFLOW = 0x02
CAN_ERR_CRTL_RX_WARNING = 0x04
CAN_ERR_CRTL_TX_WARNING = 0x08
CAN_ERR_CRTL_RX_PASSIVE = 0x10
CAN_ERR_CRTL_TX_PASSIVE = 0x20
CAN_ERR_CRTL_ACTIVE = 0x40


class BusState(enum.Enum):
    ERROR_ACTIVE = "error active"
    ERROR_WARNING = "error warning"
    ERROR_PASSIVE = "error passive"
    BUS_OFF = "bus off"


_CLASS_TEXTS = ((CAN_ERR_TX_TIMEOUT, "transmit timeout"), (CAN_ERR_LOSTARB, "lost arbitration"),
                (CAN_ERR_PROT, "protocol violation"), (CAN_ERR_TRX, "transceiver"),
                (CAN_ERR_ACK, "no acknowledge (no other node on the bus?)"), (CAN_ERR_BUSERROR, "bus error"))


@dataclass
class BusHealth:
    """The controller's state from the error frames it reported (module docstring)."""

    state: BusState = BusState.ERROR_ACTIVE
    error_frames: int = 0
    lost_frames: int = 0  # receive or transmit overflows reported by the controller
    bus_off_count: int = 0
    tx_error_counter: int = 0
    rx_error_counter: int = 0
    last_error: str = ""
    changes: list[tuple[BusState, BusState]] = field(default_factory=list)

    def take_error_frame(self, class_bits: int, data: bytes) -> Optional[tuple[BusState, BusState]]:
        """One error frame; returns (before, after) when the bus state changed."""
        self.error_frames += 1
        data = bytes(data).ljust(8, b"\0")
        before = self.state
        texts = [text for bit, text in _CLASS_TEXTS if class_bits & bit]
        if class_bits & CAN_ERR_CNT or class_bits & CAN_ERR_CRTL:
            self.tx_error_counter, self.rx_error_counter = data[6], data[7]
        if class_bits & CAN_ERR_CRTL:
            problems = data[1]
            if problems & (CAN_ERR_CRTL_RX_OVERFLOW | CAN_ERR_CRTL_TX_OVERFLOW):
                self.lost_frames += 1
                texts.append("controller overflow: frames lost")
            if problems & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE):
                self.state = BusState.ERROR_PASSIVE
            elif problems & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING):
                self.state = BusState.ERROR_WARNING
            elif problems & CAN_ERR_CRTL_ACTIVE:
                self.state = BusState.ERROR_ACTIVE
        if class_bits & CAN_ERR_BUSOFF:
            self.state = BusState.BUS_OFF
            self.bus_off_count += 1
        if class_bits & CAN_ERR_RESTARTED:
            self.state = BusState.ERROR_ACTIVE
            texts.append("controller restarted")
        if texts:
            self.last_error = ", ".join(texts)
        if self.state is not before:
            self.changes.append((before, self.state))
            return before, self.state
        return None


#: The name under which the death of python-can's notifier thread is reported.
NOTIFIER_THREAD = "can-notifier"


class BusListener(can.Listener):
    """On the network's notifier: counts received frames and bits, hands error frames to
    `on_error_frame`, and an exception that ends the notifier's thread (a bus read failing: no
    frame is received any more) to `on_notifier_failure(thread name, error)`."""

    def __init__(self, on_frame: Callable[[int], None], on_error_frame: Callable[[int, bytes], None],
                 on_notifier_failure: Optional[Callable[[str, BaseException], None]] = None) -> None:
        self.on_frame, self.on_error_frame = on_frame, on_error_frame
        self.on_notifier_failure = on_notifier_failure

    def on_error(self, exc: Exception) -> None:
        if self.on_notifier_failure is None:
            raise NotImplementedError  # python-can's own handling: the thread dies with the exception
        self.on_notifier_failure(NOTIFIER_THREAD, exc)

    def on_message_received(self, message: can.Message) -> None:
        if message.is_error_frame:
            self.on_error_frame(message.arbitration_id, bytes(message.data))
        else:
            self.on_frame(message.dlc)
