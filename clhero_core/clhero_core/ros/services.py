"""Service calls from threads and from inside callbacks, and what the graph holds."""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable, Optional

from rclpy.client import Client
from rclpy.node import Node

def call_async_with_event(client: Client, request: Any) -> tuple[Any, threading.Event]:
    """Send a request; the Event is set when the response has arrived."""
    done = threading.Event()
    future = client.call_async(request)
    future.add_done_callback(lambda _: done.set())
    return future, done


def wait_for_response(client: Client, future: Any, done: threading.Event, timeout: float) -> Optional[Any]:
    """The response of call_async_with_event, or None (and the request forgotten) on timeout."""
    if not done.wait(timeout):
        client.remove_pending_request(future)
        return None
    return future.result()


def call_blocking(client: Client, request: Any, timeout: float) -> Optional[Any]:
    """Call a service from a thread that is not spinning the client's node; None on timeout.

    The response is delivered by the executor spinning the node in another thread; waiting on
    an Event (not spin_until_future_complete) keeps round trips at about half a millisecond.
    """
    future, done = call_async_with_event(client, request)
    return wait_for_response(client, future, done, timeout)


@dataclass
class _PendingCall:
    request: Any
    on_response: Callable[[Optional[Any]], None]
    send_by: float  # monotonic: given up if the service is not discovered by then
    timeout_s: float
    future: Any = None
    answer_by: float = math.inf


class AsyncCaller:
    """Service calls that never wait: the response (None when the service was not discovered
    within the discovery timeout or did not answer within the timeout) goes to on_response on the
    node's executor thread. For a node whose timers guard the robot (docs/design-notes.md §5): a
    callback that waited for an answer would hold them all. `check()` sends what waited for the
    service and gives up on what is overdue: call it from a steady timer (CHECK_PERIOD_S)."""

    #: How often the owner calls check() [s]: the resolution of the timeouts.
    CHECK_PERIOD_S = 0.02

    def __init__(self, node: Node, service_type: Any, service_name: str,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self._client = node.create_client(service_type, service_name)
        self._clock = clock
        self._pending: list[_PendingCall] = []
        self._lock = threading.Lock()

    def call(self, request: Any, on_response: Callable[[Optional[Any]], None], timeout_s: float,
             discovery_timeout_s: float = 0.0) -> None:
        call = _PendingCall(request, on_response, self._clock() + max(timeout_s, discovery_timeout_s), timeout_s)
        with self._lock:
            self._pending.append(call)
        self._send_if_ready(call)

    def check(self) -> None:
        now = self._clock()
        with self._lock:
            waiting = list(self._pending)
        for call in waiting:
            if call.future is None:
                if not self._send_if_ready(call) and now > call.send_by:
                    self._finish(call, None)
            elif now > call.answer_by:
                self._client.remove_pending_request(call.future)
                self._finish(call, None)

    def _send_if_ready(self, call: _PendingCall) -> bool:
        if call.future is not None or not self._client.service_is_ready():
            return call.future is not None
        call.answer_by = self._clock() + call.timeout_s
        call.future = self._client.call_async(call.request)
        call.future.add_done_callback(lambda future: self._finish(call, future.result()))
        return True

    def _finish(self, call: _PendingCall, response: Optional[Any]) -> None:
        with self._lock:
            if call not in self._pending:
                return  # answered and timed out at once: the first one counts
            self._pending.remove(call)
        call.on_response(response)


def fully_qualified_names(node: Node) -> set[str]:
    """Fully qualified names of the nodes in the graph."""
    return {(namespace.rstrip("/") + "/" + name) for name, namespace in node.get_node_names_and_namespaces()}
