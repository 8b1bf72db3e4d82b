"""The leg command tables (clhero_core.leg_commands), plain Python: the library's defaults, the halt,
reading and writing messages, sizes, identities, flags, merging, and every refusal naming the leg
and the value that broke its limit (each at exactly its limit and just past it)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from clhero_core.leg_commands import (DEFAULT_ACCELERATION, DEFAULT_VELOCITY, MAX_LEG_ACCELERATION, CommandLimits,
    LegCommandSet, latched_limit_violation, normalised, validate_command)
from clhero_core.robot_geometry import MAX_LEG_VELOCITY

FIELDS = LegCommandSet.FIELDS


def one_leg(index: int, **values) -> LegCommandSet:
    """A table commanding only the leg at `index` (velocity 1 unless given)."""
    table = LegCommandSet()
    table.set_leg(index, position_command=values.get("position_command", False), pos=values.get("pos", 0.0),
                  vel=values.get("vel", 1.0), acel=values.get("acel", 10.0), decel=values.get("decel", 10.0),
                  new_acel_profile=values.get("new_acel_profile", True))
    return table


def test_the_librarys_defaults_are_the_thesis():
    assert DEFAULT_VELOCITY == pytest.approx(2.0 * math.pi) and DEFAULT_ACCELERATION == 1200.0
    assert MAX_LEG_ACCELERATION == 5000.0
    assert CommandLimits() == CommandLimits(max_velocity=MAX_LEG_VELOCITY, max_acceleration=5000.0)


def test_a_halt_commands_every_leg_to_zero_with_or_without_the_default_profile():
    halt = LegCommandSet.halt()
    assert halt.new_command == [True] * 6 and halt.vel == [0.0] * 6 and halt.new_acel_profile == [False] * 6
    assert LegCommandSet.halt(default_profile=True).new_acel_profile == [True] * 6
    assert halt.position_command == [False] * 6 and halt.acel == [0.0] * 6


def test_messages_are_read_and_written_array_by_array():
    request = SimpleNamespace(pos=[0.5] * 6, vel=[1, 2, 3, 4, 5, 6], acel=[10] * 6, decel=[20] * 6,
                              new_acel_profile=[1, 0, 1, 0, 1, 0], position_command=[0] * 6, new_command=[1] * 5 + [0])
    table = LegCommandSet.from_message(request)
    assert table.vel == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0] and all(isinstance(v, float) for v in table.vel)
    assert table.new_acel_profile == [True, False] * 3 and all(isinstance(v, bool) for v in table.new_acel_profile)
    assert table.new_command == [True] * 5 + [False]
    legs_command = SimpleNamespace(**{name: getattr(request, name) for name in FIELDS if name != "new_command"})
    assert LegCommandSet.from_message(legs_command).new_command == [True] * 6  # a LegCommand commands every leg
    short = LegCommandSet.from_message(SimpleNamespace(**{**vars(request), "vel": [1.0] * 5}))
    assert short.size_problem() == "vel has 5 elements, 6 expected"  # sizes kept as sent
    assert LegCommandSet.from_message(SimpleNamespace(**{**vars(request), "acel": [1.0] * 7})).size_problem() == \
        "acel has 7 elements, 6 expected"
    assert table.size_problem() == ""
    written = table.fill_message(SimpleNamespace(pos=None, vel=None))  # only the arrays the message has
    assert written.vel == table.vel and written.pos == table.pos and not hasattr(written, "acel")
    assert written.vel is not table.vel  # a copy: the message does not alias the table


def test_identities_leave_out_only_the_one_shot_profile_flag():
    table = one_leg(2, vel=2.0)
    resent = table.copy()
    resent.new_acel_profile = [False] * 6
    assert table.command_identity() == resent.command_identity() and table.leg_identity(2) == resent.leg_identity(2)
    for name in FIELDS:
        if name == "new_acel_profile":
            continue
        changed = table.copy()
        value = getattr(changed, name)[2]
        getattr(changed, name)[2] = (not value) if isinstance(value, bool) else value + 1.0
        assert changed.command_identity() != table.command_identity(), name
        assert changed.leg_identity(2) != table.leg_identity(2) and changed.leg_identity(3) == table.leg_identity(3)
    assert len(table.leg_identity(0)) == len(FIELDS) - 1


def test_set_leg_flags_one_leg_and_drops_an_unflagged_profile():
    table = one_leg(4, vel=-3.0, acel=50.0, decel=60.0, new_acel_profile=False)
    assert table.new_command == [False] * 4 + [True, False] and table.vel[4] == -3.0
    assert table.acel[4] == 0.0 and table.decel[4] == 0.0  # no new profile: the drive keeps its own
    flagged = one_leg(4, acel=50.0, decel=60.0)
    assert flagged.acel[4] == 50.0 and flagged.decel[4] == 60.0 and not flagged.is_empty and LegCommandSet().is_empty


def test_discard_sent_and_merge_work_leg_by_leg():
    buffer = one_leg(0, vel=1.0)
    buffer.merge(one_leg(1, vel=2.0))
    sent = buffer.copy()
    buffer.merge(one_leg(1, vel=2.5))  # newer for leg 2 after it was sent
    buffer.discard_sent(sent)
    assert buffer.new_command == [False, True, False, False, False, False] and buffer.vel[1] == 2.5
    untouched = LegCommandSet()
    untouched.merge(one_leg(5, vel=4.0))
    assert untouched.vel == [0.0] * 5 + [4.0] and untouched.new_command == [False] * 5 + [True]
    assert normalised(one_leg(0, pos=-0.5, position_command=True)).pos[0] == pytest.approx(2.0 * math.pi - 0.5)


@pytest.mark.parametrize("index", [0, 5])
def test_every_refusal_names_the_leg_and_sits_exactly_at_its_limit(index):
    limits = CommandLimits(max_velocity=10.0, max_acceleration=100.0)
    leg = index + 1
    assert validate_command(one_leg(index, vel=10.0), limits) == ""
    assert validate_command(one_leg(index, vel=-10.0), limits) == ""
    assert validate_command(one_leg(index, vel=-10.001), limits) == \
        f"leg {leg}: |vel| 10.001 rad/s exceeds the limit 10.0 rad/s"
    assert validate_command(one_leg(index, position_command=True, vel=0.0), limits) == \
        f"leg {leg}: a position command needs a nonzero velocity (its sign is the turning sense)"
    assert validate_command(one_leg(index, position_command=True, pos=2.0 * math.pi), limits) == ""
    assert validate_command(one_leg(index, position_command=True, pos=-2.0 * math.pi - 0.001), limits) == \
        f"leg {leg}: pos -6.284 rad is outside [-2*pi, 2*pi]"
    assert validate_command(one_leg(index, acel=100.0, decel=100.0), limits) == ""
    assert validate_command(one_leg(index, acel=100.001), limits) == \
        f"leg {leg}: acel 100.001 rad/s^2 is outside (0, 100.0] rad/s^2"
    assert validate_command(one_leg(index, decel=0.0), limits) == f"leg {leg}: decel 0.000 rad/s^2 is outside (0, 100.0] rad/s^2"
    assert validate_command(one_leg(index, acel=0.0, new_acel_profile=False), limits) == ""  # no profile: not checked
    nan = one_leg(index)
    nan.pos[index] = math.nan
    assert validate_command(nan, limits) == f"pos[{index}] (leg {leg}) is not finite: nan"
    assert validate_command(LegCommandSet(), limits) == "no leg is flagged in new_command"
    unflagged = one_leg(index)
    unflagged.vel[(index + 1) % 6] = 1e9  # a leg not flagged is not judged
    assert validate_command(unflagged, limits) == ""


@pytest.mark.parametrize("index", [0, 5])
def test_a_latched_table_breaks_a_lowered_limit_only_where_it_moves_beyond_it(index):
    limits = CommandLimits(max_velocity=2.0, max_acceleration=80.0)
    leg = index + 1
    assert latched_limit_violation(one_leg(index, vel=2.0, acel=80.0, decel=80.0), limits) == ""
    assert latched_limit_violation(one_leg(index, vel=-2.001), limits) == \
        f"leg {leg}: |vel| 2.001 rad/s exceeds the limit 2.0 rad/s"
    assert latched_limit_violation(one_leg(index, vel=1.0, acel=80.001), limits) == \
        f"leg {leg}: acel 80.001 rad/s^2 exceeds the limit 80.0 rad/s^2"
    assert latched_limit_violation(one_leg(index, vel=1.0, decel=80.001), limits) == \
        f"leg {leg}: decel 80.001 rad/s^2 exceeds the limit 80.0 rad/s^2"
    assert latched_limit_violation(one_leg(index, vel=0.0, acel=500.0), limits) == ""  # standing: its profile is idle


def test_set_leg_takes_its_values_by_name_only():
    with pytest.raises(TypeError):  # a swapped pos and vel cannot pass by position
        LegCommandSet().set_leg(0, False, 0.0, 1.0, 10.0, 10.0, True)


def test_discard_sent_keeps_a_newer_smaller_command_and_drops_an_equal_one_of_other_objects():
    table, sent = one_leg(2, vel=1.0), one_leg(2, vel=2.0)  # newer and slower than what went out
    table.discard_sent(sent)
    assert table.new_command[2]  # every value at most the sent one's is not the same command
    table, sent = one_leg(2, vel=1.5, pos=0.25), one_leg(2, vel=1.5, pos=0.25)
    table.vel[2], table.pos[2] = float("1.5"), float("0.25")  # equal values held by other objects
    assert table.vel[2] is not sent.vel[2] and table.pos[2] is not sent.pos[2]
    table.discard_sent(sent)
    assert not table.new_command[2]  # equal is equal, whatever object holds it


def test_a_position_command_turns_either_way_and_the_smallest_profile_is_accepted():
    assert validate_command(one_leg(1, position_command=True, pos=1.0, vel=-1.0), CommandLimits()) == ""
    assert validate_command(one_leg(1, position_command=True, pos=1.0, vel=1.0), CommandLimits()) == ""
    assert validate_command(one_leg(1, acel=0.5, decel=1e-9), CommandLimits()) == ""  # just inside (0, max]


def test_a_latched_table_turning_backwards_breaks_a_lowered_acceleration_limit():
    table = one_leg(4, vel=-1.0, acel=100.0, decel=100.0)
    assert "leg 5: acel 100.000" in latched_limit_violation(table, CommandLimits(max_acceleration=50.0))
    assert latched_limit_violation(table, CommandLimits(max_acceleration=100.0)) == ""
