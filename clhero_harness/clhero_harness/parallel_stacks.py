"""Several simulated stacks side by side: one process per job, each in a ROS domain of its own.

The gait study and the terrain benchmark split their runs into shares, one per job. A job is a
spawned process (rclpy and DDS do not survive a fork) that sets its ROS domain, brings up its
own SimulatedRobot (unpinned: pinned simulations of two stacks would share one CPU) and sends
back, through a queue, ("result", payload) per run, ("error", text) if it gives up, and ("done",
index) at the end. `run_jobs` starts the jobs, hands every result to a callback as it comes and
returns the errors; the discovery range stays localhost.
"""

from __future__ import annotations

import multiprocessing
import os
import queue
from typing import Any, Callable, Sequence

from clhero_core.ros_domains import neighbour_domain
#: How long the parent waits for a job to end after its last message [s].
JOB_JOIN_TIMEOUT_S = 30.0


def worker_domain(base: int, index: int) -> int:
    """The ROS domain of job `index`: next to this process' own, among the safe ones (ros_domains)."""
    return neighbour_domain(base, index)


def enter_job_domain(domain: int) -> None:
    """In a job, before anything of ROS starts: its domain, localhost discovery only."""
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"


def split(items: Sequence[Any], jobs: int) -> list[list[Any]]:
    """Round-robin shares (neighbouring items, often of similar cost, go to different jobs)."""
    return [list(items[index::jobs]) for index in range(max(1, jobs))]


def run_jobs(target: Callable, shares: Sequence[Sequence[Any]], arguments: tuple,
             on_result: Callable[[Any], None]) -> list[str]:
    """Run target(index, share, domain, *arguments, results) in one spawned process per non-empty
    share; on_result(payload) for each result as it arrives; the jobs' errors."""
    context = multiprocessing.get_context("spawn")
    results = context.Queue()
    base = int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)
    workers = [context.Process(target=target, args=(index, list(share), worker_domain(base, index), *arguments,
                                                    results), name=f"clhero_job_{index}")
               for index, share in enumerate(shares) if share]
    for worker in workers:
        worker.start()
    errors: list[str] = []
    running = len(workers)
    try:
        while running:
            try:
                kind, payload = results.get(timeout=1.0)
            except queue.Empty:
                if not any(worker.is_alive() for worker in workers):
                    break
                continue
            if kind == "result":
                on_result(payload)
            elif kind == "error":
                errors.append(payload)
            else:
                running -= 1
    finally:
        for worker in workers:
            worker.join(timeout=JOB_JOIN_TIMEOUT_S)
            if worker.is_alive():
                worker.terminate()
    return errors
