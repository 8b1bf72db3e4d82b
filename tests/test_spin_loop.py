"""clhero_core.ros.spinning.spin_nodes: a faulty callback is logged and the node spins on; a callback that
fails because the process is shutting down (Ctrl-C invalidated the context mid-publish) ends the
loop quietly, so a clean shutdown logs no error."""

from __future__ import annotations

from clhero_core.ros.spinning import spin_nodes



class Context:
    def __init__(self) -> None:
        self.running = True

    def ok(self) -> bool:
        return self.running


class Logger:
    def __init__(self) -> None:
        self.errors: list[str] = []

    def error(self, text: str) -> None:
        self.errors.append(text)


class Node:
    def __init__(self, context: Context) -> None:
        self.context, self.logger = context, Logger()

    def get_logger(self) -> Logger:
        return self.logger


class Executor:
    """spin_once runs a callback that raises; `shut_down_first` makes it the shutdown's victim."""

    def __init__(self, context: Context, shut_down_first: bool, spins: int = 3) -> None:
        self.context, self.shut_down_first, self.spins = context, shut_down_first, spins
        self.calls = 0
        self.nodes: list = []

    def add_node(self, node) -> None:
        self.nodes.append(node)

    def remove_node(self, node) -> None:
        self.nodes.remove(node)

    def spin_once(self, timeout_sec: float) -> None:
        self.calls += 1
        if self.calls >= self.spins:
            self.context.running = False
        if self.shut_down_first:
            self.context.running = False
        raise RuntimeError("Failed to publish: publisher's context is invalid")


def test_a_faulty_callback_is_logged_and_the_loop_goes_on():
    context = Context()
    node = Node(context)
    executor = Executor(context, shut_down_first=False, spins=3)
    spin_nodes([node], executor=executor)
    assert executor.calls == 3
    first_lines = [error.splitlines()[0] for error in node.logger.errors[:2]]
    assert first_lines == ["callback raised RuntimeError: Failed to publish: publisher's context is invalid"] * 2
    assert all("Traceback (most recent call last)" in error for error in node.logger.errors[:2])  # where it was
    assert executor.nodes == []


def test_a_callback_failing_because_of_the_shutdown_ends_the_loop_without_an_error():
    context = Context()
    node = Node(context)
    executor = Executor(context, shut_down_first=True)
    spin_nodes([node], executor=executor)
    assert executor.calls == 1 and node.logger.errors == [] and executor.nodes == []
