"""The CiA 402 drive state machine as the EPOS drives implement it: both sides, no I/O.

Master side (hw_control_interface): `decode_state` reads a statusword, `controlword_towards`
says which controlword moves a drive one transition closer to where the master wants it
(operation enabled, quick stop, disabled), fault reset included (a rising edge of controlword
bit 7, so a word with bit 7 clear comes first), and `SetPointHandshake` handles profile
position's edge-triggered new-set-point bit (controlword bit 4, acknowledged by statusword bit 12:
the bit must fall again before the next set-point, or the drive ignores it).

Drive side (epos_emulator): `DriveStateMachine` takes controlwords and faults and gives the
statusword an EPOS shows (docs/design-notes.md §8 lists the values).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Optional


class DriveState(enum.Enum):
    NOT_READY_TO_SWITCH_ON = "not ready to switch on"
    SWITCH_ON_DISABLED = "switch on disabled"
    READY_TO_SWITCH_ON = "ready to switch on"
    SWITCHED_ON = "switched on"
    OPERATION_ENABLED = "operation enabled"
    QUICK_STOP_ACTIVE = "quick stop active"
    FAULT_REACTION_ACTIVE = "fault reaction active"
    FAULT = "fault"


class Goal(enum.Enum):
    """Where the master wants a drive."""

    ENABLED = "enabled"  # operation enabled (faults are reset on the way)
    QUICK_STOP = "quick stop"  # decelerate on the quick-stop ramp
    DISABLED = "disabled"  # power stage off


# Controlwords (0x6040).
SHUTDOWN = 0x0006
SWITCH_ON = 0x0007
ENABLE_OPERATION = 0x000F
DISABLE_VOLTAGE = 0x0000
QUICK_STOP = 0x0002
FAULT_RESET = 0x0080
CW_NEW_SET_POINT = 0x0010
CW_CHANGE_SET_IMMEDIATELY = 0x0020
CW_RELATIVE = 0x0040
CW_FAULT_RESET = 0x0080
CW_HALT = 0x0100
#: A new set-point, taken at once (profile position: bits 4 and 5).
NEW_SET_POINT_BITS = CW_NEW_SET_POINT | CW_CHANGE_SET_IMMEDIATELY

# Statusword bits (0x6041).
SW_READY_TO_SWITCH_ON = 0x0001
SW_SWITCHED_ON = 0x0002
SW_OPERATION_ENABLED = 0x0004
SW_FAULT = 0x0008
SW_VOLTAGE_ENABLED = 0x0010
SW_QUICK_STOP = 0x0020  # 0 = quick stop active
SW_SWITCH_ON_DISABLED = 0x0040
SW_OFFSET_CURRENT_MEASURED = 0x0100  # maxon
SW_REMOTE = 0x0200  # NMT operational
SW_TARGET_REACHED = 0x0400
SW_SET_POINT_ACKNOWLEDGE = 0x1000  # profile position
SW_SPEED_ZERO = 0x1000  # profile velocity
SW_FOLLOWING_ERROR = 0x2000
SW_REFRESH_POWER_STAGE = 0x4000  # maxon: the transient while enabling

#: The EPOS statusword of each state (bit 8 set, as a real EPOS shows it), before the mode bits.
EPOS_STATUSWORDS = {
    DriveState.NOT_READY_TO_SWITCH_ON: 0x0100,
    DriveState.SWITCH_ON_DISABLED: 0x0140,
    DriveState.READY_TO_SWITCH_ON: 0x0121,
    DriveState.SWITCHED_ON: 0x0123,
    DriveState.OPERATION_ENABLED: 0x0137,
    DriveState.QUICK_STOP_ACTIVE: 0x0117,
    DriveState.FAULT_REACTION_ACTIVE: 0x011F,
    DriveState.FAULT: 0x0108,
}

# Modes of operation (0x6060).
PROFILE_POSITION_MODE = 1
PROFILE_VELOCITY_MODE = 3
HOMING_MODE = 6
POSITION_MODE = -1  # maxon
VELOCITY_MODE = -2  # maxon
CURRENT_MODE = -3  # maxon
MODE_NAMES = {1: "profile position", 3: "profile velocity", 6: "homing", 7: "interpolated position",
              -1: "position", -2: "velocity", -3: "current", -5: "master encoder", -6: "step/direction"}


def decode_state(statusword: int) -> DriveState:
    """The CiA 402 state of a statusword (generic masks; the maxon transients read as switched on)."""
    if statusword & 0x4F == 0x08:
        return DriveState.FAULT
    if statusword & 0x4F == 0x0F:
        return DriveState.FAULT_REACTION_ACTIVE
    if statusword & 0x4F == 0x40:
        return DriveState.SWITCH_ON_DISABLED
    low = statusword & 0x6F
    if low == 0x21:
        return DriveState.READY_TO_SWITCH_ON
    if low == 0x23:
        return DriveState.SWITCHED_ON
    if low == 0x27:
        return DriveState.OPERATION_ENABLED
    if low == 0x07:
        return DriveState.QUICK_STOP_ACTIVE
    return DriveState.NOT_READY_TO_SWITCH_ON  # its own coding (x0xx 0000) and any word of no state


def controlword_towards(state: DriveState, goal: Goal, previous_controlword: int,
                        mode_bits: int = 0, reset_fault: bool = False) -> int:
    """The controlword that takes a drive in `state` one transition towards `goal`.

    mode_bits are or-ed into the enable-operation word (profile position's set-point bits, halt).
    A faulted drive stays faulted unless `reset_fault` (a fault is cleared on purpose, never on
    the way): by a rising edge of bit 7, so when the previous word already had bit 7 set, a word
    without it comes first.
    """
    if goal is Goal.DISABLED:
        return DISABLE_VOLTAGE
    if state is DriveState.FAULT:
        if goal is not Goal.ENABLED or not reset_fault:
            return DISABLE_VOLTAGE
        return DISABLE_VOLTAGE if previous_controlword & CW_FAULT_RESET else FAULT_RESET
    if state in (DriveState.FAULT_REACTION_ACTIVE, DriveState.NOT_READY_TO_SWITCH_ON):
        return DISABLE_VOLTAGE  # nothing to do but wait
    if goal is Goal.QUICK_STOP:
        return QUICK_STOP if state is DriveState.OPERATION_ENABLED else (
            QUICK_STOP if state is DriveState.QUICK_STOP_ACTIVE else DISABLE_VOLTAGE)
    if state is DriveState.SWITCH_ON_DISABLED:
        return SHUTDOWN
    if state is DriveState.READY_TO_SWITCH_ON:
        return SWITCH_ON
    return ENABLE_OPERATION | mode_bits  # switched on, enabled, or back from quick stop active


class SetPointHandshake:
    """Profile position's new-set-point bit, one drive (edge-triggered: docs/design-notes.md §8).

    `request()` asks for a new set-point; `bits(statusword)` says what controlword bit 4 is to be
    this cycle (raised for a pending set-point, held until the drive acknowledges with statusword
    bit 12, then lowered; raised again only for the next set-point once the acknowledge has
    fallen) without changing anything; `sent(bits)` records a frame that did leave: a frame that
    could not be sent changes nothing, and the next cycle asks again.
    """

    def __init__(self) -> None:
        self.pending = False
        self.raised = False

    def request(self) -> None:
        self.pending = True

    def bits(self, statusword: int) -> int:
        acknowledged = bool(statusword & SW_SET_POINT_ACKNOWLEDGE)
        if self.raised:
            return 0 if acknowledged else NEW_SET_POINT_BITS  # taken: lower the bit
        return NEW_SET_POINT_BITS if self.pending and not acknowledged else 0

    def sent(self, bits: int) -> None:
        if not bits & CW_NEW_SET_POINT:
            self.raised = False
        elif not self.raised:  # a rising edge: it carries the pending set-point
            self.raised, self.pending = True, False
        # (a bit held high is no new edge: a set-point requested meanwhile stays pending)

    def reset(self) -> None:
        self.pending = self.raised = False


@dataclass
class Transition:
    """What a controlword or a fault did to a drive (for the emulator's side effects)."""

    previous: DriveState
    state: DriveState
    fault_reset: bool = False


class DriveStateMachine:
    """The drive's side of CiA 402, with EPOS statuswords.

    `enable_delay` models the EPOS's power-stage refresh and offset-current measurement
    between switched on and operation enabled (a few ms: the master must poll, not assume).
    `quick_stop_option` 2: after a quick stop the drive ends in switch on disabled (power off;
    the MCD EPOS's fixed reaction); 6: it stays in quick stop active, holding, until enabled or
    disabled (the EPOS2 with 0x605A = 6).
    """

    def __init__(self, enable_delay: float = 0.01, quick_stop_option: int = 2) -> None:
        self.state = DriveState.SWITCH_ON_DISABLED
        self.enable_delay = enable_delay
        self.quick_stop_option = quick_stop_option
        self._last_controlword = 0
        self._enabling_since: Optional[float] = None

    @property
    def power_on(self) -> bool:
        """The motor is driven (enabled, stopping on the quick-stop ramp, or reacting to a fault)."""
        return self.state in (DriveState.OPERATION_ENABLED, DriveState.QUICK_STOP_ACTIVE,
                              DriveState.FAULT_REACTION_ACTIVE)

    def controlword(self, word: int, now: float) -> Transition:
        previous, state = self.state, self.state
        rising_fault_reset = bool(word & CW_FAULT_RESET) and not self._last_controlword & CW_FAULT_RESET
        self._last_controlword = word
        command = word & 0x8F
        if state is DriveState.FAULT:
            if rising_fault_reset:
                self.state = DriveState.SWITCH_ON_DISABLED
            return Transition(previous, self.state, rising_fault_reset)
        if state in (DriveState.FAULT_REACTION_ACTIVE, DriveState.NOT_READY_TO_SWITCH_ON):
            return Transition(previous, state)
        if word & 0x02 == 0:  # disable voltage
            self.state = DriveState.SWITCH_ON_DISABLED
        elif word & 0x06 == 0x02:  # quick stop
            self.state = (DriveState.QUICK_STOP_ACTIVE if state in (DriveState.OPERATION_ENABLED,
                                                                   DriveState.QUICK_STOP_ACTIVE)
                          else DriveState.SWITCH_ON_DISABLED)
        elif word & 0x87 == 0x06:  # shutdown
            if state is not DriveState.QUICK_STOP_ACTIVE:
                self.state = DriveState.READY_TO_SWITCH_ON
        elif command == 0x07:  # switch on / disable operation
            if state in (DriveState.READY_TO_SWITCH_ON, DriveState.OPERATION_ENABLED):
                self.state = DriveState.SWITCHED_ON
        elif command == 0x0F:  # (switch on +) enable operation
            if state in (DriveState.READY_TO_SWITCH_ON, DriveState.SWITCHED_ON):
                self.state = DriveState.SWITCHED_ON
                if self._enabling_since is None:
                    self._enabling_since = now
            elif state is DriveState.QUICK_STOP_ACTIVE and self.quick_stop_option >= 5:
                self.state = DriveState.OPERATION_ENABLED
        if self.state is not DriveState.SWITCHED_ON or command != 0x0F:
            self._enabling_since = None
        self.tick(now)
        return Transition(previous, self.state)

    def tick(self, now: float) -> Transition:
        """Time-driven transitions: the end of enabling."""
        previous = self.state
        if self._enabling_since is not None and now - self._enabling_since >= self.enable_delay:
            self._enabling_since = None
            self.state = DriveState.OPERATION_ENABLED
        return Transition(previous, self.state)

    def fault(self) -> Transition:
        """A fault: the drive reacts (stops) before it settles in FAULT (`fault_reaction_done`)."""
        previous = self.state
        self._enabling_since = None
        if self.state is not DriveState.FAULT:
            self.state = (DriveState.FAULT_REACTION_ACTIVE if self.power_on else DriveState.FAULT)
        return Transition(previous, self.state)

    def stopped(self) -> Transition:
        """The motor came to rest: ends a fault reaction or (option 2) a quick stop."""
        previous = self.state
        if self.state is DriveState.FAULT_REACTION_ACTIVE:
            self.state = DriveState.FAULT
        elif self.state is DriveState.QUICK_STOP_ACTIVE and self.quick_stop_option < 5:
            self.state = DriveState.SWITCH_ON_DISABLED
        return Transition(previous, self.state)

    def statusword(self) -> int:
        word = EPOS_STATUSWORDS[self.state]
        if self._enabling_since is not None:
            word |= SW_REFRESH_POWER_STAGE
        return word
