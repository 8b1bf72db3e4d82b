"""Trial repeatability under load (docs/gait-search.md "Repeatable"): the gait search's trial,
walked many times as Dask tasks on more local workers than cores beside a process that keeps one
core busy, against the same trial walked alone first. In lockstep every one must give the same
figures to the last digit; a trial that does not is named with the figures that differ and the
folder of its stack's logs.

    ./scripts/bench.sh repeat [--trials 60] [--workers 3] [--output output/trial_repeatability]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from clhero_core.atomic_files import write_json_atomically
from clhero_harness.cpu_load import a_busy_core
from clhero_harness.gait_search import THESIS_GAIT
from clhero_harness.gait_trial import TrialSettings, walk_trial
from clhero_harness.study_cluster import ClusterChoice, run_tasks, study_client

DEFAULT_TRIALS = 60
#: More workers than this VM's two cores: each stack waits for the others now and then.
DEFAULT_WORKERS = 3
#: One counted cycle: short trials, many of them.
CYCLES = 1
#: The busy core spins at most this long [s] (it ends with the loaded trials).
LOAD_LIMIT_S = 3600.0


def walk_labelled(label: str, settings: TrialSettings) -> tuple[str, dict]:
    """The thesis' gait as one task, its stack's logs in settings.log_folder / label."""
    return label, walk_trial(dict(THESIS_GAIT), settings, label=label)


def differences(reference: dict, result: dict, prefix: str = "") -> list[str]:
    """The figures (dotted names) in which a trial's result differs from the reference."""
    names = []
    for key in sorted(set(reference) | set(result)):
        first, second = reference.get(key), result.get(key)
        if isinstance(first, dict) and isinstance(second, dict):
            names += differences(first, second, f"{prefix}{key}.")
        elif first != second:
            names.append(f"{prefix}{key}: {first!r} / {second!r}")
    return names


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=DEFAULT_TRIALS)
    parser.add_argument("--workers", type=int, default=DEFAULT_WORKERS)
    parser.add_argument("--output", type=Path, default=Path("output/trial_repeatability"))
    options = parser.parse_args()
    options.output.mkdir(parents=True, exist_ok=True)
    settings = TrialSettings(cycles=CYCLES, log_folder=options.output / "logs")
    started = time.monotonic()
    reference = walk_trial(dict(THESIS_GAIT), settings, label="reference")
    print(f"reference trial walked alone in {time.monotonic() - started:.0f} s")
    outcomes: list[tuple[str, dict]] = []  # (label, result)
    with a_busy_core(LOAD_LIMIT_S), study_client(ClusterChoice(workers=options.workers)) as client:
        loaded_since = time.monotonic()
        labels = [f"trial_{number:03d}" for number in range(options.trials)]
        report = run_tasks(client, walk_labelled, labels, (settings,),
                           lambda label, outcome: outcomes.append(outcome) or
                           f"{label} {'identical' if outcome[1] == reference else 'DIFFERS'}", options.trials)
        wall_s = time.monotonic() - loaded_since
    differing = {label: differences(reference, result) for label, result in outcomes if result != reference}
    summary = {"trials": options.trials, "workers": options.workers, "cores_busy_beside": 1,
               "finished": len(outcomes), "failed": report.failed, "identical": len(outcomes) - len(differing),
               "differing": differing, "wall_s": wall_s, "reference": reference}
    write_json_atomically(options.output / "summary.json", summary)
    print(f"\n{len(outcomes)} of {options.trials} trials finished on {options.workers} workers beside a busy core "
          f"in {wall_s:.0f} s ({60.0 * len(outcomes) / wall_s:.1f} per minute); failed: {len(report.failed)}")
    print(f"identical to the trial walked alone, every figure to the last digit: {summary['identical']} of "
          f"{len(outcomes)} (the limit: all of them)")
    for label, names in differing.items():
        print(f"  {label} ({settings.log_folder / label}) differs in " + "; ".join(names[:4])
              + (" ..." if len(names) > 4 else ""))
    print(f"logs of every trial's stack in {settings.log_folder}; summary in {options.output / 'summary.json'}")
    return 0 if not differing and not report.failed else 1


if __name__ == "__main__":
    raise SystemExit(main())
