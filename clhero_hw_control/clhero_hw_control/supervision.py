"""Supervision of the drives and the bus (no ROS): who is silent, faulted, rebooted, and whether the bus is on.

Everything here runs from canopen's callbacks (python-can's notifier thread: heartbeats, EMCY,
error frames) or from the cycle's `watch`, and speaks through `Halts`: each cause of a halt is
kept under its own key and cleared by its own end, so that a bus that comes back does not clear a
drive's fault.

* a drive whose heartbeat is silent for `drive_heartbeat_timeout_s`, a fault (EMCY or
  statusword): halted until the operator resets the faults;
* the bus off (an error frame): halted; when the controller restarts the halt ends by itself
  and the legs hold until the next command (what the drives did meanwhile is theirs: silent
  for longer than their heartbeat watch, they faulted and stopped, which is then a fault);
* error passive / warning, lost frames: reported, counted;
* a drive that reboots (a boot-up frame from a configured drive: brown-out, loose connector):
  halted; on a thread of its own the drive is configured again and started (the cycle then
  enables it); its leg is marked unhomed (its incremental encoder restarted from 0) and
  position commands to it are refused until it is homed again or its old homing accepted.
"""

from __future__ import annotations

import queue
import threading
import time
from typing import Callable, Optional

import canopen
from canopen.emcy import EmcyError

from clhero_core.threads import FailureHandler, start_guarded

from .can_bus import BusHealth, BusState
from .cia402 import DriveState
from .drive_cycle import DriveLink, Homing
from .drive_startup import DriveStartError, DriveStartup
from .epos_units import PositionUnwrapper
from . import epos_objects as obj

#: Pause between two tries to configure a rebooted drive that did not answer yet [s].
RECONFIGURE_RETRY_S = 0.5


class Halts:
    """Why the robot is halted and deaf to commands, by cause ('fault:3', 'silent:3', 'bus', 'reboot:3')."""

    def __init__(self, on_halt: Callable[[], None], on_event: Callable[[str, str], None]) -> None:
        self._reasons: dict[str, str] = {}
        self._lock = threading.Lock()
        self.on_halt, self.on_event = on_halt, on_event

    def set(self, cause: str, reason: str, remedy: str = "reset the faults to go on", replace: bool = False) -> None:
        """Halt for `cause` (a cause already halting keeps its first reason unless `replace`)."""
        with self._lock:
            new = self._reasons.get(cause) != reason if replace else cause not in self._reasons
            if new:
                self._reasons[cause] = reason
        self.on_halt()
        if new:
            self.on_event("error", f"robot halted: {reason}; {remedy}")

    def clear(self, *prefixes: str) -> list[str]:
        """Ends the halts whose cause starts with one of `prefixes`; returns their reasons."""
        with self._lock:
            ended = [cause for cause in self._reasons if cause.startswith(prefixes)]
            return [self._reasons.pop(cause) for cause in ended]

    def has(self, cause: str) -> bool:
        with self._lock:
            return cause in self._reasons

    @property
    def text(self) -> str:
        """'' when the robot is not halted."""
        with self._lock:
            return "; ".join(self._reasons.values())


#: How often the reconfiguration, waiting for a drive to be enabled, looks whether it must stop [s].
STOP_CHECK_S = 0.1


class Supervisor:
    """The watches of the module docstring over the master's links."""

    def __init__(self, links: list[DriveLink], startup: DriveStartup, halts: Halts,
                 drive_heartbeat_period_s: float, drive_heartbeat_timeout_s: float, enable_timeout_s: float,
                 on_event: Callable[[str, str], None], state_changed: threading.Condition,
                 on_thread_failure: FailureHandler) -> None:
        self.links, self.startup, self.halts = links, startup, halts
        #: The master's lock of the links' state, as a condition notified with every statusword
        #: (EposMaster): the reconfiguration takes it to replace a rebooted link's unwrapper and
        #: flags, never across an SDO transfer (canopen's notifier thread, which delivers the
        #: answers, takes it for every TxPDO), and waits on it for the drive to be enabled.
        self.lock = state_changed
        self.on_thread_failure = on_thread_failure
        self.drive_heartbeat_period_s = drive_heartbeat_period_s
        self.drive_heartbeat_timeout_s = drive_heartbeat_timeout_s
        self.enable_timeout_s = enable_timeout_s
        self.on_event = on_event
        self.bus_health = BusHealth()
        self._reboots: queue.SimpleQueue = queue.SimpleQueue()
        self._worker: Optional[threading.Thread] = None
        self._running = False

    # ================================================================= subscriptions (canopen's callbacks)
    def subscribe(self, nodes: dict[int, canopen.RemoteNode]) -> None:
        now = time.monotonic()
        for link in self.links:
            link.heartbeat_seen = now  # watched from now: one that never comes is silence too
            node = nodes[link.node_id]
            node.nmt.add_heartbeat_callback(self._heartbeat_handler(link))
            node.emcy.add_callback(self._emcy_handler(link))

    def _heartbeat_handler(self, link: DriveLink) -> Callable[[int], None]:
        def on_heartbeat(state: int) -> None:
            if state == obj.NMT_BOOT_UP:
                self._on_boot_up(link)
                return
            link.heartbeat_seen = time.monotonic()
            link.nmt_state = state
            if link.lost:
                link.lost = False
                self.on_event("warning", f"{link.describe()}: heartbeat back ({obj.NMT_STATE_NAMES.get(state, state)})")

        return on_heartbeat

    def _emcy_handler(self, link: DriveLink) -> Callable[[EmcyError], None]:
        def on_emcy(emergency: EmcyError) -> None:
            if emergency.code == 0:
                self.on_event("info", f"{link.describe()}: error reset")
                return
            message = obj.EmergencyMessage(emergency.code, emergency.register, bytes(emergency.data))
            link.emergencies.append(message)
            classes = ", ".join(obj.describe_error_register(message.register))
            self.on_event("error", f"{link.describe()}: EMCY 0x{message.code:04X} {message.text} (error register "
                                   f"0x{message.register:02X}: {classes})")
            self.halts.set(f"fault:{link.leg}", f"{link.describe()} reported 0x{message.code:04X} {message.text}")

        return on_emcy

    def on_error_frame(self, class_bits: int, data: bytes) -> None:
        change = self.bus_health.take_error_frame(class_bits, data)
        if change is None:
            return
        before, after = change
        health = self.bus_health
        counters = f"transmit errors {health.tx_error_counter}, receive errors {health.rx_error_counter}"
        if after is BusState.BUS_OFF:
            self.halts.set("bus", f"CAN bus off ({counters})",
                           "it resumes when the controller restarts (ip link ... restart-ms 100)")
        elif before is BusState.BUS_OFF:
            if self.halts.clear("bus"):
                self.on_event("warning", f"CAN bus back ({after.value}): the legs hold until the next command")
        else:
            self.on_event("warning" if after is not BusState.ERROR_ACTIVE else "info",
                          f"CAN bus {after.value} ({counters}; {health.last_error or 'no detail'})")

    # ================================================================= the cycle's watch
    def watch(self, now: float) -> None:
        timeout = self.drive_heartbeat_timeout_s
        for link in self.links:
            if not link.configured:  # rebooting: silent until it is configured again
                continue
            if link.heartbeat_seen is not None and not link.lost and now - link.heartbeat_seen > timeout:
                link.lost = True
                self.on_event("error", f"{link.describe()}: no heartbeat for {now - link.heartbeat_seen:.2f} s "
                                       f"(expected every {self.drive_heartbeat_period_s:g} s)")
                self.halts.set(f"silent:{link.leg}", f"{link.describe()} fell silent")
            if link.state in (DriveState.FAULT, DriveState.FAULT_REACTION_ACTIVE):
                if link.reset_fault and now - link.reset_requested > self.enable_timeout_s:
                    link.reset_fault = False  # the reset did not take: the cause is still there
                    self.halts.set(f"fault:{link.leg}", f"{link.describe()} is still in {link.state.value} after "
                                                         "its fault reset")
                elif not link.reset_fault:
                    self.halts.set(f"fault:{link.leg}", f"{link.describe()} is in {link.state.value}")

    # ================================================================= a drive that rebooted
    def _on_boot_up(self, link: DriveLink) -> None:
        if not link.configured:  # booting while the master configures it (start-up): nothing lost
            return
        link.configured = False
        link.reboots += 1
        link.angle_before_reboot = link.reading().position
        link.statusword, link.state_sync, link.motion_sync = 0, -1, -1  # unknown until it reports again
        link.homing = Homing.REBOOTED
        self.on_event("error", f"{link.describe()} rebooted (boot-up frame): its encoder restarted from 0; it is "
                               "configured and started again, and position commands to it are refused until the leg "
                               "is homed again (offset_setting) or its old homing accepted (~/accept_offsets)")
        self.halts.set(f"reboot:{link.leg}", f"{link.describe()} rebooted and is being configured again",
                       "it resumes once the drive is enabled again")
        self._reboots.put(link)

    def start(self) -> None:
        self._running = True
        self._worker = start_guarded(self._reconfigure_rebooted, "epos-reconfigure", self.on_thread_failure)

    def stop(self) -> None:
        self._running = False
        if self._worker is not None:
            self._reboots.put(None)
            self._worker.join(timeout=2.0)
            self._worker = None

    def _reconfigure_rebooted(self) -> None:
        while self._running:
            link = self._reboots.get()
            if link is None:
                return
            self._reconfigure(link)

    def _reconfigure(self, link: DriveLink) -> None:
        serial = self.startup.serial_number(link)
        if serial is not None and serial != link.identity.serial_number:
            link.homing = Homing.OTHER_DRIVE
            self.on_event("error", f"{link.describe()}: after the reboot its serial number is 0x{serial:08X}, not "
                                   f"0x{link.identity.serial_number:08X}: another drive; home the leg")
        error: Optional[Exception] = None
        deadline = time.monotonic() + self.startup.configuration.discovery_timeout_s
        while self._running and time.monotonic() < deadline:
            try:
                with self.lock:  # its TxPDOs are ignored until it is configured again
                    link.configured = False
                    link.unwrapper = PositionUnwrapper()  # the encoder counts from 0 again
                self.startup.configure(link)
                break
            except DriveStartError as failure:
                error = failure
                time.sleep(RECONFIGURE_RETRY_S)
        else:
            self.halts.set(f"reboot:{link.leg}", f"{link.describe()} rebooted and could not be configured again: "
                                                 f"{error}", "restart hw_control_interface", replace=True)
            return
        with self.lock:
            link.was_enabled = False
            link.lost = False
            link.heartbeat_seen = time.monotonic()
            link.configured = True
        self.startup.start_node(link)
        enabled_by = time.monotonic() + self.enable_timeout_s
        with self.lock:
            while self._running and not link.was_enabled and time.monotonic() < enabled_by:
                self.lock.wait(min(STOP_CHECK_S, max(0.0, enabled_by - time.monotonic())))
        if link.was_enabled:
            self.halts.clear(f"reboot:{link.leg}")
            self.on_event("warning", f"{link.describe()}: configured, started and enabled again after its "
                                     f"reboot; the leg is {link.homing.value}")
            return
        self.halts.set(f"reboot:{link.leg}", f"{link.describe()} rebooted and was not enabled again "
                                             f"({link.state.value})", replace=True)
