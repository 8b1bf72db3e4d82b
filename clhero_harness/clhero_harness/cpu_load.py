"""Load beside a run: one process that keeps a core busy.

What the suite and the benchmarks put beside a lockstep run to show that its figures do not depend
on the machine's load (docs/simulation.md "Lockstep", docs/gait-search.md "Repeatable"). It is a
load, not a worker: the simulations themselves run as Dask tasks (study_cluster.py).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import time
from typing import Iterator

#: How long the load spins unless the block ends first [s].
DEFAULT_BUSY_S = 120.0


def keep_a_core_busy(seconds: float) -> None:
    """Spin for this long (the load a loaded machine puts beside a run)."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        pass


@contextlib.contextmanager
def a_busy_core(seconds: float = DEFAULT_BUSY_S) -> Iterator[None]:
    """A process keeping one core busy while the block runs (ended with it, or after `seconds`)."""
    busy = multiprocessing.get_context("spawn").Process(target=keep_a_core_busy, args=(seconds,), daemon=True)
    busy.start()
    try:
        yield
    finally:
        busy.terminate()
        busy.join()
