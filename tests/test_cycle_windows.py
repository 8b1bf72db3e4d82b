"""Which gait cycles SimulatedRobot.whole_cycles measures: whole ones, walked without a break, the
first from standing left out (sim_records.uninterrupted_cycles), and which pattern_state messages
are entries at all (sim_records.StateChanges); no ROS."""

from __future__ import annotations

from clhero_gait_controller.patterns.tripod import PHASE_STATES, TripodState
from clhero_harness.sim_records import StateChanges, StateEntry, uninterrupted_cycles

FIRST, SECOND = TripodState.FIRST_PHASE, TripodState.SECOND_PHASE


def walking(pattern: str, start: float, cycles: int, period: float = 1.0) -> list[StateEntry]:
    """A pattern started at `start`: positioning, then `cycles` cycles of its two phases."""
    entries = [StateEntry(start, pattern, TripodState.POSITION_LEGS)]
    for cycle in range(cycles):
        entries += [StateEntry(start + 0.5 + cycle * period, pattern, FIRST),
                    StateEntry(start + 0.5 + (cycle + 0.5) * period, pattern, SECOND)]
    return entries


def window(entries: list[StateEntry], cycles: int = 1) -> tuple[float, float] | None:
    found = uninterrupted_cycles(entries, "turn", FIRST, PHASE_STATES, cycles)
    return None if found is None else (found[0].time, found[1].time)


def test_the_first_cycle_from_standing_is_left_out():
    assert window(walking("turn", 0.0, 3)) == (1.5, 2.5)
    assert window(walking("turn", 0.0, 4), cycles=2) == (1.5, 3.5)
    assert window(walking("turn", 0.0, 2)) is None  # one cycle after the first: its end not seen yet


def test_a_break_for_another_pattern_starts_the_count_again():
    # two cycles, the robot stood up on silence at 3.0, the turn started again at 5.0
    entries = walking("turn", 0.0, 2) + [StateEntry(3.0, "stand_up", 1)] + walking("turn", 5.0, 3)
    assert window(entries) == (6.5, 7.5)  # not the cycle from 1.5 across the break
    assert window(walking("turn", 0.0, 2) + [StateEntry(3.0, "stand_up", 1)]) is None
    # paused for another pattern and continued in its phases, without positioning again
    continued = walking("turn", 0.0, 2) + [StateEntry(2.2, "stand_up", 1)] + [
        StateEntry(3.0 + 0.5 * index, "turn", (FIRST, SECOND)[index % 2]) for index in range(5)]
    assert window(continued) == (4.0, 5.0)


def test_a_restart_of_the_same_pattern_starts_the_count_again():
    restarted = walking("turn", 0.0, 2) + walking("turn", 2.6, 2)
    assert window(restarted) is None
    assert window(restarted + [StateEntry(5.1, "turn", FIRST)]) == (4.1, 5.1)


def test_the_order_of_arrival_does_not_matter():
    entries = walking("turn", 0.0, 2) + [StateEntry(3.0, "stand_up", 1)] + walking("turn", 5.0, 3)
    assert window(list(reversed(entries))) == (6.5, 7.5)


def test_a_repeated_state_is_a_heartbeat_and_each_pattern_changes_on_its_own():
    changes = StateChanges()
    stream = [("turn", FIRST), ("turn", FIRST), ("walk", FIRST), ("turn", SECOND), ("walk", FIRST),
              ("turn", SECOND), ("turn", FIRST), ("walk", SECOND)]
    entries = [(pattern, state) for pattern, state in stream if changes.is_entry(pattern, state)]
    assert entries == [("turn", FIRST), ("walk", FIRST), ("turn", SECOND), ("turn", FIRST), ("walk", SECOND)]
