"""Many simulations as Dask tasks: the cluster a study runs on, each worker's ROS domain, progress.

The gait study, the terrain benchmark and the gait search (docs/gait-search.md) hand every
simulation to Dask (dask.distributed) as one task: a fresh simulated stack in the worker's own
ROS domain, its figures returned. By default the cluster is a local one, one single-threaded
worker process per core, its scheduler on 127.0.0.1; `--scheduler tcp://HOST:PORT` uses a
running one instead (`dask scheduler`, and `dask worker tcp://HOST:PORT --nthreads 1` on each
machine, started in the suite's environment). Dask does what a study needs from an engine: a
worker that dies loses its running task, which the scheduler runs again on another worker (up to
`distributed.scheduler.allowed-failures` times); the studies write every result to disk as it
arrives, so a Ctrl-C loses only the running tasks and a rerun resumes.

Each worker claims a ROS domain of its own on its host when it starts (WorkerRosDomain, with
clhero_core.ros_domains.DomainClaim) and keeps discovery on localhost, so two stacks never meet.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Iterator, Optional, Sequence

from distributed import Client, LocalCluster, wait
from distributed.diagnostics.plugin import WorkerPlugin
from tqdm import tqdm

from clhero_core.ros_domains import DomainClaim, neighbour_domain, run_domain

#: How often the progress bar looks at the running tasks [s of wall time].
PROGRESS_PERIOD_S = 1.0
#: How long a cluster's workers may take to start or join [s].
WORKERS_TIMEOUT_S = 120.0
#: How long connecting to a scheduler may take before it counts as not there [s].
SCHEDULER_CONNECT_TIMEOUT_S = 10.0


class ClusterUnavailable(RuntimeError):
    """The cluster has no worker to run on (the studies' commands say so and exit 1)."""


class WorkerRosDomain(WorkerPlugin):
    """On every worker, before its first task: a ROS domain of its own on its host (claimed from
    `first` on, never one in `avoid`) and localhost discovery, for the stacks its tasks start."""

    name = "clhero-ros-domain"

    def __init__(self, first: int, avoid: Sequence[int] = ()) -> None:
        self.first, self.avoid = first, tuple(avoid)
        self.claim: Optional[DomainClaim] = None

    def setup(self, worker) -> None:
        self.claim = DomainClaim(self.first, self.avoid)
        os.environ["ROS_DOMAIN_ID"] = str(self.claim.domain)
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

    def teardown(self, worker) -> None:
        if self.claim is not None:
            self.claim.release()


@dataclass(frozen=True)
class ClusterChoice:
    """Where a study's tasks run: a scheduler's address, or a local cluster of `workers`."""

    scheduler: Optional[str] = None
    workers: int = 0  # 0: one per core

    @property
    def local_workers(self) -> int:
        return self.workers or os.cpu_count() or 1


def add_cluster_arguments(parser: argparse.ArgumentParser) -> None:
    """--scheduler and --workers, the same on every study."""
    parser.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                        help="run the simulations on this Dask scheduler's workers (default: a local cluster)")
    parser.add_argument("--workers", type=int, default=0,
                        help="workers of the local cluster (default: one per core; each runs one stack at a time)")


def cluster_choice(options: argparse.Namespace, parser: argparse.ArgumentParser) -> ClusterChoice:
    if options.workers < 0:
        parser.error("--workers must be 0 (one per core) or more")
    if options.scheduler is not None and not options.scheduler.startswith(("tcp://", "tls://", "inproc://")):
        parser.error(f"--scheduler must be an address like tcp://HOST:PORT, got {options.scheduler!r}")
    return ClusterChoice(options.scheduler, options.workers)


@contextmanager
def study_client(choice: ClusterChoice, say: Callable[[str], None] = print) -> Iterator[Client]:
    """A client of the chosen cluster with every worker in a ROS domain of its own (from the one
    after this process' own on); a local cluster is shut down at the end."""
    base = run_domain()
    cluster = None
    if choice.scheduler is None:
        cluster = LocalCluster(n_workers=choice.local_workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
    try:
        try:
            client = Client(cluster if cluster is not None else choice.scheduler, timeout=SCHEDULER_CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError) as error:
            raise ClusterUnavailable(f"no Dask scheduler at {choice.scheduler}: {error}") from None
        try:
            client.register_plugin(WorkerRosDomain(neighbour_domain(base, 1), avoid=(base,)))
            try:  # a local cluster's every worker; a scheduler's first (more may join later)
                client.wait_for_workers(choice.local_workers if cluster is not None else 1, timeout=WORKERS_TIMEOUT_S)
            except TimeoutError:
                raise ClusterUnavailable(f"no Dask worker joined {choice.scheduler or 'the local cluster'} within "
                                   f"{WORKERS_TIMEOUT_S:g} s (start one with: dask worker {choice.scheduler} "
                                   "--nthreads 1)") from None
            workers = len(client.scheduler_info(n_workers=-1)["workers"])
            where = f"a local Dask cluster of {workers} workers" if cluster is not None else \
                f"the Dask scheduler {choice.scheduler} ({workers} workers now)"
            link = client.dashboard_link if _has_dashboard(client) else None
            say(f"Running on {where}" + (f"; dashboard: {link}" if link else ""))
            yield client
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()


def _has_dashboard(client: Client) -> bool:
    return "dashboard" in client.scheduler_info(n_workers=0).get("services", {})


@dataclass
class TaskReport:
    """What run_tasks saw: the tasks that failed, with why, and how many finished."""

    failed: list[str]
    done: int


def run_tasks(client: Client, function: Callable, items: Iterable[Any], arguments: tuple,
              on_result: Callable[[Any, Any], str], total: int, label_of: Callable[[Any], str] = str,
              payload_of: Callable[[Any], Any] = lambda item: item,
              on_failure: Callable[[Any, BaseException], None] = lambda item, error: None,
              ahead: Optional[Callable[[], int]] = None, unit: str = "run") -> TaskReport:
    """function(payload_of(item), *arguments) for every item as one Dask task (a worker death
    retried by the scheduler); on_result(item, result) in this process as each finishes (the
    caller writes it to disk there) says what it was, printed as a line; on_failure(item, error)
    for a task that raised. Items are taken as they are needed: all at once, or with `ahead`
    only that many in flight (a search that decides the next item from the results so far).
    On a terminal a progress bar of done, running and failed tasks with the time left (the lines
    carry the count and the time left too); `total` is how many items there will be."""
    pending_items = iter(items)
    futures: dict[Any, Any] = {}
    failed: list[str] = []
    done = 0
    started = time.monotonic()

    def submit_more() -> None:
        while ahead is None or len(futures) < ahead():
            item = next(pending_items, _NO_MORE)
            if item is _NO_MORE:
                return
            key = f"clhero-{label_of(item)}-{time.time_ns()}"
            futures[client.submit(function, payload_of(item), *arguments, key=key, pure=False)] = item

    submit_more()
    with tqdm(total=total, unit=unit, dynamic_ncols=True, disable=None) as bar:
        while futures:
            try:
                finished = wait(list(futures), timeout=PROGRESS_PERIOD_S, return_when="FIRST_COMPLETED").done
            except TimeoutError:  # none finished within the period: only the bar moves on
                finished = set()
            for future in finished:
                item = futures.pop(future)
                if future.status == "finished":
                    done += 1
                    text = on_result(item, future.result())
                else:
                    error = future.exception()
                    on_failure(item, error)
                    failed.append(f"{label_of(item)}: {type(error).__name__}: {error}")
                    text = f"failed: {failed[-1]}"
                counted = done + len(failed)
                elapsed = time.monotonic() - started
                bar.write(f"[{counted:>3}/{total}] {text} ({elapsed:.0f} s, about "
                          f"{max(0, total - counted) * elapsed / counted:.0f} s left)")
                bar.update(1)
            submit_more()
            bar.set_postfix_str(f"running {running_tasks(client, {future.key for future in futures})}, "
                                f"failed {len(failed)}")
    return TaskReport(failed, done)


#: The end of run_tasks' items.
_NO_MORE = object()


def worker_threads(client: Client) -> int:
    """How many tasks the cluster runs at once now (every worker's threads)."""
    return max(1, sum(client.nthreads().values()))


def running_tasks(client: Client, keys: set) -> int:
    """How many of these tasks run now: those on a worker, at most its threads each (the rest
    wait in its queue)."""
    threads = client.nthreads()
    return sum(min(threads.get(worker, 1), sum(1 for key in tasks if key in keys))
               for worker, tasks in client.processing().items())


def run_study_command(main: Callable[[], int], program: str) -> None:
    """A study's console entry: main()'s status, and on Ctrl-C what was done stays on disk and the
    command says how to resume (exit 130), however it was started: a shell that starts a job in
    the background (`&`, CI) hands it SIGINT ignored, and Python then never raises
    KeyboardInterrupt, so Python's own handler is installed here."""
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        print(f"\n{program}: interrupted; run it again with the same --output to resume", file=sys.stderr)
        sys.exit(130)
