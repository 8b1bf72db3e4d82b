import math

import pytest

from clhero_core.leg_commands import CommandLimits, LegCommandSet
from clhero_gait_controller.command_gate import CommandGate
from clhero_gait_controller.gait_manager import GaitManager
from clhero_gait_controller.pattern_args import ArgSpec
from clhero_gait_controller.response_codes import CommandAnswer, ControlAnswer, RegisterAnswer

ARGS = [ArgSpec("velocity", "float", 1.0, minimum=0.1, maximum=6.0, unit="rad/s")]


class FakeChain:
    """The command interface answering at once, or (deferred) when the test says so."""

    def __init__(self):
        self.log: list[tuple] = []
        self.ci_ok = True
        self.deferred = False
        self.waiting: list = []  # (name, done) of the calls not answered yet

    def set_active(self, name, done):
        self.log.append(("ci", name))
        if self.deferred:
            self.waiting.append((name, done))
        else:
            done(self.ci_ok, "ok" if self.ci_ok else "down")

    def answer(self, ok: bool = True):
        name, done = self.waiting.pop(0)
        done(ok, "ok" if ok else "down")

    def send(self, name, order, args):
        self.log.append((order, name, args))


@pytest.fixture
def manager():
    chain = FakeChain()
    manager = GaitManager(chain.set_active, chain.send, clock=lambda: 100.0)
    for name in ("walk", "turn"):
        assert manager.register(name, f"/{name}_node", [1, 2], ARGS).ok
    manager.chain = chain
    return manager


def test_registration_rules(manager):
    assert manager.register("walk", "/other", [1], ARGS).code == RegisterAnswer.DUPLICATE_NAME
    assert manager.register("walk", "/walk_node", [1, 2, 3], ARGS).ok  # same node refreshes
    assert manager.patterns["walk"].state_ids == (1, 2, 3)
    for bad in ("", "has space", "x" * 65, "semi;colon"):
        assert manager.register(bad, "/n", [1], ARGS).code == RegisterAnswer.INVALID_NAME
    assert manager.register("bad_states", "/n", [0, 1], ARGS).code == RegisterAnswer.INVALID_DECLARATION
    assert manager.register("bad_args", "/n", [1], ARGS * 2).code == RegisterAnswer.INVALID_DECLARATION


def test_start_switches_the_command_interface_then_stops_the_previous_pattern_then_starts(manager):
    log = manager.chain.log
    assert manager.handle("walk", "start", "").ok
    log.clear()
    assert manager.handle("turn", "start", "velocity: 2").ok
    # The command interface first (it halts the legs and gates walk out), then the FSMs.
    assert log == [("ci", "turn"), ("stop", "walk", ""), ("start", "turn", "velocity: 2.0")]
    assert manager.active_pattern == "turn"
    assert manager.patterns["turn"].args.values["velocity"] == 2.0


def test_stop_clears_the_active_pattern_and_halts(manager):
    manager.handle("walk", "start", "")
    manager.chain.log.clear()
    answer = manager.handle("walk", "stop", "")
    assert answer.ok and manager.active_pattern == ""
    assert manager.chain.log == [("stop", "walk", ""), ("ci", "")]
    assert manager.handle("walk", "stop", "").code == ControlAnswer.NOT_ACTIVE_PATTERN


@pytest.mark.parametrize("pattern, order, args, code", [
    ("walk", "dance", "", ControlAnswer.UNKNOWN_ORDER),
    ("", "start", "", ControlAnswer.NOT_REGISTERED),
    ("ghost", "start", "", ControlAnswer.NOT_REGISTERED),
    ("ghost", "update_args", "velocity: 1", ControlAnswer.NOT_REGISTERED),
    ("turn", "pause", "", ControlAnswer.NOT_ACTIVE_PATTERN),
    ("turn", "force_state", "1", ControlAnswer.NOT_ACTIVE_PATTERN),
    ("walk", "continue", "", ControlAnswer.INVALID_IN_CURRENT_STATE),
    ("walk", "update_args", "velocity: 60", ControlAnswer.ARG_OUT_OF_RANGE),
    ("walk", "update_args", "velocity: nan", ControlAnswer.INVALID_ARG_VALUE),
    ("walk", "update_args", "speed: 1", ControlAnswer.UNKNOWN_ARG),
    ("walk", "update_args", "velocity", ControlAnswer.INVALID_ARGS_SYNTAX),
    ("walk", "update_args", "", ControlAnswer.INVALID_ARGS_SYNTAX),
    ("walk", "force_state", "9", ControlAnswer.UNKNOWN_STATE),
    ("walk", "force_state", "one", ControlAnswer.UNKNOWN_STATE),
    ("turn", "start", "velocity: -1", ControlAnswer.ARG_OUT_OF_RANGE),
])
def test_refused_orders_change_nothing(manager, pattern, order, args, code):
    manager.handle("walk", "start", "")
    manager.chain.log.clear()
    before = (manager.active_pattern, manager.paused, {n: dict(p.args.values) for n, p in manager.patterns.items()})
    answer = manager.handle(pattern, order, args)
    assert answer.code == code and answer.message
    assert manager.chain.log == []
    assert before == (manager.active_pattern, manager.paused,
                      {n: dict(p.args.values) for n, p in manager.patterns.items()})


def test_pause_continue_force_state_update_args_send_what_they_say(manager):
    manager.handle("walk", "start", "")
    log = manager.chain.log
    log.clear()
    assert manager.handle("walk", "pause", "").ok and manager.paused
    assert manager.handle("walk", "pause", "").code == ControlAnswer.INVALID_IN_CURRENT_STATE
    assert manager.handle("walk", "continue", "").ok and not manager.paused
    assert manager.handle("walk", "force_state", " 2 ").ok
    assert manager.handle("walk", "force_state", "0").ok
    assert manager.handle("turn", "update_args", "velocity: 3").ok  # inactive patterns take args too
    assert log == [("pause", "walk", ""), ("continue", "walk", ""), ("force_state", "walk", "2"),
                   ("force_state", "walk", "0"), ("update_args", "turn", "velocity: 3.0")]
    assert manager.patterns["turn"].args.values["velocity"] == 3.0
    assert manager.active_pattern == "walk"  # update_args of another pattern does not start it


def test_a_restarted_active_pattern_is_no_longer_active(manager):
    manager.handle("walk", "start", "")
    manager.chain.log.clear()
    assert manager.register("walk", "/walk_node", [1, 2], ARGS).ok  # the same node name, restarted
    assert manager.active_pattern == "" and manager.chain.log == [("ci", "")]
    assert "restarted" in manager.last_event and "halted" in manager.last_event


def test_a_registration_asked_again_by_the_same_life_of_a_pattern_changes_nothing(manager):
    """A pattern whose registration answer was lost asks again: the same registration, answered
    with the first one's last order (a start sent meanwhile is its own), the walk left running;
    a new life of the node (another instance id) is a restart."""
    assert manager.register("climb", "/climb_node", [1], ARGS, instance_id="life-1", last_order_id=4).ok
    manager.handle("climb", "start", "")
    manager.chain.log.clear()
    again = manager.register("climb", "/climb_node", [1], ARGS, instance_id="life-1", last_order_id=9)
    assert again.ok and "asked again" in again.message
    assert manager.registered_order_id("climb") == 4
    assert manager.active_pattern == "climb" and manager.chain.log == []
    restarted = manager.register("climb", "/climb_node", [1], ARGS, instance_id="life-2", last_order_id=9)
    assert restarted.ok and manager.registered_order_id("climb") == 9
    assert manager.active_pattern == "" and "restarted" in manager.last_event
    assert manager.register("other", "/other_node", [1], ARGS, last_order_id=3).ok  # no id: every one new
    assert manager.register("other", "/other_node", [1], ARGS, last_order_id=5).ok
    assert manager.registered_order_id("other") == 5 and manager.registered_order_id("gone") == 0


def test_a_start_refused_by_the_command_interface_changes_nothing(manager):
    assert manager.handle("walk", "start", "velocity: 1.5").ok
    manager.chain.log.clear()
    manager.chain.ci_ok = False
    event_before = manager.last_event
    answer = manager.handle("turn", "start", "velocity: 3")
    assert answer.code == ControlAnswer.COMMAND_INTERFACE_UNAVAILABLE and "nothing changed" in answer.message
    assert manager.chain.log == [("ci", "turn")]  # asked, refused: no stop of walk, no start of turn
    assert manager.active_pattern == "walk" and not manager.paused
    assert manager.patterns["turn"].args.values["velocity"] == 1.0  # args not applied
    assert manager.patterns["walk"].args.values["velocity"] == 1.5
    assert manager.last_event == event_before
    manager.chain.ci_ok = True
    assert manager.handle("walk", "pause", "").ok  # walk is still the active pattern


def test_vanished_active_pattern_is_unregistered_and_legs_halted():
    chain = FakeChain()
    now = [0.0]
    manager = GaitManager(chain.set_active, chain.send, clock=lambda: 100.0, monotonic=lambda: now[0])
    manager.register("walk", "/walk_node", [1], ARGS)
    manager.handle("walk", "start", "")
    now[0] = 1.0
    assert manager.prune({"/walk_node"}, liveness_timeout=0.5) == []
    assert manager.prune(set(), liveness_timeout=5.0) == []  # heartbeat recent enough
    now[0] = 10.0
    assert manager.prune(set(), liveness_timeout=5.0) == ["walk"]
    assert manager.active_pattern == "" and chain.log[-1] == ("ci", "")
    assert "disappeared" in manager.last_event and "halted" in manager.last_event


def test_an_order_waiting_for_the_command_interface_is_answered_when_it_answers(manager):
    chain = manager.chain
    chain.deferred = True
    answers = []
    assert manager.handle("walk", "start", "velocity: 1.5", on_answer=answers.append) is None  # not yet
    assert manager.active_pattern == "" and answers == [] and chain.log == [("ci", "walk")]
    assert manager.handle("turn", "pause", "").code == ControlAnswer.NOT_ACTIVE_PATTERN  # others at once
    chain.answer(True)
    assert [answer.ok for answer in answers] == [True] and manager.active_pattern == "walk"
    assert chain.log[-1] == ("start", "walk", "velocity: 1.5")
    stopped = []
    assert manager.handle("walk", "stop", "", on_answer=stopped.append) is None
    assert manager.active_pattern == ""  # at once: nothing is active while the halt is confirmed
    chain.answer(False)
    assert stopped[0].code == ControlAnswer.COMMAND_INTERFACE_UNAVAILABLE and "did not confirm" in stopped[0].message


def test_a_start_superseded_while_it_waits_starts_nothing(manager):
    chain = manager.chain
    assert manager.handle("walk", "start", "").ok
    chain.deferred = True
    answers = []
    manager.handle("turn", "start", "velocity: 3", on_answer=answers.append)
    manager.unregister("walk", "node gone")  # meanwhile: the active pattern vanished, the legs halt
    assert manager.active_pattern == ""
    chain.answer(True)  # turn's switch, answered after the halt was asked
    chain.answer(True)  # the halt
    assert answers[0].code == ControlAnswer.COMMAND_INTERFACE_UNAVAILABLE and "nothing started" in answers[0].message
    assert manager.active_pattern == "" and ("start", "turn", "velocity: 3.0") not in chain.log
    assert manager.patterns["turn"].args.values["velocity"] == 1.0


# ---------------------------------------------------------------- command gate
def velocity_command(legs, velocity):
    command = LegCommandSet()
    for leg in legs:
        command.set_leg(leg - 1, position_command=False, pos=0.0, vel=velocity, acel=100.0, decel=100.0,
                        new_acel_profile=True)
    return command


def test_gate_accepts_only_the_active_pattern_and_halts_on_change():
    gate = CommandGate(CommandLimits(), pattern_timeout=0.5)
    assert gate.request("walk", velocity_command([1], 1.0))[0] == CommandAnswer.NOT_ACTIVE_PATTERN
    gate.set_active("walk")
    code, _, published = gate.request("walk", velocity_command([1, 2], 1.5))
    assert code == CommandAnswer.ACCEPTED and published.source_pattern == "walk"
    assert published.table.vel[:3] == [1.5, 1.5, 0.0]
    assert gate.request("turn", velocity_command([1], 1.0))[0] == CommandAnswer.NOT_ACTIVE_PATTERN
    halt = gate.set_active("turn")
    assert halt.source_pattern == "" and halt.table.vel == [0.0] * 6 and not any(halt.table.position_command)


@pytest.mark.parametrize("mutate", [
    lambda c: c.vel.__setitem__(0, math.nan),
    lambda c: c.pos.__setitem__(3, math.inf),
    lambda c: c.vel.__setitem__(0, 1e9),
    lambda c: c.acel.__setitem__(0, -5.0),
    lambda c: c.decel.__setitem__(0, 1e12),
    lambda c: c.new_command.__setitem__(0, False),
    lambda c: c.vel.pop(),
    lambda c: (c.position_command.__setitem__(0, True), c.vel.__setitem__(0, 0.0)),
    lambda c: (c.position_command.__setitem__(0, True), c.pos.__setitem__(0, 100.0)),
])
def test_gate_refuses_invalid_requests_whole(mutate):
    gate = CommandGate(CommandLimits(), pattern_timeout=0.5)
    gate.set_active("walk")
    gate.request("walk", velocity_command([2], 0.7))
    command = velocity_command([1], 1.0)
    mutate(command)
    code, message, published = gate.request("walk", command)
    assert code == CommandAnswer.INVALID_COMMAND and message and published is None
    assert gate.repeat().table.vel == [0.0, 0.7, 0.0, 0.0, 0.0, 0.0]


def test_gate_emergency_stop_and_silence_watchdog():
    now = [0.0]
    gate = CommandGate(CommandLimits(), pattern_timeout=0.5, clock=lambda: now[0])
    gate.set_active("walk")
    gate.request("walk", velocity_command([1, 2, 3], 2.0))
    halt = gate.engage_emergency_stop()
    assert halt.table.vel == [0.0] * 6
    assert gate.request("walk", velocity_command([1], 1.0))[0] == CommandAnswer.EMERGENCY_STOP
    gate.release_emergency_stop()
    assert gate.request("walk", velocity_command([1], 1.0))[0] == CommandAnswer.ACCEPTED
    now[0] = 0.4
    assert gate.check_silence() is None
    now[0] = 1.0
    silence = gate.check_silence()
    assert silence is not None and silence.table.vel == [0.0] * 6 and silence.source_pattern == ""
    assert gate.check_silence() is None  # halts once
    gate.heard_from("walk")
    assert not gate.silence_halted
    now[0] = 2.0
    gate.heard_from("walk", running=False)  # a restarted process reusing the name: still silent
    assert gate.check_silence() is not None


def test_silence_halt_comes_at_the_timeout_and_only_the_active_pattern_keeps_it_away():
    now = [10.0]
    gate = CommandGate(CommandLimits(), pattern_timeout=0.5, clock=lambda: now[0])
    assert gate.check_silence() is None  # no active pattern: nothing to watch
    gate.set_active("walk")
    gate.request("walk", velocity_command([1], 2.0))  # heard at 10.0
    for step in range(1, 60):  # another pattern's heartbeats every 10 ms do not count
        now[0] = 10.0 + 0.01 * step
        gate.heard_from("turn")
        gate.heard_from("")
        halted = gate.check_silence()
        if now[0] <= 10.5 + 1e-9:
            assert halted is None, now[0]
        else:
            assert halted is not None, now[0]  # the first check past the timeout halts
            break
    assert 10.5 < now[0] <= 10.52
    assert gate.repeat().table.vel == [0.0] * 6  # the re-sent table is the halt
    now[0] = 20.0
    gate.heard_from("walk")  # the active pattern again: re-armed at 20.0
    now[0] = 20.5
    assert gate.check_silence() is None
    now[0] = 20.501
    assert gate.check_silence() is not None
    gate.set_active("")  # no active pattern: disarmed
    now[0] = 100.0
    assert gate.check_silence() is None


def test_silence_watchdog_trips_once_per_silence():
    from clhero_core.silence_watchdog import SilenceWatchdog

    watchdog = SilenceWatchdog(0.25)
    assert not watchdog.tripped and watchdog.last_fed is None  # new: neither tripped nor fed
    assert not watchdog.expired(1e9)  # never fed: disarmed
    watchdog.feed(1.0)
    assert watchdog.last_fed == 1.0
    assert not watchdog.expired(1.25) and watchdog.expired(1.2501) and not watchdog.expired(5.0)
    assert watchdog.tripped and watchdog.trips == 1
    watchdog.feed(6.0)
    assert not watchdog.tripped and watchdog.expired(6.3) and watchdog.trips == 2
    watchdog.disarm()  # tripped, then nothing to watch: no longer tripped, never trips
    assert not watchdog.tripped and not watchdog.expired(1e9) and watchdog.last_fed is None
    for bad in (0.0, -0.25):
        with pytest.raises(ValueError):
            SilenceWatchdog(bad)
    watchdog.set_timeout(1e-9)  # just above zero is a timeout
    with pytest.raises(ValueError):
        watchdog.set_timeout(-1.0)
    assert watchdog.timeout == 1e-9


def test_repeat_sends_the_profile_flag_once_and_wraps_positions():
    gate = CommandGate(CommandLimits(), pattern_timeout=0.5)
    gate.set_active("walk")
    command = LegCommandSet()
    command.set_leg(0, position_command=True, pos=-math.pi / 2, vel=1.0, acel=10.0, decel=10.0,
                    new_acel_profile=True)
    _, _, published = gate.request("walk", command)
    assert published.table.new_acel_profile[0] is True
    assert published.table.pos[0] == pytest.approx(3 * math.pi / 2)
    assert gate.repeat().table.new_acel_profile[0] is False
    assert gate.repeat().table.pos[0] == pytest.approx(3 * math.pi / 2)


def test_relay_limiter_keeps_the_average_rate_despite_jitter():
    from clhero_gait_controller.command_gate import RelayRateLimiter

    limiter = RelayRateLimiter(500.0)
    rng = __import__("random").Random(1)
    relayed = 0
    for index in range(10000):  # 1 kHz input with +-0.3 ms jitter, 10 s
        now = index * 1_000_000 + rng.randint(-300_000, 300_000)
        if limiter.due(now):
            limiter.relayed(now)
            relayed += 1
    assert 4950 <= relayed <= 5000  # 500 Hz, never above
    slow = RelayRateLimiter(500.0)
    assert sum(1 for i in range(100) if slow.due(i * 10_000_000) and (slow.relayed(i * 10_000_000) or True)) == 100
    back = RelayRateLimiter(500.0)
    back.relayed(10_000_000_000)
    assert back.due(1_000)  # clock went backwards (sim reset): relay at once


def test_discard_sent_keeps_commands_set_meanwhile():
    buffer = velocity_command([1, 2, 3], 1.0)
    sent = buffer.copy()
    buffer.set_leg(1, position_command=False, pos=0.0, vel=2.0, acel=100.0, decel=100.0, new_acel_profile=True)
    buffer.discard_sent(sent)
    assert buffer.new_command == [False, True, False, False, False, False]
    assert buffer.vel[1] == 2.0


def test_liveness_is_timed_on_the_monotonic_clock_whatever_the_wall_clock_does():
    chain = FakeChain()
    wall, steady = [1000.0], [5.0]
    manager = GaitManager(chain.set_active, chain.send, clock=lambda: wall[0], monotonic=lambda: steady[0])
    manager.register("walk", "/walk_node", [1], ARGS)
    wall[0] += 3600.0  # an NTP step of an hour: nobody went silent
    assert manager.prune(set(), liveness_timeout=2.0) == []
    wall[0] -= 7200.0  # and back: nobody is kept alive either
    steady[0] += 2.1
    assert manager.prune(set(), liveness_timeout=2.0) == ["walk"]


def _fresh(text: str) -> str:
    """The same characters as a new string object (a name from a message is never the literal)."""
    return "".join(list(text))


def test_the_relay_limiters_slots_at_their_edges():
    from clhero_gait_controller.command_gate import RelayRateLimiter

    for bad in (0.0, -0.5, -1.0):
        with pytest.raises(ValueError):
            RelayRateLimiter(bad)
    assert RelayRateLimiter(0.5).period_ns == 2_000_000_000 and RelayRateLimiter(1.0).period_ns == 1_000_000_000
    limiter = RelayRateLimiter(100.0, early_fraction=0.1)  # 10 ms slots, 1 ms early counts
    assert limiter.period_ns == 10_000_000
    assert limiter.due(0)  # the first at once
    limiter.relayed(0)
    assert not limiter.due(8_999_999) and limiter.due(9_000_000)  # a slot's early edge, both sides
    limiter.relayed(9_000_000)  # early, on schedule: the next slot stays at 20 ms
    assert not limiter.due(18_999_999) and limiter.due(19_000_000)
    limiter.relayed(19_500_000)
    assert not limiter.due(28_999_999) and limiter.due(29_000_000)
    limiter.relayed(29_999_999)  # the last instant of the slot after: still on schedule (next at 40 ms)
    assert not limiter.due(38_999_999) and limiter.due(39_000_000)
    limiter.relayed(60_000_000)  # one slot past where it should: a gap, the slots restart from it
    assert not limiter.due(60_000_000)  # the same instant again is no step back in time
    assert not limiter.due(68_999_999) and limiter.due(69_000_000)
    assert limiter.due(59_999_999)  # the clock went back (a sim reset): relay at once
    assert not limiter.due(60_000_000 + 1_000_000)  # the same instant is no backwards step
    exact = RelayRateLimiter(3.0)
    assert exact.period_ns == 333_333_333
    late = RelayRateLimiter(100.0, early_fraction=0.1)
    late.relayed(0)  # the next slot at 10 ms
    late.relayed(20_000_000)  # exactly a whole slot after it: a gap, the slots restart from it
    assert not late.due(28_999_999) and late.due(29_000_000)
    inside = RelayRateLimiter(100.0, early_fraction=0.1)
    inside.relayed(0)
    inside.relayed(19_999_999)  # the slot's last instant: on schedule, the next slot at 20 ms (not 30)
    assert inside.due(20_000_000)
    twice = RelayRateLimiter(100.0, early_fraction=0.1)
    twice.relayed(0)
    twice.relayed(0)  # relayed twice at one instant: two slots used, the next at 20 ms
    assert not twice.due(18_999_999) and twice.due(19_000_000)
    back = RelayRateLimiter(100.0, early_fraction=0.1)
    back.relayed(100_000_000)
    back.relayed(50_000_000)  # relayed after the clock went back (a sim reset): the slots restart from it
    assert not back.due(58_999_999) and back.due(59_000_000)


def test_only_the_active_patterns_own_name_feeds_the_gate():
    now = [0.0]
    gate = CommandGate(CommandLimits(), pattern_timeout=0.5, clock=lambda: now[0])
    assert gate.check_silence() is None  # no active pattern: never silent
    gate.set_active(_fresh("m"))
    now[0] = 0.51  # the timeout runs from the switch, not from a first heartbeat
    assert gate.check_silence() is not None
    gate.set_active("m")
    for other in ("a", "z", "", "mm"):  # before and after it in order, empty, a longer name
        now[0] += 0.3
        gate.heard_from(other)
        command = LegCommandSet(new_command=[True] * 6, vel=[1.0] * 6)
        answer, why, _ = gate.request(other, command)
        assert answer.name == "NOT_ACTIVE_PATTERN" and "(active: m)" in why, (other, why)
    assert gate.check_silence() is not None  # nobody else kept it alive
    gate.set_active("m")
    now[0] += 0.3
    gate.heard_from(_fresh("m"))  # its own name, however the string was made
    now[0] += 0.3
    assert gate.check_silence() is None
    assert gate.request(_fresh("m"), LegCommandSet(new_command=[True] * 6, vel=[1.0] * 6))[0].name == "ACCEPTED"
    gate.heard_from("m", running=False)  # a stopped pattern's heartbeat does not count
    now[0] += 0.51
    assert gate.check_silence() is not None
    gate.set_active("")
    assert "(active: none)" in gate.request("m", LegCommandSet(new_command=[True] * 6, vel=[1.0] * 6))[1]


def test_a_released_emergency_stop_restarts_the_silence_timeout():
    now = [0.0]
    gate = CommandGate(CommandLimits(), pattern_timeout=0.5, clock=lambda: now[0])
    gate.set_active("m")
    gate.engage_emergency_stop()
    now[0] = 10.0
    gate.release_emergency_stop()  # a long e-stop: the pattern gets its full timeout again
    now[0] = 10.4
    assert gate.check_silence() is None
    now[0] = 10.51
    assert gate.check_silence() is not None
    idle = CommandGate(CommandLimits(), pattern_timeout=0.5, clock=lambda: now[0])
    idle.engage_emergency_stop()
    idle.release_emergency_stop()  # nothing active: nothing armed
    now[0] = 100.0
    assert idle.check_silence() is None and not idle.silence_halted
