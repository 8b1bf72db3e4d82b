"""Executors, clocks and the life of a node executable: one executor per process, short callbacks
(docs/design-notes.md §5), Ctrl-C and SIGTERM ending a node cleanly."""

from __future__ import annotations

import contextlib
import faulthandler
import signal
import threading
from dataclasses import dataclass
from typing import Any, Callable, Optional, Sequence

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from ..executor_heartbeat import HEARTBEAT_PERIOD_S, beat, heartbeat_fd_from_environment
from ..threads import FailureHandler, describe_failure, traceback_text

#: How long an executor waits per spin_once (the EventsExecutor must spin with a finite timeout).
SPIN_TIMEOUT_S = 0.1


#: How long a shutdown waits for a spinning thread to end [s].
THREAD_JOIN_TIMEOUT_S = 2.0


def steady_clock() -> Clock:
    """A monotonic wall clock for timers that must run whatever the node clock does (watchdogs)."""
    return Clock(clock_type=ClockType.STEADY_TIME)


def actuator_clock(node: Node) -> Clock:
    """The clock an actuator interface judges command silence by: the node clock on sim time
    (the simulation's own time, so a paused simulation trips nothing), else the steady clock.

    The command interface's keep-alive ticks on the same clock, so that its re-sends are as
    frequent for the actuator's watchdog at any real-time factor."""
    if node.get_parameter("use_sim_time").value:
        return node.get_clock()
    return steady_clock()


def make_executor(context: Optional[rclpy.context.Context] = None):
    """One executor per process: the EventsExecutor where this rclpy has it (docs/design-notes.md §5)."""
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:  # pragma: no cover - older rclpy
        return SingleThreadedExecutor(context=context)
    return EventsExecutor(context=context)


def spin_nodes(nodes: Sequence[Node], keep_running: Callable[[], bool] = lambda: True,
               executor: Any = None) -> None:
    """Spin nodes in one executor until shutdown (Ctrl-C, SIGTERM) or keep_running() is False."""
    context = nodes[0].context
    executor = executor or make_executor(context)
    for node in nodes:
        executor.add_node(node)
    try:
        with contextlib.suppress(KeyboardInterrupt, ExternalShutdownException):  # the normal ends
            while context.ok() and keep_running():
                try:
                    executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
                except (KeyboardInterrupt, ExternalShutdownException):
                    raise
                except Exception as error:  # a faulty callback must not take the node down
                    if not context.ok():
                        break  # shutting down: a callback caught mid-publish by the shutdown is no fault
                    nodes[0].get_logger().error(f"callback raised {type(error).__name__}: {error}\n"
                                                f"{traceback_text(error)}")
    finally:
        for node in nodes:
            executor.remove_node(node)


class SpinThread:
    """Spins nodes (spin_nodes) in a thread of their own until stop()."""

    def __init__(self, nodes: Sequence[Node], executor: Any = None, name: str = "spin") -> None:
        self._running = threading.Event()
        self._running.set()
        self._thread = threading.Thread(target=spin_nodes, args=(list(nodes), self._running.is_set, executor),
                                        name=name, daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._running.clear()
        self._thread.join(timeout=THREAD_JOIN_TIMEOUT_S)


def init_for_executable(args: Optional[list[str]] = None) -> None:
    """rclpy.init for a node executable, with Ctrl-C / SIGTERM ending it cleanly.

    rclpy's own handler shuts the context down (the spin loops end) and then chains to Python's
    handler; the default one would raise KeyboardInterrupt wherever the main thread is, which
    inside a C++ callback (a service response being taken) aborts the process. Ours does nothing.
    SIGUSR1 dumps the stack of every thread to stderr (diagnosing a stalled node).
    """
    signal.signal(signal.SIGINT, lambda *_: None)
    faulthandler.register(signal.SIGUSR1, all_threads=True)  # `kill -USR1 <pid>`: every thread's stack
    rclpy.init(args=args)


#: The dead worker threads of this process (process_failure): the process exits non-zero with them.
_FAILURES: list[str] = []
_FAILURES_LOCK = threading.Lock()


def process_failure(node: Node, halt: Callable[[], None] = lambda: None) -> FailureHandler:
    """The on_failure of a worker thread the node cannot do without (clhero_core.threads): halt
    what it drives, say so as an ERROR with the traceback, and end the process (its context shut
    down, run_node_groups exits non-zero naming the thread), so that the bring-up sees the child
    end, names it and why, and stops the robot. A thread that ends because the node is shutting
    down is no failure."""

    def on_failure(thread_name: str, error: BaseException) -> None:
        if not node.context.ok():
            return
        line = describe_failure(thread_name, error)
        try:
            halt()
        except Exception as halt_error:  # noqa: BLE001 - the process ends all the same; both are said
            line += f" (and halting failed: {type(halt_error).__name__}: {halt_error})"
        node.get_logger().fatal(f"{line}; the process ends\n{traceback_text(error)}")
        with _FAILURES_LOCK:
            _FAILURES.append(f"{node.get_name()}: {line}")
        node.context.try_shutdown()

    return on_failure


def process_failures() -> list[str]:
    """What ended this process from a worker thread (process_failure), oldest first."""
    with _FAILURES_LOCK:
        return list(_FAILURES)


@dataclass
class NodeGroup:
    """The nodes one executable contributes to a process, and what starts and stops the threads of
    their own (a pattern's FSM thread). An executable that can share a process with others
    (clhero_bringup's node_host, docs/simulation.md "One process for the loop") builds its nodes
    through a function that returns one of these, from its arguments and the keyword arguments
    every node of it gets (cli_args: its own parameter files and values)."""

    nodes: list[Node]
    start: Callable[[], None] = lambda: None
    stop: Callable[[], None] = lambda: None


def run_node_groups(build_groups: Callable[[list[NodeGroup]], None], args: Optional[list[str]] = None) -> None:
    """The life of a node process: init, build_groups(groups) adds the groups to the list, start
    them, spin every node in one executor, and on the way out (Ctrl-C, SIGTERM, error) stop the
    groups and destroy every node built (also those of a group whose construction failed midway).
    A worker thread that died (process_failure) makes the process exit non-zero, naming it.
    Started by the bring-up, the executor beats on the pipe it was given (executor_heartbeat)."""
    init_for_executable(args)
    groups: list[NodeGroup] = []
    started: list[NodeGroup] = []
    try:  # a worker thread's death (process_failure) ends the spin; its exit status is set below
        build_groups(groups)
        heartbeat_fd = heartbeat_fd_from_environment()
        nodes = [node for group in groups for node in group.nodes]
        if heartbeat_fd is not None and nodes:  # the bring-up hears that the executor runs
            nodes[0].create_timer(HEARTBEAT_PERIOD_S, lambda: beat(heartbeat_fd), clock=steady_clock())
        for group in groups:
            group.start()
            started.append(group)
        with contextlib.suppress(KeyboardInterrupt, ExternalShutdownException):  # the normal ends
            spin_nodes(nodes)
    finally:
        for group in reversed(started):
            group.stop()
        for group in reversed(groups):
            for node in group.nodes:
                node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    failures = process_failures()
    if failures:  # a worker thread died: the bring-up reads the exit status and this line
        raise SystemExit("; ".join(failures))


def run_node_main(node_factory: Callable[[], Node], args: Optional[list[str]] = None) -> None:
    """The main() of a single-node executable."""
    run_node_groups(lambda groups: groups.append(NodeGroup([node_factory()])), args)
