"""Worker threads whose death is heard: a thread the robot cannot do without (the physics loop,
the EPOS cycle, the drives' reconfiguration, a recorder's writer) that ends with an exception
calls its owner's `on_failure(thread_name, error)`, which halts what it drives and ends the
process (clhero_core.ros.spinning.process_failure: an ERROR with the traceback, a non-zero exit
the bring-up reports). Plain Python: the owners' cores use it without ROS."""

from __future__ import annotations

import threading
import traceback
from typing import Callable

#: What a guarded thread calls when it dies: (the thread's name, the exception).
FailureHandler = Callable[[str, BaseException], None]


def describe_failure(thread_name: str, error: BaseException) -> str:
    """One line for a dead thread: its name and the exception (the traceback goes separately)."""
    return f"thread {thread_name} died: {type(error).__name__}: {error}"


def traceback_text(error: BaseException) -> str:
    return "".join(traceback.format_exception(type(error), error, error.__traceback__))


def start_guarded(target: Callable[[], None], name: str, on_failure: FailureHandler,
                  daemon: bool = True) -> threading.Thread:
    """Start target in a thread named `name`; an exception that ends it goes to on_failure."""

    def run() -> None:
        try:
            target()
        except BaseException as error:  # noqa: BLE001 - whatever ends the thread is reported, never lost
            on_failure(name, error)

    thread = threading.Thread(target=run, name=name, daemon=daemon)
    thread.start()
    return thread
