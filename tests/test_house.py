"""The shape of the code base: packages import only downward, no module imports in a circle, large
modules say why they are one concept, every actuator back end is an ActuatorBackEnd, and the test
command selects the tests it is given."""

from __future__ import annotations

import ast
import os
import pathlib
import re
import subprocess
import xml.etree.ElementTree as ElementTree

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
#: Each package and the clhero packages it may import (its layer and the ones below it).
ALLOWED_IMPORTS = {
    "clhero_core": {"clhero_msgs"},
    "clhero_gait_controller": {"clhero_msgs", "clhero_core"},
    "clhero_odom": {"clhero_msgs", "clhero_core"},
    "clhero_hw_control": {"clhero_msgs", "clhero_core"},
    "clhero_teleop": {"clhero_msgs", "clhero_core", "clhero_gait_controller"},
    "clhero_sim_control": {"clhero_msgs", "clhero_core", "clhero_hw_control"},
    "clhero_mapping": {"clhero_msgs", "clhero_core"},
    "clhero_test_bench": {"clhero_msgs", "clhero_core"},
    "clhero_bringup": {"clhero_msgs", "clhero_core", "clhero_sim_control"},
    "clhero_harness": {"clhero_msgs", "clhero_core", "clhero_gait_controller", "clhero_odom", "clhero_sim_control",
                       "clhero_bringup", "clhero_test_bench", "clhero_mapping"},
}
#: Past this many lines a module must say in its docstring which one concept it holds.
MODULE_LINES = 400


def python_packages() -> list[str]:
    return sorted(path.parent.name for path in ROOT.glob("clhero_*/setup.py"))


def modules() -> dict[str, pathlib.Path]:
    """Dotted module name -> file, for every module of every Python package."""
    found = {}
    for package in python_packages():
        for path in (ROOT / package / package).rglob("*.py"):
            parts = path.relative_to(ROOT / package).with_suffix("").parts
            found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return found


def imported_modules(name: str, path: pathlib.Path, known: dict[str, pathlib.Path]) -> set[str]:
    """The clhero modules a module imports anywhere in it (inside functions too)."""
    package_parts = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    imported = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package_parts[:len(package_parts) - node.level + 1] + ([base] if base else []))
            for alias in node.names:
                candidate = f"{base}.{alias.name}"
                imported.add(candidate if candidate in known else base)
        elif isinstance(node, ast.Import):
            imported.update(alias.name for alias in node.names)
    return {module for module in imported if module.startswith("clhero_")}


def test_the_layering_names_every_package():
    assert set(python_packages()) == set(ALLOWED_IMPORTS)


def test_packages_import_only_downward_and_declare_what_they_import():
    known = modules()
    for name, path in known.items():
        package = name.split(".")[0]
        for module in imported_modules(name, path, known):
            other = module.split(".")[0]
            assert other == package or other in ALLOWED_IMPORTS[package], f"{name} imports {module}"
    for package, allowed in ALLOWED_IMPORTS.items():
        declared = {element.text for element in ElementTree.parse(ROOT / package / "package.xml").getroot()
                    if element.tag in ("depend", "exec_depend")}
        used = {module.split(".")[0] for name, path in known.items() if name.split(".")[0] == package
                for module in imported_modules(name, path, known)} - {package}
        assert used <= declared, f"{package} imports {sorted(used - declared)} without declaring them"


def test_no_module_imports_in_a_circle():
    known = modules()
    graph = {name: {module for module in imported_modules(name, path, known) if module in known} - {name}
             for name, path in known.items()}
    # a package's __init__ importing its own submodules is how Python packages work: not a circle
    graph = {name: {module for module in targets if not name.startswith(module + ".")} for name, targets in graph.items()}
    visiting, done = set(), set()

    def visit(module: str, trail: list[str]) -> None:
        if module in done:
            return
        assert module not in visiting, "import circle: " + " -> ".join(trail[trail.index(module):] + [module])
        visiting.add(module)
        for target in graph[module]:
            visit(target, trail + [module])
        visiting.discard(module)
        done.add(module)

    for module in graph:
        visit(module, [])


def test_a_module_past_its_size_says_which_one_concept_it_holds():
    for name, path in modules().items():
        lines = len(path.read_text().splitlines())
        if lines > MODULE_LINES:
            docstring = ast.get_docstring(ast.parse(path.read_text())) or ""
            assert "One concept:" in docstring, f"{name}: {lines} lines and no 'One concept:' in its docstring"


def test_every_actuator_back_end_is_an_actuator_back_end():
    from clhero_core.actuator import ActuatorBackEnd
    from clhero_hw_control.epos_master import EposMaster
    from clhero_sim_control.ideal_legs import IdealLegs
    from clhero_sim_control.sim_control_interface import SimControlInterfaceNode

    for back_end in (EposMaster, IdealLegs, SimControlInterfaceNode):
        assert issubclass(back_end, ActuatorBackEnd), back_end.__name__
    assert not issubclass(dict, ActuatorBackEnd)


def collected(*arguments: str) -> set[str]:
    """The test files ./scripts/test.sh collects with these arguments."""
    result = subprocess.run([str(ROOT / "scripts" / "test.sh"), "--collect-only", "-q", *arguments], cwd=ROOT,
                            capture_output=True, text=True, timeout=300, env=dict(os.environ))
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    return {match.group(1) for match in re.finditer(r"^(tests/[\w/]+\.py)::", result.stdout, re.M)}


@pytest.mark.slow
def test_the_test_command_runs_what_it_is_given_and_everything_without_arguments():
    assert collected("tests/test_core_fsm.py") == {"tests/test_core_fsm.py"}
    assert collected("tests/test_core_fsm.py::test_stop_forces_idle_and_force_state",
                     "tests/test_core_args.py") == {"tests/test_core_fsm.py", "tests/test_core_args.py"}
    # Without arguments pytest takes pytest.ini's testpaths (collecting them all here would cost
    # the suite seconds): the script adds no path of its own, and the ini names the whole suite.
    script = (ROOT / "scripts" / "test.sh").read_text()
    assert re.search(r'python -m pytest "\$@"$', script, re.M), script
    assert re.search(r"^testpaths = tests$", (ROOT / "pytest.ini").read_text(), re.M)
