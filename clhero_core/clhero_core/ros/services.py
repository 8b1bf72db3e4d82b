"""Service calls from threads and from inside callbacks, and what the graph holds."""

from __future__ import annotations

import threading
from typing import Any, Optional

import rclpy
from rclpy.client import Client
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from .spinning import SpinThread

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


class ServiceCaller:
    """Blocking service calls usable from inside a callback of another node.

    A node's callback cannot wait for a response its own executor must deliver, so the client
    lives on a private node spun by a private executor thread.
    """

    def __init__(self, owner: Node, service_type: Any, service_name: str) -> None:
        # Wall time: the caller only waits for answers; on sim time it would handle every /clock.
        self._node = rclpy.create_node(f"{owner.get_name()}_caller", namespace=owner.get_namespace(),
                                       context=owner.context, start_parameter_services=False,
                                       parameter_overrides=[Parameter("use_sim_time", value=False)])
        self._client = self._node.create_client(service_type, service_name)
        self._spinner = SpinThread([self._node], SingleThreadedExecutor(context=owner.context),
                                   name=f"{service_name}_caller")

    def call(self, request: Any, timeout: float, discovery_timeout: float = 0.0) -> Optional[Any]:
        """The response, or None when the service was not found within discovery_timeout (or
        timeout, if longer) or did not answer within timeout."""
        if not self._client.service_is_ready() and \
                not self._client.wait_for_service(timeout_sec=max(timeout, discovery_timeout)):
            return None
        return call_blocking(self._client, request, timeout)

    def destroy(self) -> None:
        self._spinner.stop()
        self._node.destroy_node()


def fully_qualified_names(node: Node) -> set[str]:
    """Fully qualified names of the nodes in the graph."""
    return {(namespace.rstrip("/") + "/" + name) for name, namespace in node.get_node_names_and_namespaces()}
