"""CiA 402 (clhero_hw_control/cia402.py) against the standard's tables (CiA 402-2, the device
control state machine; maxon's EPOS firmware specification for its statuswords and modes): every
controlword and statusword bit, every statusword decoded with the bits it ignores set too, and the
drive side's transition for every command in every state, with the command's don't-care bits set
and clear."""

from __future__ import annotations

import pytest

from clhero_hw_control import cia402
from clhero_hw_control.cia402 import EPOS_STATUSWORDS, DriveState, DriveStateMachine, decode_state

S = DriveState


def test_the_controlwords_and_statusword_bits_are_the_standards():
    assert (cia402.SHUTDOWN, cia402.SWITCH_ON, cia402.ENABLE_OPERATION, cia402.DISABLE_VOLTAGE,
            cia402.QUICK_STOP, cia402.FAULT_RESET) == (0x06, 0x07, 0x0F, 0x00, 0x02, 0x80)
    assert (cia402.CW_NEW_SET_POINT, cia402.CW_CHANGE_SET_IMMEDIATELY, cia402.CW_RELATIVE, cia402.CW_FAULT_RESET,
            cia402.CW_HALT) == (1 << 4, 1 << 5, 1 << 6, 1 << 7, 1 << 8)
    assert cia402.NEW_SET_POINT_BITS == 0x30
    bits = (cia402.SW_READY_TO_SWITCH_ON, cia402.SW_SWITCHED_ON, cia402.SW_OPERATION_ENABLED, cia402.SW_FAULT,
            cia402.SW_VOLTAGE_ENABLED, cia402.SW_QUICK_STOP, cia402.SW_SWITCH_ON_DISABLED)
    assert bits == tuple(1 << bit for bit in range(7))
    assert (cia402.SW_OFFSET_CURRENT_MEASURED, cia402.SW_REMOTE, cia402.SW_TARGET_REACHED,
            cia402.SW_SET_POINT_ACKNOWLEDGE, cia402.SW_SPEED_ZERO, cia402.SW_FOLLOWING_ERROR,
            cia402.SW_REFRESH_POWER_STAGE) == (1 << 8, 1 << 9, 1 << 10, 1 << 12, 1 << 12, 1 << 13, 1 << 14)
    assert (cia402.PROFILE_POSITION_MODE, cia402.PROFILE_VELOCITY_MODE, cia402.HOMING_MODE, cia402.POSITION_MODE,
            cia402.VELOCITY_MODE, cia402.CURRENT_MODE) == (1, 3, 6, -1, -2, -3)
    assert cia402.MODE_NAMES == {1: "profile position", 3: "profile velocity", 6: "homing", 7: "interpolated position",
                                 -1: "position", -2: "velocity", -3: "current", -5: "master encoder",
                                 -6: "step/direction"}


#: maxon's statuswords of each state (EPOS firmware specification, "Device Control"), bit 8 set.
EPOS_TABLE = {S.NOT_READY_TO_SWITCH_ON: 0x0100, S.SWITCH_ON_DISABLED: 0x0140, S.READY_TO_SWITCH_ON: 0x0121,
              S.SWITCHED_ON: 0x0123, S.OPERATION_ENABLED: 0x0137, S.QUICK_STOP_ACTIVE: 0x0117,
              S.FAULT_REACTION_ACTIVE: 0x011F, S.FAULT: 0x0108}
#: CiA 402's statusword coding (value under its mask) per state.
CODING = {S.NOT_READY_TO_SWITCH_ON: (0x4F, 0x00), S.SWITCH_ON_DISABLED: (0x4F, 0x40),
          S.READY_TO_SWITCH_ON: (0x6F, 0x21), S.SWITCHED_ON: (0x6F, 0x23), S.OPERATION_ENABLED: (0x6F, 0x27),
          S.QUICK_STOP_ACTIVE: (0x6F, 0x07), S.FAULT_REACTION_ACTIVE: (0x4F, 0x0F), S.FAULT: (0x4F, 0x08)}


def test_the_epos_statuswords_are_maxons_and_decode_to_their_states():
    assert EPOS_STATUSWORDS == EPOS_TABLE
    for state, word in EPOS_TABLE.items():
        assert decode_state(word) is state


@pytest.mark.parametrize("state", list(CODING), ids=lambda state: state.name)
def test_every_statusword_decodes_with_the_bits_its_state_ignores_set_or_clear(state):
    mask, value = CODING[state]
    ignored = [bit for bit in range(16) if not mask & (1 << bit)]
    for bit in ignored:
        assert decode_state(value | (1 << bit)) is state, f"{state.name} with bit {bit} set"
    assert decode_state(value | sum(1 << bit for bit in ignored)) is state
    for bit in range(7):  # each bit its state looks at, flipped: no longer this state (a word of no
        if mask & (1 << bit) and state is not S.NOT_READY_TO_SWITCH_ON:  # state reads as not ready)
            assert decode_state(value ^ (1 << bit)) is not state, f"{state.name} with bit {bit} flipped"


def test_a_statusword_of_no_state_reads_as_not_ready():
    assert decode_state(0x01) is S.NOT_READY_TO_SWITCH_ON  # ready to switch on without voltage/quick-stop bits
    assert decode_state(0x0B) is S.NOT_READY_TO_SWITCH_ON


#: CiA 402's command codings: (bits that matter, their value); bit 7 (fault reset) is 0 in each.
COMMANDS = {"shutdown": (0x87, 0x06), "switch on": (0x8F, 0x07), "disable voltage": (0x82, 0x00),
            "quick stop": (0x86, 0x02), "disable operation": (0x8F, 0x07), "enable operation": (0x8F, 0x0F)}
#: The transitions of CiA 402-2's state machine (numbers as in its figure), the EPOS's quick stop
#: option 2 (quick stop active -> switch on disabled once stopped; enable from it not allowed).
NEXT = {
    S.SWITCH_ON_DISABLED: {"shutdown": S.READY_TO_SWITCH_ON},  # 2
    S.READY_TO_SWITCH_ON: {"switch on": S.SWITCHED_ON, "disable operation": S.SWITCHED_ON,  # 3 (one coding)
                           "enable operation": S.OPERATION_ENABLED,  # 3 + 4
                           "disable voltage": S.SWITCH_ON_DISABLED, "quick stop": S.SWITCH_ON_DISABLED},  # 7
    S.SWITCHED_ON: {"enable operation": S.OPERATION_ENABLED, "shutdown": S.READY_TO_SWITCH_ON,  # 4, 6
                    "disable voltage": S.SWITCH_ON_DISABLED, "quick stop": S.SWITCH_ON_DISABLED},  # 10
    S.OPERATION_ENABLED: {"disable operation": S.SWITCHED_ON, "switch on": S.SWITCHED_ON,  # 5 (one coding)
                          "shutdown": S.READY_TO_SWITCH_ON,  # 8
                          "disable voltage": S.SWITCH_ON_DISABLED, "quick stop": S.QUICK_STOP_ACTIVE},  # 9, 11
    S.QUICK_STOP_ACTIVE: {"disable voltage": S.SWITCH_ON_DISABLED},  # 12
    S.FAULT: {},  # only a fault reset's rising edge leaves it (15)
    S.FAULT_REACTION_ACTIVE: {},  # it ends on its own (14)
    S.NOT_READY_TO_SWITCH_ON: {},
}


def _after(state: DriveState, word: int, quick_stop_option: int = 2) -> DriveState:
    machine = DriveStateMachine(enable_delay=0.01, quick_stop_option=quick_stop_option)
    machine.state = state
    machine.controlword(word, now=0.0)
    machine.tick(1.0)  # past the enabling delay
    return machine.state


def _codings(command: str) -> list[int]:
    """The command's word with its don't-care bits clear, each set alone, and all set."""
    mask, value = COMMANDS[command]
    free = [1 << bit for bit in range(16) if not mask & (1 << bit)]
    return [value] + [value | bit for bit in free] + [value | sum(free)]


@pytest.mark.parametrize("state", list(NEXT), ids=lambda state: state.name)
@pytest.mark.parametrize("command", list(COMMANDS))
def test_the_drive_takes_every_command_in_every_state_as_the_standard_says(state, command):
    expected = NEXT[state].get(command, state)
    for word in _codings(command):
        assert _after(state, word) is expected, f"{command} (0x{word:04X}) in {state.name}"


def test_enable_from_quick_stop_active_only_with_an_option_of_5_or_more():
    assert _after(S.QUICK_STOP_ACTIVE, 0x0F, quick_stop_option=2) is S.QUICK_STOP_ACTIVE
    assert _after(S.QUICK_STOP_ACTIVE, 0x0F, quick_stop_option=4) is S.QUICK_STOP_ACTIVE
    assert _after(S.QUICK_STOP_ACTIVE, 0x0F, quick_stop_option=5) is S.OPERATION_ENABLED  # 16
    assert _after(S.QUICK_STOP_ACTIVE, 0x0F, quick_stop_option=6) is S.OPERATION_ENABLED


@pytest.mark.parametrize("state", [S.FAULT, S.SWITCH_ON_DISABLED, S.OPERATION_ENABLED], ids=lambda s: s.name)
def test_a_fault_reset_acts_on_its_rising_edge_in_fault_only(state):
    machine = DriveStateMachine()
    machine.state = state
    machine.controlword(0x80, now=0.0)  # rising edge of bit 7
    assert machine.state is (S.SWITCH_ON_DISABLED if state is S.FAULT else state if state is not S.OPERATION_ENABLED
                             else S.SWITCH_ON_DISABLED)  # 0x80 is also "disable voltage" (bit 1 clear)
    held = DriveStateMachine()
    held.state = S.FAULT
    held.controlword(0x80, now=0.0)
    held.state = S.FAULT
    held.controlword(0x80, now=0.1)  # still high: no edge
    assert held.state is S.FAULT


def test_a_fault_reset_is_asked_for_after_any_word_without_bit_7():
    from clhero_hw_control.cia402 import FAULT_RESET, DISABLE_VOLTAGE, Goal, controlword_towards

    for previous in (0x0000, 0x0006, 0x010F, 0x0070):
        assert controlword_towards(S.FAULT, Goal.ENABLED, previous, reset_fault=True) == FAULT_RESET
    for previous in (0x0080, 0x0086, 0x0180):  # bit 7 still high: low first, for an edge
        assert controlword_towards(S.FAULT, Goal.ENABLED, previous, reset_fault=True) == DISABLE_VOLTAGE


def test_the_drive_sees_a_fault_resets_edge_after_any_word_without_bit_7():
    for previous in (0x0100, 0x010F, 0x0006):
        machine = DriveStateMachine()
        machine.controlword(previous, now=0.0)
        machine.state = S.FAULT
        transition = machine.controlword(0x0080, now=0.1)
        assert machine.state is S.SWITCH_ON_DISABLED and transition.fault_reset, hex(previous)
    assert not DriveStateMachine().controlword(0x0006, now=0.0).fault_reset  # a plain command resets nothing


def test_the_set_point_handshake_reads_only_its_own_bits():
    from clhero_hw_control.cia402 import NEW_SET_POINT_BITS, SetPointHandshake

    handshake = SetPointHandshake()
    handshake.request()
    assert handshake.bits(0x0437) == NEW_SET_POINT_BITS  # other bits set, no acknowledge: raise it
    assert handshake.bits(0x6437) == NEW_SET_POINT_BITS  # bits above the acknowledge's too
    handshake.sent(NEW_SET_POINT_BITS)
    assert handshake.bits(0x1437) == 0  # acknowledged among other bits: lower it
    handshake.sent(0x0020)  # a word with bit 5 but not bit 4: the set-point bit fell
    assert not handshake.raised
    handshake.request()
    handshake.reset()
    assert not handshake.pending and not handshake.raised


def test_the_drive_defaults_are_the_mcd_epos_and_enabling_takes_its_delay_at_any_time():
    machine = DriveStateMachine()
    assert machine.enable_delay == 0.01 and machine.quick_stop_option == 2
    machine.state = S.SWITCHED_ON
    machine.controlword(0x0F, now=10.0)
    assert machine.tick(10.005).state is S.SWITCHED_ON  # not before its delay, late in a run too
    assert machine.tick(10.0101).state is S.OPERATION_ENABLED


@pytest.mark.parametrize("word", [0x0007, 0x0006, 0x008F], ids=["switch on", "shutdown", "enable with bit 7"])
def test_enabling_is_abandoned_by_any_other_command_before_its_delay(word):
    machine = DriveStateMachine()
    machine.state = S.SWITCHED_ON
    machine.controlword(0x0F, now=0.0)
    machine.controlword(word, now=0.005)
    assert machine.tick(1.0).state is not S.OPERATION_ENABLED


def test_enable_operation_with_the_fault_reset_bit_is_no_enable():
    assert _after(S.SWITCHED_ON, 0x008F) is S.SWITCHED_ON and _after(S.READY_TO_SWITCH_ON, 0x0087) is S.READY_TO_SWITCH_ON


@pytest.mark.parametrize("option, after", [(2, S.SWITCH_ON_DISABLED), (4, S.SWITCH_ON_DISABLED),
                                           (5, S.QUICK_STOP_ACTIVE), (6, S.QUICK_STOP_ACTIVE)])
def test_a_quick_stop_ends_by_its_option_once_the_motor_stopped(option, after):
    machine = DriveStateMachine(quick_stop_option=option)
    machine.state = S.QUICK_STOP_ACTIVE
    assert machine.stopped().state is after


def test_the_motor_stopping_changes_nothing_outside_a_stop():
    for state in (S.OPERATION_ENABLED, S.SWITCHED_ON, S.FAULT):
        machine = DriveStateMachine(quick_stop_option=2)
        machine.state = state
        assert machine.stopped().state is state
    reacting = DriveStateMachine()
    reacting.state = S.FAULT_REACTION_ACTIVE
    assert reacting.stopped().state is S.FAULT


def test_a_quick_stop_is_held_while_active_and_from_a_drive_not_enabled_the_voltage_goes():
    from clhero_hw_control.cia402 import DISABLE_VOLTAGE, QUICK_STOP, Goal, controlword_towards

    assert controlword_towards(S.OPERATION_ENABLED, Goal.QUICK_STOP, 0x0F) == QUICK_STOP
    assert controlword_towards(S.QUICK_STOP_ACTIVE, Goal.QUICK_STOP, 0x02) == QUICK_STOP
    for state in (S.SWITCHED_ON, S.READY_TO_SWITCH_ON, S.SWITCH_ON_DISABLED):
        assert controlword_towards(state, Goal.QUICK_STOP, 0x06) == DISABLE_VOLTAGE
