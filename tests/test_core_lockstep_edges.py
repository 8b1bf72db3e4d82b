"""The lockstep core (clhero_core/lockstep.py) at its edges: slow tick rates and stamps below
zero, the barrier's defaults, a participant ahead of the pending tick, a repeated tick's timeout,
a tick answered before, a script that ordered nothing, a lease of one nanosecond and odd leases,
orders due together in arrival order, an order decided at tick 0, a pattern process' ticks in and
out of order and its outstanding requests counted exactly, the pending tick announced again
every ANNOUNCE_PERIOD_S while it waits."""

from __future__ import annotations

import pytest

from clhero_core.lockstep import (ANNOUNCE_PERIOD_S, Acknowledgement, LeaseAcknowledger, OrderQueue,
                                  TickAcknowledger, TickBarrier, on_tick_grid, tick_period_ns)

MS = 1_000_000


def test_slow_tick_rates_and_stamps_below_zero():
    assert tick_period_ns(1.0) == 1_000_000_000 and tick_period_ns(0.5) == 2_000_000_000
    assert tick_period_ns(0.001) == 10**12
    assert not on_tick_grid(-1, 1) and not on_tick_grid(-10 * MS, 10 * MS)  # before the start: never a tick
    assert on_tick_grid(0, 10 * MS) and on_tick_grid(20 * MS, 10 * MS) and not on_tick_grid(20 * MS + 1, 10 * MS)


def test_the_barriers_default_timeouts_are_the_documented_ones():
    barrier = TickBarrier()
    assert barrier.timeout_s == 5.0 and barrier.join_timeout_s == 60.0  # docs/simulation.md "Lockstep"
    assert barrier.awaited_order_id() == 0 and barrier.received_order_id() == 0  # nobody: nothing ordered


def test_a_participant_that_acknowledged_beyond_the_pending_tick_is_not_waited_for():
    barrier = TickBarrier(["script"])
    barrier.acknowledge(Acknowledgement("script", 30 * MS), 0.0)
    assert barrier.tick(10 * MS, 0.0)  # complete at once
    assert barrier.tick(30 * MS, 0.0)
    assert not barrier.tick(40 * MS, 0.0) and barrier.waiting_for() == ["script"]


def test_a_repeated_tick_keeps_the_time_of_its_first_arrival_for_the_timeout():
    barrier = TickBarrier(["script"], timeout_s=5.0)
    barrier.acknowledge(Acknowledgement("script", 0), 0.0)
    assert not barrier.tick(int("10000000000"), 1.0)  # stamps as messages give them: a new int each time
    assert not barrier.tick(int("10000000000"), 4.0)  # the simulation repeats the tick
    assert barrier.overdue(5.9) == []
    assert barrier.overdue(6.1) == ["script"]  # 5 s from its first arrival, not from the repeat


def test_a_pending_tick_is_announced_again_every_period_and_none_is_without_one():
    barrier = TickBarrier(["script"])
    assert not barrier.announcement_due(100.0)  # no tick pending: nothing to announce
    assert not barrier.tick(10 * MS, 1.0)
    assert barrier.announcement_due(1.0)  # never announced yet
    barrier.announced(1.0)
    assert not barrier.announcement_due(1.0 + ANNOUNCE_PERIOD_S - 1e-6)
    assert barrier.announcement_due(1.0 + ANNOUNCE_PERIOD_S)
    barrier.acknowledge(Acknowledgement("script", 10 * MS), 2.0)  # complete: nothing pending any more
    assert not barrier.announcement_due(10.0)
    assert ANNOUNCE_PERIOD_S == 0.25  # docs/simulation.md "Lockstep"


def test_a_tick_answered_before_is_answered_again_whoever_joined_since():
    barrier = TickBarrier()
    barrier.acknowledge(Acknowledgement("pattern_a", 10 * MS, pattern_process=True), 0.0)
    assert barrier.tick(10 * MS, 0.0)
    barrier.acknowledge(Acknowledgement("pattern_b", 5 * MS, pattern_process=True), 0.1)  # a late joiner, behind
    assert barrier.tick(10 * MS, 0.2)  # answered before: answered again
    assert not barrier.tick(5 * MS, 0.3)  # an older tick: not answered (it was never this barrier's)
    assert not barrier.tick(20 * MS, 0.4) and barrier.waiting_for() == ["pattern_a", "pattern_b"]


def test_a_script_that_ordered_nothing_holds_no_pattern_process():
    barrier = TickBarrier(["script"])
    barrier.acknowledge(Acknowledgement("tripod", 10 * MS, pattern_process=True), 0.0)  # no order received
    barrier.acknowledge(Acknowledgement("script", 10 * MS), 0.0)  # no order issued
    assert barrier.awaited_order_id() == 0 and barrier.received_order_id() == 0
    assert barrier.tick(10 * MS, 0.0)
    barrier.acknowledge(Acknowledgement("script", 20 * MS, order_id=1), 0.0)  # an order issued ...
    assert not barrier.tick(20 * MS, 0.0) and barrier.waiting_for() == ["tripod"]  # ... awaited
    barrier.acknowledge(Acknowledgement("tripod", 20 * MS, pattern_process=True, order_id=1), 0.0)
    assert barrier.completed_ns == 20 * MS


def test_a_lease_of_one_nanosecond_is_a_lease_and_none_below():
    LeaseAcknowledger(1, lambda stamp, until: None)
    for bad in (0, -1):
        with pytest.raises(ValueError):
            LeaseAcknowledger(bad, lambda stamp, until: None)


def test_an_odd_lease_acknowledges_at_its_half_rounded_down_and_after_a_jump():
    sent = []
    follower = LeaseAcknowledger(3, lambda stamp, until: sent.append((stamp, until)))
    assert follower.state_done(0) and sent[-1] == (0, 3)
    assert follower.state_done(1) and sent[-1] == (1, 4)  # 3 // 2 = 1 ns on: half the lease used
    jumper = LeaseAcknowledger(3, lambda stamp, until: sent.append((stamp, until)))
    jumper.state_done(0)
    assert jumper.state_done(2) and sent[-1] == (2, 5)  # past the half, not exactly at it


def test_a_state_older_than_the_newest_repeats_the_last_acknowledgement():
    sent = []
    follower = LeaseAcknowledger(100, lambda stamp, until: sent.append((stamp, until)))
    follower.state_done(10)
    assert not follower.state_done(20)  # within the lease's first half: nothing to send
    assert follower.state_done(15) and sent == [(10, 110), (10, 110)]  # older than the newest: the stack waits


def test_orders_due_at_one_tick_come_in_arrival_order_whatever_tick_they_named():
    queue = OrderQueue()
    queue.put(30 * MS, "late")
    queue.put(10 * MS, "early")
    assert queue.due(40 * MS) == ["late", "early"] and len(queue) == 0


def test_an_order_decided_at_tick_0_acts_at_the_next_tick_not_on_arrival():
    queue = OrderQueue()
    queue.put(0, "decided at the first tick")
    assert queue.due(None) == [] and queue.due(0) == []
    assert queue.due(10 * MS) == ["decided at the first tick"]


def _one_member(acknowledger: TickAcknowledger) -> None:
    acknowledger.add_member("tripod", lambda: True, lambda: 0, lambda: 0)


def test_a_pattern_process_takes_newer_ticks_and_ignores_older_ones():
    sent = []
    acknowledger = TickAcknowledger(sent.append)
    _one_member(acknowledger)
    assert acknowledger.new_tick(10 * MS) and acknowledger.tick_ns == 10 * MS
    assert acknowledger.new_tick(20 * MS) and acknowledger.tick_ns == 20 * MS
    assert acknowledger.maybe_acknowledge() and len(sent) == 1
    assert not acknowledger.new_tick(15 * MS) and acknowledger.tick_ns == 20 * MS  # older: nothing changes
    assert not acknowledger.maybe_acknowledge() and len(sent) == 1  # ... nor is anything sent again
    assert not acknowledger.new_tick(int("20000000")) and acknowledger.maybe_acknowledge()  # the same again: re-sent
    assert len(sent) == 2


@pytest.mark.parametrize("requests", [1, 2, 3])
def test_every_outstanding_request_is_waited_for_however_many(requests):
    sent = []
    acknowledger = TickAcknowledger(sent.append)
    _one_member(acknowledger)
    acknowledger.new_tick(10 * MS)
    for _ in range(requests):
        acknowledger.request_sent()
    for _ in range(requests - 1):
        acknowledger.request_answered()
        assert not sent, "acknowledged with a request still unanswered"
    acknowledger.request_answered()
    assert len(sent) == 1


def test_an_answer_to_no_request_does_not_count_against_the_next_one():
    sent = []
    acknowledger = TickAcknowledger(sent.append)
    _one_member(acknowledger)
    acknowledger.request_answered()  # a late duplicate answer: nothing outstanding
    acknowledger.new_tick(10 * MS)
    acknowledger.request_sent()
    assert not acknowledger.maybe_acknowledge() and not sent
    acknowledger.request_answered()
    assert len(sent) == 1
