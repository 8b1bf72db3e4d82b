"""Mutation testing of the plain-Python core with cosmic-ray (docs/tests.md "Mutation testing"):
each mutant of a module (a reversed comparison, an off-by-one constant, a dropped `not`, ...) is
put into the installed copy the tests import, the module's own unit tests run against it, and a
mutant they do not kill is a survivor, listed with its line and change. Usage, from
./scripts/mutation.sh:

    ./scripts/mutation.sh clhero_core.leg_commands            # the module's own tests (CORE_TESTS)
    ./scripts/mutation.sh clhero_core.leg_commands tests/x.py # these tests instead
    ./scripts/mutation.sh core                                # every module of CORE_TESTS

Results: output/mutation/<module>/ (cosmic-ray's session database and config), the score and the
survivors printed and written to output/mutation/summary.json (atomically)."""

from __future__ import annotations

import ast
import importlib.util
import json
import subprocess
import sys
from pathlib import Path

from cosmic_ray.work_db import WorkDB, use_db
from cosmic_ray.work_item import TestOutcome

from clhero_core.atomic_files import write_text_atomically

ROOT = Path(__file__).resolve().parents[1]
OUTPUT = ROOT / "output" / "mutation"
#: The plain-Python core modules and the unit tests that guard each (no ROS graph: seconds a run).
CORE_TESTS = {
    "clhero_core.leg_commands": ["tests/test_core_leg_commands.py", "tests/test_core_manager_gate.py"],
    "clhero_core.silence_watchdog": ["tests/test_core_manager_gate.py", "tests/test_actuator_watchdogs.py"],
    "clhero_core.lockstep": ["tests/test_core_lockstep.py", "tests/test_core_lockstep_edges.py"],
    "clhero_gait_controller.command_gate": ["tests/test_core_manager_gate.py",
                                            "tests/test_parameters_at_run_time.py::"
                                            "test_the_gate_applies_new_limits_and_timeouts_at_once"],
    "clhero_gait_controller.operator_watch": ["tests/test_operator_watch.py"],
    "clhero_gait_controller.gait_math": ["tests/test_core_gait_math.py", "tests/test_core_gait_math_constraints.py",
                                         "tests/test_teleop_core.py"],
    "clhero_gait_controller.fsm": ["tests/test_core_fsm.py", "tests/test_core_lockstep.py"],
    "clhero_teleop.velocity_mapping": ["tests/test_core_velocity_mapping.py", "tests/test_teleop_core.py",
                                       "tests/test_senses_and_limits.py"],
    "clhero_harness.gait_study": ["tests/test_gait_study_core.py", "tests/test_gait_study_measures.py"],
    "clhero_odom.leg_odometry": ["tests/test_odom_core.py"],
    "clhero_odom.dead_reckoning": ["tests/test_core_dead_reckoning.py", "tests/test_odom_core.py"],
    "clhero_hw_control.cia402": ["tests/test_hw_core.py", "tests/test_core_cia402.py"],
    "clhero_hw_control.epos_units": ["tests/test_hw_core.py"],
    "clhero_test_bench.pid": ["tests/test_bench_core.py"],
    "clhero_test_bench.centring": ["tests/test_bench_core.py", "tests/test_bench_pieces.py"],
    "clhero_test_bench.belt": ["tests/test_bench_core.py"],
    "clhero_test_bench.bench_core": ["tests/test_bench_core.py"],
    "clhero_test_bench.trials": ["tests/test_bench_pieces.py"],
}
#: A mutant whose tests run longer than this is counted as killed by timeout [s].
TIMEOUT_S = 60.0


def module_file(module: str) -> Path:
    """The installed copy of the module: the file the tests import."""
    spec = importlib.util.find_spec(module)
    if spec is None or spec.origin is None:
        raise SystemExit(f"no module {module} in this environment (built? ./scripts/with_env.sh true)")
    return Path(spec.origin)


def annotation_spans(path: Path) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """Where the module's type annotations are: with `from __future__ import annotations` they are
    never evaluated, so a mutant inside one is equivalent (it changes nothing the code does)."""
    tree = ast.parse(path.read_text())
    annotations = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.returns is not None:
            annotations.append(node.returns)
        elif isinstance(node, ast.arg) and node.annotation is not None:
            annotations.append(node.annotation)
        elif isinstance(node, ast.AnnAssign):
            annotations.append(node.annotation)
    return [((a.lineno, a.col_offset), (a.end_lineno, a.end_col_offset)) for a in annotations]


def in_annotation(position: tuple[int, int], spans: list) -> bool:
    return any(start <= tuple(position) <= end for start, end in spans)


def config_text(path: Path, tests: list[str]) -> str:
    command = " ".join([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *tests])
    return (f'[cosmic-ray]\nmodule-path = "{path}"\ntimeout = {TIMEOUT_S}\nexcluded-modules = []\n'
            f'test-command = "{command}"\n\n[cosmic-ray.distributor]\nname = "local"\n')


def run(module: str, tests: list[str]) -> dict:
    """Mutate one module, run its tests against each mutant; the score and the survivors."""
    directory = OUTPUT / module
    directory.mkdir(parents=True, exist_ok=True)
    config, session = directory / "config.toml", directory / "session.sqlite"
    write_text_atomically(config, config_text(module_file(module), tests))
    session.unlink(missing_ok=True)
    subprocess.run(["cosmic-ray", "init", str(config), str(session)], check=True, cwd=ROOT)
    subprocess.run(["cosmic-ray", "exec", str(config), str(session)], check=True, cwd=ROOT)
    survivors, killed, incompetent, equivalent = [], 0, 0, 0
    spans = annotation_spans(module_file(module))
    with use_db(str(session), WorkDB.Mode.open) as db:
        for item, result in db.completed_work_items:
            mutation = item.mutations[0]
            if in_annotation(mutation.start_pos, spans):
                equivalent += 1  # postponed annotations: the mutant is the same program
            elif result.test_outcome is TestOutcome.KILLED:
                killed += 1
            elif result.test_outcome is TestOutcome.INCOMPETENT:
                incompetent += 1
            else:
                survivors.append({"line": mutation.start_pos[0], "operator": mutation.operator_name,
                                  "occurrence": mutation.occurrence,
                                  "diff": "\n".join(line for line in (result.diff or "").splitlines()
                                                    if line.startswith(("+", "-")) and
                                                    not line.startswith(("+++", "---")))})
    total = killed + len(survivors)
    return {"module": module, "tests": tests, "mutants": total, "killed": killed,
            "survived": len(survivors), "incompetent": incompetent, "equivalent_in_annotations": equivalent,
            "score": killed / total if total else 1.0, "survivors": sorted(survivors, key=lambda s: s["line"])}


def main(arguments: list[str]) -> int:
    if not arguments:
        print(__doc__)
        return 2
    target, tests = arguments[0], arguments[1:]
    modules = list(CORE_TESTS) if target == "core" else target.split(",")
    results = []
    for module in modules:
        chosen = tests or CORE_TESTS.get(module)
        if not chosen:
            raise SystemExit(f"no tests known for {module}: name them after it")
        result = run(module, chosen)
        results.append(result)
        print(f"{module}: {result['killed']} of {result['mutants']} mutants killed "
              f"({100 * result['score']:.1f} %), {result['survived']} survived, {result['incompetent']} incompetent, "
              f"{result['equivalent_in_annotations']} in annotations (equivalent, not counted)")
        for survivor in result["survivors"]:
            print(f"  line {survivor['line']} {survivor['operator']}: {survivor['diff']}")
        summary = OUTPUT / "summary.json"  # after each module: an interrupted run keeps what it measured
        previous = json.loads(summary.read_text()) if summary.exists() else {}
        previous[module] = result
        write_text_atomically(summary, json.dumps(previous, indent=1) + "\n")
    killed = sum(result["killed"] for result in results)
    total = sum(result["mutants"] for result in results)
    print(f"score: {killed} of {total} mutants killed ({100 * killed / max(total, 1):.1f} %)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
