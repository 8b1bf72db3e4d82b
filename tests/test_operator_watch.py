"""A walk ordered by an operator on another machine stops when that operator falls silent
(operator_watch + gait_manager; fake clocks, no ROS)."""

from __future__ import annotations

import pytest
from test_core_manager_gate import ARGS, FakeChain

from clhero_gait_controller.gait_manager import GaitManager
from clhero_gait_controller.operator_watch import FORGET_AFTER_TIMEOUTS, OperatorWatch
from clhero_gait_controller.response_codes import ControlAnswer

TIMEOUT_S = 1.0
TERMINAL, PAD = "control_terminal@station:1", "pad@station:2"


class Clock:
    def __init__(self) -> None:
        self.now = 50.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def robot():
    chain, clock = FakeChain(), Clock()
    manager = GaitManager(chain.set_active, chain.send, clock=lambda: 100.0,
                          operators=OperatorWatch(TIMEOUT_S), monotonic=clock)
    for name in ("walk", "turn"):
        assert manager.register(name, f"/{name}_node", [1, 2], ARGS).ok
    manager.chain, manager.time = chain, clock
    return manager


def advance(manager: GaitManager, seconds: float, beating: tuple[str, ...] = ()) -> bool:
    """Let time pass in 0.1 s checks, the given operators beating every 0.2 s; True if a check stopped."""
    stopped = False
    for tick in range(round(seconds / 0.1)):
        manager.time.now += 0.1
        if tick % 2 == 1:
            for operator in beating:
                manager.operator_heard(operator)
        stopped = manager.check_operator() or stopped
    return stopped


def test_the_watch_times_silence_at_its_edge():
    watch = OperatorWatch(TIMEOUT_S)
    assert watch.is_heard("", 0.0)  # the robot itself
    assert not watch.is_heard(TERMINAL, 0.0) and watch.silence(TERMINAL, 0.0) == float("inf")
    watch.heard(TERMINAL, 10.0)
    assert watch.is_heard(TERMINAL, 11.0) and not watch.is_heard(TERMINAL, 11.001)
    watch.tie(TERMINAL)
    assert watch.lost(11.0) is None and watch.lost(11.001) == TERMINAL
    watch.release()
    assert watch.lost(20.0) is None


def test_operators_long_silent_are_forgotten_but_not_the_walks_own():
    watch = OperatorWatch(TIMEOUT_S)
    watch.heard(TERMINAL, 0.0)
    watch.heard(PAD, 0.0)
    watch.tie(PAD)
    horizon = FORGET_AFTER_TIMEOUTS * TIMEOUT_S
    assert {name for name, _ in watch.heard_lately(horizon)} == {TERMINAL, PAD}
    assert [name for name, _ in watch.heard_lately(horizon + 0.1)] == [PAD]


def test_an_operator_not_heard_cannot_move_the_robot_but_can_always_stop_it(robot):
    answer = robot.handle("walk", "start", "", TERMINAL)
    assert answer.code == ControlAnswer.OPERATOR_NOT_HEARD and "nothing changed" in answer.message
    assert robot.active_pattern == "" and robot.chain.log == []
    assert robot.handle("walk", "start", "").ok  # the robot itself needs no heartbeat
    for order, args in (("update_args", "velocity: 2"), ("force_state", "1")):
        assert robot.handle("walk", order, args, TERMINAL).code == ControlAnswer.OPERATOR_NOT_HEARD
    assert robot.patterns["walk"].args.values["velocity"] == 1.0
    assert robot.handle("walk", "pause", "", TERMINAL).ok
    assert robot.handle("walk", "continue", "", TERMINAL).code == ControlAnswer.OPERATOR_NOT_HEARD
    assert robot.handle("walk", "stop", "", TERMINAL).ok and robot.active_pattern == ""


def test_the_walk_of_a_silent_operator_stops_once_within_one_check_of_the_timeout(robot):
    robot.operator_heard(TERMINAL)
    assert robot.handle("walk", "start", "", TERMINAL).ok
    assert robot.snapshot().walk_operator == TERMINAL
    assert not advance(robot, 5.0, beating=(TERMINAL,))  # heard: walks on
    assert robot.active_pattern == "walk"
    robot.chain.log.clear()
    assert not advance(robot, 0.9)  # silent 0.9 s: walks on (the edge itself: the watch's own test)
    assert robot.active_pattern == "walk"
    assert advance(robot, 0.2)  # 1.1 s silent: stopped
    assert robot.active_pattern == "" and robot.snapshot().walk_operator == ""
    assert robot.chain.log == [("stop", "walk", ""), ("ci", "")]
    assert f"operator {TERMINAL} not heard for 1." in robot.last_event and "legs halted" in robot.last_event
    assert not advance(robot, 2.0)  # once
    assert robot.chain.log == [("stop", "walk", ""), ("ci", "")]
    # the link returns: nothing moves until the operator orders again
    assert not advance(robot, 2.0, beating=(TERMINAL,))
    assert robot.active_pattern == "" and robot.chain.log == [("stop", "walk", ""), ("ci", "")]
    assert robot.handle("walk", "start", "", TERMINAL).ok and robot.active_pattern == "walk"


def test_the_walk_belongs_to_whoever_started_or_continued_it_last(robot):
    robot.operator_heard(TERMINAL)
    robot.operator_heard(PAD)
    assert robot.handle("walk", "start", "", TERMINAL).ok
    assert robot.handle("turn", "start", "", PAD).ok and robot.snapshot().walk_operator == PAD
    assert not advance(robot, 3.0, beating=(PAD,))  # the terminal's silence does not matter now
    assert robot.active_pattern == "turn"
    robot.operator_heard(TERMINAL)
    assert robot.handle("turn", "pause", "", PAD).ok and robot.handle("turn", "continue", "", TERMINAL).ok
    assert robot.snapshot().walk_operator == TERMINAL
    assert advance(robot, 1.2, beating=(PAD,)) and robot.active_pattern == ""
    # a walk the robot started itself (a navigation stack on board) is tied to nobody
    assert robot.handle("walk", "start", "").ok and robot.snapshot().walk_operator == ""
    assert not advance(robot, 5.0) and robot.active_pattern == "walk"
    robot.operator_heard(TERMINAL)
    assert robot.handle("walk", "update_args", "velocity: 2", TERMINAL).ok
    assert robot.snapshot().walk_operator == ""  # an update ties nothing
    assert not advance(robot, 3.0) and robot.active_pattern == "walk"


def test_an_operator_is_forgotten_after_exactly_the_horizon_and_silence_is_never_negative():
    from clhero_gait_controller.operator_watch import FORGET_AFTER_TIMEOUTS

    watch = OperatorWatch(0.5)
    horizon = FORGET_AFTER_TIMEOUTS * 0.5
    watch.heard("pad", 0.0)
    watch.heard("terminal", 0.0)
    watch.tie("".join(["term", "inal"]))  # the same name as another string object (from a message)
    assert [name for name, _ in watch.heard_lately(horizon)] == ["pad", "terminal"]  # at the horizon: kept
    assert [name for name, _ in watch.heard_lately(horizon + 0.001)] == ["terminal"]  # past it: forgotten
    watch.release()
    assert watch.heard_lately(horizon + 0.001) == []  # untied, the walk's operator goes too
    watch.heard("pad", 10.0)
    assert watch.silence("pad", 9.0) == 0.0  # a clock read before the heartbeat: no negative silence
    assert watch.heard_lately(9.5) == [("pad", 0.0)]
    assert watch.silence("nobody", 10.0) == float("inf")
