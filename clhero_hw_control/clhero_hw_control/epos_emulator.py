"""Six emulated EPOS drives (MCD EPOS 60 W or EPOS2) on a python-can bus, speaking real CANopen frames (no ROS).

Each drive is built from its type's own object table (drive_dictionary, `data/`), not from the
master's code: an SDO to an object the drive lacks is aborted with 0x06020000, a wrong size with
0x06070010, a read-only object with 0x06010002, a value beyond the table's limits with
0x06090031 / 0x06090032, as a real drive answers (canopen's LocalNode does the first three from
the table; the limits, the PDO mapping rules and the values the emulation cannot take are
checked here).

What a drive does on the bus: NMT (boot-up, start/stop/pre-operational, reset node/communication),
the SDO server, the CiA 402 state machine with EPOS statuswords (cia402.DriveStateMachine; the
quick stop ends as the drive type does: the MCD EPOS's fixed reaction unpowers after the ramp,
the EPOS2 with 0x605A = 6 holds), profile position and profile velocity modes (with the
new-set-point handshake, change-immediately, relative targets, halt), RxPDOs applied on reception
(in mapping order, controlword last) and TxPDOs on every n-th SYNC from the PDO configuration
written to it, heartbeat producer (0x1017) and consumer (0x1016: the PC's silence faults the
drive, which then quick-stops by itself), EMCY on faults, 0x1001/0x1003, and a reboot (brown-out:
boot-up frame, the default dictionary, an encoder counting from 0 again).

The motion behind the drives is the suite's one drive law (clhero_core.drive_law.Drive,
an EPOS-like profile generator with its torque loop), driven from a backend: `MotorModel` (six
rotors, for tests without MuJoCo) or the MuJoCo simulation (hil_simulation). The drive law works
in the leg's frame; the emulated drive converts at its boundary (counts, rpm, rpm/s, mA, the
mirrored mounting, an encoder that counts from 0 at power-up unless `encoders_referenced`).

Faults to inject: a drive fault with its EMCY code, a silent drive (off the bus), a weak motor
(torque limits scaled down), lost frames (a share of its transmissions dropped), a reboot.

Threads: CAN callbacks (python-can's notifier) change registers and queue motion requests;
`tick(now)`, called by whoever owns the motion's time (the MotorModel ticker or the simulation
thread), applies them to the drive law and refreshes what the drive reports.
"""

from __future__ import annotations

import math
import random
import struct
import threading
import time
from dataclasses import dataclass, replace
from typing import Callable, Optional, Protocol, Sequence

import canopen
from canopen.sdo import SdoAbortedError

from clhero_core.drive_law import Drive, DriveParameters, LegDrives
from clhero_core.robot_geometry import NUMBER_OF_LEGS

from . import cia402
from . import epos_objects as obj
from .cia402 import DriveState
from .drive_commands import DriveWiring
from .drive_profiles import MCD_EPOS_60W, DriveProfile
from .epos_units import (RAD_PER_COUNT, int32_difference, leg_torque_to_milliamperes, rad_per_s_to_rpm,
    rpm_per_s_to_rad_per_s2, rpm_to_rad_per_s, to_int32)

#: Serial number of the robot's node 1 (0x1018:4, read back from it); the emulator numbers the
#: others after it.
NODE_1_SERIAL_NUMBER = 0x60002998


def emulated_serial_number(node_id: int) -> int:
    return NODE_1_SERIAL_NUMBER + node_id - 1
#: Below this leg speed a drive counts as stopped [rad/s] (the end of a quick stop or fault reaction).
STOPPED_SPEED = 1e-3
#: Statusword bit 12 in profile velocity mode (speed = 0) below this motor speed [rpm].
SPEED_ZERO_RPM = 10


class MotionBackend(Protocol):
    """Where the six drives' motion comes from (index = leg - 1)."""

    def drive(self, index: int) -> Drive: ...

    def joint_state(self, index: int) -> tuple[float, float, float]:
        """(unwrapped angle [rad], velocity [rad/s], torque [N m]) of a leg."""
        ...


class MotorModel:
    """Six rotors moved by the drive law: inertia, viscous friction and an optional load torque.

    Integrated with the drive's PD implicit (as MuJoCo does): stable at a 1 ms step.
    """

    def __init__(self, parameters: DriveParameters = DriveParameters(), initial_angles: Sequence[float] = (0.0,) * 6,
                 inertia: float = 3e-3, friction: float = 0.01) -> None:
        self.drives = LegDrives(parameters)
        self.drives.reset(initial_angles)
        self.angles = [float(angle) for angle in initial_angles]
        self.velocities = [0.0] * NUMBER_OF_LEGS
        self.load_torques = [0.0] * NUMBER_OF_LEGS  # external torque on each leg [N m]
        self.inertia, self.friction = inertia, friction

    def drive(self, index: int) -> Drive:
        return self.drives.drives[index]

    def joint_state(self, index: int) -> tuple[float, float, float]:
        return self.angles[index], self.velocities[index], self.drives.drives[index].torque

    def advance(self, dt: float) -> None:
        for index, drive in enumerate(self.drives.drives):
            angle, velocity = self.angles[index], self.velocities[index]
            u = drive.update(dt, angle, velocity)
            load = self.load_torques[index]
            if drive.enabled:
                kp, kv = drive.parameters.position_gain, drive.parameters.velocity_gain
                velocity = ((self.inertia * velocity + dt * (kp * (u - angle) + load))
                            / (self.inertia + dt * (kp * dt + kv + self.friction)))
            else:
                velocity = (self.inertia * velocity + dt * load) / (self.inertia + dt * self.friction)
            self.velocities[index] = velocity
            self.angles[index] = angle + dt * velocity


@dataclass(frozen=True)
class EmulatorSettings:
    enable_delay_s: float = 0.01  # switched on -> operation enabled (the EPOS's power-stage refresh)
    current_filter_s: float = 0.01  # time constant of the averaged current (0x2027)
    #: True: the encoders count the true leg angle (a robot homed before); False: from 0 at power-up.
    encoders_referenced: bool = True
    seed: int = 1  # random source of lost frames


class EmulatedEpos:
    """One EPOS drive on the bus (module docstring)."""

    def __init__(self, node_id: int, index: int, sense: int, backend: MotionBackend, network: canopen.Network,
                 settings: EmulatorSettings, clock: Callable[[], float] = time.monotonic,
                 profile: DriveProfile = MCD_EPOS_60W, serial_number: Optional[int] = None) -> None:
        self.node_id, self.index, self.sense = node_id, index, sense
        self.backend, self.network, self.settings, self.clock = backend, network, settings, clock
        self.profile, self.dictionary = profile, profile.dictionary
        self.serial_number = emulated_serial_number(node_id) if serial_number is None else serial_number
        self.lock = threading.RLock()
        self.node = canopen.LocalNode(node_id, self.dictionary.canopen_dictionary(
            node_id, profile.identity_values(self.serial_number)))
        # The heartbeat is produced by tick() (canopen's own producer cannot be silenced).
        self.node._write_callbacks.remove(self.node.nmt.on_write)
        self.node.add_read_callback(self._on_sdo_read)
        self.node.add_write_callback(self._on_sdo_write)
        network.add_node(self.node)
        network.subscribe(0, self._on_nmt)
        self._random = random.Random(settings.seed * 1000 + node_id)
        self._motion: list[Callable[[Drive], None]] = []
        self._rx_subscriptions: dict[int, Callable] = {}
        self._consumer_subscriptions: dict[int, Callable] = {}
        self._tx_pdos: list[tuple[int, int, str, tuple[tuple[int, int], ...]]] = []
        self._sync_count = 0
        self.zero_counts = 0 if settings.encoders_referenced else self._counts_from_zero_here()
        self.reboots = 0
        self._reset_application()
        # Faults to inject.
        self.silent = False
        self.lost_frame_share = 0.0
        self._nominal_parameters = self._parameters = backend.drive(index).parameters
        self._boot()

    def _counts_from_zero_here(self) -> int:
        """The encoder offset that makes it count from 0 at the leg's angle now (an incremental encoder's power-up)."""
        angle, _, _ = self.backend.joint_state(self.index)
        return -self.sense * int(round(angle / RAD_PER_COUNT))

    # ================================================================= state
    def _reset_application(self) -> None:
        self.controlword = 0
        self.mode = 0
        self.halted = False
        self.set_point_acknowledged = False
        self.goal_counts: Optional[int] = None  # profile position: the accepted target (unbounded)
        self.set_points_accepted = 0  # profile-position set-points taken (rising edges of bit 4)
        self._buffered_goal: Optional[int] = None
        self.error_register = 0
        self.error_history: list[int] = []
        self.counts = self.velocity_rpm = self.current_ma = self.demand_counts = 0
        self.averaged_current_ma = 0.0
        self.following_error = 0
        self.target_reached = True
        self._consumer_last_seen: Optional[float] = None
        self._consumer_faulted = False
        self._last_heartbeat_sent = -math.inf
        self._last_tick: Optional[float] = None
        # The MCD EPOS's quick stop is its fixed reaction (as option 2); the EPOS2's is set by 0x605A.
        self.machine = cia402.DriveStateMachine(
            self.settings.enable_delay_s,
            self.value(obj.QUICK_STOP_OPTION_CODE) if self.dictionary.has(obj.QUICK_STOP_OPTION_CODE) else 2)

    def _boot(self) -> None:
        """Boot-up message, then pre-operational (what an EPOS does at power-up and after a reset)."""
        self.node.nmt._state = obj.NMT_PRE_OPERATIONAL
        self._rebuild_pdos()
        self._send(obj.HEARTBEAT_COB_BASE + self.node_id, b"\x00")

    @property
    def nmt_state(self) -> int:
        return self.node.nmt._state

    def value(self, index: int, subindex: int = 0) -> int:
        """The current value of an object (live drive values, else what was written, else the default)."""
        live = self._live_value(index, subindex)
        if live is not None:
            return live
        return self.dictionary.decode(index, subindex, self.node.get_data(index, subindex))

    def _live_value(self, index: int, subindex: int) -> Optional[int]:
        if index == obj.STATUSWORD:
            return self.statusword()
        if index == obj.POSITION_ACTUAL:
            return to_int32(self.counts)
        if index == obj.POSITION_DEMAND:
            return to_int32(self.demand_counts)
        if index == obj.VELOCITY_ACTUAL:
            return self.velocity_rpm
        if index == obj.CURRENT_ACTUAL:
            return _clamp16(self.current_ma)
        if index == obj.CURRENT_ACTUAL_AVERAGED:
            return _clamp16(int(round(self.averaged_current_ma)))
        if index == obj.FOLLOWING_ERROR_ACTUAL:
            return _clamp16(self.following_error)
        if index == obj.MODES_OF_OPERATION_DISPLAY:
            return self.mode
        if index == obj.ERROR_REGISTER:
            return self.error_register
        if index == obj.ERROR_HISTORY:
            if subindex == 0:
                return len(self.error_history)
            return self.error_history[subindex - 1] if subindex <= len(self.error_history) else 0
        return None

    def statusword(self) -> int:
        word = self.machine.statusword()
        if self.nmt_state == obj.NMT_OPERATIONAL:
            word |= cia402.SW_REMOTE
        if self.machine.state is DriveState.OPERATION_ENABLED:
            if self.target_reached:
                word |= cia402.SW_TARGET_REACHED
            if self.mode == cia402.PROFILE_POSITION_MODE and self.set_point_acknowledged:
                word |= cia402.SW_SET_POINT_ACKNOWLEDGE
            if self.mode == cia402.PROFILE_VELOCITY_MODE and abs(self.velocity_rpm) < SPEED_ZERO_RPM:
                word |= cia402.SW_SPEED_ZERO
        return word

    # ================================================================= SDO
    def _on_sdo_read(self, index: int, subindex: int, od: object) -> Optional[int]:
        with self.lock:
            return self._live_value(index, subindex)

    def _on_sdo_write(self, index: int, subindex: int, od: object, data: bytes) -> None:
        """Runs after the LocalNode found the object, its write access and its size in the table."""
        with self.lock:
            entry = self.dictionary.object(index, subindex)
            value = self.dictionary.decode(index, subindex, data) if entry.numeric else 0
            self._check_write(index, subindex, value)
            self.node.data_store.setdefault(index, {})[subindex] = bytes(data)
            self._apply_write(index, subindex, value)

    def set_stored(self, index: int, subindex: int, value: int) -> None:
        """A value the drive holds in its memory, as a configuration tool (EPOS Studio) left it:
        the same checks as an SDO write (the table's limits; raises SdoAbortedError)."""
        self._on_sdo_write(index, subindex, None, self.dictionary.encode(index, subindex, value))

    def _check_write(self, index: int, subindex: int, value: int) -> None:
        entry = self.dictionary.object(index, subindex)
        if entry.low_limit is not None and value < entry.low_limit:
            raise SdoAbortedError(0x06090032)  # value of parameter written too low
        if entry.high_limit is not None and value > entry.high_limit:
            raise SdoAbortedError(0x06090031)  # value of parameter written too high
        if 0x1600 <= index <= 0x1603 or 0x1A00 <= index <= 0x1A03:
            communication = index - 0x200
            if not self.value(communication, 1) & obj.PDO_NOT_VALID:
                raise SdoAbortedError(0x08000022)  # mapping of a valid PDO: invalidate it first
            if subindex >= 1:
                mapped_index, mapped_sub, bits = obj.parse_mapping(value)
                if value and not self._mappable(mapped_index, mapped_sub, bits, rx=index < 0x1A00):
                    raise SdoAbortedError(0x06040041)  # object cannot be mapped
            elif value:
                bits = sum(obj.parse_mapping(self.value(index, sub))[2] for sub in range(1, value + 1))
                if bits > 64:
                    raise SdoAbortedError(0x06040042)  # mapped objects exceed the PDO length
        elif index == obj.ERROR_HISTORY and value != 0:
            raise SdoAbortedError(0x06090030)
        elif index == obj.MODES_OF_OPERATION and value not in cia402.MODE_NAMES:
            raise SdoAbortedError(0x06090030)
        elif index == obj.QUICK_STOP_OPTION_CODE and value not in (2, 6):
            raise SdoAbortedError(0x06090030)  # the options emulated: 2 (then disabled), 6 (then holding)

    def _mappable(self, index: int, subindex: int, bits: int, rx: bool) -> bool:
        """An object this drive maps into a PDO of that direction, with its own size."""
        if not self.dictionary.has(index, subindex):
            return False
        entry = self.dictionary.object(index, subindex)
        writable = "w" in entry.access
        return entry.mappable and entry.numeric and entry.bits == bits and (writable if rx else entry.access != "wo")

    def _apply_write(self, index: int, subindex: int, value: int) -> None:
        """A value written by SDO or RPDO (stored already)."""
        if index == obj.CONTROLWORD:
            self._controlword(value)
        elif index == obj.MODES_OF_OPERATION:
            if value != self.mode:
                self.mode = value
                self.goal_counts = self._buffered_goal = None
                if value == cia402.PROFILE_VELOCITY_MODE:
                    self._apply_velocity()
        elif index in (obj.TARGET_VELOCITY, obj.PROFILE_ACCELERATION, obj.PROFILE_DECELERATION):
            if self.mode == cia402.PROFILE_VELOCITY_MODE:
                self._apply_velocity()
        elif index == obj.ERROR_HISTORY:
            self.error_history.clear()
        elif index == obj.QUICK_STOP_OPTION_CODE:
            self.machine.quick_stop_option = value
        elif index == obj.CONSUMER_HEARTBEAT_TIME:
            self._consumer_last_seen, self._consumer_faulted = None, False
            self._subscribe_consumer()
        elif 0x1400 <= index <= 0x1403 or 0x1800 <= index <= 0x1803 or 0x1600 <= index <= 0x1603 \
                or 0x1A00 <= index <= 0x1A03:
            self._rebuild_pdos()

    # ================================================================= CiA 402
    def _controlword(self, word: int) -> None:
        previous_word, self.controlword = self.controlword, word
        transition = self.machine.controlword(word, self.clock())
        if transition.fault_reset:
            self.error_register = 0
            self._send(obj.EMCY_COB_BASE + self.node_id, obj.EmergencyMessage(0, 0, b"").to_frame())
        quick_stop = DriveState.QUICK_STOP_ACTIVE
        if self.machine.state is quick_stop and transition.previous is not quick_stop:
            self._queue_stop(self.value(obj.QUICK_STOP_DECELERATION))
        if self.machine.state is not DriveState.OPERATION_ENABLED:
            return
        halt = bool(word & cia402.CW_HALT)
        if halt != self.halted:
            self.halted = halt
            if halt:
                self._queue_stop(self.value(obj.PROFILE_DECELERATION))
            elif self.mode == cia402.PROFILE_VELOCITY_MODE:
                self._apply_velocity()
        if self.mode == cia402.PROFILE_POSITION_MODE:
            rising = bool(word & cia402.CW_NEW_SET_POINT) and not previous_word & cia402.CW_NEW_SET_POINT
            if rising:
                self._accept_set_point(word)
            elif not word & cia402.CW_NEW_SET_POINT:
                self.set_point_acknowledged = False
        elif self.mode == cia402.PROFILE_VELOCITY_MODE and transition.previous is not DriveState.OPERATION_ENABLED:
            self._apply_velocity()

    def _accept_set_point(self, word: int) -> None:
        target = self.value(obj.TARGET_POSITION)
        if word & cia402.CW_RELATIVE:  # relative to the previous target (where the drive is, if none)
            goal = (self.demand_counts if self.goal_counts is None else self.goal_counts) + target
        else:  # the absolute 32-bit target nearest to where the drive's counter is
            goal = self.demand_counts + int32_difference(target, to_int32(self.demand_counts))
        self.set_point_acknowledged = True
        self.set_points_accepted += 1
        if not word & cia402.CW_CHANGE_SET_IMMEDIATELY and not self.target_reached:
            self._buffered_goal = goal  # one-deep buffer: started when the current move ends
            return
        self._start_move(goal)

    def _start_move(self, goal_counts: int) -> None:
        self.goal_counts, self._buffered_goal, self.target_reached = goal_counts, None, False
        speed = rpm_to_rad_per_s(min(self.value(obj.PROFILE_VELOCITY), self.value(obj.MAX_PROFILE_VELOCITY)))
        acceleration, deceleration = self._profile()
        goal_angle = self.sense * (goal_counts - self.zero_counts) * RAD_PER_COUNT

        def move(drive: Drive) -> None:
            drive.set_profile(acceleration, deceleration)
            drive.move_to(goal_angle, speed)

        self._motion.append(move)

    def _apply_velocity(self) -> None:
        if self.machine.state is not DriveState.OPERATION_ENABLED or self.halted:
            return
        limit = self.value(obj.MAX_PROFILE_VELOCITY)
        rpm = max(-limit, min(limit, self.value(obj.TARGET_VELOCITY)))
        velocity = self.sense * rpm_to_rad_per_s(rpm)
        acceleration, deceleration = self._profile()
        self.target_reached = False
        self._motion.append(lambda drive: drive.command(0.0, velocity, acceleration, deceleration, True, False))

    def _profile(self) -> tuple[float, float]:
        return (rpm_per_s_to_rad_per_s2(self.value(obj.PROFILE_ACCELERATION)),
                rpm_per_s_to_rad_per_s2(self.value(obj.PROFILE_DECELERATION)))

    def _queue_stop(self, deceleration_rpm_per_s: int) -> None:
        deceleration = rpm_per_s_to_rad_per_s2(deceleration_rpm_per_s)
        self._motion.append(lambda drive: drive.command(0.0, 0.0, deceleration, deceleration, True, False))

    def inject_fault(self, code: int) -> None:
        """A drive fault: EMCY, error register, error history, fault reaction (quick stop), FAULT."""
        with self.lock:
            self.error_register |= obj.error_register_for(code)
            self.error_history = ([code] + self.error_history)[:5]
            self._send(obj.EMCY_COB_BASE + self.node_id,
                       obj.EmergencyMessage(code, self.error_register, b"").to_frame())
            was_powered = self.machine.power_on
            self.machine.fault()
            if was_powered:
                self._queue_stop(self.value(obj.QUICK_STOP_DECELERATION))

    # ================================================================= NMT, heartbeats
    def _on_nmt(self, can_id: int, data: bytes, timestamp: float) -> None:
        if self.silent or len(data) < 2 or data[1] not in (0, self.node_id):
            return
        command = data[0]
        with self.lock:
            if command == 0x81:  # reset node: application and communication back to the defaults
                self._reset_node()
            elif command == 0x82:  # reset communication
                for index in [index for index in self.node.data_store if 0x1000 <= index < 0x2000]:
                    del self.node.data_store[index]
                self._consumer_last_seen, self._consumer_faulted = None, False
                self._boot()

    def _reset_node(self) -> None:
        self.node.data_store.clear()
        self._unsubscribe_consumer()
        self._reset_application()
        self._boot()

    def reboot(self) -> None:
        """A power cycle (brown-out, a loose connector): the default dictionary, an encoder counting
        from 0 where the leg is, the motor unpowered, a boot-up frame, then pre-operational."""
        with self.lock:
            self.reboots += 1
            self.zero_counts = self._counts_from_zero_here()
            self._reset_node()

    def _unsubscribe_consumer(self) -> None:
        for cob, callback in self._consumer_subscriptions.items():
            self.network.unsubscribe(cob, callback)
        self._consumer_subscriptions = {}

    def _subscribe_consumer(self) -> None:
        self._unsubscribe_consumer()
        producer, _ = self._consumer()
        if producer:
            self._consumer_subscriptions[obj.HEARTBEAT_COB_BASE + producer] = self._on_consumed_heartbeat
            self.network.subscribe(obj.HEARTBEAT_COB_BASE + producer, self._on_consumed_heartbeat)

    def _consumer(self) -> tuple[int, float]:
        """(producer node id, timeout [s]) of the first active consumer entry (0, 0 when none)."""
        for subindex in (1, 2):
            value = self.value(obj.CONSUMER_HEARTBEAT_TIME, subindex)
            producer, milliseconds = (value >> 16) & 0x7F, value & 0xFFFF
            if producer and milliseconds:
                return producer, milliseconds * 1e-3
        return 0, 0.0

    def _on_consumed_heartbeat(self, can_id: int, data: bytes, timestamp: float) -> None:
        if not self.silent:
            with self.lock:
                self._consumer_last_seen = self.clock()
                self._consumer_faulted = False

    # ================================================================= PDOs
    def _rebuild_pdos(self) -> None:
        for cob, callback in self._rx_subscriptions.items():
            self.network.unsubscribe(cob, callback)
        self._rx_subscriptions, self._tx_pdos = {}, []
        for number in range(4):
            for communication in (0x1400 + number, 0x1800 + number):
                cob = self.value(communication, 1)
                count = self.value(communication + 0x200, 0)
                if cob & 0x80000000 or not count:
                    continue
                entries = tuple(obj.parse_mapping(self.value(communication + 0x200, sub))[:2]
                                for sub in range(1, count + 1))
                layout = "<" + "".join(self.dictionary.struct_code(*entry) for entry in entries)
                cob &= 0x7FF
                if communication < 0x1800:
                    callback = self._rpdo_handler(layout, entries)
                    self._rx_subscriptions[cob] = callback
                    self.network.subscribe(cob, callback)
                else:
                    self._tx_pdos.append((cob, self.value(communication, 2), layout, entries))

    def _rpdo_handler(self, layout: str, entries: tuple[tuple[int, int], ...]) -> Callable:
        size = struct.calcsize(layout)

        def on_rpdo(can_id: int, data: bytes, timestamp: float) -> None:
            if self.silent or self.nmt_state != obj.NMT_OPERATIONAL:
                return
            if len(data) < size:
                self.inject_fault(0x8210)  # PDO length error
                return
            values = struct.unpack_from(layout, data)
            with self.lock:
                ordered = sorted(zip(entries, values), key=lambda item: item[0] == (obj.CONTROLWORD, 0))
                for (index, subindex), value in ordered:
                    self.node.data_store.setdefault(index, {})[subindex] = self.dictionary.encode(index, subindex,
                                                                                                   value)
                    self._apply_write(index, subindex, value)

        return on_rpdo

    def on_sync(self) -> None:
        if self.silent or self.nmt_state != obj.NMT_OPERATIONAL:
            return
        self._sync_count += 1
        frames = []
        with self.lock:
            for cob, transmission_type, layout, entries in self._tx_pdos:
                if 1 <= transmission_type <= 240 and self._sync_count % transmission_type == 0:
                    frames.append((cob, struct.pack(layout, *(self.value(*entry) for entry in entries))))
        for cob, data in frames:
            self._send(cob, data)

    def _send(self, cob_id: int, data: bytes) -> None:
        if self.silent or (self.lost_frame_share and self._random.random() < self.lost_frame_share):
            return
        self.network.send_message(cob_id, data)

    # ================================================================= faults to inject
    def set_silent(self, silent: bool) -> None:
        """Off the bus (receives and sends nothing, SDO included) or back on it."""
        if silent == self.silent:
            return
        self.silent = silent
        if silent:
            self.network.unsubscribe(self.node.sdo.rx_cobid, self.node.sdo.on_request)
        else:
            self.network.subscribe(self.node.sdo.rx_cobid, self.node.sdo.on_request)

    # ================================================================= time
    def set_weak(self, factor: float) -> None:
        """Scale the motor's torque limits (1 = nominal): a weak or overloaded motor."""
        nominal = self._nominal_parameters
        self._parameters = replace(nominal, peak_torque=nominal.peak_torque * factor,
                                   continuous_torque=nominal.continuous_torque * factor)

    def tick(self, now: float) -> None:
        """Apply queued motion to the drive law and refresh the reported values."""
        drive = self.backend.drive(self.index)
        with self.lock:
            self.machine.tick(now)
            motion, self._motion = self._motion, []
        if self.machine.power_on:
            drive.enable(True)
        for request in motion:
            request(drive)
        if not self.machine.power_on:
            drive.enable(False)
        if drive.parameters is not self._parameters:
            drive.parameters = self._parameters
        angle, velocity, torque = self.backend.joint_state(self.index)
        with self.lock:
            self._refresh(now, drive, angle, velocity, torque)

    def tick_bus(self, now: float) -> None:
        """The drive's bus timers: its heartbeat, and its watch on the PC's heartbeat."""
        with self.lock:
            self._timers(now)

    def _refresh(self, now: float, drive: Drive, angle: float, velocity: float, torque: float) -> None:
        dt = 0.0 if self._last_tick is None else max(0.0, now - self._last_tick)
        self._last_tick = now
        self.counts = self.zero_counts + self.sense * int(round(angle / RAD_PER_COUNT))
        self.demand_counts = self.zero_counts + self.sense * int(round(drive.reference / RAD_PER_COUNT))
        self.velocity_rpm = self.sense * rad_per_s_to_rpm(velocity)
        self.current_ma = self.sense * leg_torque_to_milliamperes(torque)
        blend = 1.0 if self.settings.current_filter_s <= 0.0 else min(1.0, dt / self.settings.current_filter_s)
        self.averaged_current_ma += (self.current_ma - self.averaged_current_ma) * blend
        self.following_error = self.demand_counts - self.counts
        state = self.machine.state
        if state is DriveState.OPERATION_ENABLED:
            if self.mode == cia402.PROFILE_POSITION_MODE:
                self.target_reached = drive.position_mode and drive.holding
                if self.target_reached and self._buffered_goal is not None:
                    self._start_move(self._buffered_goal)
                if abs(self.following_error) > self.value(obj.MAX_FOLLOWING_ERROR):
                    self.inject_fault(0x8611)
            else:
                self.target_reached = drive.reference_velocity == drive.commanded_velocity
        if state in (DriveState.QUICK_STOP_ACTIVE, DriveState.FAULT_REACTION_ACTIVE) and \
                abs(drive.reference_velocity) < STOPPED_SPEED:
            self.machine.stopped()  # the next tick switches the power stage off

    def _timers(self, now: float) -> None:
        period_ms = self.value(obj.PRODUCER_HEARTBEAT_TIME)
        if period_ms and now - self._last_heartbeat_sent >= period_ms * 1e-3:
            self._last_heartbeat_sent = now
            self._send(obj.HEARTBEAT_COB_BASE + self.node_id, bytes([self.nmt_state]))
        producer, timeout = self._consumer()
        if producer and self._consumer_last_seen is not None and not self._consumer_faulted \
                and now - self._consumer_last_seen > timeout:
            self._consumer_faulted = True
            self.inject_fault(0x8130)  # the PC (or the bus) fell silent: stop by ourselves


def _clamp16(value: int) -> int:
    return max(-32768, min(32767, int(value)))


class EposEmulator:
    """The robot's six drives on one bus (the wiring says which node turns which leg)."""

    def __init__(self, network: canopen.Network, backend: MotionBackend, wiring: DriveWiring = DriveWiring(),
                 settings: EmulatorSettings = EmulatorSettings(), clock: Callable[[], float] = time.monotonic,
                 profile: DriveProfile = MCD_EPOS_60W) -> None:
        self.network, self.backend, self.wiring, self.clock = network, backend, wiring, clock
        self.drives = {node: EmulatedEpos(node, wiring.leg_of(node) - 1, wiring.sense(node), backend, network,
                                          settings, clock, profile)
                       for node in sorted(wiring.leg_nodes)}
        network.subscribe(obj.SYNC_COB_ID, self._on_sync)
        self._ticker: Optional[threading.Thread] = None
        self._running = False

    def _on_sync(self, can_id: int, data: bytes, timestamp: float) -> None:
        for drive in self.drives.values():
            drive.on_sync()

    def drive_of_leg(self, leg: int) -> EmulatedEpos:
        return self.drives[self.wiring.node_of(leg)]

    def tick(self, now: Optional[float] = None) -> None:
        """The drives' motion: call it from the thread that moves the backend, after each step."""
        now = self.clock() if now is None else now
        for drive in self.drives.values():
            drive.tick(now)

    def start_ticker(self, period: float = 0.001, advance: Optional[Callable[[float], None]] = None) -> None:
        """Run the drives' bus timers (heartbeats) every `period` on a thread of their own, and
        with `advance` (a MotorModel's) also move the backend and tick the motion there. A
        simulation that moves the backend itself calls tick() after its steps: its stalls (a
        rendered frame) then never silence the drives' heartbeats."""
        self._running = True

        def run() -> None:
            next_time = time.monotonic()
            while self._running:
                if advance is not None:
                    advance(period)
                    self.tick()
                now = self.clock()
                for drive in self.drives.values():
                    drive.tick_bus(now)
                next_time += period
                delay = next_time - time.monotonic()
                if delay > 0.0:
                    time.sleep(delay)
                elif delay < -0.1:
                    next_time = time.monotonic()

        self._ticker = threading.Thread(target=run, name="epos-emulator", daemon=True)
        self._ticker.start()

    def stop(self) -> None:
        self._running = False
        if self._ticker is not None:
            self._ticker.join(timeout=2.0)
            self._ticker = None
