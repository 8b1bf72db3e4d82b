"""What each test file costs: wall seconds and CPU seconds (a pytest plugin that conftest.py registers).

CPU seconds are this process' own and those of every process it started and waited for (the
bring-ups' nodes, the benchmarks' stacks: `resource.RUSAGE_CHILDREN`), so a file whose stack runs in
other processes is charged for them. At the end of a run the files are listed by wall time and the
figures written (atomically) to output/suite_costs.json, the numbers docs/tests.md quotes.
"""

from __future__ import annotations

import resource
import time
from pathlib import Path

import pytest

from clhero_core.atomic_files import write_json_atomically

#: Where the figures go, relative to the repository root.
COSTS_FILE = Path("output") / "suite_costs.json"
#: Files listed in the terminal summary (the rest are in the JSON file).
LISTED_FILES = 25


def _cpu_seconds() -> float:
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


class SuiteCosts:
    """Charges each test's set-up, call and tear-down to its file."""

    def __init__(self) -> None:
        self.files: dict[str, dict[str, float]] = {}
        self.started_wall = time.monotonic()
        self.started_cpu = _cpu_seconds()

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_protocol(self, item: pytest.Item, nextitem):
        wall, cpu = time.monotonic(), _cpu_seconds()
        yield
        entry = self.files.setdefault(item.location[0], {"tests": 0, "wall_s": 0.0, "cpu_s": 0.0})
        entry["tests"] += 1
        entry["wall_s"] += time.monotonic() - wall
        entry["cpu_s"] += _cpu_seconds() - cpu

    def pytest_terminal_summary(self, terminalreporter) -> None:
        if not self.files:
            return
        total = {"wall_s": time.monotonic() - self.started_wall, "cpu_s": _cpu_seconds() - self.started_cpu,
                 "tests": sum(entry["tests"] for entry in self.files.values())}
        ranked = sorted(self.files.items(), key=lambda item: -item[1]["wall_s"])
        terminalreporter.section("cost per test file (wall s, CPU s of it and the processes it waited for)")
        for name, entry in ranked[:LISTED_FILES]:
            terminalreporter.write_line(f"{entry['wall_s']:8.1f} {entry['cpu_s']:8.1f} {entry['tests']:5d}  {name}")
        terminalreporter.write_line(f"{total['wall_s']:8.1f} {total['cpu_s']:8.1f} {total['tests']:5d}  "
                                    f"all {len(self.files)} files")
        path = Path(str(terminalreporter.config.rootpath)) / COSTS_FILE
        path.parent.mkdir(parents=True, exist_ok=True)
        write_json_atomically(path, {"total": total, "files": dict(ranked)})


def register(config: pytest.Config) -> None:
    """Registered by conftest.py's pytest_configure (once per run)."""
    if not config.pluginmanager.has_plugin("suite_costs"):
        config.pluginmanager.register(SuiteCosts(), "suite_costs")
