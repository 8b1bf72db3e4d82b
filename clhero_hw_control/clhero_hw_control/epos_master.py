"""The CANopen master of the robot's six EPOS drives behind leg commands and leg states (no ROS).

One concept: the master, which owns the links' state and the threads that share it (the caller's
commands, the cycle, canopen's notifier, the reconfiguration worker: one lock, a worker's death
reported through on_thread_failure).

It works over an injected canopen Network (`can_bus.open_network`, or a test bus) and is put
together from the concepts of this package, one module each:

* drive_startup: find, identify (drive_profiles), check (drive_check) and configure the drives;
* drive_cycle: the SYNC + PDO cycle, recording only what was sent;
* supervision: heartbeats, EMCY, bus state, reboots, and the halts they cause;
* drive_commands / epos_units / cia402: set-points, units, the drive state machine.

`start` finds, checks and configures every drive in pre-operational, puts them operational and
runs the cycle on a thread of its own, which enables every drive that is not in fault (a fault is
the operator's to clear: `reset_faults`, or `reset_faults_at_start`). The command interface's
emergency stop takes each drive's own means (drive_profiles): the EPOS2's quick stop holds, the
MCD EPOS holds on its quick-stop ramp in profile velocity mode.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Callable, Optional

import can
import canopen

from clhero_core.actuator import LegStateSample
from clhero_core.leg_commands import LegCommandSet
from clhero_core.robot_geometry import LEG_IDS, NUMBER_OF_LEGS
from clhero_core.threads import FailureHandler, start_guarded

from . import cia402
from . import epos_objects as obj
from .can_bus import BusListener, BusSettings, FrameSender, SendStatistics, frame_bits
from .cia402 import DriveState, Goal
from .drive_commands import DriveWiring, LegFrame, LegReading, ProfileDefaults, SetPoint
from .drive_cycle import CycleStatistics, DriveCycle, DriveLink, Homing
from .drive_startup import DriveConfiguration, DriveErrors, DriveNotFound, DriveStartError, DriveStartup
from .epos_units import rad_per_s2_to_rpm_per_s
from .offset_store import SavedOffsets
from .supervision import Halts, Supervisor

__all__ = ["BusSettings", "DriveNotFound", "DriveStartError", "EposMaster", "MasterSettings"]


@dataclass(frozen=True)
class MasterSettings:
    cycle_rate_hz: float = 200.0
    pc_node_id: int = 100  # node id of the PC's heartbeat
    pc_heartbeat_period_s: float = 0.05
    drive_heartbeat_period_s: float = 0.1
    #: A drive whose heartbeat is silent this long is lost (2.5 of its periods: found within 3).
    drive_heartbeat_timeout_s: float = 0.25
    #: The drives fault (and quick-stop) when the PC's heartbeat is silent this long.
    pc_heartbeat_timeout_s: float = 0.25
    sdo_timeout_s: float = 0.3
    discovery_timeout_s: float = 10.0  # how long start-up waits for every drive to answer
    enable_timeout_s: float = 2.0
    max_following_error: float = 0.35  # [rad] at the leg; the drive faults beyond it
    quick_stop_deceleration: float = 200.0  # [rad/s^2]
    max_profile_velocity_rpm: int = 12000
    drive_type: str = "mcd_epos_60w"  # drive_profiles.DRIVE_TYPES (the robot's drives)
    #: Clear the faults the drives have when the master starts (else they are the operator's to clear).
    reset_faults_at_start: bool = False
    profile: ProfileDefaults = field(default_factory=ProfileDefaults)

    def configuration(self) -> DriveConfiguration:
        return DriveConfiguration(self.drive_type, self.pc_node_id, self.pc_heartbeat_timeout_s,
                                  self.drive_heartbeat_period_s, self.max_following_error,
                                  self.quick_stop_deceleration, self.max_profile_velocity_rpm, self.sdo_timeout_s,
                                  self.discovery_timeout_s)


@dataclass
class MasterStatistics:
    """The cycle's, the sender's and the received frames' figures over one window."""

    cycle: CycleStatistics
    sending: SendStatistics

    @property
    def elapsed_s(self) -> float:
        return max(1e-9, time.monotonic() - self.cycle.started)

    @property
    def bits(self) -> int:
        return self.sending.bits_sent + self.cycle.bits_received


#: How many cycles stop() waits for the drives to report their power stage off.
DISABLE_TIMEOUT_CYCLES = 20


class EposMaster:
    """Six EPOS drives behind leg commands and leg states (module docstring)."""

    def __init__(self, network: canopen.Network, bus: BusSettings, settings: MasterSettings = MasterSettings(),
                 wiring: DriveWiring = DriveWiring(), saved_offsets: Optional[SavedOffsets] = None,
                 on_state: Optional[Callable[[float, LegStateSample], None]] = None,
                 on_event: Optional[Callable[[str, str], None]] = None,
                 on_thread_failure: Optional[FailureHandler] = None) -> None:
        self.network, self.bus_settings, self.settings, self.wiring = network, bus, settings, wiring
        self.saved_offsets = saved_offsets
        #: (the SYNC's time.monotonic(), the legs' state): one call per cycle, from the cycle thread.
        self.on_state = on_state or (lambda stamp, sample: None)
        #: (severity 'info' | 'warning' | 'error', text): what an operator must hear about.
        self.on_event = on_event or (lambda severity, text: None)
        self.links = [DriveLink(leg, wiring.node_of(leg), LegFrame(wiring.sense(wiring.node_of(leg))))
                      for leg in LEG_IDS]
        #: What a dead worker thread of the master (the cycle, the reconfiguration) calls, after the
        #: master stopped commanding (the drives' heartbeat watch then quick-stops them).
        self.on_thread_failure = on_thread_failure or self._raise_in_thread
        # The links' state, shared by the ROS thread (commands, goals), the cycle thread, canopen's
        # notifier thread (TxPDOs: statusword, position) and the reconfiguration worker (a rebooted
        # drive's unwrapper and flags); _state_changed is notified with every statusword taken.
        self._lock = threading.RLock()
        self._state_changed = threading.Condition(self._lock)
        self._pending_command: Optional[LegCommandSet] = None
        self.quick_stop_active = False
        self.cycle_period = 1.0 / settings.cycle_rate_hz
        self.sender = FrameSender(network)
        self.cycle = DriveCycle(self.links, self.sender, self.cycle_period, settings.pc_node_id,
                                settings.pc_heartbeat_period_s, settings.profile)
        self.halts = Halts(self._on_halt, self.on_event)
        self.startup = DriveStartup(network, self.links, wiring, settings.configuration(), self.on_event,
                                    bus.describe())
        self.supervisor = Supervisor(self.links, self.startup, self.halts, settings.drive_heartbeat_period_s,
                                     settings.drive_heartbeat_timeout_s, settings.enable_timeout_s, self.on_event,
                                     self._state_changed, self._worker_failed)
        #: Why the last command was refused ('' = it was not).
        self.refusal = ""
        self._running = False
        self._thread: Optional[threading.Thread] = None
        self._listener = BusListener(self._count_received, self.supervisor.on_error_frame, self._worker_failed)
        network.notifier.add_listener(self._listener)

    @property
    def halt_reason(self) -> str:
        """Why the robot is halted and deaf to commands ('' = it is not)."""
        return self.halts.text

    # ================================================================= start / stop
    def start(self) -> None:
        """Find, check, configure and enable the drives, then run the cycle (raises DriveNotFound /
        DriveStartError; the master is stopped again on failure, the network left to its owner)."""
        try:
            self.network.nmt.state = "PRE-OPERATIONAL"
            self.startup.find_and_check()
            self._apply_saved_offsets()
            for link in self.links:
                self.startup.configure(link)
                link.configured = True
                link.reset_fault, link.reset_requested = self.settings.reset_faults_at_start, time.monotonic()
                link.reset_sync = self.cycle.sync_number
            self.supervisor.subscribe(self.startup.nodes)
            for link in self.links:
                for layout, take in ((obj.STATE_PDO, link.take_state), (obj.MOTION_PDO, link.take_motion)):
                    self.network.subscribe(layout.cob_id(link.node_id), self._pdo_handler(link, layout, take))
            self.network.nmt.state = "OPERATIONAL"
            self.supervisor.start()
            self._running = True
            self._thread = start_guarded(self._run, "epos-cycle", self._worker_failed)
            self._wait_enabled()
        except Exception:
            self.stop()
            raise

    def _apply_saved_offsets(self) -> None:
        for link in self.links:
            if self.saved_offsets is None:
                continue
            offset, why = self.saved_offsets.offset_for(link.leg, link.identity.serial_number)
            if offset is not None:
                link.frame.offset, link.homing = offset, Homing.HOMED
            elif link.leg in self.saved_offsets.offsets_rad:
                link.homing = Homing.OTHER_DRIVE
                self.on_event("error", f"{link.describe()}: {why}: its offset is not applied and position commands "
                                       "to it are refused until the leg is homed (offset_setting)")

    def _wait_enabled(self) -> None:
        """Every drive not in fault enabled within enable_timeout_s; a faulted one halts the robot."""
        def all_enabled() -> bool:
            return not [link for link in self.links if not link.was_enabled and
                        (link.reset_fault or link.state is not DriveState.FAULT)]

        with self._state_changed:  # woken by every statusword (the cycle marks the enabled ones)
            self._state_changed.wait_for(all_enabled, self.settings.enable_timeout_s)
        faulted = [link for link in self.links if link.state is DriveState.FAULT and not link.reset_fault]
        stuck = [f"{link.describe()}: {link.state.value} (statusword 0x{link.statusword:04X}"
                 + (f", last EMCY 0x{link.emergencies[-1].code:04X} {link.emergencies[-1].text}"
                    if link.emergencies else "") + ")"
                 for link in self.links if not link.was_enabled and link not in faulted]
        if stuck:
            raise DriveStartError(f"drives not enabled within {self.settings.enable_timeout_s:g} s: "
                                  + "; ".join(stuck))
        for link in faulted:
            self.halts.set(f"fault:{link.leg}", f"{link.describe()} was in fault at start-up "
                                                 f"(statusword 0x{link.statusword:04X})")
        enabled = NUMBER_OF_LEGS - len(faulted)
        self.on_event("info", f"{enabled} of {NUMBER_OF_LEGS} drives enabled on {self.bus_settings.describe()} "
                              f"at {self.settings.cycle_rate_hz:g} Hz")

    @staticmethod
    def _raise_in_thread(thread_name: str, error: BaseException) -> None:
        raise error  # no handler given: the thread dies loudly (threading.excepthook)

    def _worker_failed(self, thread_name: str, error: BaseException) -> None:
        """A worker thread died: nothing commands the drives any more (their watch of the PC's
        heartbeat quick-stops them); the owner is told (on_thread_failure: the node ends)."""
        self._running = False
        self.on_thread_failure(thread_name, error)

    def stop(self) -> None:
        """Stop the cycle (the drives' heartbeat consumers then quick-stop them: disable first,
        and wait until every drive on the bus reports its power stage off)."""
        if self._running and self._thread is not None:
            with self._lock:
                for link in self.links:
                    link.goal = Goal.DISABLED
                if not self._state_changed.wait_for(self._all_disabled, DISABLE_TIMEOUT_CYCLES * self.cycle_period):
                    still = [link.describe() for link in self.links if not self._disabled(link)]
                    self.on_event("warning", f"stopping with {', '.join(still)} not reported disabled within "
                                             f"{DISABLE_TIMEOUT_CYCLES} cycles: their heartbeat watch quick-stops them")
        self._running = False
        self.supervisor.stop()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        try:
            self.network.nmt.state = "PRE-OPERATIONAL"
        except (can.CanError, OSError) as error:  # the bus is gone already: the drives' heartbeat watch acts
            self.on_event("warning", f"NMT pre-operational not sent ({type(error).__name__}: {error}): the bus is "
                                     "gone; the drives' watch of the PC's heartbeat stops them")
        if self._listener in self.network.notifier.listeners:
            self.network.notifier.remove_listener(self._listener)

    # ================================================================= inputs (ROS thread)
    def command(self, command: LegCommandSet) -> bool:
        """A six-leg command; False (ignored, `refusal` says why) while halted, quick-stopped, or
        when it gives a leg whose homing is lost a position to go to."""
        with self._lock:
            self.refusal = self._refusal(command)
            if self.refusal:
                return False
            self._pending_command = command
        return True

    def _refusal(self, command: LegCommandSet) -> str:
        if self.halt_reason:
            return self.halt_reason
        if self.quick_stop_active:
            return "the emergency stop is active"
        resetting = [link for link in self.links if link.reset_fault and not link.was_enabled]
        if resetting:  # a command now would be dropped by the drive's re-enabling (it holds once enabled)
            return "; ".join(f"{link.describe()} is re-enabling after its fault reset" for link in resetting)
        unhomed = [link for index, link in enumerate(self.links) if link.homing.refuses_positions
                   and command.position_command[index] and command.vel[index] != 0.0]
        if unhomed:
            return "; ".join(f"leg {link.leg} is {link.homing.value}" for link in unhomed) + \
                ": its position commands are refused until it is homed (offset_setting) or its homing accepted"
        return ""

    def halt(self) -> None:
        """Every leg to velocity 0 with the default profile (the command watchdog's halt)."""
        self._on_halt()

    def leg_state(self) -> LegStateSample:
        """The legs as the drives' last TxPDOs said, with each leg's homing."""
        return state_sample([link.reading() for link in self.links], self.links)

    def _on_halt(self) -> None:
        with self._lock:
            self._pending_command = LegCommandSet.halt(default_profile=True)
            self.cycle.forget_commands()

    def set_quick_stop(self, active: bool) -> None:
        """The command interface's emergency stop, by each drive's own means (module docstring);
        released: re-enable where needed, hold."""
        quick_stop_ramp = rad_per_s2_to_rpm_per_s(self.settings.quick_stop_deceleration)
        with self._lock:
            self.quick_stop_active = active
            self._pending_command = None
            self.cycle.forget_commands()
            for link in self.links:
                if link.profile is not None and link.profile.emergency_stop_by_quick_stop:
                    link.goal = Goal.QUICK_STOP if active else Goal.ENABLED
                elif active:  # hold on the quick-stop ramp, powered
                    velocity, acceleration, _ = link.motion_profile
                    link.motion_profile = (velocity, acceleration, quick_stop_ramp)
                    link.pending = SetPoint(cia402.PROFILE_VELOCITY_MODE)

    def reset_faults(self) -> int:
        """Clear every drive's fault (controlword bit 7 edge) and the halts of faults and silent
        drives; the drives re-enable and hold. Returns at once (the number of drives in fault)."""
        with self._lock:
            faulted = sum(link.state in (DriveState.FAULT, DriveState.FAULT_REACTION_ACTIVE) for link in self.links)
            now = time.monotonic()
            for link in self.links:
                link.reset_fault, link.reset_requested, link.reset_sync = True, now, self.cycle.sync_number
                link.emergencies.clear()
            self.halts.clear("fault:", "silent:")
            self._on_halt()
        return faulted

    def declare_angle(self, leg: int, angle: float) -> None:
        """Homing: the leg is at `angle` now."""
        link = self.links[leg - 1]
        with self._lock:
            link.frame.offset = link.frame.offset_for(link.counts, angle)
            link.homing = Homing.HOMED

    def accept_homing(self) -> list[int]:
        """The legs whose drive rebooted keep the angle they had before it (the operator knows they
        did not move); returns those legs (configured again, with a known angle)."""
        accepted = []
        with self._lock:
            for link in self.links:
                if link.homing is Homing.REBOOTED and link.configured and link.angle_before_reboot is not None:
                    link.frame.offset = link.frame.offset_for(link.counts, link.angle_before_reboot)
                    link.homing = Homing.HOMED
                    accepted.append(link.leg)
        return accepted

    def offsets(self) -> list[Optional[float]]:
        """The homed legs' offsets (None where a leg is not homed), to be saved."""
        return [link.frame.offset if link.homing is Homing.HOMED else None for link in self.links]

    def serial_numbers(self) -> list[int]:
        return [link.identity.serial_number for link in self.links]

    def read_errors(self) -> list[DriveErrors]:
        return self.startup.read_errors()

    # ================================================================= frames in (notifier thread)
    def _pdo_handler(self, link: DriveLink, layout: obj.PdoLayout, take: Callable[[tuple, int], None]) -> Callable:
        """A TxPDO subscription: unpack the frame, hand its values and the current SYNC to the link."""
        codec = link.codecs[layout]
        cycle = self.cycle

        def on_pdo(can_id: int, data: bytes, timestamp: float) -> None:
            if len(data) < codec.size:
                return
            with self._state_changed:
                if link.configured:  # a rebooted drive's frames wait for its reconfiguration
                    take(codec.unpack(data), cycle.sync_number)
                    self._state_changed.notify_all()

        return on_pdo

    @staticmethod
    def _disabled(link: DriveLink) -> bool:
        """Its power stage is off (or it is off the bus: nothing to wait for)."""
        return link.lost or link.state not in (DriveState.OPERATION_ENABLED, DriveState.QUICK_STOP_ACTIVE)

    def _all_disabled(self) -> bool:
        return all(self._disabled(link) for link in self.links)

    def _count_received(self, size: int) -> None:
        statistics = self.cycle.statistics
        statistics.frames_received += 1
        statistics.bits_received += frame_bits(size)

    # ================================================================= the cycle thread
    def _run(self) -> None:
        next_time = time.monotonic()
        while self._running:
            self._cycle(next_time)
            next_time += self.cycle_period
            delay = next_time - time.monotonic()
            if delay > 0.0:
                time.sleep(delay)
            else:
                self.cycle.statistics.late_cycles += 1
                if delay < -0.1:
                    next_time = time.monotonic()

    def _cycle(self, now: float) -> None:
        cycle = self.cycle
        if cycle.count_cycle():
            self.on_state(cycle.sync_time, self.leg_state())
        with self._lock:  # a fault reset (another thread) never comes between a watch's look and its halt
            self.supervisor.watch(now)
            for link in self.links:
                cycle.note_enabling(link)
            command, self._pending_command = self._pending_command, None
            if command is not None:
                cycle.plan(command)
            groups = [cycle.groups_of(link) for link in self.links]
        cycle.send(now, [set_point for set_point, _ in groups], [profile for _, profile in groups if profile])

    def take_statistics(self) -> MasterStatistics:
        """The statistics since the previous call (and a fresh window)."""
        return MasterStatistics(self.cycle.take_statistics(), self.sender.take_statistics())


def state_sample(readings: list[LegReading], links: list[DriveLink]) -> LegStateSample:
    """The legs' state of one cycle (index = leg - 1), with whether each leg is homed."""
    return LegStateSample([reading.position for reading in readings], [reading.velocity for reading in readings],
                          [reading.torque for reading in readings], [reading.current for reading in readings],
                          [link.homing is Homing.HOMED for link in links])
