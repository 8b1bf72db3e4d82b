"""The README's examples run as written: every Python block, and every shell command of the wheel path.

Each Python block runs in a fresh interpreter, as a user pasting it would run it (the blocks that
bring the simulated stack up are in the slow set). Each shell command shown is either run here or
named below with what runs it, so that a new command in the README cannot go untested.
"""

from __future__ import annotations

import os
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
#: Shell commands of the README exercised elsewhere: command -> what runs it.
RUN_ELSEWHERE = {
    "./scripts/test.sh": "CI (.ci/run runs it, checked below)",
    "./scripts/demo.sh": "test_the_main_job_runs_as_written",
}
#: The apt-installed ROS path: its block starts with this line and needs /opt/ros/jazzy.
APT_ROS_BLOCK_START = "source /opt/ros/jazzy/setup.bash"


def blocks(language: str) -> list[tuple[str, int, str]]:
    """(document name, line, code) of every fenced block in the given language."""
    found = []
    for document in DOCUMENTS:
        text = document.read_text()
        for match in re.finditer(rf"^```{language}\n(.*?)^```", text, re.S | re.M):
            found.append((document.name, text[:match.start()].count("\n") + 1, match.group(1)))
    return found


def commands(code: str) -> list[str]:
    """The command lines of a shell block (continuations joined, comments dropped)."""
    joined = code.replace("\\\n", " ")
    return [line.split("  #")[0].strip() for line in joined.splitlines()
            if line.strip() and not line.strip().startswith("#")]


PYTHON_BLOCKS = blocks("python")
SHELL_BLOCKS = blocks("bash")


def needs_the_stack(code: str) -> bool:
    return "SimulatedRobot(" in code


def run_python(code: str, timeout: float) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=timeout,
                          env=dict(os.environ))


def test_there_are_examples_to_run():
    assert any(needs_the_stack(code) for _, _, code in PYTHON_BLOCKS)
    assert len(PYTHON_BLOCKS) >= 2 and SHELL_BLOCKS


@pytest.mark.parametrize("document, line, code", [block for block in PYTHON_BLOCKS if not needs_the_stack(block[2])],
                         ids=lambda value: str(value) if isinstance(value, int) else None)
def test_python_example_runs(document, line, code):
    result = run_python(code, timeout=60.0)
    assert result.returncode == 0, f"{document}:{line}\n{result.stderr[-3000:]}"


@pytest.mark.slow
@pytest.mark.parametrize("document, line, code", [block for block in PYTHON_BLOCKS if needs_the_stack(block[2])],
                         ids=lambda value: str(value) if isinstance(value, int) else None)
def test_python_example_with_the_simulated_stack_runs_and_shuts_down_cleanly(document, line, code):
    result = run_python(code, timeout=300.0)
    output = result.stdout + result.stderr
    assert result.returncode == 0, f"{document}:{line}\n{output[-3000:]}"
    assert "[ERROR]" not in output and "Traceback" not in output, output[-3000:]


def test_every_shell_command_is_run_somewhere():
    """Each command is run by test_wheel_path_commands_run, by the apt-ROS test, or named in RUN_ELSEWHERE."""
    ci = (ROOT / ".ci" / "run").read_text()
    assert "./scripts/test.sh" in ci
    for document, line, code in SHELL_BLOCKS:
        lines = commands(code)
        if lines[0] == APT_ROS_BLOCK_START:
            continue
        for command in lines:
            runnable = command.startswith(("source scripts/", "install/"))
            assert runnable or command in RUN_ELSEWHERE, f"{document}:{line}: nothing runs {command!r}"


def test_wheel_path_commands_run():
    for document, line, code in SHELL_BLOCKS:
        lines = [command for command in commands(code) if command not in RUN_ELSEWHERE]
        if not lines or lines[0] == APT_ROS_BLOCK_START:
            continue
        script = "set -e\n" + "\n".join(lines)
        result = subprocess.run(["bash", "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=300,
                                env=dict(os.environ))
        assert result.returncode == 0, f"{document}:{line}\n{result.stdout[-2000:]}\n{result.stderr[-2000:]}"
        assert "usage: clhero_bringup" in result.stdout and "usage: walk_report" in result.stdout


def test_apt_ros_path_commands_build_and_run():
    if not pathlib.Path("/opt/ros/jazzy/setup.bash").is_file():
        pytest.skip("needs ROS 2 Jazzy installed from apt in /opt/ros/jazzy")
    block = next(code for _, _, code in SHELL_BLOCKS if commands(code)[0] == APT_ROS_BLOCK_START)
    lines = commands(block)
    # Sourcing, building and one ros2 run that ends by itself (the others run until Ctrl-C).
    script = ("set -e\n" + "\n".join(lines[:3])
              + "\nros2 run clhero_bringup clhero_bringup nosuch || test $? = 2\n")
    result = subprocess.run(["bash", "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stderr[-3000:]


@pytest.mark.slow
def test_the_main_job_runs_as_written(tmp_path):
    result = subprocess.run(["./scripts/demo.sh", "--output", str(tmp_path / "report")], cwd=ROOT,
                            capture_output=True, text=True, timeout=600, env=dict(os.environ))
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert "Walk report" in result.stdout and (tmp_path / "report" / "report.json").is_file()
    assert "[ERROR]" not in result.stdout + result.stderr
