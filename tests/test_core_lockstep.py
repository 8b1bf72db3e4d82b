"""The lockstep core (clhero_core.lockstep): the barrier, the order queue, the pattern process'
acknowledgements, and the FSM's quiescence they rest on. No ROS."""

from __future__ import annotations

import threading
import time

import pytest

from clhero_core.lockstep import (ACT_ON_ARRIVAL, Acknowledgement, LeaseAcknowledger, OrderQueue, TickAcknowledger,
                                  TickBarrier, on_tick_grid, stamp_ns_of, tick_period_ns)
from clhero_gait_controller.fsm import StateMachine
from clhero_sim_control.simulation import CommandDelayLine
from clhero_core.leg_commands import LegCommandSet

MS = 1_000_000


def pattern_ack(tick_ms: int, order_id: int = 0, name: str = "patterns") -> Acknowledgement:
    return Acknowledgement(name, tick_ms * MS, pattern_process=True, order_id=order_id)


def script_ack(tick_ms: int, lease_ms: int = -1, order_id: int = 0, name: str = "script") -> Acknowledgement:
    return Acknowledgement(name, tick_ms * MS, order_id=order_id, lease_until_ns=lease_ms * MS if lease_ms >= 0 else -1)


# ----------------------------------------------------------------- grid
def test_the_tick_grid_is_whole_multiples_of_the_period_and_never_zero():
    period = tick_period_ns(100.0)
    assert period == 10 * MS
    assert on_tick_grid(10 * MS, period) and on_tick_grid(20 * MS, period)
    assert not on_tick_grid(15 * MS, period) and not on_tick_grid(10 * MS + 1, period) and not on_tick_grid(10 * MS - 1, period)
    assert on_tick_grid(0, period)  # t = 0 is a multiple; the node shells never see it as a stamp (unstamped)
    assert not on_tick_grid(-10 * MS, period)
    with pytest.raises(ValueError):
        tick_period_ns(0.0)
    # a sim time accumulated in 1 ms steps still lands on the grid
    time_s = 0.0
    for _ in range(40_000):
        time_s += 0.001
    assert on_tick_grid(stamp_ns_of(time_s), period)


# ----------------------------------------------------------------- barrier
def test_a_tick_completes_only_once_every_participant_acknowledged_it():
    barrier = TickBarrier()
    assert barrier.tick(10 * MS, 0.0)  # nobody to wait for
    barrier.acknowledge(pattern_ack(10), 0.0)
    assert not barrier.tick(20 * MS, 0.0)
    assert barrier.waiting_for() == ["patterns"]
    assert not barrier.acknowledge(pattern_ack(10), 0.0)  # an older tick's acknowledgement
    assert barrier.acknowledge(pattern_ack(20), 0.0)
    assert barrier.completed_ns == 20 * MS and barrier.pending_ns is None


def test_an_expected_participant_is_waited_for_before_it_ever_spoke():
    barrier = TickBarrier(expected=["script"])
    assert not barrier.tick(10 * MS, 0.0)
    assert barrier.waiting_for() == ["script"] and barrier.waits_for_others()
    assert barrier.acknowledge(script_ack(10), 0.0)


def test_a_lease_lets_ticks_pass_up_to_and_including_its_end():
    barrier = TickBarrier(expected=["script"])
    barrier.tick(10 * MS, 0.0)
    assert barrier.acknowledge(script_ack(10, lease_ms=29), 0.0)
    assert barrier.tick(20 * MS, 0.0)  # inside the lease
    assert not barrier.tick(30 * MS, 0.0)  # just outside
    assert barrier.waiting_for() == ["script"]
    barrier.drop(["script"])
    barrier2 = TickBarrier(expected=["script"])
    barrier2.tick(10 * MS, 0.0)
    barrier2.acknowledge(script_ack(10, lease_ms=30), 0.0)
    assert barrier2.tick(20 * MS, 0.0) and barrier2.tick(30 * MS, 0.0)  # a lease ending on a tick covers it


def test_a_tick_waits_until_every_pattern_process_has_the_scripts_order():
    barrier = TickBarrier(expected=["script"])
    barrier.acknowledge(pattern_ack(0, name="a"), 0.0)
    barrier.acknowledge(pattern_ack(0, name="b"), 0.0)
    barrier.tick(10 * MS, 0.0)
    barrier.acknowledge(pattern_ack(10, name="a"), 0.0)
    barrier.acknowledge(pattern_ack(10, name="b"), 0.0)
    assert not barrier.acknowledge(script_ack(10, order_id=7), 0.0)  # sent order 7 on this tick
    assert barrier.waiting_for() == ["a", "b"]
    assert not barrier.acknowledge(pattern_ack(10, order_id=6, name="a"), 0.0)
    assert not barrier.acknowledge(pattern_ack(10, order_id=7, name="a"), 0.0)
    assert barrier.waiting_for() == ["b"]
    assert barrier.acknowledge(pattern_ack(10, order_id=8, name="b"), 0.0)
    assert barrier.received_order_id() == 7


def test_the_barrier_keeps_each_patterns_newest_states_published():
    barrier = TickBarrier()
    barrier.acknowledge(Acknowledgement("a", 0, True, states_published=(("stand_up", 3), ("turn", 0))), 0.0)
    barrier.acknowledge(Acknowledgement("b", 0, True, states_published=(("lay_down", 4),)), 0.0)
    barrier.acknowledge(Acknowledgement("b", 0, True, states_published=(("lay_down", 2),)), 0.0)  # older
    barrier.acknowledge(script_ack(0), 0.0)
    assert barrier.states_published() == {"lay_down": 4, "stand_up": 3, "turn": 0}


def test_a_repeated_tick_is_answered_again_once_complete_and_never_twice_while_pending():
    barrier = TickBarrier(expected=["script"])
    assert not barrier.tick(10 * MS, 0.0)
    assert not barrier.tick(10 * MS, 0.0)
    assert barrier.acknowledge(script_ack(10, lease_ms=15), 0.0)
    assert barrier.tick(10 * MS, 0.0)  # the simulation asks again: answer again
    assert not barrier.tick(5 * MS, 0.0)  # an older one than the last answered: nothing to say


def test_leaving_and_dropping_end_the_wait_for_a_participant():
    barrier = TickBarrier(expected=["script"])
    barrier.tick(10 * MS, 0.0)
    assert barrier.acknowledge(Acknowledgement("script", 0, leaving=True), 0.0)
    assert "script" not in barrier.participants
    barrier = TickBarrier(expected=["script", "other"])
    barrier.tick(10 * MS, 0.0)
    assert not barrier.drop(["script"])
    assert barrier.drop(["other"])


def test_overdue_participants_by_their_timeouts_just_inside_and_just_outside():
    barrier = TickBarrier(expected=["script"], timeout_s=5.0, join_timeout_s=60.0)
    barrier.acknowledge(pattern_ack(0), 100.0)
    barrier.tick(10 * MS, 100.0)
    assert barrier.overdue(104.9) == []
    assert barrier.overdue(160.0) == ["patterns"]  # the script has 60 s to join
    assert barrier.overdue(160.1) == ["patterns", "script"]
    barrier = TickBarrier(timeout_s=5.0)
    barrier.acknowledge(script_ack(0), 100.0)
    barrier.tick(10 * MS, 102.0)
    barrier.acknowledge(script_ack(5), 104.0)  # heard (holding the tick): the timeout counts from here
    assert barrier.overdue(108.9) == []
    assert barrier.overdue(109.1) == ["script"]
    assert TickBarrier().overdue(1e9) == []  # no tick pending, nobody is late
    # a pattern process that keeps acknowledging but never got the script's order: named all the same
    barrier = TickBarrier(timeout_s=5.0)
    barrier.acknowledge(pattern_ack(0, order_id=3), 100.0)
    barrier.acknowledge(script_ack(10, lease_ms=30, order_id=4), 100.0)
    assert not barrier.tick(10 * MS, 100.0)
    for wall in (101.0, 103.0, 105.0):
        barrier.acknowledge(pattern_ack(10, order_id=3), wall)  # the repeats of a tick nobody answered
    assert barrier.waiting_for() == ["patterns"]
    assert barrier.overdue(104.9) == []
    assert barrier.overdue(105.1) == ["patterns"]


# ----------------------------------------------------------------- orders
def test_orders_act_at_the_first_tick_after_their_stamp_in_arrival_order():
    queue = OrderQueue()
    queue.put(10 * MS, "b")
    queue.put(ACT_ON_ARRIVAL, "now")
    queue.put(10 * MS, "c")
    queue.put(20 * MS, "later")
    assert queue.due(None) == ["now"]
    assert queue.due(10 * MS) == []  # the tick it was decided on: not yet
    assert queue.due(10 * MS + 1) == ["b", "c"]
    assert len(queue) == 1
    assert queue.due(20 * MS) == [] and queue.due(30 * MS) == ["later"]


def test_a_commands_delay_line_gives_the_newest_due_command():
    line = CommandDelayLine(5 * MS)
    first, second = LegCommandSet.halt(), LegCommandSet.halt(default_profile=True)
    line.put(10 * MS, first)
    line.put(20 * MS, second)
    assert line.due(14 * MS) is None
    assert line.due(15 * MS) is first
    assert line.due(30 * MS) is second and line.due(30 * MS) is None
    with pytest.raises(ValueError):
        CommandDelayLine(-1)


def test_a_follower_acknowledges_a_lease_ahead_and_the_barrier_waits_only_past_it():
    sent = []
    follower = LeaseAcknowledger(100 * MS, lambda stamp, until: sent.append((stamp, until)))
    assert follower.state_done(0) and sent == [(0, 100 * MS)]  # the first state at once
    assert not follower.state_done(50 * MS - 1)  # just inside half the lease: nothing new
    assert follower.state_done(50 * MS) and sent[-1] == (50 * MS, 150 * MS)  # half of it used up
    assert not follower.state_done(60 * MS)
    assert follower.state_done(60 * MS) and sent[-1] == (50 * MS, 150 * MS) and len(sent) == 3  # seen again
    barrier = TickBarrier(expected=["legs_odometry"])
    assert not barrier.tick(0, 0.0)  # an expected follower not heard yet: the first tick waits
    assert barrier.acknowledge(Acknowledgement("legs_odometry", 50 * MS, lease_until_ns=150 * MS), 0.0)
    assert barrier.tick(150 * MS, 0.0)  # the lease's last tick: no wait
    assert not barrier.tick(160 * MS, 0.0) and barrier.waiting_for() == ["legs_odometry"]  # just past it
    with pytest.raises(ValueError):
        LeaseAcknowledger(0, lambda stamp, until: None)


def test_a_follower_that_joins_before_its_input_lets_the_first_lease_pass():
    """The SLAM: waited for from the first tick, its scans do not come with every tick; it joins
    at its start with a lease from sim time 0."""
    sent = []
    follower = LeaseAcknowledger(100 * MS, lambda stamp, until: sent.append((stamp, until)))
    follower.join()
    assert sent == [(0, 100 * MS)]
    follower.join()
    assert sent == [(0, 100 * MS)]  # joined once
    barrier = TickBarrier(expected=["slam"])
    assert not barrier.tick(0, 0.0)
    assert barrier.acknowledge(Acknowledgement("slam", 0, lease_until_ns=100 * MS), 0.0)
    assert barrier.tick(100 * MS, 0.0) and not barrier.tick(110 * MS, 0.0)  # the lease's last tick, one past it
    assert not follower.state_done(50 * MS - 1)  # the first scan within half the lease: no new lease yet
    assert follower.state_done(50 * MS) and sent[-1] == (50 * MS, 150 * MS)


def test_a_follower_told_a_tick_waits_for_it_repeats_only_an_acknowledgement_that_covers_the_tick():
    """Covered: the acknowledgement was lost on its way and goes again. Not covered: the follower
    is behind, and says nothing (the barrier's timeout is for that)."""
    sent = []
    follower = LeaseAcknowledger(100 * MS, lambda stamp, until: sent.append((stamp, until)))
    assert not follower.waited_for(0) and sent == []  # nothing sent yet: nothing to repeat
    follower.state_done(20 * MS)
    assert follower.waited_for(120 * MS) and sent == [(20 * MS, 120 * MS)] * 2  # the lease's last tick
    assert not follower.waited_for(120 * MS + 1) and len(sent) == 2  # one past it: behind
    assert follower.waited_for(0) and len(sent) == 3


# ----------------------------------------------------------------- a pattern process
def test_a_process_acknowledges_once_every_member_is_quiescent_and_each_content_once():
    sent = []
    acknowledger = TickAcknowledger(sent.append)
    quiet = {"a": True, "b": False}
    orders = {"a": 3, "b": 2}
    acknowledger.add_member("a", lambda: quiet["a"], lambda: orders["a"], lambda: 5)
    acknowledger.add_member("b", lambda: quiet["b"], lambda: orders["b"], lambda: 7)
    assert not acknowledger.maybe_acknowledge()  # no tick yet
    assert acknowledger.new_tick(10 * MS)
    assert not acknowledger.maybe_acknowledge()  # b still works
    quiet["b"] = True
    assert acknowledger.maybe_acknowledge()
    assert sent[-1].tick_ns == 10 * MS and sent[-1].order_id == 2  # the lowest: every member has it
    assert sent[-1].states_published == (("a", 5), ("b", 7))
    assert not acknowledger.maybe_acknowledge()  # said already
    acknowledger.request_sent()
    orders["b"] = 3
    assert not acknowledger.maybe_acknowledge()  # an unanswered request belongs to the tick
    acknowledger.request_answered()
    assert sent[-1].order_id == 3
    assert not acknowledger.new_tick(10 * MS)  # repeated: not new, but acknowledged again
    assert acknowledger.maybe_acknowledge()
    assert not acknowledger.new_tick(5 * MS)


def test_a_tick_is_acted_on_whole_before_a_thread_going_to_wait_may_acknowledge_it():
    """The tick's first order stops one pattern, whose thread goes to wait and looks at the
    acknowledgement while the tick's second order, which starts another, is not given yet: the
    tick must wait for the started one (its first command belongs to this tick, not the next)."""
    sent = []
    acknowledger = TickAcknowledger(sent.append)
    started_has_work = threading.Event()
    acknowledger.add_member("stopped", lambda: True, lambda: 1, lambda: 0)
    acknowledger.add_member("started", lambda: not started_has_work.is_set(), lambda: 1, lambda: 0)
    acknowledger.on_tick(10 * MS, lambda stamp_ns: None)
    assert [content.tick_ns for content in sent] == [10 * MS]
    looked = threading.Event()
    threads = []

    def stopped_thread_goes_to_wait() -> None:
        acknowledger.maybe_acknowledge()
        looked.set()

    def give_the_ticks_orders(stamp_ns: int) -> None:
        threads.append(threading.Thread(target=stopped_thread_goes_to_wait))  # the first order stopped it
        threads[0].start()
        looked.wait(0.2)  # time enough for it to look, were it let
        started_has_work.set()  # the second order starts the other

    acknowledger.on_tick(20 * MS, give_the_ticks_orders)
    threads[0].join(5.0)
    assert looked.is_set()
    assert [content.tick_ns for content in sent] == [10 * MS]  # 20 ms waits for the started pattern
    started_has_work.clear()  # its thread acted and waits for the next tick
    assert acknowledger.maybe_acknowledge() and sent[-1].tick_ns == 20 * MS


def test_the_fsm_is_quiescent_only_while_it_waits_for_what_has_not_come():
    ticks = {"now": 0}
    idle_calls = []
    engine = StateMachine(on_idle=lambda: idle_calls.append(1))
    entered = threading.Event()

    def state(robot) -> None:
        entered.set()
        for _ in engine.state_loop(0.01):
            target = ticks["now"] + 10
            engine.wait_for_tick(lambda: ticks["now"] >= target)

    engine.attach_state(1, state, initial=True)
    thread = threading.Thread(target=engine.run, args=(None,), daemon=True)
    thread.start()
    deadline = time.monotonic() + 2.0
    while not engine.quiescent() and time.monotonic() < deadline:  # idle in state 0
        time.sleep(0.001)
    assert engine.quiescent() and idle_calls
    engine.start()
    assert not engine.quiescent()  # an order came: it will run
    assert entered.wait(2.0)
    while not engine.quiescent() and time.monotonic() < deadline:  # waits for tick 10
        time.sleep(0.001)
    assert engine.quiescent()
    ticks["now"] = 9
    assert engine.quiescent()  # just before its tick
    ticks["now"] = 10
    assert not engine.quiescent()  # its tick came: it has work to do
    engine.notify()
    engine.shutdown()
    thread.join(2.0)


def test_a_tick_wakes_a_thread_waiting_for_ticks_and_leaves_one_waiting_for_an_order_asleep():
    ticks = {"now": 0}
    engine = StateMachine()
    wakes = []
    condition = engine._condition
    real_notify_all = condition.notify_all
    condition.notify_all = lambda: (wakes.append(1), real_notify_all())
    entered = threading.Event()

    def state(robot) -> None:
        entered.set()
        engine.wait_for_tick(lambda: ticks["now"] >= 10)

    engine.attach_state(1, state, initial=True)
    thread = threading.Thread(target=engine.run, args=(None,), daemon=True)
    thread.start()
    deadline = time.monotonic() + 2.0
    while not engine.quiescent() and time.monotonic() < deadline:  # idle in state 0: waits for an order
        time.sleep(0.001)
    engine.notify()
    assert wakes == []  # nothing for a tick to wake
    engine.start()
    assert entered.wait(2.0)
    while not engine.quiescent() and time.monotonic() < deadline:  # in wait_for_tick
        time.sleep(0.001)
    wakes.clear()
    ticks["now"] = 10
    engine.notify()
    assert wakes == [1]
    while engine.active_state() == 1 and not engine.quiescent() and time.monotonic() < deadline:
        time.sleep(0.001)
    engine.shutdown()
    thread.join(2.0)
    assert not thread.is_alive()


def test_the_grid_and_stamps_exactly():
    for bad in (0.0, -100.0):
        with pytest.raises(ValueError):
            tick_period_ns(bad)
    assert tick_period_ns(7.0) == 142_857_143  # rounded to the nearest ns, not truncated
    assert tick_period_ns(1e9) == 1
    assert stamp_ns_of(1.5) == 1_500_000_000 and stamp_ns_of(2.0000000004) == 2_000_000_000
    assert stamp_ns_of(2.0000000006) == 2_000_000_001


def test_the_timeouts_count_from_when_the_wait_began_at_any_wall_time():
    # wall times near zero (a monotonic clock shortly after boot): only the difference counts
    barrier = TickBarrier(expected=["script"], timeout_s=5.0, join_timeout_s=60.0)
    barrier.tick(10 * MS, 10.0)
    assert barrier.overdue(70.0) == []
    assert barrier.overdue(70.1) == ["script"]  # never joined, 60.1 s after the first tick
    barrier = TickBarrier(timeout_s=5.0)
    barrier.acknowledge(script_ack(0), 3.0)
    barrier.tick(10 * MS, 3.0)
    assert barrier.overdue(8.0) == [] and barrier.overdue(8.1) == ["script"]  # heard at 3 s, silent 5.1 s
    barrier = TickBarrier(timeout_s=5.0)
    barrier.acknowledge(pattern_ack(0, order_id=3), 2.0)
    barrier.acknowledge(script_ack(10, lease_ms=30, order_id=4), 2.0)
    barrier.tick(10 * MS, 2.0)
    barrier.acknowledge(pattern_ack(10, order_id=3), 6.5)  # acknowledged, the script's order still missing
    assert barrier.overdue(7.0) == [] and barrier.overdue(7.1) == ["patterns"]


def test_the_barrier_runs_the_patterns_its_pattern_processes_named_while_they_are_in_it():
    barrier = TickBarrier(expected=["sim_session"])
    barrier.acknowledge(Acknowledgement("gait_patterns", 0, pattern_process=True,
                                        states_published=(("walk", 3), ("turn", 1))), 0.0)
    barrier.acknowledge(Acknowledgement("sim_session", 0), 0.0)
    assert barrier.runs_pattern("walk") and barrier.runs_pattern("turn")
    assert not barrier.runs_pattern("sim_session")  # a participant, not a pattern
    assert not barrier.runs_pattern("") and not barrier.runs_pattern("outsider")
    barrier.drop(["gait_patterns"])
    assert not barrier.runs_pattern("walk")
