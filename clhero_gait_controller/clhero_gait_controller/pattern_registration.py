"""A pattern's registration with the gait pattern interface, retried until it is accepted.

Start order does not matter: the registration waits for the service, and for the order topic to
match (so that no start order is missed), and retries every `retry_period`; a manager that
restarts (and no longer lists the pattern) gets the registration again.
"""

from __future__ import annotations

import threading
import time
from typing import Callable, Iterable, Iterator, Optional

from rclpy.node import Node

from clhero_core.ros.services import call_blocking
from clhero_core.ros.topics import REGISTER_GAIT_PATTERN
from clhero_msgs.srv import RegisterGaitPattern

from .response_codes import RegisterAnswer

#: Before registering, wait this long for the order topic to match (so that no start is missed).
ORDER_TOPIC_MATCH_TIMEOUT_S = 5.0
ORDER_TOPIC_POLL_S = 0.01
#: How long the first registration attempt waits for the answer [s]; each one after waits twice as
#: long, up to REGISTRATION_ANSWER_TIMEOUT_S. An answer is lost now and then (the interface's
#: response sent before its writer matched this client's reader: "failed to send response"), and
#: in lockstep the pattern's orders wait for it, so the first attempt is asked again soon; a loaded
#: start (two stacks starting at once on two cores) answered after more than 1 s, which the longer
#: waits cover. A request sent again carries the same instance id and is answered as the first was
#: (RegisterGaitPattern), so asking again changes nothing.
REGISTRATION_FIRST_ANSWER_TIMEOUT_S = 1.0
REGISTRATION_ANSWER_TIMEOUT_S = 5.0


def registration_answer_timeouts() -> Iterator[float]:
    """How long the attempts in a row wait for their answers [s]: the first
    REGISTRATION_FIRST_ANSWER_TIMEOUT_S, each next one twice as long, up to REGISTRATION_ANSWER_TIMEOUT_S."""
    timeout = REGISTRATION_FIRST_ANSWER_TIMEOUT_S
    while True:
        yield timeout
        timeout = min(2.0 * timeout, REGISTRATION_ANSWER_TIMEOUT_S)


class PatternRegistration:
    """Registers the pattern from a thread of its own (run) until stopped.

    The request is built when run() starts (`make_request`), once the pattern's states are attached.
    """

    def __init__(self, node: Node, pattern_name: str, make_request: Callable[[], RegisterGaitPattern.Request],
                 order_subscription, retry_period: float, stopping: threading.Event,
                 on_registered: Callable[[Optional[int]], None] = lambda last_order_id: None) -> None:
        self._node = node
        self._on_registered = on_registered  # (the interface's last order id), None when unlisted
        self._pattern_name = pattern_name
        self._make_request = make_request
        self._order_subscription = order_subscription
        self._retry_period = retry_period
        self._stopping = stopping
        self._client = node.create_client(RegisterGaitPattern, REGISTER_GAIT_PATTERN)
        self.registered = threading.Event()

    def check_listed(self, registered_patterns: Iterable[str]) -> None:
        """A manager status: if it does not list this pattern (a restarted manager), register again."""
        if self.registered.is_set() and self._pattern_name not in registered_patterns:
            self._node.get_logger().warning("the gait pattern interface does not list this pattern: re-registering")
            self.registered.clear()
            self._on_registered(None)

    def run(self) -> None:
        request = self._make_request()
        logger = self._node.get_logger()
        answer_timeouts = registration_answer_timeouts()
        while not self._stopping.is_set() and self._node.context.ok():
            if self.registered.is_set():
                self._stopping.wait(self._retry_period)
                continue
            if not self._client.wait_for_service(timeout_sec=self._retry_period):
                continue
            deadline = time.monotonic() + ORDER_TOPIC_MATCH_TIMEOUT_S
            while self._order_subscription.get_publisher_count() == 0 and time.monotonic() < deadline:
                self._stopping.wait(ORDER_TOPIC_POLL_S)
            response = call_blocking(self._client, request, timeout=max(next(answer_timeouts), self._retry_period))
            if response is None:
                continue
            answer_timeouts = registration_answer_timeouts()
            if response.ans == RegisterAnswer.SUCCESS:
                self._on_registered(response.last_order_id)
                self.registered.set()
                logger.info(f"registered as {self._pattern_name}")
            elif response.ans == RegisterAnswer.DUPLICATE_NAME:
                logger.warning(f"registration refused, retrying: {response.message}", throttle_duration_sec=5.0)
                self._stopping.wait(self._retry_period)
            else:
                logger.error(f"registration refused for good ({response.ans}): {response.message}")
                return
