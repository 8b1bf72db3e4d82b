"""A CAN bus between processes on this machine: a socketcand-protocol server on 127.0.0.1.

Where there is no CAN hardware (and no vcan), processes share a bus through this hub: every
client that opens the channel in raw mode gets every frame any other client sends, as on a real
bus. It speaks the socketcand protocol, so the stock python-can client reaches it::

    can.Bus(interface="socketcand", host="127.0.0.1", port=29536, channel="can0")

and so do CAN tools (`python -m can.logger -i socketcand ...`, `python -m can.viewer ...`).
The hub only ever listens on a loopback address.

    ros2 run clhero_hw_control can_hub --ros-args -p port:=29536 -p channel:=can0
"""

from __future__ import annotations

import contextlib
import ipaddress
import selectors
import socket
import threading
import time
from typing import Optional

from clhero_core.ros.parameters import declare_parameter
from clhero_core.ros.spinning import run_node_main

DEFAULT_PORT = 29536
DEFAULT_CHANNEL = "can0"
#: A client whose unsent output grows past this is too slow to be a bus member: it is dropped [bytes].
MAX_CLIENT_BACKLOG = 1 << 20


class _Client:
    def __init__(self, connection: socket.socket) -> None:
        self.connection = connection
        self.inbox = b""
        self.outbox = bytearray()
        self.opened = False
        self.raw = False


def frame_text(can_id: int, data: bytes, timestamp: float) -> bytes:
    """The socketcand `frame` message of one standard or extended frame."""
    identifier = f"{can_id:03X}" if can_id <= 0x7FF else f"{can_id:08X}"
    return f"< frame {identifier} {timestamp:.6f} {data.hex().upper()} >".encode("ascii")


def parse_send(text: str) -> Optional[tuple[int, bytes]]:
    """(id, data) of a `< send ID DLC B0 B1 ... >` message, None when malformed."""
    parts = text.strip("<> ").split()
    if len(parts) < 3 or parts[0] != "send":
        return None
    try:
        can_id, length = int(parts[1], 16), int(parts[2], 16)
        data = bytes(int(byte, 16) for byte in parts[3:3 + length])
    except ValueError:
        return None
    if len(data) != length or length > 8 or can_id > 0x1FFFFFFF:
        return None
    return can_id, data


class CanHub:
    """The hub: accept clients, relay each client's frames to all the others (one thread)."""

    def __init__(self, host: str = "127.0.0.1", port: int = DEFAULT_PORT, channel: str = DEFAULT_CHANNEL) -> None:
        if not ipaddress.ip_address(socket.gethostbyname(host)).is_loopback:
            raise ValueError(f"the CAN hub listens on loopback addresses only, not {host}")
        self.channel = channel
        self._selector = selectors.DefaultSelector()
        self._listener = socket.create_server((host, port), reuse_port=False)
        self._listener.setblocking(False)
        self.port = self._listener.getsockname()[1]
        self._selector.register(self._listener, selectors.EVENT_READ, None)
        self._clients: dict[socket.socket, _Client] = {}
        self._running = False
        self._thread: Optional[threading.Thread] = None

    def start(self) -> "CanHub":
        self._running = True
        self._thread = threading.Thread(target=self.serve, name="can-hub", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._running = False
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        for client in list(self._clients.values()):
            self._drop(client)
        self._selector.close()
        self._listener.close()

    def serve(self) -> None:
        self._running = True
        while self._running:
            for key, events in self._selector.select(timeout=0.1):
                if key.data is None:
                    self._accept()
                    continue
                client = key.data
                if events & selectors.EVENT_READ:
                    self._read(client)
                if events & selectors.EVENT_WRITE and client.connection in self._clients:
                    self._flush(client)

    def _accept(self) -> None:
        try:
            connection, _ = self._listener.accept()
        except BlockingIOError:
            return
        connection.setblocking(False)
        connection.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        client = _Client(connection)
        self._clients[connection] = client
        self._selector.register(connection, selectors.EVENT_READ, client)
        self._queue(client, b"< hi >")

    def _read(self, client: _Client) -> None:
        try:
            chunk = client.connection.recv(65536)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            chunk = b""
        if not chunk:
            self._drop(client)
            return
        client.inbox += chunk
        while True:
            start, end = client.inbox.find(b"<"), client.inbox.find(b">")
            if start < 0 or end < 0:
                if start < 0:
                    client.inbox = b""
                return
            message, client.inbox = client.inbox[start:end + 1].decode("ascii", "replace"), client.inbox[end + 1:]
            self._handle(client, message)

    def _handle(self, client: _Client, message: str) -> None:
        words = message.strip("<> ").split()
        if not words:
            return
        if words[0] == "open":
            if len(words) == 2 and words[1] == self.channel:
                client.opened = True
                self._queue(client, b"< ok >")
            else:
                self._queue(client, f"< error no such channel, this hub serves {self.channel} >".encode("ascii"))
        elif words[0] == "rawmode" and client.opened:
            client.raw = True
            self._queue(client, b"< ok >")
        elif words[0] == "send" and client.raw:
            frame = parse_send(message)
            if frame is not None:
                self._relay(client, *frame)
        elif words[0] == "echo":
            self._queue(client, b"< echo >")

    def _relay(self, sender: _Client, can_id: int, data: bytes) -> None:
        text = frame_text(can_id, data, time.time())
        for client in list(self._clients.values()):
            if client is not sender and client.raw:
                self._queue(client, text)

    def _queue(self, client: _Client, text: bytes) -> None:
        client.outbox += text
        if len(client.outbox) > MAX_CLIENT_BACKLOG:
            self._drop(client)
            return
        self._flush(client)

    def _flush(self, client: _Client) -> None:
        try:
            sent = client.connection.send(client.outbox)
        except (BlockingIOError, InterruptedError):
            sent = 0
        except OSError:
            self._drop(client)
            return
        del client.outbox[:sent]
        events = selectors.EVENT_READ | (selectors.EVENT_WRITE if client.outbox else 0)
        self._selector.modify(client.connection, events, client)

    def _drop(self, client: _Client) -> None:
        if self._clients.pop(client.connection, None) is None:
            return
        # KeyError: never registered (dropped while connecting); ValueError: its socket is closed already
        with contextlib.suppress(KeyError, ValueError):
            self._selector.unregister(client.connection)
        client.connection.close()


def main(args: Optional[list[str]] = None) -> None:
    """The `can_hub` executable: the hub as a ROS node (parameters host, port, channel)."""
    from rclpy.node import Node

    class CanHubNode(Node):
        def __init__(self) -> None:
            super().__init__("can_hub")
            host = declare_parameter(self, "host", "127.0.0.1", "Loopback address to listen on")
            port = declare_parameter(self, "port", DEFAULT_PORT, "TCP port (socketcand protocol)", 1, 65535)
            channel = declare_parameter(self, "channel", DEFAULT_CHANNEL, "The bus' channel name")
            self.hub = CanHub(host, port, channel).start()
            self.get_logger().info(f"CAN hub on {host}:{self.hub.port}, channel {channel} (socketcand protocol)")

        def destroy_node(self) -> None:
            self.hub.stop()
            super().destroy_node()

    run_node_main(CanHubNode, args)


if __name__ == "__main__":
    main()
