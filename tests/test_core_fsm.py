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
