"""One emulated EPOS drive (MCD EPOS 60 W or EPOS2) on a python-can bus, speaking real CANopen frames (no ROS).

One concept: one drive as the bus sees it; its dictionary, NMT state, SDO server, PDO engine and
CiA 402 state machine are one state that every frame reads and changes, so they stay one class.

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
import threading
import time
from dataclasses import dataclass, replace
from typing import Callable, Optional

import canopen
from canopen.sdo import SdoAbortedError

from clhero_core.drive_law import Drive

from . import cia402
from . import epos_objects as obj
from .cia402 import DriveState
from .drive_profiles import MCD_EPOS_60W, DriveProfile
from .emulated_comms import EmulatedPdos, HeartbeatConsumer, check_mapping_write, is_mapping_object, is_pdo_object
from .epos_units import (RAD_PER_COUNT, int32_difference, leg_torque_to_milliamperes, rad_per_s_to_rpm,
    rpm_per_s_to_rad_per_s2, rpm_to_rad_per_s, to_int32)
from .motor_model import MotionBackend

#: Serial number of the robot's node 1 (0x1018:4, read back from it); the emulator numbers the
#: others after it.
NODE_1_SERIAL_NUMBER = 0x60002998


def emulated_serial_number(node_id: int) -> int:
    return NODE_1_SERIAL_NUMBER + node_id - 1


#: Below this leg speed a drive counts as stopped [rad/s] (the end of a quick stop or fault reaction).
STOPPED_SPEED = 1e-3
#: Statusword bit 12 in profile velocity mode (speed = 0) below this motor speed [rpm].
SPEED_ZERO_RPM = 10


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
        self.pdos = EmulatedPdos(self)
        self.heartbeat_consumer = HeartbeatConsumer(self)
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
        self.heartbeat_consumer.forget()
        self._last_heartbeat_sent = -math.inf
        self._last_tick: Optional[float] = None
        # The MCD EPOS's quick stop is its fixed reaction (as option 2); the EPOS2's is set by 0x605A.
        self.machine = cia402.DriveStateMachine(
            self.settings.enable_delay_s,
            self.value(obj.QUICK_STOP_OPTION_CODE) if self.dictionary.has(obj.QUICK_STOP_OPTION_CODE) else 2)

    def _boot(self) -> None:
        """Boot-up message, then pre-operational (what an EPOS does at power-up and after a reset)."""
        self.node.nmt._state = obj.NMT_PRE_OPERATIONAL
        self.pdos.rebuild()
        self.send(obj.HEARTBEAT_COB_BASE + self.node_id, b"\x00")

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
            self.apply_write(index, subindex, value)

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
        if is_mapping_object(index):
            check_mapping_write(self.dictionary, self.value, index, subindex, value)
        elif index == obj.ERROR_HISTORY and value != 0:
            raise SdoAbortedError(0x06090030)
        elif index == obj.MODES_OF_OPERATION and value not in cia402.MODE_NAMES:
            raise SdoAbortedError(0x06090030)
        elif index == obj.QUICK_STOP_OPTION_CODE and value not in (2, 6):
            raise SdoAbortedError(0x06090030)  # the options emulated: 2 (then disabled), 6 (then holding)

    def apply_write(self, index: int, subindex: int, value: int) -> None:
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
            self.heartbeat_consumer.restart()
        elif is_pdo_object(index):
            self.pdos.rebuild()

    # ================================================================= CiA 402
    def _controlword(self, word: int) -> None:
        previous_word, self.controlword = self.controlword, word
        transition = self.machine.controlword(word, self.clock())
        if transition.fault_reset:
            self.error_register = 0
            self.send(obj.EMCY_COB_BASE + self.node_id, obj.EmergencyMessage(0, 0, b"").to_frame())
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
            self.send(obj.EMCY_COB_BASE + self.node_id,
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
                self.heartbeat_consumer.forget()
                self._boot()

    def _reset_node(self) -> None:
        self.node.data_store.clear()
        self.heartbeat_consumer.unsubscribe()
        self._reset_application()
        self._boot()

    def reboot(self) -> None:
        """A power cycle (brown-out, a loose connector): the default dictionary, an encoder counting
        from 0 where the leg is, the motor unpowered, a boot-up frame, then pre-operational."""
        with self.lock:
            self.reboots += 1
            self.zero_counts = self._counts_from_zero_here()
            self._reset_node()

    def on_sync(self) -> None:
        self.pdos.on_sync()

    def send(self, cob_id: int, data: bytes) -> None:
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
            self.send(obj.HEARTBEAT_COB_BASE + self.node_id, bytes([self.nmt_state]))
        if self.heartbeat_consumer.timed_out(now):
            self.inject_fault(0x8130)  # the PC (or the bus) fell silent: stop by ourselves


def _clamp16(value: int) -> int:
    return max(-32768, min(32767, int(value)))
