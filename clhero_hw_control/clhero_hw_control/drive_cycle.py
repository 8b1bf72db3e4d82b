"""The SYNC + PDO cycle of the master: what each drive is sent, and only what left counts (no ROS).

Every cycle (docs/design-notes.md §8):

1. the state the drives sent after the previous SYNC (TxPDO1: statusword, position, averaged
   current; TxPDO2: velocity, mode display, following error) becomes one leg state sample;
2. SYNC and, every `pc_heartbeat_period_s`, the PC's heartbeat, which the drives consume;
3. per drive one set-point frame: RxPDO3 (mode, target velocity, controlword) in profile
   velocity mode or RxPDO4 (mode, target position, controlword) in profile position mode. Each
   carries its whole set-point, so no set-point depends on the order in which two frames leave
   (an adapter that sends by CAN-id priority sends RxPDO3 before RxPDO4);
4. RxPDO1/2 (profile velocity, acceleration, deceleration) when a drive's profile changes: a
   new set-point that needs the new profile waits in `pending` until the profile was queued in
   an earlier cycle. The profiles have the lower CAN-ids, so a profile queued before its
   set-point leaves before it whether the adapter sends its queue in order or by CAN-id, however
   late the queue drains (a count of cycles between them would only be a guess at the queue's
   speed).

Sending goes through `FrameSender`: a frame refused by a full transmit queue is tried again until
its deadline, and what a frame changes is recorded only once it is in the queue (the last
controlword, the new-set-point handshake, the profile sent); a frame that was refused is built
again next cycle. The SYNC goes first, so no data frame ever keeps it out.
"""

from __future__ import annotations

import enum
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Callable, Optional

from clhero_core.leg_commands import LegCommandSet

from . import cia402
from . import epos_objects as obj
from .can_bus import FrameSender
from .cia402 import DriveState, Goal, SetPointHandshake
from .drive_check import DriveReport
from .drive_commands import LegFrame, LegReading, ProfileDefaults, SetPoint, leg_reading, plan_set_point
from .drive_profiles import DriveProfile
from .epos_units import PositionUnwrapper

#: (profile velocity rpm, acceleration rpm/s, deceleration rpm/s) of a drive.
MotionProfile = tuple[int, int, int]
#: Shares of the cycle period by which the SYNC with the PC's heartbeat, and the data frames, must
#: be in the transmit queue (a frame refused until then is built again by the next cycle).
SYNC_DEADLINE_SHARE = 0.5
DATA_DEADLINE_SHARE = 0.7
#: A fault reset is done once the drive reports itself enabled in a state received this many SYNCs
#: after the last one sent when the reset was asked: its answer to a SYNC sent after the reset
#: (a state tagged one SYNC later may be the answer to the SYNC before, delivered late, which need
#: not show a fault the drive already reported by EMCY; taken for the reset's, it used the reset up
#: and left the drive in fault).
RESET_SETTLE_SYNCS = 2


class Homing(enum.Enum):
    """Whether a leg's angle is referenced (thesis 7.5: the encoders are incremental)."""

    HOMED = "homed"
    NOT_HOMED = "not homed yet"
    REBOOTED = "homing lost: its drive rebooted (encoder restarted from 0)"
    OTHER_DRIVE = "homing refused: the saved offset is another drive's"

    @property
    def refuses_positions(self) -> bool:
        """Position commands would go to a wrong angle: they are refused until the leg is homed."""
        return self in (Homing.REBOOTED, Homing.OTHER_DRIVE)


class DriveLink:
    """The master's view of one drive (fed by its TPDOs, heartbeat and EMCY) and what it was sent."""

    def __init__(self, leg: int, node_id: int, frame: LegFrame) -> None:
        self.leg, self.node_id, self.frame = leg, node_id, frame
        self.unwrapper = PositionUnwrapper()
        #: What the drive said about itself at start-up (identity, settings: drive_check).
        self.identity = DriveReport(node_id)
        self.profile: Optional[DriveProfile] = None
        self.codecs: dict[obj.PdoLayout, obj.PdoCodec] = {}
        self.statusword = 0
        self.counts = 0
        self.velocity_rpm = 0
        self.current_ma = 0
        self.mode_display = 0
        self.following_error = 0
        self.state_sync = -1  # the SYNC after which TxPDO1 / TxPDO2 last came
        self.motion_sync = -1
        self.heartbeat_seen: Optional[float] = None
        self.nmt_state = -1
        self.emergencies: deque = deque(maxlen=20)
        self.lost = False
        #: PDOs, heartbeats and limits written (False from a reboot until it is configured again).
        self.configured = False
        self.homing = Homing.NOT_HOMED
        self.angle_before_reboot: Optional[float] = None
        self.reboots = 0
        # What the master sends.
        self.goal = Goal.ENABLED
        self.reset_fault = False  # clearing its fault (controlword bit 7 edge) until it is enabled
        self.reset_requested = 0.0  # [s, monotonic] when
        #: The last SYNC sent when the reset was asked (RESET_SETTLE_SYNCS).
        self.reset_sync = -1
        self.last_controlword = 0
        self.handshake = SetPointHandshake()
        self.active = SetPoint(cia402.PROFILE_VELOCITY_MODE)  # what its set-point frame carries
        self.pending: Optional[SetPoint] = None  # a new set-point waiting for its profile to be queued
        self.motion_profile: MotionProfile = (1, 0, 0)
        self.sent_profile: Optional[MotionProfile] = None
        self.was_enabled = False

    def bind(self, profile: DriveProfile) -> None:
        """The drive's type is known: its PDO frames take that type's dictionary."""
        self.profile = profile
        self.codecs = {layout: layout.codec(profile.dictionary) for layout in obj.CYCLIC_PDOS}

    @property
    def state(self) -> DriveState:
        return cia402.decode_state(self.statusword)

    def take_state(self, values: tuple, sync: int) -> None:
        """TxPDO1 (statusword, position, averaged current) after SYNC number `sync`."""
        self.statusword, raw, self.current_ma = values
        self.counts = self.unwrapper.update(raw)
        self.state_sync = sync

    def take_motion(self, values: tuple, sync: int) -> None:
        """TxPDO2 (velocity, mode display, following error) after SYNC number `sync`."""
        self.velocity_rpm, self.mode_display, self.following_error = values
        self.motion_sync = sync

    def describe(self) -> str:
        return f"leg {self.leg} (node {self.node_id})"

    def reading(self) -> LegReading:
        return leg_reading(self.frame, self.counts, self.velocity_rpm, self.current_ma)

    def describe_set_point(self) -> str:
        """What the drive is being sent, in its units (for /diagnostics)."""
        active = self.active
        text = (f"position {active.target_position} counts at {active.profile_velocity_rpm} rpm"
                if active.mode == cia402.PROFILE_POSITION_MODE else f"velocity {active.target_velocity_rpm} rpm")
        if self.handshake.pending or self.handshake.raised:
            text += ", new set-point " + ("raised" if self.handshake.raised else "waiting for the acknowledge to fall")
        return text + (", a newer one waiting for its profile" if self.pending is not None else "")

    def hold(self) -> None:
        """Velocity 0 from now, nothing pending (a drive just (re-)enabled, a halt)."""
        self.active, self.pending = SetPoint(cia402.PROFILE_VELOCITY_MODE), None
        self.handshake.reset()


@dataclass
class CycleStatistics:
    """What the cycle achieved since the last `take` (for /diagnostics and the benchmark)."""

    cycles: int = 0
    complete: int = 0
    frames_received: int = 0
    bits_received: int = 0
    syncs_skipped: int = 0  # cycles whose SYNC could not be sent (a bus that is off)
    late_cycles: int = 0
    started: float = field(default_factory=time.monotonic)


@dataclass
class FrameGroup:
    """Frames that count only together: `on_sent` runs once every one of them has left."""

    frames: list[tuple[int, bytes]]
    on_sent: Callable[[], None]


class DriveCycle:
    """Builds and sends one cycle's frames (module docstring); the master's lock is held while planning."""

    def __init__(self, links: list[DriveLink], sender: FrameSender, period_s: float, pc_node_id: int,
                 pc_heartbeat_period_s: float, profile_defaults: ProfileDefaults) -> None:
        self.links, self.sender, self.period_s = links, sender, period_s
        self.pc_node_id, self.pc_heartbeat_period_s = pc_node_id, pc_heartbeat_period_s
        self.profile_defaults = profile_defaults
        self.sync_number = 0
        self.sync_time = 0.0
        self._sync_sent = False  # the previous cycle's SYNC left: its state sample is due
        self.statistics = CycleStatistics()
        self._last_pc_heartbeat = -float("inf")
        #: The command identity each leg last planned (a re-sent command changes nothing).
        self.identities: list[Optional[tuple]] = [None] * len(links)

    # ================================================================= planning (under the master's lock)
    def forget_commands(self) -> None:
        """The next command is planned whole, even if it equals the last one (after a halt or a fault)."""
        self.identities = [None] * len(self.links)

    def plan(self, command: LegCommandSet) -> None:
        """Set-points for the legs whose command changed (a re-send changes nothing)."""
        for index, link in enumerate(self.links):
            identity = command.leg_identity(index)
            if identity == self.identities[index]:
                continue
            self.identities[index] = identity
            set_point = plan_set_point(link.frame, link.counts, command.position_command[index],
                                       command.pos[index], command.vel[index], command.acel[index],
                                       command.decel[index], command.new_acel_profile[index], self.profile_defaults)
            velocity, acceleration, deceleration = link.motion_profile
            link.motion_profile = (set_point.profile_velocity_rpm or velocity,
                                   set_point.acceleration_rpm_per_s or acceleration,
                                   set_point.deceleration_rpm_per_s or deceleration)
            link.pending = set_point

    def note_enabling(self, link: DriveLink) -> None:
        """A drive that has just been (re-)enabled holds until a new command comes: no command
        from before its fault or quick stop resumes by itself."""
        enabled = link.state is DriveState.OPERATION_ENABLED
        if enabled and not link.was_enabled:
            link.hold()
            self.identities[link.leg - 1] = None
        link.was_enabled = enabled
        if link.reset_fault and enabled and link.state_sync >= link.reset_sync + RESET_SETTLE_SYNCS:
            link.reset_fault = False

    def groups_of(self, link: DriveLink) -> tuple[FrameGroup, Optional[FrameGroup]]:
        """(the set-point frame, the profile frames or None) of one drive this cycle."""
        enabled = link.was_enabled
        profile_group = None
        if enabled and link.motion_profile != link.sent_profile:
            profile = link.motion_profile
            velocity, acceleration, deceleration = profile

            def profile_sent() -> None:
                link.sent_profile = profile

            profile_group = FrameGroup(
                [(obj.PROFILE_PDO.cob_id(link.node_id), link.codecs[obj.PROFILE_PDO].pack((velocity, acceleration))),
                 (obj.DECELERATION_PDO.cob_id(link.node_id), link.codecs[obj.DECELERATION_PDO].pack((deceleration,)))],
                profile_sent)
        elif link.pending is not None:
            # its profile was queued in an earlier cycle (or there was no new one): it takes over
            link.active, link.pending = link.pending, None
            if link.active.mode == cia402.PROFILE_POSITION_MODE:
                link.handshake.request()
            else:
                link.handshake.reset()
        set_point = link.active
        position_mode = set_point.mode == cia402.PROFILE_POSITION_MODE
        handshaking = enabled and position_mode and link.mode_display == cia402.PROFILE_POSITION_MODE
        bits = link.handshake.bits(link.statusword) if handshaking else 0
        controlword = cia402.controlword_towards(link.state, link.goal, link.last_controlword, bits, link.reset_fault)
        if position_mode:
            frame = (obj.SET_POINT_PDO.cob_id(link.node_id), link.codecs[obj.SET_POINT_PDO].pack(
                (cia402.PROFILE_POSITION_MODE, set_point.target_position, controlword)))
        else:
            frame = (obj.COMMAND_PDO.cob_id(link.node_id), link.codecs[obj.COMMAND_PDO].pack(
                (set_point.mode, set_point.target_velocity_rpm, controlword)))

        def set_point_sent() -> None:
            link.last_controlword = controlword
            if handshaking:
                link.handshake.sent(bits)

        return FrameGroup([frame], set_point_sent), profile_group

    # ================================================================= sending (without the lock)
    def send(self, now: float, set_points: list[FrameGroup], profiles: list[FrameGroup]) -> None:
        """SYNC and the PC's heartbeat first (this cycle's data frames never keep them out of the
        queue; the RxPDOs are applied on reception, so their place around the SYNC changes
        nothing), then the set-points, then the profiles."""
        sync_deadline = now + SYNC_DEADLINE_SHARE * self.period_s
        data_deadline = now + DATA_DEADLINE_SHARE * self.period_s
        self._sync_sent = self.sender.send(obj.SYNC_COB_ID, b"", sync_deadline)
        if self._sync_sent:
            self.sync_number += 1
            self.sync_time = time.monotonic()
        else:
            self.statistics.syncs_skipped += 1
        if now - self._last_pc_heartbeat >= self.pc_heartbeat_period_s and \
                self.sender.send(obj.HEARTBEAT_COB_BASE + self.pc_node_id, bytes([obj.NMT_OPERATIONAL]),
                                 sync_deadline):
            self._last_pc_heartbeat = now
        for group in set_points + profiles:
            self._send_group(group, data_deadline)

    def _send_group(self, group: FrameGroup, deadline: float) -> None:
        # a list, not a generator: every frame is tried even after one was refused
        if all([self.sender.send(cob_id, data, deadline) for cob_id, data in group.frames]):
            group.on_sent()

    def count_cycle(self) -> bool:
        """Counts the previous SYNC's cycle; True when a leg state sample is due (the previous
        cycle's SYNC was sent: with none, as on a bus that is off, no stale state goes out as new)."""
        if not self._sync_sent:
            return False
        statistics = self.statistics
        statistics.cycles += 1
        if all(link.state_sync == self.sync_number and link.motion_sync == self.sync_number for link in self.links):
            statistics.complete += 1
        return True

    def take_statistics(self) -> CycleStatistics:
        taken, self.statistics = self.statistics, CycleStatistics()
        return taken
