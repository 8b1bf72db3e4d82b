"""gait_search: the alternating tripod's best gaits for a leg shape and a world, found by Optuna.

One concept: the search as a command (its study, its trials on the cluster, its front and files).

    python -m clhero_harness.gait_search --world flat --trials 30
    ros2 run clhero_harness gait_search --world slope --trials 30 --scheduler tcp://HOST:8786

A multi-objective search (Optuna's TPE, seeded) over the tripod's ground sweep angle, ground
velocity, flight velocity and stance centre (patterns/tripod.py, each within the gait's own
limits), maximising the walking speed and minimising the cost of transport (the drives'
mechanical energy from the simulated joint torques and velocities over m g d) under constraints:
no fall, a tilt and a hip-height limit, no leg past the drives' speed or torque (gait_trial.py).
Every trial is one simulation through the full ROS 2 stack, as one Dask task (study_cluster.py);
args the gait refuses (its constraints, checked here) cost no simulation. `--sampler grid` walks
the thesis' chapter-5 grid (sweep angle x ground velocity, equal phases, centred stance) through
the same trials, for a search against the grid on the same budget; the thesis' choice (60 deg,
1 rad/s) is the first trial of every search.

The study is stored in <output>/study.db (Optuna's RDB storage, SQLite): an interrupted search
(Ctrl-C) resumes when run again (its unfinished trials walked again), and `optuna-dashboard
sqlite:///<output>/study.db` opens it. Each study writes to <output>/<study>/: pareto.png (the
front, with the grid's and the thesis' gait where measured), best_trials.csv (the front), best.yaml
(the gait file that walk_report, clhero_bringup and control_terminal load with --gait-params;
clhero_core.gait_params) and summary.json. docs/gait-search.md has the figures and how to
reproduce them.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Iterator, Mapping, Optional, Sequence

import optuna

from clhero_core.atomic_files import write_figure_atomically, write_json_atomically, write_text_atomically
from clhero_core.gait_params import GaitParams, args_text, write_gait_params
from clhero_core.robot_geometry import LEG_SHAPES, MAX_LEG_VELOCITY
from clhero_gait_controller.gait_math import MAX_STANCE_CENTRE

from .gait_trial import (DEFAULT_TRIAL_CYCLES, NOT_WALKED_COST_OF_TRANSPORT, PATTERN, TrialLimits, TrialResult,
    TrialSettings, trial_feasibility, walk_trial)
from .study_cluster import (ClusterUnavailable, add_cluster_arguments, cluster_choice, run_tasks, study_client,
    run_study_command, worker_threads)

#: The search's ranges: sweep angles of the chapter-5 study, ground velocities from its slowest
#: to a little past its fastest (the aerial-speed limit cuts the fast narrow sweeps), every flight
#: velocity the drives allow (0 = equal phases), every stance centre the gait accepts.
SEARCH_SPACE = {"ground_angle": (math.radians(30.0), math.radians(120.0)), "ground_velocity": (0.5, 6.0),
                "flight_velocity": (0.0, MAX_LEG_VELOCITY), "stance_centre": (-MAX_STANCE_CENTRE, MAX_STANCE_CENTRE)}
#: The thesis' gait (Table 8.5: 60 deg, 1 rad/s; equal phases, centred stance): every study's first trial.
THESIS_GAIT = {"ground_angle": math.radians(60.0), "ground_velocity": 1.0, "flight_velocity": 0.0,
               "stance_centre": 0.0}
#: The chapter-5 grid (gait_study_runner's defaults).
GRID_ANGLES_DEG = (30.0, 45.0, 60.0, 75.0, 90.0, 120.0)
GRID_VELOCITIES = (0.5, 1.0, 2.0, 3.0, 5.0)
SAMPLERS = ("tpe", "grid")
PICKS = ("fastest", "efficient")
DEFAULT_TRIALS = 30
DEFAULT_SEED = 1
#: TPE's random start-up trials before it models the results.
TPE_STARTUP_TRIALS = 8
STORAGE_NAME = "study.db"
#: Trial attributes in the storage.
SIMULATED, FIGURES, REFUSED = "simulated", "figures", "refused"


# ================================================================= plain: the front and the pick
@dataclass(frozen=True)
class Measured:
    """One trial as the front sees it."""

    number: int
    args: Mapping[str, float]
    speed_m_per_s: float
    cost_of_transport: float
    feasible: bool
    result: Optional[TrialResult] = None


def dominates(a: Measured, b: Measured) -> bool:
    """a is at least as fast and as cheap as b, and better in one."""
    return (a.speed_m_per_s >= b.speed_m_per_s and a.cost_of_transport <= b.cost_of_transport
            and (a.speed_m_per_s > b.speed_m_per_s or a.cost_of_transport < b.cost_of_transport))


def pareto_front(trials: Sequence[Measured]) -> list[Measured]:
    """The feasible trials no other feasible trial dominates, fastest first."""
    feasible = [trial for trial in trials if trial.feasible]
    return sorted((trial for trial in feasible if not any(dominates(other, trial) for other in feasible)),
                  key=lambda trial: (-trial.speed_m_per_s, trial.cost_of_transport))


def pick(front: Sequence[Measured], how: str) -> Optional[Measured]:
    """The front's fastest trial, or its most efficient (lowest cost of transport)."""
    if not front:
        return None
    if how == "fastest":
        return max(front, key=lambda trial: (trial.speed_m_per_s, -trial.cost_of_transport))
    if how == "efficient":
        return min(front, key=lambda trial: (trial.cost_of_transport, -trial.speed_m_per_s))
    raise ValueError(f"pick must be one of {PICKS}, got {how!r}")


def refusal(args: Mapping[str, float]) -> Optional[str]:
    """Why the alternating tripod would refuse these args (its limits and constraints), else None."""
    from clhero_gait_controller.pattern_args import ArgError, ArgSet
    from clhero_gait_controller.patterns.tripod import WALKING_ARGS, WALKING_CONSTRAINTS

    try:
        ArgSet.from_specs(WALKING_ARGS, WALKING_CONSTRAINTS).validate(args_text(args))
    except ArgError as error:
        return error.message
    return None


# ================================================================= the study
def study_name(sampler: str, leg_shape: str, world: str) -> str:
    return f"{sampler}-{leg_shape}-{world}"


def make_sampler(kind: str, seed: int) -> optuna.samplers.BaseSampler:
    """TPE, multi-objective with the trials' constraints (Trial.set_constraint; a pending trial
    counts as its liar value, so that several in flight spread out); for the grid, whose points
    are queued in the study (open_study), a sampler that only ever takes them."""
    if kind == "grid":
        return optuna.samplers.RandomSampler(seed=seed)
    return optuna.samplers.TPESampler(seed=seed, n_startup_trials=TPE_STARTUP_TRIALS, multivariate=True,
                                      constant_liar=True)


def suggest(trial: optuna.Trial, kind: str) -> dict[str, float]:
    """The trial's args: the four of the search space, or the grid's two with equal phases and a
    centred stance."""
    if kind == "grid":
        return {"ground_angle": trial.suggest_float("ground_angle", *SEARCH_SPACE["ground_angle"]),
                "ground_velocity": trial.suggest_float("ground_velocity", *SEARCH_SPACE["ground_velocity"]),
                "flight_velocity": 0.0, "stance_centre": 0.0}
    return {name: trial.suggest_float(name, low, high) for name, (low, high) in SEARCH_SPACE.items()}


def suggest_fixed(params: Mapping[str, float]) -> dict[str, float]:
    """A grid point's args (equal phases, centred stance)."""
    return {"flight_velocity": 0.0, "stance_centre": 0.0, **params}


def open_study(storage: str, name: str, kind: str, seed: int) -> optuna.Study:
    """The stored study, created with the thesis' gait as its first trial (the search) or every
    grid point queued (the grid); trials an interrupted run left running are failed and queued
    again with the same args."""
    study = optuna.create_study(storage=storage, study_name=name, directions=["maximize", "minimize"],
                                sampler=make_sampler(kind, seed), load_if_exists=True)
    if not study.trials:
        study.set_user_attr("seed", seed)
        study.set_user_attr("sampler", kind)
        queued = [{"ground_angle": math.radians(angle), "ground_velocity": velocity}
                  for angle in GRID_ANGLES_DEG for velocity in GRID_VELOCITIES] if kind == "grid" else [THESIS_GAIT]
        for params in queued:
            study.enqueue_trial(params)
    for stale in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
        study.tell(stale.number, state=optuna.trial.TrialState.FAIL)
        study.enqueue_trial(dict(stale.params), user_attrs={"repeats": stale.number})
    return study


def queued_trials(study: optuna.Study) -> int:
    return len(study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.WAITING,)))


def simulated_trials(study: optuna.Study) -> int:
    return sum(1 for trial in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))
               if trial.user_attrs.get(SIMULATED))


def measured(study: optuna.Study) -> list[Measured]:
    """Every simulated trial of a study."""
    found = []
    for trial in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,)):
        if not trial.user_attrs.get(SIMULATED):
            continue
        result = TrialResult.from_dict(trial.user_attrs[FIGURES])
        speed, cost = trial.values
        found.append(Measured(trial.number, dict(trial.user_attrs["args"]), speed, cost,
                              all(value <= 0.0 for value in trial.constraints.values()), result))
    return found


@dataclass(frozen=True)
class SearchSettings:
    sampler: str
    trials: int
    seed: int
    trial: TrialSettings
    limits: TrialLimits = TrialLimits()


def trials_to_walk(study: optuna.Study, settings: SearchSettings, in_flight: list[int]) -> Iterator[tuple[Any, dict]]:
    """(trial, args) for every simulation still in the budget; args the gait refuses are told at
    once (infeasible, no simulation). in_flight[0] counts what was handed out and not told yet."""
    while simulated_trials(study) + in_flight[0] < settings.trials:
        if settings.sampler == "grid" and not queued_trials(study):  # every grid point walked
            return
        trial = study.ask()
        args = suggest(trial, settings.sampler)
        trial.set_user_attr("args", args)
        why = refusal(args)
        if why is not None:
            trial.set_user_attr(SIMULATED, False)
            trial.set_user_attr(REFUSED, why)
            trial.set_constraint("accepted", 1.0)
            study.tell(trial, [0.0, NOT_WALKED_COST_OF_TRANSPORT])
            continue
        in_flight[0] += 1
        yield trial, args


def run_search(study: optuna.Study, settings: SearchSettings, client) -> list[str]:
    """Walk the budget's trials on the cluster, telling each to the study as it ends."""
    in_flight = [0]

    def told(item: tuple[Any, dict], figures: dict) -> str:
        trial, args = item
        in_flight[0] -= 1
        result = TrialResult.from_dict(figures)
        constraints = trial_feasibility(result, settings.limits)
        trial.set_user_attr(SIMULATED, True)
        trial.set_user_attr(FIGURES, figures)
        for constraint, value in constraints.items():
            trial.set_constraint(constraint, value)
        speed, cost = result.objectives()
        study.tell(trial, [speed, cost])
        broken = [name for name, value in constraints.items() if value > 0.0]
        verdict = "feasible" if not broken else f"infeasible ({', '.join(broken)}: {result.measures.outcome}" + \
            (f", {result.measures.note})" if result.measures.note else ")")
        return f"trial {trial.number}: {describe_args(args)} -> {speed:.4f} m/s, CoT {cost:.3f}, {verdict}"

    def failed(item: tuple[Any, dict], error: BaseException) -> None:
        trial, _ = item
        in_flight[0] -= 1
        study.tell(trial, state=optuna.trial.TrialState.FAIL)

    total = max(0, settings.trials - simulated_trials(study))
    if settings.sampler == "grid":  # the grid's points the gait accepts, at most
        waiting = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.WAITING,))
        total = min(total, sum(1 for trial in waiting
                               if refusal(suggest_fixed(trial.system_attrs.get("fixed_params", {}))) is None))
    return run_tasks(client, walk_search_trial, trials_to_walk(study, settings, in_flight), (settings.trial,), told,
                     total, label_of=lambda item: f"trial-{item[0].number}",
                     payload_of=lambda item: (item[1], f"trial_{item[0].number:04d}"), on_failure=failed,
                     ahead=lambda: worker_threads(client), unit="trial").failed


def walk_search_trial(payload: tuple[dict, str], settings: TrialSettings) -> dict:
    """A search trial as a Dask task: its args and its label (its logs' folder)."""
    args, label = payload
    return walk_trial(args, settings, label)


def describe_args(args: Mapping[str, float]) -> str:
    return (f"sweep {math.degrees(args['ground_angle']):5.1f} deg, ground {args['ground_velocity']:.2f} rad/s, "
            f"flight {args['flight_velocity']:5.2f} rad/s, centre {math.degrees(args['stance_centre']):+5.1f} deg")


# ================================================================= outputs
def is_thesis_gait(args: Mapping[str, float]) -> bool:
    return all(math.isclose(float(args[name]), value, abs_tol=1e-9) for name, value in THESIS_GAIT.items())


def write_outputs(folder: Path, name: str, trials: list[Measured], grid: list[Measured], settings: SearchSettings,
                  how: str, storage: str, wall_s: float) -> dict:
    """pareto.png, best_trials.csv, best.yaml (where a trial is feasible) and summary.json."""
    folder.mkdir(parents=True, exist_ok=True)
    front = pareto_front(trials)
    chosen = pick(front, how)
    thesis = next((trial for trial in trials + grid if is_thesis_gait(trial.args)), None)
    plot_front(folder / "pareto.png", name, trials, front, grid, thesis)
    write_text_atomically(folder / "best_trials.csv", front_table(front))
    summary: dict[str, Any] = {
        "study": name, "storage": storage, "sampler": settings.sampler, "seed": settings.seed,
        "leg_shape": settings.trial.leg_shape, "world": settings.trial.world, "cycles": settings.trial.cycles,
        "limits": asdict(settings.limits), "simulated": len(trials), "feasible": sum(t.feasible for t in trials),
        "front": [trial_summary(trial) for trial in front], "pick": how,
        "best": trial_summary(chosen) if chosen else None, "wall_s": wall_s,
        "best_speed_m_per_s": max((t.speed_m_per_s for t in trials if t.feasible), default=None),
        "best_cost_of_transport": min((t.cost_of_transport for t in trials if t.feasible), default=None),
        "thesis_gait": trial_summary(thesis) if thesis else None,
        "thesis_gait_dominated_by": sum(dominates(t, thesis) for t in trials if t.feasible) if thesis else None}
    if chosen is not None:
        write_gait_params(folder / "best.yaml", GaitParams(PATTERN, dict(chosen.args), {
            "study": name, "storage": storage, "trial": chosen.number, "pick": how, "leg_shape": settings.trial.leg_shape,
            "world": settings.trial.world, "cycles": settings.trial.cycles, "seed": settings.seed,
            "speed_m_per_s": chosen.speed_m_per_s, "cost_of_transport": chosen.cost_of_transport}),
            comment=f"The {how} feasible gait of gait_search's study {name} (docs/gait-search.md).\n"
                    "walk_report, clhero_bringup and control_terminal load it with --gait-params.")
    write_json_atomically(folder / "summary.json", summary)
    return summary


def trial_summary(trial: Measured) -> dict:
    return {"trial": trial.number, "args": dict(trial.args), "speed_m_per_s": trial.speed_m_per_s,
            "cost_of_transport": trial.cost_of_transport, "feasible": trial.feasible}


def front_table(front: Sequence[Measured]) -> str:
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(["trial", "ground_angle_deg", "ground_velocity_rad_per_s", "flight_velocity_rad_per_s",
                     "stance_centre_deg", "speed_m_per_s", "cost_of_transport", "max_tilt_deg", "lowest_hip_m",
                     "fastest_leg_rad_per_s", "saturated_share"])
    for trial in front:
        measures = trial.result.measures
        writer.writerow([trial.number, f"{math.degrees(trial.args['ground_angle']):.3f}",
                         f"{trial.args['ground_velocity']:.4f}", f"{trial.args['flight_velocity']:.4f}",
                         f"{math.degrees(trial.args['stance_centre']):.3f}", f"{trial.speed_m_per_s:.6g}",
                         f"{trial.cost_of_transport:.6g}", f"{measures.max_tilt_deg:.3g}",
                         f"{trial.result.lowest_hip_m:.4f}", f"{trial.result.fastest_leg_rad_per_s:.3g}",
                         f"{measures.saturated_share:.3g}"])
    return text.getvalue()


def plot_front(path: Path, name: str, trials: Sequence[Measured], front: Sequence[Measured],
               grid: Sequence[Measured], thesis: Optional[Measured]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(9.0, 6.0))
    feasible = [trial for trial in trials if trial.feasible]
    infeasible = [trial for trial in trials if not trial.feasible and trial.speed_m_per_s > 0.0]
    axis.scatter([t.speed_m_per_s for t in feasible], [t.cost_of_transport for t in feasible], s=25,
                 color="tab:blue", alpha=0.6, label=f"trials ({len(feasible)} feasible)")
    if infeasible:
        axis.scatter([t.speed_m_per_s for t in infeasible], [t.cost_of_transport for t in infeasible], s=25,
                     marker="x", color="grey", label=f"infeasible ({len(infeasible)}, walked)")
    axis.plot([t.speed_m_per_s for t in front], [t.cost_of_transport for t in front], "o-", color="tab:red",
              label="Pareto front")
    grid_feasible = [t for t in grid if t.feasible]
    if grid_feasible:
        grid_front = pareto_front(grid)
        axis.scatter([t.speed_m_per_s for t in grid_feasible], [t.cost_of_transport for t in grid_feasible], s=30,
                     marker="s", facecolors="none", edgecolors="tab:orange", label="chapter-5 grid")
        axis.plot([t.speed_m_per_s for t in grid_front], [t.cost_of_transport for t in grid_front], "--",
                  color="tab:orange", label="grid's front")
    if thesis is not None:
        axis.scatter([thesis.speed_m_per_s], [thesis.cost_of_transport], s=220, marker="*", color="black", zorder=5,
                     label="thesis' gait (60 deg, 1 rad/s)")
    axis.set_xlabel("walking speed [m/s]")
    axis.set_ylabel("cost of transport")
    axis.grid(True, alpha=0.3)
    axis.legend(fontsize=8)
    axis.set_title(f"Alternating tripod in MuJoCo: {name}")
    write_figure_atomically(figure, path, dpi=100)


# ================================================================= command line
def main(argv: Optional[list[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog="gait_search", description=__doc__.split("\n")[0])
    parser.add_argument("--world", default="flat", metavar="SPEC", help="the world (terrain.py spec; default flat)")
    parser.add_argument("--leg-shape", choices=sorted(LEG_SHAPES), default="c160")
    parser.add_argument("--trials", type=int, default=DEFAULT_TRIALS,
                        help=f"simulations in the study's budget (default {DEFAULT_TRIALS}; refused args cost none)")
    parser.add_argument("--sampler", choices=SAMPLERS, default="tpe",
                        help="tpe (default): the search; grid: the chapter-5 grid through the same trials")
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED, help="the sampler's seed (stored with the study)")
    parser.add_argument("--cycles", type=int, default=DEFAULT_TRIAL_CYCLES, help="counted tripod cycles per trial")
    parser.add_argument("--pick", choices=PICKS, default="fastest",
                        help="which front trial best.yaml holds: the fastest (default) or the most efficient")
    parser.add_argument("--real-time-factor", type=float, default=0.0,
                        help="each stack's speed (default 0: as fast as it computes; lockstep: the same figures)")
    parser.add_argument("--output", type=Path, default=Path("output") / "gait_search", help="output folder")
    add_cluster_arguments(parser)
    options = parser.parse_args(sys.argv[1:] if argv is None else argv)
    cluster = cluster_choice(options, parser)
    if options.trials < 1 or options.cycles < 1:
        parser.error("--trials and --cycles must be at least 1")
    from clhero_sim_control.terrain import parse_world, world_spec

    try:
        world = world_spec(parse_world(options.world))
    except ValueError as error:
        parser.error(f"--world: {error}")
    output = options.output.resolve()
    output.mkdir(parents=True, exist_ok=True)
    storage = f"sqlite:///{output / STORAGE_NAME}"
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    name = study_name(options.sampler, options.leg_shape, world)
    study = open_study(storage, name, options.sampler, options.seed)
    if study.user_attrs.get("seed") != options.seed:
        parser.error(f"study {name} in {output / STORAGE_NAME} was seeded with {study.user_attrs.get('seed')}: give "
                     "that --seed, or another --output")
    settings = SearchSettings(options.sampler, options.trials, options.seed,
                              TrialSettings(options.leg_shape, world, options.cycles, options.real_time_factor,
                                            output / name / "logs"))
    done = simulated_trials(study)
    print(f"gait_search: study {name} in {output / STORAGE_NAME}: {done} of {options.trials} simulations done"
          f" (optuna-dashboard {storage} shows it)", flush=True)
    started = time.monotonic()
    failures: list[str] = []
    if done < options.trials:
        try:
            with study_client(cluster) as client:
                failures = run_search(study, settings, client)
        except ClusterUnavailable as error:
            print(f"gait_search: {error}", file=sys.stderr)
            return 1
    grid_name = study_name("grid", options.leg_shape, world)
    grid = measured(optuna.load_study(study_name=grid_name, storage=storage)) \
        if grid_name != name and grid_name in optuna.get_all_study_names(storage) else []
    summary = write_outputs(output / name, name, measured(study), grid, settings, options.pick, storage,
                            time.monotonic() - started)
    print_summary(summary, output / name)
    for failure in failures:
        print(f"gait_search: {failure}", file=sys.stderr)
    return 1 if failures or summary["simulated"] < options.trials and options.sampler != "grid" else 0


def print_summary(summary: dict, folder: Path) -> None:
    print(f"\n{summary['simulated']} simulated trials, {summary['feasible']} feasible; the front "
          f"({len(summary['front'])} trials, fastest first):")
    for entry in summary["front"]:
        print(f"  trial {entry['trial']:>3}: {describe_args(entry['args'])}: {entry['speed_m_per_s']:.4f} m/s, "
              f"CoT {entry['cost_of_transport']:.3f}")
    thesis = summary["thesis_gait"]
    if thesis:
        print(f"The thesis' gait (60 deg, 1 rad/s): {thesis['speed_m_per_s']:.4f} m/s, CoT "
              f"{thesis['cost_of_transport']:.3f}; dominated by {summary['thesis_gait_dominated_by']} feasible trials")
    if summary["best"]:
        best = summary["best"]
        print(f"best.yaml ({summary['pick']}): trial {best['trial']}, {best['speed_m_per_s']:.4f} m/s, CoT "
              f"{best['cost_of_transport']:.3f}")
    print(f"Written to {folder}/: pareto.png, best_trials.csv, summary.json" + (", best.yaml" if summary["best"] else
                                                                                "; no feasible trial, no best.yaml"))


def console_main() -> None:
    run_study_command(main, "gait_search")


if __name__ == "__main__":
    console_main()
