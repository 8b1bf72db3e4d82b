"""A CAN controller and its Linux netdev, emulated in front of any python-can bus (the emulator's test bus; no ROS).

python-can's `virtual` bus (and the CAN hub) deliver every frame at once, in order, and never
fail; a real SocketCAN adapter does not. `EmulatedController` wraps the bus the master sends on
and gives it what the robot's PC has:

* a finite transmit queue (`tx_queue_length`, 10 frames as a SocketCAN netdev by default):
  `send` into a full queue fails with `can.CanOperationError("Transmit buffer full")`, as
  python-can's socketcan interface does;
* CAN-id arbitration: of the frames waiting, the lowest id leaves first (`arbitration_delay_s`
  holds the bus for another node's frame before each burst, so that a whole cycle's frames
  compete), at the bit timing of `bitrate` (worst-case stuffing); or, with `by_id=False`, the
  queue in the order it was filled, as an adapter with a single transmit buffer sends it;
* error frames as SocketCAN reports them (`is_error_frame`, error class in the id, controller
  problems in data[1], error counters in data[6:8]): `error_passive()`, `error_active()`, and
  `bus_off()`, after which nothing is sent (the queue is lost, `send` fails with "Network is
  down") until the controller restarts by itself after `restart_ms` (`ip link ... restart-ms`;
  0 = only `restart()`), with a "restarted" error frame.

Frames from the other nodes arrive unchanged: the controller only shapes what this node sends.
"""

from __future__ import annotations

import errno
import heapq
import itertools
import queue
import threading
import time
from typing import Optional

import can

from .can_bus import (CAN_ERR_BUSOFF, CAN_ERR_CNT, CAN_ERR_CRTL, CAN_ERR_CRTL_ACTIVE, CAN_ERR_CRTL_TX_PASSIVE,
    CAN_ERR_RESTARTED, frame_bits)

DEFAULT_TX_QUEUE_LENGTH = 10  # a SocketCAN netdev's txqueuelen


class EmulatedController(can.BusABC):
    """The netdev's queue, arbitration, bit timing and error states over `inner` (module docstring)."""

    #: Longest wait on the inner bus before the error frames are looked at again [s].
    RECEIVE_SLICE_S = 0.01

    def __init__(self, inner: can.BusABC, tx_queue_length: int = DEFAULT_TX_QUEUE_LENGTH,
                 bitrate: int = 1_000_000, arbitration_delay_s: float = 0.0, restart_ms: int = 100,
                 by_id: bool = True) -> None:
        self.inner = inner
        self.by_id = by_id
        self.tx_queue_length, self.bitrate = tx_queue_length, bitrate
        self.arbitration_delay_s, self.restart_ms = arbitration_delay_s, restart_ms
        self.channel_info = f"emulated controller on {inner.channel_info}"
        self._pending: list[tuple[int, int, can.Message]] = []  # heap of (id or 0, order, frame)
        self._order = itertools.count()
        self._condition = threading.Condition()
        self._error_frames: queue.SimpleQueue = queue.SimpleQueue()
        self._bus_off = False
        self._running = True
        self.frames_transmitted = 0
        self.frames_lost_at_bus_off = 0
        #: The ids in the order they left (the last 10 000), for tests of arbitration.
        self.transmitted_ids: list[int] = []
        self._transmitter = threading.Thread(target=self._transmit, name="emulated-can-controller", daemon=True)
        self._transmitter.start()
        super().__init__(channel=inner.channel_info)

    # ================================================================= python-can's bus
    def send(self, msg: can.Message, timeout: Optional[float] = None) -> None:
        with self._condition:
            if self._bus_off:
                raise can.CanOperationError("Failed to transmit: Network is down", errno.ENETDOWN)
            if len(self._pending) >= self.tx_queue_length:
                raise can.CanOperationError("Transmit buffer full")
            heapq.heappush(self._pending, (msg.arbitration_id if self.by_id else 0, next(self._order), msg))
            self._condition.notify()

    def _recv_internal(self, timeout: Optional[float]) -> tuple[Optional[can.Message], bool]:
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:  # in slices, so that an error frame never waits behind a quiet bus
            if not self._error_frames.empty():  # only this thread takes them: what is there stays
                return self._error_frames.get_nowait(), False
            remaining = self.RECEIVE_SLICE_S if deadline is None else min(self.RECEIVE_SLICE_S,
                                                                          deadline - time.monotonic())
            message = self.inner.recv(max(0.0, remaining))
            if message is not None or (deadline is not None and time.monotonic() >= deadline):
                return message, False

    def shutdown(self) -> None:
        with self._condition:
            self._running = False
            self._condition.notify_all()
        self._transmitter.join(timeout=2.0)
        self.inner.shutdown()
        super().shutdown()

    # ================================================================= the wire
    def _transmit(self) -> None:
        bus_free_at = time.monotonic()
        while True:
            with self._condition:
                idle = not self._pending
                while self._running and not self._pending:
                    self._condition.wait(0.1)
                if not self._running:
                    return
            if idle and self.arbitration_delay_s > 0.0:
                time.sleep(self.arbitration_delay_s)  # another node's frame holds the bus: a burst of ours queues up
            with self._condition:
                if not self._pending:
                    continue
                _, _, message = heapq.heappop(self._pending)  # arbitration: the lowest id wins (or the oldest)
            bus_free_at = max(bus_free_at, time.monotonic()) + frame_bits(message.dlc) / self.bitrate
            delay = bus_free_at - time.monotonic()
            if delay > 0.0005:  # sleep only what the clock can resolve; the average rate stays the bitrate's
                time.sleep(delay)
            self.inner.send(message)
            self.frames_transmitted += 1
            self.transmitted_ids.append(message.arbitration_id)
            del self.transmitted_ids[:-10000]

    # ================================================================= faults
    def _report(self, class_bits: int, controller: int = 0, tx_errors: int = 0, rx_errors: int = 0) -> None:
        data = bytes([0, controller, 0, 0, 0, 0, tx_errors, rx_errors])
        self._error_frames.put(can.Message(arbitration_id=class_bits, is_error_frame=True, data=data,
                                           is_extended_id=False, timestamp=time.time()))

    def error_passive(self, tx_errors: int = 128) -> None:
        """The transmit error counter passed 127: error passive (frames still go out)."""
        self._report(CAN_ERR_CRTL | CAN_ERR_CNT, CAN_ERR_CRTL_TX_PASSIVE, tx_errors)

    def error_active(self) -> None:
        self._report(CAN_ERR_CRTL | CAN_ERR_CNT, CAN_ERR_CRTL_ACTIVE, 0)

    def bus_off(self) -> None:
        """The transmit error counter passed 255: off the bus, the queue lost; restart after restart_ms."""
        with self._condition:
            self._bus_off = True
            self.frames_lost_at_bus_off += len(self._pending)
            self._pending.clear()
        self._report(CAN_ERR_BUSOFF | CAN_ERR_CNT, 0, 255)
        if self.restart_ms > 0:
            timer = threading.Timer(self.restart_ms * 1e-3, self.restart)
            timer.daemon = True
            timer.start()

    def restart(self) -> None:
        with self._condition:
            if not self._bus_off:
                return
            self._bus_off = False
        self._report(CAN_ERR_RESTARTED | CAN_ERR_CRTL, CAN_ERR_CRTL_ACTIVE)

    @property
    def is_bus_off(self) -> bool:
        return self._bus_off

    def queued(self) -> int:
        with self._condition:
            return len(self._pending)
