"""The gait controller chain with real rclpy nodes (in-process executors, real DDS)."""

from __future__ import annotations

import math
import time

import pytest
from chain_helpers import Chain, leg_request, wait_until
from rclpy.parameter import Parameter

from clhero_core.angles import signed_difference
from clhero_core.robot_geometry import ALL_LEGS
from clhero_core.ros.messages import stamp_seconds
from clhero_core.ros.qos import ORDER_QOS, STATE_QOS
from clhero_core.ros.services import call_blocking
from clhero_core.ros.topics import (LEGS_STATE, LEGS_STATE_COM, LEG_COMMAND_REQUEST, PATTERN_STATE,
    REGISTER_GAIT_PATTERN)
from clhero_gait_controller.clhero_robot import ClheroRobot
from clhero_gait_controller.fsm import PatternStatus
from clhero_gait_controller.pattern_args import ArgSpec
from clhero_gait_controller.patterns import check_mode
from clhero_gait_controller.patterns.common import move_and_wait
from clhero_msgs.msg import ArgDeclaration, LegState, PatternState
from clhero_msgs.srv import GaitPatternControl, LegCommandRequest, RegisterGaitPattern

Answer = GaitPatternControl.Response


def make_check_mode(context) -> ClheroRobot:
    robot = ClheroRobot(check_mode.PATTERN_NAME, args=check_mode.ARGS, context=context)
    robot.attach_state(1, check_mode.state_1, initial=True)
    robot.attach_state(2, check_mode.state_2)
    robot.buffer_commands(True)
    return robot


def make_spinner(context, name: str, velocity: float) -> ClheroRobot:
    """A pattern that turns every leg at a velocity that identifies it."""
    robot = ClheroRobot(name, args=[ArgSpec("gain", "float", 1.0, 0.0, 2.0)], context=context)

    def state_1(r: ClheroRobot) -> None:
        for _ in r.state_loop(rate_hz=50.0):
            r.set_leg_velocity(ALL_LEGS, velocity)

    robot.attach_state(1, state_1, initial=True)
    return robot


def start_spinning(chain: Chain, context, velocity: float, name: str = "spinner") -> None:
    """A spinner registered, started, and every leg turning at its velocity."""
    chain.add_patterns(make_spinner(context, name, velocity))
    assert chain.commander.wait_for_patterns([name], 15.0)
    assert chain.commander.start(name).ok
    assert wait_until(lambda: chain.recorder.last_state().vel.tolist() == [velocity] * 6, 5.0)


@pytest.fixture
def chain(ros_context):
    chain = Chain(ros_context)
    yield chain
    chain.close()


def positions(chain: Chain) -> list[float]:
    state = chain.recorder.last_state()
    return list(state.pos) if state else []


def test_registration_works_whatever_starts_first(ros_context):
    chain = Chain(ros_context, with_manager=False)
    try:
        robot = make_check_mode(ros_context)
        chain.add_patterns(robot)
        time.sleep(1.0)  # the pattern retries while the manager is absent
        assert not robot.registered
        chain.start_manager()
        assert chain.commander.wait_for_patterns(["check_mode"], timeout=15.0)
        info = chain.commander.status().patterns[0]
        assert info.node_name == "/check_mode" and list(info.state_ids) == [1, 2]
        assert info.args[0].name == "velocity" and info.args[0].unit == "rad/s"
    finally:
        chain.close()


def test_check_mode_cycle_with_pause_continue_and_stop(chain, ros_context):
    chain.add_patterns(make_check_mode(ros_context))
    commander = chain.commander
    assert commander.wait_for_patterns(["check_mode"], 15.0)
    assert commander.start("check_mode", "velocity: 4.0").ok
    # state 1: every leg forward to 90 deg, then state 2
    assert commander.wait_for_status(lambda s: s.active_state == 2, 10.0)
    # state 1 ends when every leg is within 2 deg of 90 deg; state 2 has just begun to turn them
    # backwards (at most 50 ms at 4 rad/s by now)
    assert all(-math.radians(2.0) - 4.0 * 0.05 <= signed_difference(p, math.pi / 2) <= math.radians(2.0)
               for p in positions(chain))
    result = commander.pause("check_mode")
    assert result.ok, result.message
    assert commander.wait_for_status(lambda s: s.paused, 5.0)
    time.sleep(0.3)
    frozen = positions(chain)
    time.sleep(0.5)
    assert positions(chain) == pytest.approx(frozen, abs=1e-6)  # pause holds the legs
    assert chain.recorder.last_state().vel == pytest.approx([0.0] * 6)
    assert commander.status().active_state == 2
    assert commander.resume("check_mode").ok
    # state 2 goes backwards to 270 deg: the legs pass below 80 deg, never above 100 deg on the way
    assert wait_until(lambda: all(math.radians(10) < p < math.radians(80) for p in positions(chain)), 5.0)
    assert all(v < 0.0 for v in chain.recorder.last_state().vel)  # turning backwards
    assert commander.wait_for_status(lambda s: s.active_state == 1, 10.0)
    assert commander.stop("check_mode").ok
    status = commander.wait_for_status(lambda s: s.active_pattern == "", 5.0)
    assert status is not None and "halted" in status.last_event
    time.sleep(0.3)
    assert chain.recorder.last_state().vel == pytest.approx([0.0] * 6)
    assert chain.recorder.commands[-1][1].vel.tolist() == [0.0] * 6


def test_every_order_answers_its_codes(chain, ros_context):
    chain.add_patterns(make_check_mode(ros_context), make_spinner(ros_context, "spinner", 1.0))
    c = chain.commander
    assert c.wait_for_patterns(["check_mode", "spinner"], 15.0)
    assert c.order("check_mode", "jump").code == Answer.UNKNOWN_ORDER
    assert c.order("check_mode", "").code == Answer.UNKNOWN_ORDER
    assert c.start("nobody").code == Answer.NOT_REGISTERED
    assert c.start("").code == Answer.NOT_REGISTERED
    assert c.pause("check_mode").code == Answer.NOT_ACTIVE_PATTERN
    assert c.start("check_mode", "velocity: x").code == Answer.INVALID_ARG_VALUE
    assert c.start("check_mode").ok
    assert c.resume("check_mode").code == Answer.INVALID_IN_CURRENT_STATE
    assert c.stop("spinner").code == Answer.NOT_ACTIVE_PATTERN
    assert c.force_state("check_mode", 5).code == Answer.UNKNOWN_STATE
    assert c.force_state("check_mode", "x").code == Answer.UNKNOWN_STATE
    assert c.update_args("check_mode", "velocity: 1e400").code == Answer.INVALID_ARG_VALUE
    assert c.update_args("check_mode", "velocity: 50").code == Answer.ARG_OUT_OF_RANGE
    assert c.update_args("check_mode", "colour: red").code == Answer.UNKNOWN_ARG
    assert c.update_args("check_mode", ",,,").code == Answer.INVALID_ARGS_SYNTAX
    assert c.update_args("check_mode", "\x00\xff" * 100).code == Answer.INVALID_ARGS_SYNTAX
    assert c.update_args("check_mode", "velocity: 2.5").ok
    status = c.wait_for_status(lambda s: "velocity: 2.5" in s.patterns[0].current_args, 5.0)
    assert status is not None
    # force_state (debug) really moves the FSM
    assert c.wait_for_status(lambda s: s.active_state in (1, 2), 5.0)
    assert c.force_state("check_mode", 2).ok
    assert c.wait_for_status(lambda s: s.active_state == 2, 5.0)
    assert c.pause("check_mode").ok
    assert c.pause("check_mode").code == Answer.INVALID_IN_CURRENT_STATE
    # start of another pattern stops the previous one first
    assert c.start("spinner").ok
    status = c.wait_for_status(lambda s: s.active_pattern == "spinner" and s.active_state == 1, 5.0)
    assert status is not None and not status.paused
    robots = {robot.pattern_name: robot for runner in chain.runners for robot in runner.robots}
    assert wait_until(lambda: robots["check_mode"].status() == PatternStatus.STOPPED, 5.0)
    assert wait_until(lambda: chain.recorder.last_state().vel.tolist() == [1.0] * 6, 5.0)
    assert c.stop("spinner").ok
    assert c.stop("spinner").code == Answer.NOT_ACTIVE_PATTERN


def test_emergency_stop_halts_and_refuses_until_released(chain, ros_context):
    start_spinning(chain, ros_context, 2.0)
    c = chain.commander
    ok, message = c.set_emergency_stop(True)
    assert ok and "engaged" in message
    engaged_at = time.monotonic()
    time.sleep(0.5)
    assert chain.recorder.last_state().vel.tolist() == [0.0] * 6
    assert all(m.vel.tolist() == [0.0] * 6 for m in chain.recorder.commands_since(engaged_at + 0.05))
    client = chain.commander.node.create_client(LegCommandRequest, LEG_COMMAND_REQUEST)
    assert client.wait_for_service(timeout_sec=5.0)
    request = leg_request("spinner", vel=[1.0] * 6)
    assert call_blocking(client, request, 5.0).ans == LegCommandRequest.Response.EMERGENCY_STOP
    assert c.set_emergency_stop(False)[0]
    assert wait_until(lambda: chain.recorder.last_state().vel.tolist() == [2.0] * 6, 5.0)


def test_a_registration_asked_again_keeps_its_first_answer_and_the_order_sent_meanwhile(chain, ros_context):
    """A pattern whose registration answer was lost asks again (the same instance_id): it is
    answered with the first registration's last order id, so a start sent in between is still
    its own; a new life of the node (another id) hears that everything until now was earlier."""
    chain.add_patterns(make_spinner(ros_context, "spinner", 1.0))
    c = chain.commander
    assert c.wait_for_patterns(["spinner"], 15.0)
    register = c.node.create_client(RegisterGaitPattern, REGISTER_GAIT_PATTERN)
    assert register.wait_for_service(timeout_sec=5.0)

    def registration(instance_id: str) -> RegisterGaitPattern.Response:
        return call_blocking(register, RegisterGaitPattern.Request(pattern_name="lost_answer", node_name="/lost",
                                                                   state_ids=[1], instance_id=instance_id), 5.0)

    first = registration("life-1")
    assert first.ans == RegisterGaitPattern.Response.SUCCESS
    assert c.start("spinner").ok and c.stop("spinner").ok  # orders after the registration
    again = registration("life-1")
    assert again.ans == RegisterGaitPattern.Response.SUCCESS and again.last_order_id == first.last_order_id
    restarted = registration("life-2")
    assert restarted.last_order_id >= first.last_order_id + 2


def test_malformed_inputs_get_codes_and_nothing_dies(chain, ros_context):
    chain.add_patterns(make_spinner(ros_context, "spinner", 1.0))
    c = chain.commander
    assert c.wait_for_patterns(["spinner"], 15.0)
    node = c.node
    register = node.create_client(RegisterGaitPattern, REGISTER_GAIT_PATTERN)
    command = node.create_client(LegCommandRequest, LEG_COMMAND_REQUEST)
    assert register.wait_for_service(timeout_sec=5.0) and command.wait_for_service(timeout_sec=5.0)

    def reg(**fields):
        return call_blocking(register, RegisterGaitPattern.Request(**fields), 5.0).ans

    R = RegisterGaitPattern.Response
    assert reg(pattern_name="", node_name="/x") == R.INVALID_NAME
    assert reg(pattern_name="a b", node_name="/x") == R.INVALID_NAME
    assert reg(pattern_name="spinner", node_name="/impostor") == R.DUPLICATE_NAME
    assert reg(pattern_name="p", node_name="/x", state_ids=[-3]) == R.INVALID_DECLARATION
    assert reg(pattern_name="p", node_name="/x",
               args=[ArgDeclaration(name="v", type="float", default_value="nan", min_value=0.0, max_value=1.0)]) \
        == R.INVALID_DECLARATION
    assert reg(pattern_name="p", node_name="/x",
               args=[ArgDeclaration(name="v", type="quaternion", default_value="1")]) == R.INVALID_DECLARATION

    assert c.start("spinner").ok
    assert wait_until(lambda: chain.recorder.last_state().vel.tolist() == [1.0] * 6, 5.0)
    C = LegCommandRequest.Response
    for fields in ({"vel": [math.nan] * 6}, {"vel": [math.inf] + [0.0] * 5}, {"vel": [1e30] * 6},
                   {"pos": [1e300] * 6, "position_command": [True] * 6, "vel": [1.0] * 6},
                   {"acel": [-1.0] * 6, "new_acel_profile": [True] * 6, "vel": [1.0] * 6},
                   {"new_command": [False] * 6, "vel": [1.0] * 6}):
        request = leg_request("spinner", **fields)
        response = call_blocking(command, request, 5.0)
        assert response.ans == C.INVALID_COMMAND and response.message
    rogue = leg_request("rogue", vel=[5.0] * 6)
    assert call_blocking(command, rogue, 5.0).ans == C.NOT_ACTIVE_PATTERN
    # a legs_state with wrong array sizes is dropped: the patterns never receive it
    relayed: list[LegState] = []
    node.create_subscription(LegState, LEGS_STATE_COM, relayed.append, STATE_QOS)
    assert wait_until(lambda: len(relayed) > 5, 5.0)  # the ideal legs' states do arrive
    bad_state = node.create_publisher(LegState, LEGS_STATE, STATE_QOS)
    assert wait_until(lambda: bad_state.get_subscription_count() > 0, 5.0)
    bad_states = [LegState(pos=[1.0] * 3, vel=[0.0] * 6, torq=[0.0] * 6), LegState(pos=[1.0] * 6, vel=[0.0] * 6),
                  LegState(pos=[1.0] * 6, vel=[0.0] * 7, torq=[0.0] * 6),
                  LegState(pos=[1.0] * 6, vel=[0.0] * 6, torq=[0.0] * 6, current=[0.5] * 2)]
    for index in range(40):
        bad = bad_states[index % len(bad_states)]
        bad.header.stamp.sec = 2_000_000_000  # far after every real state: the relay would not thin it
        bad_state.publish(bad)
        time.sleep(0.01)
    time.sleep(0.3)
    assert relayed and all(len(m.pos) == len(m.vel) == len(m.torq) == 6 and len(m.current) in (0, 6)
                           for m in relayed)
    assert all(m.header.stamp.sec != 2_000_000_000 for m in relayed)
    # everything still answers and the legs still do what the active pattern says
    assert all(m.vel.tolist() in ([1.0] * 6, [0.0] * 6) for _, m in chain.recorder.commands)
    assert c.update_args("spinner", "gain: 2").ok
    assert chain.recorder.last_state().vel.tolist() == [1.0] * 6
    # arrays of any size but six are refused whole, and nothing of them reaches legs_command
    before = len(chain.recorder.commands)
    for size in (0, 1, 5, 7, 100):
        for field in ("vel", "pos", "new_command", "position_command", "acel"):
            value = [True] if field in ("new_command", "position_command") else [3.0]
            request = leg_request("spinner", vel=[3.0] * 6)
            setattr(request, field, value * size)
            response = call_blocking(command, request, 5.0)
            assert response is not None, f"{field} of size {size}: no answer"
            assert response.ans == C.INVALID_COMMAND, (field, size, response.message)
            assert f"{field} has {size} elements" in response.message
    time.sleep(0.3)
    assert all(m.vel.tolist() != [3.0] * 6 and len(m.vel) == 6 for _, m in chain.recorder.commands[before:])
    assert call_blocking(command, leg_request("spinner", vel=[1.0] * 6), 5.0).ans == C.ACCEPTED
    assert c.stop("spinner").ok


def test_a_silent_active_pattern_gets_the_legs_halted(chain, ros_context):
    robot = make_spinner(ros_context, "spinner", 1.5)
    runner = chain.add_patterns(robot)
    c = chain.commander
    assert c.wait_for_patterns(["spinner"], 15.0)
    assert c.start("spinner").ok
    assert wait_until(lambda: chain.recorder.last_state().vel.tolist() == [1.5] * 6, 5.0)
    heard: list[float] = []  # stamps of the spinner's heartbeats (wall clock, as the command interface's)
    c.node.create_subscription(PatternState, PATTERN_STATE,
                               lambda m: heard.append(stamp_seconds(m.header.stamp))
                               if m.pattern_name == "spinner" else None, ORDER_QOS)
    assert wait_until(lambda: len(heard) >= 2, 5.0)
    silent_since = time.monotonic()
    runner.stop()  # the pattern node goes away: no heartbeat, no command
    silent_wall = time.time()  # nothing of the pattern's is sent after this
    assert wait_until(lambda: chain.recorder.last_state().vel.tolist() == [0.0] * 6, 5.0)
    halt = next(m for stamp, m in list(chain.recorder.commands) if stamp >= silent_since and not m.source_pattern)
    halt_stamp = stamp_seconds(halt.header.stamp)
    # 0.5 s after the last thing heard (a heartbeat, or one of its 50 Hz commands, which can come up
    # to a heartbeat period later), checked at 50 Hz: no earlier than 0.5 s after the last
    # heartbeat, no later than 0.5 s + one check (+ scheduling) after the pattern went away.
    assert halt_stamp - max(heard) >= 0.5 - 0.001, halt_stamp - max(heard)
    assert halt_stamp - silent_wall < 0.5 + 0.02 + 0.08, halt_stamp - silent_wall
    status = c.wait_for_status(lambda s: "spinner" not in s.registered_patterns, 15.0)
    assert status is not None and status.active_pattern == "" and "disappeared" in status.last_event


def test_library_reports_missing_state_and_keeps_refused_commands(ros_context):
    from clhero_gait_controller.clhero_robot import LegStateUnavailable
    from chain_helpers import Spinner

    robot = make_spinner(ros_context, "lonely", 1.0)
    spinner = Spinner([robot.node])
    chain = None
    try:
        with pytest.raises(LegStateUnavailable):
            robot.leg_state(timeout=0.2)
        robot.buffer_commands(True)
        robot.set_leg_velocity([1, 2], 0.5)
        robot.set_leg_position(3, -math.pi / 2, velocity=-1.0)
        with pytest.raises(ValueError):
            robot.set_leg_velocity(7, 1.0)
        with pytest.raises(ValueError):
            robot.set_leg_velocity(1, math.nan)
        pending = robot.pending_commands()
        assert pending.new_command == [True, True, True, False, False, False]
        assert pending.pos[2] == pytest.approx(3 * math.pi / 2)  # wrapped to [0, 2*pi)
        chain = Chain(ros_context)  # a command interface with no active pattern
        assert wait_until(lambda: robot._command_client.service_is_ready(), 10.0)
        assert robot.send_commands() is False  # refused: not the active pattern
        assert robot.pending_commands().new_command == pending.new_command  # kept, not dropped
        robot.clear_commands()
        assert robot.pending_commands().is_empty and robot.send_commands() is False
        assert len(robot.leg_positions()) == 6  # the ideal legs now stream a state
    finally:
        spinner.stop()
        robot.node.destroy_node()
        if chain is not None:
            chain.close()


def test_patterns_register_again_with_a_restarted_manager(chain, ros_context):
    chain.add_patterns(make_spinner(ros_context, "spinner", 1.0))
    c = chain.commander
    assert c.wait_for_patterns(["spinner"], 15.0)
    chain.manager_spinner.stop()
    chain.manager.destroy_node()
    restarted_at = time.time()
    chain.start_manager()  # a fresh, empty registry
    assert chain.manager._manager.patterns == {}
    # Only the new manager publishes after restarted_at: the pattern registered with it again.
    assert c.wait_for_status(lambda s: stamp_seconds(s.header.stamp) > restarted_at
                             and "spinner" in s.registered_patterns, 15.0)
    assert c.start("spinner").ok
    assert wait_until(lambda: chain.recorder.last_state().vel.tolist() == [1.0] * 6, 5.0)


def make_slow_mover(context, give_up_after_s: float) -> ClheroRobot:
    """State 1 sends leg 1 half a turn at 0.05 rad/s (a minute's move) and waits for it, giving up
    after give_up_after_s; state 2 holds."""
    robot = ClheroRobot("slow_mover", args=[ArgSpec("gain", "float", 1.0, 0.0, 2.0)], context=context)
    robot.attach_state(1, lambda r: move_and_wait(r, {1: (math.pi, 0.05)}, math.radians(2.0), next_state=2,
                                                  give_up_after_s=give_up_after_s), initial=True)
    robot.attach_state(2, lambda r: move_and_wait(r, {}, math.radians(2.0), next_state=None))
    robot.buffer_commands(True)
    return robot


@pytest.mark.parametrize("give_up_after_s", [0.6, math.inf])
def test_a_state_waiting_for_a_leg_gives_up_after_its_time(chain, ros_context, give_up_after_s):
    robot = make_slow_mover(ros_context, give_up_after_s)
    chain.add_patterns(robot)
    assert chain.commander.wait_for_patterns(["slow_mover"], 15.0)
    assert chain.commander.start("slow_mover").ok
    started = time.monotonic()
    if math.isfinite(give_up_after_s):  # the leg is nowhere near pi when the state ends
        assert chain.commander.wait_for_status(lambda s: s.active_state == 2, 5.0)
        assert give_up_after_s - 0.3 <= time.monotonic() - started <= give_up_after_s + 1.5
        assert positions(chain)[0] < 0.2
    else:  # twice the finite case's time and more: it does not give up
        time.sleep(1.3)
        assert chain.commander.status().active_state == 1


def test_a_pattern_that_joins_again_hears_the_order_history_and_acts_only_on_newer_orders(chain, ros_context):
    """The interface keeps its last orders for late joiners (a subscription that matched after an
    order went out still gets it); a pattern registering again must not act on those of its name
    from before its registration: the old spinner's start is in the history when the new one joins."""
    first = chain.add_patterns(make_spinner(ros_context, "spinner", 1.0))
    c = chain.commander
    assert c.wait_for_patterns(["spinner"], 15.0)
    assert c.start("spinner").ok
    assert wait_until(lambda: chain.recorder.last_state().vel.tolist() == [1.0] * 6, 5.0)
    first.stop()  # the pattern's process dies: no stop order was sent
    assert c.wait_for_status(lambda s: "spinner" not in s.registered_patterns, 15.0)
    again = make_spinner(ros_context, "spinner", 2.0)
    chain.add_patterns(again)
    assert c.wait_for_patterns(["spinner"], 15.0)
    assert wait_until(lambda: again.registered, 5.0)
    time.sleep(1.0)
    assert again.status() == PatternStatus.STOPPED  # the old start, heard from the history, is not for it
    assert c.start("spinner").ok  # a new order is
    assert wait_until(lambda: chain.recorder.last_state().vel.tolist() == [2.0] * 6, 5.0)


def test_in_lockstep_an_order_held_until_the_registration_is_answered_holds_its_tick(ros_context):
    """An order of a pattern whose registration answer is late (lost, and asked again) is held until
    the answer; while held it is not acknowledged as received, so the tick it was decided on waits
    for it and it acts at the next tick, on every run. Orders of other patterns count at once."""
    from clhero_msgs.msg import PatternCommand

    tick_ns = 10_000_000
    robot = ClheroRobot("walker", context=ros_context, parameter_overrides=[Parameter("lockstep", value=True)])
    robot.attach_state(1, lambda r: None, initial=True)

    def order(pattern: str, order_id: int) -> PatternCommand:
        return PatternCommand(pattern_name=pattern, order=PatternCommand.ORDER_START, order_id=order_id,
                              act_after_ns=tick_ns)

    try:
        robot.leg_state_cache.ticks.on_leg_state(tick_ns)
        robot._on_order(order("other", 3))
        assert robot._orders_taken() == 3
        robot._on_order(order("walker", 4))  # the registration not answered yet: held
        robot._on_order(order("other", 5))
        assert robot._orders_taken() == 3  # the tick waits for order 4
        robot._on_registered(2)  # the answer: orders after id 2 are this registration's own
        assert robot._orders_taken() == 5
        assert len(robot._orders) == 1  # waiting for the next tick, not done at once
        assert robot._engine.status == PatternStatus.STOPPED
    finally:
        robot.node.destroy_node()


def test_a_registration_unanswered_is_asked_again_after_1_then_2_then_4_then_5_s():
    from itertools import islice

    from clhero_gait_controller.pattern_registration import registration_answer_timeouts

    assert list(islice(registration_answer_timeouts(), 6)) == [1.0, 2.0, 4.0, 5.0, 5.0, 5.0]
