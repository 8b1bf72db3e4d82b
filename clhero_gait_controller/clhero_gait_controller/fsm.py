"""The gait pattern finite-state machine engine (the core of the Clhero_robot library).

Plain Python: no ROS. One engine runs one pattern. States are functions taking the robot object;
a state commands the legs on entry, then loops (see `state_loop`) checking its transition
conditions while it is the active state. State 0 is the common idle state: it sends nothing and
moves to the initial state when the pattern is started; stop forces state 0 at once.

Status: STOPPED (in state 0), ACTIVE (transitions allowed), PAUSED (the FSM is frozen: no
transitions, state loops block; continue resumes the same state).

In a lockstep simulation the engine tells when its thread is done with a tick (`quiescent`): it
waits for a later tick, an order or a continue, and nothing it waits for has happened yet
(clhero_core.lockstep.TickAcknowledger).
"""

from __future__ import annotations

import threading
from enum import IntEnum
from typing import Any, Callable, Iterator, Optional

IDLE_STATE = 0
#: How often a waiting thread re-checks shutdown (orders wake it at once anyway).
WAKE_CHECK_PERIOD_S = 0.1

StateFunction = Callable[[Any], None]


class PatternStatus(IntEnum):
    """Mirrors PatternState.STATUS_*."""

    STOPPED = 0
    ACTIVE = 1
    PAUSED = 2


class StateMachine:
    """States, transitions, pause and the thread that runs the active state's function.

    `sleep` is how state loops wait between iterations (it gets the engine so that it can be
    woken by orders); the default waits on wall time. `on_change` is called (outside the lock)
    after every change of status or active state.
    """

    def __init__(self, sleep: Optional[Callable[["StateMachine", float], None]] = None,
                 on_change: Optional[Callable[[], None]] = None,
                 on_error: Optional[Callable[[int, Exception], None]] = None,
                 on_idle: Optional[Callable[[], None]] = None) -> None:
        """on_idle: called (outside the lock) whenever the thread starts to wait for an order, a
        continue or a tick (wait_for_tick): the moment it may have finished a tick's work."""
        self._condition = threading.Condition()
        self._states: dict[int, StateFunction] = {}
        self._initial_state: Optional[int] = None
        self._status = PatternStatus.STOPPED
        self._active_state = IDLE_STATE
        self._entry = 0  # increments at every state entry (also re-entry of the same id)
        self._running: tuple[int, int] = (IDLE_STATE, 0)
        self._shutdown = False
        self._sleep = sleep or StateMachine.wait_wall
        self._on_change = on_change
        self._on_error = on_error
        self._on_idle = on_idle
        #: What would wake the thread from the wait it is in (None: it is not waiting, it works).
        self._waiting: Optional[Callable[[], bool]] = None
        self._waits_for_tick = False  # the thread is in wait_for_tick: notify() has someone to wake

    # ----------------------------------------------------------------- declaration
    def attach_state(self, state_id: int, function: StateFunction, initial: bool = False) -> None:
        """Add a state; ids are positive integers (0 is the built-in idle state)."""
        if isinstance(state_id, bool) or not isinstance(state_id, int) or state_id <= IDLE_STATE:
            raise ValueError(f"state ids are positive integers (0 is the idle state), got {state_id!r}")
        if not callable(function):
            raise TypeError("a state must be a callable taking the robot")
        with self._condition:
            if state_id in self._states:
                raise ValueError(f"state {state_id} is already attached")
            if initial and self._initial_state is not None:
                raise ValueError(f"state {self._initial_state} is already the initial state")
            self._states[state_id] = function
            if initial:
                self._initial_state = state_id

    @property
    def state_ids(self) -> tuple[int, ...]:
        with self._condition:
            return tuple(sorted(self._states))

    @property
    def initial_state(self) -> Optional[int]:
        return self._initial_state

    # ----------------------------------------------------------------- queries
    @property
    def status(self) -> PatternStatus:
        with self._condition:
            return self._status

    def active_state(self) -> int:
        with self._condition:
            return self._active_state

    def is_paused(self) -> bool:
        return self.status == PatternStatus.PAUSED

    def quiescent(self) -> bool:
        """True when the thread waits and what it waits for has not happened: it has finished
        acting on what it has seen."""
        with self._condition:
            return self._waiting is not None and not self._waiting()

    # ----------------------------------------------------------------- orders
    def start(self) -> bool:
        """Activate: from state 0 the FSM enters the initial state. Restarts a running pattern."""
        with self._condition:
            if self._initial_state is None:
                return False
            self._enter(IDLE_STATE)
            self._status = PatternStatus.ACTIVE
        self._changed()
        return True

    def stop(self) -> None:
        """Force state 0 and stop."""
        with self._condition:
            self._status = PatternStatus.STOPPED
            self._enter(IDLE_STATE)
        self._changed()

    def pause(self) -> bool:
        """Freeze the FSM in its current state; only while active."""
        return self._switch_status(PatternStatus.ACTIVE, PatternStatus.PAUSED)

    def resume(self) -> bool:
        """Continue the paused state; only while paused."""
        return self._switch_status(PatternStatus.PAUSED, PatternStatus.ACTIVE)

    def transition(self, state_id: int) -> bool:
        """Move to another state (or re-enter this one); refused unless active and id known."""
        with self._condition:
            if self._status != PatternStatus.ACTIVE or state_id not in self._states:
                return False
            self._enter(state_id)
        self._changed()
        return True

    def force_state(self, state_id: int) -> bool:
        """Debug order: enter any known state (0 included) while active or paused."""
        with self._condition:
            if self._status == PatternStatus.STOPPED:
                return False
            if state_id != IDLE_STATE and state_id not in self._states:
                return False
            self._enter(state_id)
        self._changed()
        return True

    def shutdown(self) -> None:
        """End `run` and every state loop."""
        with self._condition:
            self._shutdown = True
            self._condition.notify_all()

    @property
    def is_shut_down(self) -> bool:
        return self._shutdown

    # ----------------------------------------------------------------- running
    def state_loop(self, period: float) -> Iterator[int]:
        """Yield every `period` seconds while the calling state stays the active one.

        Blocks while paused; ends at once when the state is left (transition, stop, force_state)
        or the engine shuts down. Call it from a state function only.
        """
        if period <= 0.0:
            raise ValueError("the loop period must be positive")
        with self._condition:
            running = self._running
        iteration = 0

        def paused() -> bool:
            return self._status == PatternStatus.PAUSED and self._is_current(running)

        while True:
            with self._condition:
                held = paused()
                if not held and not self._is_current(running):
                    return
            if held:
                self._idle_wait(lambda: not paused(), WAKE_CHECK_PERIOD_S)
                continue
            yield iteration
            iteration += 1
            self._sleep(self, period)

    def wait_for_tick(self, reached: Callable[[], bool]) -> None:
        """Wait until reached() (a tick has come) or the calling state is left or the engine shuts
        down, as a thread that has finished its work (quiescent meanwhile); woken by notify()."""
        with self._condition:
            running = self._running
            self._waits_for_tick = True  # before the first look: a tick after it wakes the thread

        def wake() -> bool:
            return reached() or not self._is_current(running)

        try:
            while True:
                with self._condition:
                    if wake():
                        return
                self._idle_wait(wake, WAKE_CHECK_PERIOD_S)
        finally:
            with self._condition:
                self._waits_for_tick = False

    def notify(self) -> None:
        """A tick came: a thread in wait_for_tick looks again. One waiting for an order is left
        asleep (orders wake it themselves): at every tick, six patterns' threads of which one walks
        would otherwise each take the interpreter's lock for nothing."""
        with self._condition:
            if self._waits_for_tick:
                self._condition.notify_all()

    def _idle_wait(self, wake: Callable[[], bool], timeout: float) -> None:
        """Wait (lock not held by the caller) until wake() or timeout, marked as quiescent."""
        with self._condition:
            if wake():
                return
            self._waiting = wake
        if self._on_idle is not None:
            self._on_idle()
        with self._condition:
            try:
                self._condition.wait_for(wake, timeout)
            finally:
                self._waiting = None

    def wait_wall(self, seconds: float) -> None:
        """Wait on wall time, waking early when an order changes the FSM."""
        with self._condition:
            running = self._running
            if self._is_current(running):
                self._condition.wait(seconds)

    def run(self, robot: Any) -> None:
        """Run state functions until shutdown (the thesis' state-handler thread).

        In state 0 it waits for a start, then enters the initial state. A state function that
        returns without a transition leaves the FSM in that state until an order or a
        transition changes it (its entry actions are not re-run). A state function that raises
        stops the pattern (state 0) and reports the error through `on_error`.
        """
        finished: Optional[tuple[int, int]] = None

        def order_came() -> bool:
            return self._shutdown or (self._active_state, self._entry) != finished

        while True:
            function: Optional[StateFunction] = None
            with self._condition:
                if self._shutdown:
                    return
                current = (self._active_state, self._entry)
                idle = current == finished
            if idle:
                self._idle_wait(order_came, WAKE_CHECK_PERIOD_S)
                continue
            with self._condition:
                if self._shutdown:
                    return
                current = (self._active_state, self._entry)
                if current == finished:
                    continue
                self._running = current
                if self._active_state != IDLE_STATE:
                    function = self._states[self._active_state]
                elif self._status == PatternStatus.ACTIVE and self._initial_state is not None:
                    self._enter(self._initial_state)
                else:
                    finished = current
                    continue
            if function is None:
                self._changed()
                continue
            try:
                function(robot)
            except Exception as error:  # a faulty pattern must not kill the runner
                self.stop()
                if self._on_error is not None:
                    self._on_error(current[0], error)
            finished = current

    # ----------------------------------------------------------------- internals
    def _switch_status(self, expected: PatternStatus, new: PatternStatus) -> bool:
        with self._condition:
            if self._status != expected:
                return False
            self._status = new
            self._condition.notify_all()
        self._changed()
        return True

    def _enter(self, state_id: int) -> None:
        self._active_state = state_id
        self._entry += 1
        self._condition.notify_all()

    def _is_current(self, running: tuple[int, int]) -> bool:
        return not self._shutdown and running == (self._active_state, self._entry)

    def _changed(self) -> None:
        if self._on_change is not None:
            self._on_change()
