"""The ROS domains the scripts, the tests and the parallel jobs pick stay where DDS ports cannot
meet Linux's ephemeral ports (clhero_core.ros_domains; no ROS)."""

from __future__ import annotations

import os
import pathlib
import random
import re
import subprocess
import sys

import pytest

from clhero_core.ros_domains import (EPHEMERAL_PORTS_FROM, SAFE_DOMAIN_IDS, SAFE_PARTICIPANTS, DomainClaim,
    highest_port, neighbour_domain, pick_run_domain, run_domain)

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_every_safe_domain_keeps_its_ports_below_the_ephemeral_range_and_the_next_one_does_not():
    assert all(highest_port(domain) < EPHEMERAL_PORTS_FROM for domain in SAFE_DOMAIN_IDS)
    assert highest_port(SAFE_DOMAIN_IDS[-1] + 1, participants=1) >= EPHEMERAL_PORTS_FROM
    assert highest_port(SAFE_DOMAIN_IDS[-1], SAFE_PARTICIPANTS + 5) >= EPHEMERAL_PORTS_FROM  # the count is tight
    assert 0 not in SAFE_DOMAIN_IDS  # every unconfigured ROS user's domain


def test_neighbours_wrap_within_the_safe_domains_and_stay_distinct():
    for base in (SAFE_DOMAIN_IDS[0], 50, SAFE_DOMAIN_IDS[-1]):
        neighbours = [neighbour_domain(base, offset) for offset in range(len(SAFE_DOMAIN_IDS))]
        assert sorted(neighbours) == list(SAFE_DOMAIN_IDS)
        assert neighbours[0] == base
    assert neighbour_domain(SAFE_DOMAIN_IDS[-1], 1) == SAFE_DOMAIN_IDS[0]
    assert neighbour_domain(SAFE_DOMAIN_IDS[0], -1) == SAFE_DOMAIN_IDS[-1]
    assert neighbour_domain(100, 50) == 49  # the shared test stack of a run on 100


def test_claims_take_distinct_domains_skip_the_avoided_and_give_them_back(tmp_path):
    first = DomainClaim(100, avoid=(7,), folder=tmp_path)
    second = DomainClaim(100, avoid=(7,), folder=tmp_path)  # 100 is held: the next one, wrapping past 101
    third = DomainClaim(1, avoid=(1, 2), folder=tmp_path)  # 1 and 2 avoided (2 also held by no one)
    assert (first.domain, second.domain, third.domain) == (100, 101, 3)
    assert DomainClaim(101, folder=tmp_path).domain == 1  # 101 held: it wraps to the first safe domain
    first.release()
    assert DomainClaim(100, folder=tmp_path).domain == 100  # given back


def test_a_killed_holder_gives_its_domain_back_and_a_live_one_keeps_it(tmp_path):
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; from clhero_core.ros_domains import DomainClaim;"
                               f" claim = DomainClaim(40, folder=__import__('pathlib').Path({str(tmp_path)!r}));"
                               " print(claim.domain, flush=True); time.sleep(60)"],
                              stdout=subprocess.PIPE, text=True, env=dict(os.environ))
    try:
        assert holder.stdout.readline().strip() == "40"
        assert DomainClaim(40, folder=tmp_path).domain == 41  # held by the live process
    finally:
        holder.kill()
        holder.wait()
    assert DomainClaim(40, folder=tmp_path).domain == 40


def test_a_claim_of_every_domain_says_so(tmp_path):
    with pytest.raises(RuntimeError, match="every safe ROS domain"):
        DomainClaim(1, avoid=SAFE_DOMAIN_IDS, folder=tmp_path)


def test_a_run_picks_a_safe_domain_unless_one_is_set(monkeypatch):
    generator = random.Random(7)
    assert {pick_run_domain(generator) for _ in range(3000)} == set(SAFE_DOMAIN_IDS)
    monkeypatch.setenv("ROS_DOMAIN_ID", "42")
    assert run_domain() == 42
    monkeypatch.setenv("ROS_DOMAIN_ID", "")
    chosen = run_domain()
    assert chosen in SAFE_DOMAIN_IDS and int(os.environ["ROS_DOMAIN_ID"]) == chosen


@pytest.mark.parametrize("script, variable, values", [
    ("scripts/with_env.sh", "RANDOM", (0, 1, 100, 101, 32767)),  # bash's RANDOM: 0..32767
    (".ci/run", "$", (1, 100, 101, 4194303, 4194304)),  # a pid: 1..4194304 (pid_max)
])
def test_the_scripts_pick_their_domain_among_the_safe_ones(script, variable, values):
    expression = re.search(r"\$\(\((.*?)\)\)", next(line for line in (ROOT / script).read_text().splitlines()
                                                   if "ROS_DOMAIN_ID" in line and "$((" in line)).group(1)
    name = "RANDOM" if variable == "RANDOM" else "$$"
    assert name in expression
    for value in values:
        evaluated = subprocess.run(["bash", "-c", f"echo $(( {expression.replace(name, str(value))} ))"],
                                   capture_output=True, text=True, check=True).stdout
        assert int(evaluated) in SAFE_DOMAIN_IDS, (script, value, evaluated)
