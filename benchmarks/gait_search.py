"""Gait search benchmark (docs/gait-search.md): the studies' scaling on Dask, and the search
against the chapter-5 grid and per world.

1. Scaling: the same gait trials (TRIALS_FOR_SCALING of them, the chapter-5 grid's walking points)
   as Dask tasks on a local cluster of 1 worker, of 2 workers, and on an external scheduler with
   2 workers started here as `dask scheduler` / `dask worker` on 127.0.0.1 (what a cluster does,
   on loopback): tasks per minute each, against the ideal of one more worker per core.
2. The search against the grid on flat ground: gait_search --sampler grid (the chapter-5 grid,
   sweep angle x ground velocity) and then the TPE search with the grid's number of simulations:
   best speed, best cost of transport, the thesis' gait (60 deg, 1 rad/s) against the front.
3. Per world (flat, slope, uneven, step): the search's fastest feasible gait against the thesis'.

    ./scripts/bench.sh search [--trials N] [--skip-scaling] [--output output/gait_search_benchmark]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from clhero_core.atomic_files import write_json_atomically
from clhero_harness.gait_search import GRID_ANGLES_DEG, GRID_VELOCITIES, main as gait_search, refusal
from clhero_harness.gait_trial import TrialSettings, walk_trial
from clhero_harness.study_cluster import ClusterChoice, run_tasks, study_client

#: Trials each scaling run walks (the same ones each time).
TRIALS_FOR_SCALING = 8
WORLDS = ("flat", "slope", "uneven", "step")
DEFAULT_WORLD_TRIALS = 20
#: How long an external scheduler or worker may take to come up [s].
EXTERNAL_START_TIMEOUT_S = 60.0


def scaling_args() -> list[dict]:
    """TRIALS_FOR_SCALING walking points of the chapter-5 grid (the aerial-speed limit left out)."""
    points = [{"ground_angle": math.radians(angle), "ground_velocity": velocity, "flight_velocity": 0.0,
               "stance_centre": 0.0} for velocity in GRID_VELOCITIES[:3] for angle in GRID_ANGLES_DEG[1:]]
    return [args for args in points if refusal(args) is None][:TRIALS_FOR_SCALING]


def tasks_per_minute(choice: ClusterChoice, trials: list[dict], output: Path) -> float:
    """Walk the trials on the chosen cluster; tasks per minute of wall time from the first
    submission to the last result (the cluster's start-up left out)."""
    settings = TrialSettings(log_folder=output / "scaling_logs")
    with study_client(choice) as client:
        started = time.monotonic()
        report = run_tasks(client, walk_trial, trials, (settings,), lambda item, result: "trial done", len(trials),
                           label_of=lambda args: f"scaling-{args['ground_angle']:.3f}-{args['ground_velocity']:g}")
        wall = time.monotonic() - started
    if report.failed:
        raise RuntimeError(f"scaling trials failed: {report.failed}")
    return 60.0 * len(trials) / wall


def external_cluster(workers: int, folder: Path):
    """`dask scheduler` and `dask worker` (workers processes, one thread each) on 127.0.0.1."""
    dask = shutil.which("dask") or "dask"
    scheduler_file = folder / "scheduler.json"
    scheduler_file.unlink(missing_ok=True)
    scheduler = subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                  "--scheduler-file", str(scheduler_file)], stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL, env=dict(os.environ))
    deadline = time.monotonic() + EXTERNAL_START_TIMEOUT_S
    while not scheduler_file.exists() and time.monotonic() < deadline:
        time.sleep(0.2)
    address = json.loads(scheduler_file.read_text())["address"]
    worker = subprocess.Popen([dask, "worker", address, "--nworkers", str(workers), "--nthreads", "1", "--host",
                               "127.0.0.1", "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              env=dict(os.environ))
    return address, scheduler, worker


def wait_for_workers(address: str, workers: int) -> None:
    from distributed import Client

    with Client(address, timeout=EXTERNAL_START_TIMEOUT_S) as client:
        client.wait_for_workers(workers, timeout=EXTERNAL_START_TIMEOUT_S)


def scaling(output: Path) -> dict:
    trials = scaling_args()
    one = tasks_per_minute(ClusterChoice(workers=1), trials, output)
    two = tasks_per_minute(ClusterChoice(workers=2), trials, output)
    with tempfile.TemporaryDirectory() as folder:
        address, scheduler, worker = external_cluster(2, Path(folder))
        try:
            wait_for_workers(address, 2)
            external = tasks_per_minute(ClusterChoice(scheduler=address), trials, output)
        finally:
            for process in (worker, scheduler):
                process.terminate()
                process.wait(timeout=30)
    cores = os.cpu_count() or 1
    print(f"\nScaling ({len(trials)} trials each, {cores} cores): 1 local worker {one:.1f} tasks/min, 2 local workers "
          f"{two:.1f} tasks/min (ratio {two / one:.2f}; ideal {min(2, cores)}.00 with a core per worker), external "
          f"scheduler + 2 workers on 127.0.0.1 {external:.1f} tasks/min ({external / two:.2f} of the local cluster's)",
          flush=True)
    return {"trials": len(trials), "cores": cores, "local_1_per_min": one, "local_2_per_min": two,
            "external_2_per_min": external, "ratio_2_to_1": two / one}


def run_search(output: Path, world: str, sampler: str, trials: int) -> dict:
    code = gait_search(["--world", world, "--sampler", sampler, "--trials", str(trials), "--output", str(output)])
    if code != 0 and sampler != "grid":
        raise RuntimeError(f"gait_search --world {world} --sampler {sampler} ended with {code}")
    from clhero_harness.gait_search import study_name
    from clhero_sim_control.terrain import parse_world, world_spec

    name = study_name(sampler, "c160", world_spec(parse_world(world)))
    return json.loads((output / name / "summary.json").read_text())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", type=int, default=DEFAULT_WORLD_TRIALS, help="simulations per world's search")
    parser.add_argument("--skip-scaling", action="store_true")
    parser.add_argument("--output", type=Path, default=Path("output") / "gait_search_benchmark")
    options = parser.parse_args()
    output = options.output.resolve()
    output.mkdir(parents=True, exist_ok=True)
    figures: dict = {}
    if not options.skip_scaling:
        figures["scaling"] = scaling(output)
    grid = run_search(output, "flat", "grid", len(GRID_ANGLES_DEG) * len(GRID_VELOCITIES))
    search = run_search(output, "flat", "tpe", grid["simulated"])
    figures["grid_vs_search"] = {"grid": grid, "search": search}
    print(f"\nOn flat ground, {grid['simulated']} simulations each: grid best speed {grid['best_speed_m_per_s']:.4f} m/s, "
          f"best CoT {grid['best_cost_of_transport']:.3f}; search best speed {search['best_speed_m_per_s']:.4f} m/s, "
          f"best CoT {search['best_cost_of_transport']:.3f}; the thesis' gait {search['thesis_gait']['speed_m_per_s']:.4f} "
          f"m/s, CoT {search['thesis_gait']['cost_of_transport']:.3f}, dominated by "
          f"{search['thesis_gait_dominated_by']} of the search's and {grid['thesis_gait_dominated_by']} of the grid's "
          "feasible trials", flush=True)
    figures["worlds"] = {}
    for world in WORLDS:
        summary = search if world == "flat" and options.trials == grid["simulated"] else \
            run_search(output, world, "tpe", options.trials)
        figures["worlds"][world] = summary
    print("\nPer world: the search's fastest feasible gait against the thesis' (60 deg, 1 rad/s)")
    for world, summary in figures["worlds"].items():
        best, thesis = summary["best"], summary["thesis_gait"]
        if best is None:
            print(f"  {world:<7} no feasible trial in {summary['simulated']}")
            continue
        gain = best["speed_m_per_s"] / thesis["speed_m_per_s"] - 1.0 if thesis and thesis["speed_m_per_s"] > 0 \
            else math.nan
        args = best["args"]
        print(f"  {world:<7} sweep {math.degrees(args['ground_angle']):5.1f} deg, ground {args['ground_velocity']:.2f}, "
              f"flight {args['flight_velocity']:.2f} rad/s, centre {math.degrees(args['stance_centre']):+5.1f} deg: "
              f"{best['speed_m_per_s']:.4f} m/s, CoT {best['cost_of_transport']:.3f}; thesis' gait "
              f"{thesis['speed_m_per_s']:.4f} m/s ({'feasible' if thesis['feasible'] else 'infeasible'}), CoT "
              f"{thesis['cost_of_transport']:.3f}; speed {100 * gain:+.0f} %")
    write_json_atomically(output / "benchmark.json", figures)
    print(f"\nWritten to {output}/: study.db, one folder per study, benchmark.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
