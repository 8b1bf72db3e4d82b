"""ROS domain ids that are safe to pick per run on Linux (no ROS import: scripts and tests use it first).

Fast DDS (as every RTPS implementation) derives its UDP ports from the domain id: participant
`p` of domain `d` listens on 7400 + 250 d + 10 + 2 p (discovery) and + 11 + 2 p (user data),
the multicast ports 7400 + 250 d (+ 1). Linux hands out ephemeral ports from 32768 up
(/proc/sys/net/ipv4/ip_local_port_range), so a domain above 101 puts its ports where any other
socket on the host may already sit, and a participant may fail to bind or meet a stranger's
traffic. Ids 1-101 keep every port of up to SAFE_PARTICIPANTS participants below the range; 0 is
left out, as it is the domain of every ROS user who sets nothing.
"""

from __future__ import annotations

import fcntl
import os
import random
import tempfile
from pathlib import Path
from typing import IO, Iterable, Optional

#: RTPS port mapping (DDSI-RTPS 2.x, 9.6.1.1): port base, domain gain, participant gain, offsets.
PORT_BASE, DOMAIN_GAIN, PARTICIPANT_GAIN = 7400, 250, 2
DISCOVERY_UNICAST_OFFSET, USER_UNICAST_OFFSET = 10, 11
#: The lowest port of Linux's default ephemeral range.
EPHEMERAL_PORTS_FROM = 32768
FIRST_SAFE_DOMAIN_ID, LAST_SAFE_DOMAIN_ID = 1, 101
SAFE_DOMAIN_IDS = range(FIRST_SAFE_DOMAIN_ID, LAST_SAFE_DOMAIN_ID + 1)
#: Participants per domain (processes with a node, tools included) whose ports stay below the range
#: in the highest safe domain.
SAFE_PARTICIPANTS = 50


def highest_port(domain_id: int, participants: int = SAFE_PARTICIPANTS) -> int:
    """The highest UDP port that `participants` participants of a domain listen on."""
    return PORT_BASE + DOMAIN_GAIN * domain_id + USER_UNICAST_OFFSET + PARTICIPANT_GAIN * (participants - 1)


def neighbour_domain(base: int, offset: int) -> int:
    """The safe domain `offset` after `base` (wrapping within SAFE_DOMAIN_IDS): the shared test stack's,
    a parallel job's. Distinct offsets below len(SAFE_DOMAIN_IDS) give distinct domains."""
    return FIRST_SAFE_DOMAIN_ID + (base - FIRST_SAFE_DOMAIN_ID + offset) % len(SAFE_DOMAIN_IDS)


def pick_run_domain(generator: Optional[random.Random] = None) -> int:
    """A safe domain for one run (a test session, a benchmark): chosen at random, so that two runs
    side by side seldom meet (each also keeps discovery on localhost)."""
    return (generator or random).choice(SAFE_DOMAIN_IDS)


def run_domain() -> int:
    """This run's domain: ROS_DOMAIN_ID where the caller set it, else a new one (and set it)."""
    chosen = os.environ.get("ROS_DOMAIN_ID", "")
    if not chosen.strip():
        chosen = str(pick_run_domain())
        os.environ["ROS_DOMAIN_ID"] = chosen
    return int(chosen)


#: Where the domain claims of this host are kept (one lock file per claimed domain).
CLAIMS_FOLDER = Path(tempfile.gettempdir()) / "clhero-ros-domains"


class DomainClaim:
    """A safe ROS domain held by this process on this host until released (or the process ends).

    Several simulated stacks on one host (Dask workers, the test suite's shared stack) each need a
    domain of their own: a claim takes the first domain from `first` on (wrapping within
    SAFE_DOMAIN_IDS, skipping `avoid`) whose lock file no other holder has locked. The lock is a
    flock on an open file, so a process that dies, even killed, gives its domain back at once."""

    def __init__(self, first: int, avoid: Iterable[int] = (), folder: Path = CLAIMS_FOLDER) -> None:
        skipped = set(avoid)
        folder.mkdir(parents=True, exist_ok=True)
        self._lock: Optional[IO[str]] = None
        for offset in range(len(SAFE_DOMAIN_IDS)):
            domain = neighbour_domain(first, offset)
            if domain in skipped:
                continue
            lock = (folder / f"{domain}.lock").open("a+")
            try:
                fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                lock.close()
                continue
            lock.seek(0)
            lock.truncate()
            lock.write(f"{os.getpid()}\n")
            lock.flush()
            self._lock, self.domain = lock, domain
            return
        raise RuntimeError(f"every safe ROS domain ({FIRST_SAFE_DOMAIN_ID}-{LAST_SAFE_DOMAIN_ID}) is claimed on this "
                           f"host or avoided (claims in {folder})")

    def release(self) -> None:
        """Give the domain back (closing the lock file unlocks it)."""
        if self._lock is not None:
            self._lock.close()
            self._lock = None
