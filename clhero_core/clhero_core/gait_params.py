"""A gait's arguments in a file (best.yaml): what the gait search found, loaded by the robot.

gait_search (docs/gait-search.md) writes the pattern's name, its args and what the search
measured with them; three places load it: `clhero_bringup <profile> --gait-params FILE` (the
pattern's default args: every start without args walks the found gait, from any front end),
`walk_report --gait-params FILE` (the main job walks it, and measures it as the search did) and
`control_terminal --gait-params FILE` (Enter at the args prompt sends them). Plain Python (no ROS).

    pattern: alternating_tripod
    args: {ground_angle: 1.1, ground_velocity: 2.3, flight_velocity: 9.0, stance_centre: 0.05}
    found: {speed_m_per_s: ..., cost_of_transport: ..., leg_shape: c160, world: flat, ...}
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import yaml

from .atomic_files import write_text_atomically


@dataclass(frozen=True)
class GaitParams:
    """A pattern's args (numbers or choices) and what was found with them."""

    pattern: str
    args: Mapping[str, Any]
    #: What the search measured and how (study, trial, leg shape, world, figures, seed).
    found: Mapping[str, Any] = field(default_factory=dict)

    def args_text(self) -> str:
        """The args in the pattern's syntax ('name: value, ...'), floats to the last digit, so that
        the pattern walks exactly what was measured."""
        return args_text(self.args)


def args_text(args: Mapping[str, Any]) -> str:
    """'name: value, ...' of a mapping; floats written with repr (they read back to the same bits)."""
    return ", ".join(f"{name}: {value!r}" if isinstance(value, float) else f"{name}: {value}"
                     for name, value in args.items())


def load_gait_params(path: Path) -> GaitParams:
    """Read a gait file; ValueError (naming the file) for anything that is not one."""
    try:
        content = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as error:
        raise ValueError(f"{path}: cannot read a gait file ({error})") from None
    if not isinstance(content, dict) or not isinstance(content.get("pattern"), str) \
            or not isinstance(content.get("args"), dict) or not content["args"]:
        raise ValueError(f"{path}: a gait file has 'pattern' (a name) and 'args' (a mapping of name: value)")
    for name, value in content["args"].items():
        if not isinstance(name, str) or isinstance(value, bool) or not isinstance(value, (int, float, str)) \
                or (isinstance(value, float) and not math.isfinite(value)):
            raise ValueError(f"{path}: arg {name!r} = {value!r} is not a finite number or a choice")
    found = content.get("found", {})
    if not isinstance(found, dict):
        raise ValueError(f"{path}: 'found' must be a mapping")
    return GaitParams(content["pattern"], dict(content["args"]), dict(found))


def write_gait_params(path: Path, params: GaitParams, comment: str = "") -> None:
    """Write a gait file atomically (a comment line on top where given)."""
    text = yaml.safe_dump({"pattern": params.pattern, "args": dict(params.args), "found": dict(params.found)},
                          sort_keys=False, default_flow_style=False)
    header = "".join(f"# {line}\n" for line in comment.splitlines())
    write_text_atomically(Path(path), header + text)
