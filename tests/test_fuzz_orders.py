"""Property test: under 500+ random orders from several clients, at most one pattern ever drives
the legs, and no command of a non-active pattern reaches legs_command."""

from __future__ import annotations

import random
import threading

import pytest
import rclpy
from chain_helpers import Chain, Spinner, leg_request, wait_until

from clhero_core.robot_geometry import ALL_LEGS
from clhero_core.ros.services import call_blocking
from clhero_core.ros.topics import LEG_COMMAND_REQUEST
from clhero_gait_controller.clhero_robot import ClheroRobot
from clhero_gait_controller.commander import GaitCommander
from clhero_gait_controller.pattern_args import ArgSpec
from clhero_gait_controller.response_codes import ControlAnswer, Order
from clhero_msgs.srv import LegCommandRequest

#: Each pattern turns the legs at a velocity that identifies it in the legs_command stream.
SIGNATURES = {"alpha": 0.5, "beta": 1.0, "gamma": 1.5}
#: A rogue client sends requests in the name of every pattern (and of unregistered names), each
#: name with its own velocity: a request naming the active pattern is legitimately accepted (the
#: gate cannot tell who calls; SROS2 can), a request naming any other pattern must never get through.
ROGUE_SIGNATURES = {"alpha": 9.5, "beta": 9.75, "gamma": 10.0, "ghost": 10.25, "": 10.5}
CLIENTS = 3
ORDERS_PER_CLIENT = 180


def make_pattern(context, name: str) -> ClheroRobot:
    robot = ClheroRobot(name, args=[ArgSpec("gain", "float", 1.0, 0.0, 2.0)], context=context)
    velocity = SIGNATURES[name]

    def state_1(r: ClheroRobot) -> None:
        for _ in r.state_loop(rate_hz=100.0):
            r.set_leg_velocity(ALL_LEGS, velocity)

    def state_2(r: ClheroRobot) -> None:
        r.set_leg_position(ALL_LEGS, 1.0, velocity=velocity)
        for _ in r.state_loop(rate_hz=100.0):
            r.transition(1)

    robot.attach_state(1, state_1, initial=True)
    robot.attach_state(2, state_2)
    return robot


@pytest.mark.slow  # 540 orders and a flood: seconds, out of the edit-test loop
def test_random_orders_never_let_two_patterns_drive_the_legs(ros_context):
    chain = Chain(ros_context)
    try:
        chain.add_patterns(*(make_pattern(ros_context, name) for name in SIGNATURES))
        assert chain.commander.wait_for_patterns(SIGNATURES, 20.0)
        started: set[str] = set()
        answers: list[tuple[str, str, str, int, str]] = []
        lock = threading.Lock()
        stop_rogue = threading.Event()

        def client(seed: int) -> None:
            rng = random.Random(seed)
            commander = GaitCommander(f"fuzz_client_{seed}", context=ros_context)
            try:
                for _ in range(ORDERS_PER_CLIENT):
                    pattern = rng.choice([*SIGNATURES, *SIGNATURES, "ghost", ""])
                    order = rng.choice([*Order.ALL, *Order.ALL, "bogus", "START"])
                    args = rng.choice(["", "gain: 1.5", "gain: 7", "gain: x", "gain:", "1", "2", "0", "9"])
                    result = commander.order(pattern, order, args)
                    with lock:
                        answers.append((pattern, order, args, result.code, result.message))
                        if order == Order.START and result.ok:
                            started.add(pattern)
            finally:
                commander.close()

        def rogue() -> None:
            """Floods leg_command_request in the name of every pattern, active or not."""
            node = rclpy.create_node("rogue", context=ros_context)
            client_ = node.create_client(LegCommandRequest, LEG_COMMAND_REQUEST)
            spinner = Spinner([node])
            rng = random.Random(99)
            try:
                client_.wait_for_service(timeout_sec=5.0)
                while not stop_rogue.is_set():
                    name = rng.choice(list(ROGUE_SIGNATURES))
                    request = leg_request(name, vel=[ROGUE_SIGNATURES[name]] * 6)
                    call_blocking(client_, request, 2.0)
            finally:
                spinner.stop()
                node.destroy_node()

        rogue_thread = threading.Thread(target=rogue, daemon=True)
        rogue_thread.start()
        threads = [threading.Thread(target=client, args=(seed,), daemon=True) for seed in range(CLIENTS)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(timeout=240.0)
            assert not thread.is_alive(), "a client hung"
        stop_rogue.set()
        rogue_thread.join(timeout=10.0)

        # every order was answered with a known code and a message
        assert len(answers) == CLIENTS * ORDERS_PER_CLIENT >= 500
        known = {code.value for code in ControlAnswer}
        for pattern, order, args, code, message in answers:
            assert code in known and message, (pattern, order, args, code)
            if order not in Order.ALL:
                assert code == ControlAnswer.UNKNOWN_ORDER
            elif pattern not in SIGNATURES:
                assert code == ControlAnswer.NOT_REGISTERED
        assert len(started) >= 2, "the fuzz should switch between patterns"

        status = chain.commander.status()
        assert status.active_pattern in ("", *SIGNATURES)
        if status.active_pattern:
            if status.paused:
                chain.commander.resume(status.active_pattern)
            assert chain.commander.stop(status.active_pattern).ok
        assert wait_until(lambda: chain.recorder.last_state().vel.tolist() == [0.0] * 6, 5.0)

        with chain.recorder.lock:
            stream = [message for _, message in chain.recorder.commands]
        assert len(stream) > 100
        segment_sources: set[str] = set()
        segments = 0
        for message in stream:
            velocities = message.vel.tolist()
            if message.source_pattern == "":
                assert velocities == [0.0] * 6 and not any(message.position_command)
                assert len(segment_sources) <= 1, f"two patterns between halts: {segment_sources}"
                segment_sources = set()
                segments += 1
                continue
            assert message.source_pattern in started
            source = message.source_pattern
            # a pause holds (velocity 0); otherwise every leg carries a velocity sent in the name of
            # the active pattern: never one sent in the name of another pattern
            allowed = {SIGNATURES[source], ROGUE_SIGNATURES[source], 0.0}
            assert set(velocities) <= allowed, (source, velocities)
            segment_sources.add(message.source_pattern)
        assert len(segment_sources) <= 1
        assert segments >= len(started)
    finally:
        chain.close()
