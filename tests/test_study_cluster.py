"""Many simulations as Dask tasks (clhero_harness.study_cluster) and the gait search on them:
a trial repeats to the digit, a local cluster's workers each in a ROS domain of their own, an
external scheduler and worker on loopback started here, a worker killed mid-task, a search
interrupted with Ctrl-C and resumed, and its best.yaml loaded by the bring-up and walked by
walk_report with the search's figures. Real stacks on MuJoCo, real Dask processes on 127.0.0.1."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import psutil
import pytest

from clhero_core.gait_params import load_gait_params
from clhero_core.ros_domains import SAFE_DOMAIN_IDS
from clhero_harness.gait_search import THESIS_GAIT
from clhero_harness.gait_trial import TrialResult, TrialSettings, trial_feasibility, walk_trial
from clhero_harness.study_cluster import ClusterChoice, run_tasks, study_client

pytestmark = pytest.mark.slow

#: One counted cycle keeps the trials short; the figures are measured all the same. Each trial's
#: stack logs into a folder of its own under this run's temporary folder.
SHORT = TrialSettings(cycles=1, log_folder=Path(tempfile.gettempdir()) / f"clhero_study_cluster_{os.getpid()}")
#: How long a Dask process may take to come up [s].
START_TIMEOUT_S = 60.0


def thesis_trial() -> dict:
    return walk_trial(dict(THESIS_GAIT), SHORT)


@pytest.fixture(scope="module")
def reference():
    """The thesis' gait walked once in this process: what every other run of it must equal."""
    return thesis_trial()


def test_a_trial_walks_the_thesis_gait_and_repeats_to_the_digit(reference):
    result = TrialResult.from_dict(reference)
    speed, cost = result.objectives()
    assert 0.13 < speed < 0.17, speed  # 96-98 % of eq. 9.13's 0.156 m/s
    assert 0.5 < cost < 3.0, cost
    assert all(value <= 0.0 for value in trial_feasibility(result).values()), trial_feasibility(result)
    assert 0.10 < result.lowest_hip_m < 0.16 and 0.0 < result.fastest_leg_rad_per_s < 38.0
    assert thesis_trial() == reference  # the same args: the same figures, every digit


def test_a_local_cluster_runs_trials_on_two_workers_each_in_a_ros_domain_of_its_own(reference):
    base = int(os.environ["ROS_DOMAIN_ID"])
    results = []
    with study_client(ClusterChoice(workers=2)) as client:
        domains = client.run(lambda: (os.environ["ROS_DOMAIN_ID"], os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"]))
        arguments = [dict(THESIS_GAIT), {**THESIS_GAIT, "ground_velocity": 2.0}] * 2
        report = run_tasks(client, walk_trial, arguments, (SHORT,), lambda args, result: results.append(
            (args["ground_velocity"], result)) or "done", len(arguments))
    assert report.failed == [] and report.done == 4
    ids = [int(domain) for domain, _ in domains.values()]
    assert len(set(ids)) == 2 and base not in ids and all(domain in SAFE_DOMAIN_IDS for domain in ids), domains
    assert all(discovery == "LOCALHOST" for _, discovery in domains.values())
    thesis = [result for velocity, result in results if velocity == 1.0]
    assert thesis == [reference, reference]  # whichever worker walked it
    faster = [TrialResult.from_dict(result).objectives()[0] for velocity, result in results if velocity == 2.0]
    assert faster[0] == faster[1] > 1.6 * TrialResult.from_dict(reference).objectives()[0]


def start_external_cluster(folder: Path, workers: int) -> tuple[str, list[subprocess.Popen]]:
    """`dask scheduler` and `dask worker` on 127.0.0.1, as a person starts them on a cluster."""
    dask = shutil.which("dask")
    assert dask, "the dask command is not installed"
    scheduler_file = folder / "scheduler.json"
    scheduler = subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                  "--scheduler-file", str(scheduler_file)], stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL, env=dict(os.environ))
    deadline = time.monotonic() + START_TIMEOUT_S
    while not scheduler_file.exists() and time.monotonic() < deadline:
        time.sleep(0.2)
    address = json.loads(scheduler_file.read_text())["address"]
    assert address.startswith("tcp://127.0.0.1:"), address
    worker = subprocess.Popen([dask, "worker", address, "--nworkers", str(workers), "--nthreads", "1", "--host",
                               "127.0.0.1", "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              env=dict(os.environ))
    return address, [worker, scheduler]


def stop(processes: list[subprocess.Popen]) -> None:
    for process in processes:
        process.terminate()
        try:
            process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def test_the_gait_study_runs_on_an_external_scheduler_and_worker_on_loopback(tmp_path):
    address, processes = start_external_cluster(tmp_path, 1)
    try:
        study = subprocess.run([sys.executable, "-m", "clhero_harness.gait_study_runner", "--angles", "60",
                                "--velocities", "0.5,1", "--cycles", "1", "--no-recording", "--scheduler", address,
                                "--output", str(tmp_path / "study")], capture_output=True, text=True, timeout=300,
                               env=dict(os.environ))
    finally:
        stop(processes)
    assert study.returncode == 0, study.stdout[-3000:] + study.stderr[-3000:]
    assert f"the Dask scheduler {address}" in study.stdout
    rows = (tmp_path / "study" / "gait_study.csv").read_text().splitlines()
    assert len(rows) == 3 and all(",walks," in row for row in rows[1:]), rows


def test_a_worker_killed_mid_task_loses_only_that_task_and_its_stack(reference):
    results, children = [], []
    with study_client(ClusterChoice(workers=2)) as client:
        future = client.submit(walk_trial, dict(THESIS_GAIT), SHORT, key="clhero-killed-trial", pure=False)
        deadline = time.monotonic() + START_TIMEOUT_S
        victim = None
        while victim is None and time.monotonic() < deadline:  # the worker whose stack is up
            for address, keys in client.processing().items():
                if future.key in keys:
                    pid = client.run(os.getpid, workers=[address])[address]
                    stacks = psutil.Process(pid).children(recursive=True)
                    if len(stacks) >= 2:
                        victim, children = pid, stacks
            time.sleep(0.2)
        assert victim is not None, "no worker started the trial's stack"
        os.kill(victim, signal.SIGKILL)
        results.append(future.result(timeout=300))
        workers = client.scheduler_info(n_workers=-1)["workers"]
    assert results == [reference]  # walked again elsewhere, to the digit
    assert len(workers) == 2  # the nanny started a new worker
    gone = psutil.wait_procs(children, timeout=30)[1]
    assert not gone, f"the killed worker's stack is still running: {gone}"


class LineReader:
    """A process' output lines as they come (a thread reads them)."""

    def __init__(self, process: subprocess.Popen) -> None:
        self.lines: list[str] = []
        self._thread = threading.Thread(target=self._read, args=(process,), daemon=True)
        self._thread.start()

    def _read(self, process: subprocess.Popen) -> None:
        for line in process.stdout:
            self.lines.append(line)

    def wait_for(self, text: str, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if any(text in line for line in self.lines):
                return True
            time.sleep(0.2)
        return False

    def text(self) -> str:
        self._thread.join(timeout=30)
        return "".join(self.lines)


SEARCH = [sys.executable, "-m", "clhero_harness.gait_search", "--trials", "4", "--cycles", "1", "--workers", "2"]


def test_a_search_resumes_after_ctrl_c_and_its_best_gait_walks_in_the_stack_with_its_figures(tmp_path):
    import optuna

    output = tmp_path / "search"
    first = subprocess.Popen([*SEARCH, "--output", str(output)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                             text=True, env=dict(os.environ), start_new_session=True)
    reader = LineReader(first)
    assert reader.wait_for("[  1/4]", 300.0), reader.lines[-20:]
    os.killpg(first.pid, signal.SIGINT)
    first.wait(timeout=120)
    text = reader.text()
    assert first.returncode == 130, text[-3000:]
    assert "run it again with the same --output to resume" in text
    storage = f"sqlite:///{output / 'study.db'}"
    study = optuna.load_study(study_name="tpe-c160-flat", storage=storage)
    told = [trial for trial in study.trials if trial.state == optuna.trial.TrialState.COMPLETE]
    walked = [trial for trial in told if trial.user_attrs.get("simulated")]  # (refused args cost no simulation)
    assert 1 <= len(walked) < 4, [trial.state for trial in study.trials]

    again = subprocess.run([*SEARCH, "--output", str(output)], capture_output=True, text=True, timeout=600,
                           env=dict(os.environ))
    assert again.returncode == 0, again.stdout[-3000:] + again.stderr[-3000:]
    assert f"{len(walked)} of 4 simulations done" in again.stdout
    study = optuna.load_study(study_name="tpe-c160-flat", storage=storage)
    simulated = [trial for trial in study.trials if trial.user_attrs.get("simulated")]
    assert len(simulated) == 4 and all(trial.state == optuna.trial.TrialState.COMPLETE for trial in simulated)
    assert all(trial.values == told_trial.values for told_trial in told for trial in study.trials
               if trial.number == told_trial.number)  # what was done before Ctrl-C stays as it was
    repeated = [trial for trial in study.trials if "repeats" in trial.user_attrs]
    interrupted = [trial for trial in study.trials if trial.state == optuna.trial.TrialState.FAIL]
    assert len(repeated) == len(interrupted) and {t.user_attrs["repeats"] for t in repeated} == \
        {t.number for t in interrupted}  # the unfinished trials were walked again with their args
    folder = output / "tpe-c160-flat"
    for name in ("pareto.png", "best_trials.csv", "summary.json", "best.yaml"):
        assert (folder / name).stat().st_size > 0, name
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["thesis_gait"] is not None and summary["seed"] == 1
    gait = load_gait_params(folder / "best.yaml")
    assert gait.pattern == "alternating_tripod" and gait.found["trial"] == summary["best"]["trial"]
    assert summary["best"]["speed_m_per_s"] == max(entry["speed_m_per_s"] for entry in summary["front"])

    report = subprocess.run([sys.executable, "-m", "clhero_harness.walk_report", "--gait-params",
                             str(folder / "best.yaml"), "--output", str(tmp_path / "walk")], capture_output=True,
                            text=True, timeout=300, env=dict(os.environ))
    assert report.returncode == 0, report.stdout[-3000:] + report.stderr[-3000:]
    replayed = json.loads((tmp_path / "walk" / "report.json").read_text())["gait_params"]
    assert replayed["speed_m_per_s"] == gait.found["speed_m_per_s"]  # the search's figures, every digit
    assert replayed["cost_of_transport"] == gait.found["cost_of_transport"]


def test_the_bring_up_starts_the_tripod_from_a_gait_file_and_refuses_a_bad_one(tmp_path):
    from clhero_core.gait_params import GaitParams, write_gait_params
    from clhero_harness.sim_session import SimulatedRobot

    path = tmp_path / "best.yaml"
    args = {"ground_angle": 0.9, "ground_velocity": 1.5, "flight_velocity": 12.0, "stance_centre": 0.1}
    write_gait_params(path, GaitParams("alternating_tripod", args))
    with SimulatedRobot(0.0, patterns=("stand_up", "alternating_tripod"), gait_params=path,
                        log_dir=tmp_path / "logs") as robot:
        status = robot.orders.wait_for_status(lambda status: any(
            info.pattern_name == "alternating_tripod" for info in status.patterns), 30.0)
        info = next(info for info in status.patterns if info.pattern_name == "alternating_tripod")
        current = dict(part.split(": ") for part in info.current_args.split(", "))
        assert {name: float(current[name]) for name in args} == args
        stand = next(info for info in status.patterns if info.pattern_name == "stand_up")
        assert "flight_velocity" not in stand.current_args  # a file for another pattern leaves it alone
        robot.stand_up()
        begin = robot.start_pattern("alternating_tripod")  # no args: the file's
        robot.wait_sim_time(3.0)
        robot.orders.stop("alternating_tripod")
        assert robot.latest_pose().x > 0.2, robot.latest_pose()
        assert robot.entries("alternating_tripod", since=begin)
    bad = tmp_path / "bad.yaml"
    write_gait_params(bad, GaitParams("alternating_tripod", {"ground_angle": 0.3, "ground_velocity": 5.0}))
    started = subprocess.run([sys.executable, "-m", "clhero_bringup.profiles", "sim", "--gait-params",
                              str(tmp_path / "missing.yaml")], capture_output=True, text=True, timeout=60,
                             env=dict(os.environ))
    assert started.returncode == 2 and "cannot read a gait file" in started.stderr, started.stderr
    with pytest.raises(RuntimeError, match="did not register|air_velocity"):
        with SimulatedRobot(0.0, patterns=("stand_up", "alternating_tripod"), gait_params=bad,
                            log_dir=tmp_path / "bad_logs"):
            pass
    log = (tmp_path / "bad_logs").glob("*.log")
    assert any("air_velocity" in path.read_text() for path in log)


def test_a_scheduler_that_is_not_there_is_said_and_changes_nothing(tmp_path):
    study = subprocess.run([sys.executable, "-m", "clhero_harness.gait_study_runner", "--angles", "60",
                            "--velocities", "1", "--scheduler", "tcp://127.0.0.1:9", "--output", str(tmp_path)],
                           capture_output=True, text=True, timeout=300, env=dict(os.environ))
    assert study.returncode == 1 and "no Dask scheduler at tcp://127.0.0.1:9" in study.stderr, study.stderr[-2000:]
    assert not (tmp_path / "gait_study.csv").exists()
    refused = subprocess.run([sys.executable, "-m", "clhero_harness.gait_search", "--scheduler", "127.0.0.1:8786",
                              "--output", str(tmp_path)], capture_output=True, text=True, timeout=60, env=dict(os.environ))
    assert refused.returncode == 2 and "an address like tcp://HOST:PORT" in refused.stderr
