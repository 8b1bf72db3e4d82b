"""A recording's messages as the nodes see them: CDR decoded by rclpy into the message classes
(clhero_core/recording reads the file; this turns its bytes into messages)."""

from __future__ import annotations

from typing import Any, Iterator

from rclpy.serialization import deserialize_message

from ..recording.reader import Recording, RecordedMessage
from .messages import message_class


def decoded(message: RecordedMessage) -> Any:
    """The message object, exactly as a subscription would have handed it over."""
    return deserialize_message(message.data, message_class(message.type_name))


def decoded_on(recording: Recording, *topics: str) -> Iterator[tuple[RecordedMessage, Any]]:
    """(record, message) for these topics, in log-time order."""
    for record in recording.on(*topics):
        yield record, decoded(record)
