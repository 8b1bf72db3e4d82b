import threading
import time

from clhero_gait_controller.fsm import IDLE_STATE, PatternStatus, StateMachine

import pytest


def wait_for(predicate, timeout=3.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.002)
    return False


class Recording:
    def __init__(self):
        self.entries: list[int] = []
        self.loops = {1: 0, 2: 0}


def make_engine(errors=None):
    engine = StateMachine(on_error=(lambda state, error: errors.append((state, error))) if errors is not None
                          else None)
    record = Recording()

    def looping_state(state_id, next_state):
        def state(_robot):
            record.entries.append(state_id)
            for _ in engine.state_loop(0.005):
                record.loops[state_id] += 1
                if record.loops[state_id] % 5 == 0 and next_state:
                    engine.transition(next_state)
        return state

    engine.attach_state(1, looping_state(1, 2), initial=True)
    engine.attach_state(2, looping_state(2, None))
    thread = threading.Thread(target=engine.run, args=(None,), daemon=True)
    thread.start()
    return engine, record, thread


def test_idle_until_start_then_initial_state_then_transition():
    engine, record, thread = make_engine()
    time.sleep(0.05)
    assert engine.active_state() == IDLE_STATE and record.entries == []
    assert engine.transition(1) is False  # stopped: transitions refused
    assert engine.start()
    assert wait_for(lambda: engine.active_state() == 2)
    assert record.entries[:2] == [1, 2]
    engine.shutdown()
    thread.join(2)
    assert not thread.is_alive()


def test_pause_freezes_and_continue_resumes_the_same_state():
    engine, record, thread = make_engine()
    engine.start()
    assert wait_for(lambda: engine.active_state() == 2)
    assert engine.pause() and engine.status == PatternStatus.PAUSED
    assert engine.pause() is False
    loops = record.loops[2]
    time.sleep(0.1)
    assert record.loops[2] <= loops + 1  # the loop is blocked
    assert engine.transition(1) is False
    assert engine.resume()
    assert wait_for(lambda: record.loops[2] > loops + 3)
    assert record.entries.count(2) == 1  # same entry, not re-entered
    assert engine.resume() is False
    engine.shutdown()
    thread.join(2)


def test_stop_forces_idle_and_force_state():
    engine, record, thread = make_engine()
    engine.start()
    assert wait_for(lambda: engine.active_state() == 2)
    engine.stop()
    assert engine.active_state() == IDLE_STATE and engine.status == PatternStatus.STOPPED
    assert engine.force_state(2) is False  # not while stopped
    engine.start()
    assert wait_for(lambda: engine.active_state() == 2)
    entries = record.entries.count(1)
    assert engine.force_state(1)
    assert wait_for(lambda: record.entries.count(1) == entries + 1)
    assert engine.force_state(7) is False
    engine.shutdown()
    thread.join(2)


def test_a_raising_state_stops_the_pattern_and_reports():
    errors = []
    engine = StateMachine(on_error=lambda state, error: errors.append((state, str(error))))

    def broken(_robot):
        raise RuntimeError("boom")

    engine.attach_state(1, broken, initial=True)
    thread = threading.Thread(target=engine.run, args=(None,), daemon=True)
    thread.start()
    engine.start()
    assert wait_for(lambda: errors == [(1, "boom")])
    assert engine.status == PatternStatus.STOPPED and engine.active_state() == IDLE_STATE
    engine.shutdown()
    thread.join(2)


def test_attach_errors():
    engine = StateMachine()
    engine.attach_state(1, lambda r: None, initial=True)
    with pytest.raises(ValueError):
        engine.attach_state(1, lambda r: None)
    with pytest.raises(ValueError):
        engine.attach_state(0, lambda r: None)
    with pytest.raises(ValueError):
        engine.attach_state(2, lambda r: None, initial=True)
    with pytest.raises(TypeError):
        engine.attach_state(3, "not callable")
    assert StateMachine().start() is False  # no initial state


# ------------------------------------------------------------------ each edge, each sense
# The engine re-checks shutdown every WAKE_CHECK_PERIOD_S as a backstop; the tests below make it
# far longer than any of them waits, so that every wake they see is the one its order or tick gave.
@pytest.fixture
def no_backstop(monkeypatch):
    from clhero_gait_controller import fsm

    monkeypatch.setattr(fsm, "WAKE_CHECK_PERIOD_S", 60.0)


def running(engine):
    thread = threading.Thread(target=engine.run, args=(None,), daemon=True)
    thread.start()
    return thread


def finish(engine, thread):
    engine.shutdown()
    thread.join(2.0)
    assert not thread.is_alive()


def test_the_statuses_are_the_pattern_state_messages_values():
    from clhero_msgs.msg import PatternState

    assert (PatternStatus.STOPPED, PatternStatus.ACTIVE, PatternStatus.PAUSED) == (
        PatternState.STATUS_STOPPED, PatternState.STATUS_ACTIVE, PatternState.STATUS_PAUSED)


@pytest.mark.parametrize("state_id", [0, -1, -7, True, 1.0, "1"])
def test_only_positive_integers_are_state_ids(state_id):
    with pytest.raises(ValueError, match="positive integers"):
        StateMachine().attach_state(state_id, lambda robot: None)


def test_the_declared_states_and_the_initial_one_read_back():
    engine = StateMachine()
    assert engine.initial_state is None and engine.state_ids == ()
    engine.attach_state(3, lambda robot: None)
    engine.attach_state(1, lambda robot: None, initial=True)
    assert engine.state_ids == (1, 3) and engine.initial_state == 1
    assert engine.is_shut_down is False
    engine.shutdown()
    assert engine.is_shut_down is True


def test_paused_reads_true_only_while_paused(no_backstop):
    engine = StateMachine()
    engine.attach_state(1, lambda robot: None, initial=True)
    assert not engine.is_paused()  # stopped
    engine.start()
    assert not engine.is_paused()  # active
    assert engine.pause() is True and engine.is_paused()
    assert engine.resume() is True and not engine.is_paused()


def test_transition_and_force_state_say_yes_when_they_act(no_backstop):
    entries = []
    engine = StateMachine()
    engine.attach_state(1, lambda robot: entries.append(1), initial=True)
    engine.attach_state(2, lambda robot: entries.append(2))
    thread = running(engine)
    engine.start()
    assert wait_for(lambda: entries == [1])
    assert engine.transition(2) is True
    assert wait_for(lambda: entries == [1, 2])
    assert engine.transition(5) is False and engine.force_state(5) is False
    assert engine.force_state(-1) is False  # not a state, though below the idle one
    assert engine.force_state(IDLE_STATE) is True and engine.active_state() == IDLE_STATE
    finish(engine, thread)


def test_a_state_function_that_returns_is_not_run_again_and_the_thread_then_waits(no_backstop):
    runs = []
    engine = StateMachine()
    engine.attach_state(1, lambda robot: runs.append(1), initial=True)
    thread = running(engine)
    engine.start()
    assert wait_for(lambda: runs == [1] and engine.quiescent())
    time.sleep(0.05)
    assert runs == [1] and engine.quiescent()  # it waits for an order, it does not spin
    assert engine.transition(1)  # re-entering is an order: run again
    assert wait_for(lambda: runs == [1, 1])
    finish(engine, thread)


def test_forcing_idle_while_paused_stays_idle_until_resumed(no_backstop):
    entries = []
    engine = StateMachine()
    engine.attach_state(1, lambda robot: entries.append(1), initial=True)
    thread = running(engine)
    engine.start()
    assert wait_for(lambda: entries == [1])
    assert engine.pause()
    assert engine.force_state(IDLE_STATE)
    time.sleep(0.05)
    assert engine.active_state() == IDLE_STATE and entries == [1]  # no initial state while paused
    finish(engine, thread)


@pytest.mark.parametrize("period, ok", [(0.0, False), (-0.01, False), (1e-4, True), (2.0, True)])
def test_a_state_loop_period_must_be_positive(period, ok):
    loop = StateMachine().state_loop(period)
    if ok:
        assert next(loop) == 0
        loop.close()
    else:
        with pytest.raises(ValueError, match="positive"):
            next(loop)


def test_a_state_loop_counts_its_iterations_from_zero_and_holds_while_paused(no_backstop):
    seen = []
    engine = StateMachine(sleep=lambda machine, seconds: None)

    def state(robot):
        for iteration in engine.state_loop(0.01):
            seen.append(iteration)
            if iteration == 2:
                engine.pause()

    engine.attach_state(1, state, initial=True)
    thread = running(engine)
    engine.start()
    assert wait_for(lambda: seen == [0, 1, 2] and engine.quiescent())
    time.sleep(0.05)
    assert seen == [0, 1, 2] and engine.quiescent()  # held, waiting (not spinning) for the resume
    engine.stop()
    finish(engine, thread)


def test_waiting_for_a_tick_ends_on_the_tick_or_on_leaving_the_state_and_not_before(no_backstop):
    ticks = {"now": 0}
    returned = []
    engine = StateMachine()

    def state(robot):
        engine.wait_for_tick(lambda: ticks["now"] >= 1)
        returned.append(ticks["now"])
        engine.wait_for_tick(lambda: ticks["now"] >= 100)
        returned.append("left")

    engine.attach_state(1, state, initial=True)
    engine.attach_state(2, lambda robot: None)
    thread = running(engine)
    engine.start()
    assert wait_for(engine.quiescent)
    time.sleep(0.05)
    assert returned == []  # no tick yet
    engine.notify()
    time.sleep(0.05)
    assert returned == []  # a notify without the tick
    ticks["now"] = 1
    engine.notify()
    assert wait_for(lambda: returned == [1], 1.0)  # the tick, told
    assert wait_for(engine.quiescent)
    assert engine.transition(2)  # leaving the state ends the second wait, no tick needed
    assert wait_for(lambda: returned == [1, "left"], 1.0)
    finish(engine, thread)


def test_an_order_wakes_a_thread_waiting_for_one_at_once(no_backstop):
    entries = []
    engine = StateMachine()
    engine.attach_state(1, lambda robot: entries.append(1), initial=True)
    engine.attach_state(2, lambda robot: entries.append(2))
    thread = running(engine)
    assert wait_for(engine.quiescent)
    engine.start()
    assert wait_for(lambda: entries == [1], 1.0)
    assert wait_for(engine.quiescent)
    engine.transition(2)
    assert wait_for(lambda: entries == [1, 2], 1.0)
    assert wait_for(engine.quiescent)
    engine.transition(1)  # to a lower state id: the wake does not hang on the ids' order
    assert wait_for(lambda: entries == [1, 2, 1], 1.0)
    finish(engine, thread)


def test_after_a_tick_wait_a_tick_no_longer_wakes_the_thread_waiting_for_an_order(no_backstop):
    ticks = {"now": 0}
    engine = StateMachine()
    wakes = []
    real_notify_all = engine._condition.notify_all
    engine._condition.notify_all = lambda: (wakes.append(1), real_notify_all())
    engine.attach_state(1, lambda robot: engine.wait_for_tick(lambda: ticks["now"] >= 1), initial=True)
    thread = running(engine)
    assert wait_for(engine.quiescent)
    engine.notify()
    assert wakes == []  # a fresh engine: nobody waits for a tick
    engine.start()
    assert wait_for(engine.quiescent)
    ticks["now"] = 1
    engine.notify()
    assert wait_for(lambda: engine.quiescent() and engine.active_state() == 1)
    time.sleep(0.05)
    wakes.clear()
    engine.notify()
    assert wakes == []  # the state returned: it waits for an order now
    finish(engine, thread)
