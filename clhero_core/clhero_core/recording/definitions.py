"""Message definitions as rosbag2 stores them in an MCAP schema (encoding `ros2msg`).

The type's own .msg text first, then every type its fields use (recursively, each once), each
after a line of 80 '=' and a line `MSG: <package>/msg/<Name>`: the "complete message definition"
a reader needs to decode a message it has no generated code for. The .msg files are those of the
installed interface packages (`share/<package>/msg/<Name>.msg` under each ament prefix), as
rosbag2's local message definition source finds them; the type hash (RIHS01) comes from the
type description beside them (`<Name>.json`), which rosbag2 stores per topic since Iron.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Optional, Sequence

#: The line between two definitions.
DEFINITION_SEPARATOR = "=" * 80
#: Field types that are not messages (the .msg primitives).
PRIMITIVE_TYPES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32",
    "int64", "uint64", "string", "wstring"})
#: A field's type with its array or bound suffix: `float64[]`, `int32[6]`, `string<=10`, `T[<=3]`.
_TYPE_SUFFIX = re.compile(r"(<=\d+)?(\[(<=)?\d*\])?$")


class DefinitionNotFound(LookupError):
    """An interface type whose .msg file no installed package has."""


def ament_prefixes() -> list[Path]:
    """The install prefixes ROS searches (AMENT_PREFIX_PATH, first wins)."""
    return [Path(entry) for entry in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if entry]


def split_type_name(type_name: str) -> tuple[str, str]:
    """`pkg/msg/Name` or `pkg/Name` -> (pkg, Name); ValueError for anything else."""
    parts = type_name.split("/")
    if len(parts) == 3 and parts[1] == "msg" or len(parts) == 2:
        return parts[0], parts[-1]
    raise ValueError(f"{type_name!r} is not a message type name (package/msg/Name)")


def interface_file(type_name: str, suffix: str, prefixes: Optional[Sequence[Path]] = None) -> Path:
    """The type's `<Name><suffix>` file in the first prefix whose share folder has it."""
    package, name = split_type_name(type_name)
    for prefix in ament_prefixes() if prefixes is None else prefixes:
        path = Path(prefix) / "share" / package / "msg" / f"{name}{suffix}"
        if path.is_file():
            return path
    raise DefinitionNotFound(f"no installed package has {package}/msg/{name}{suffix}")


def field_types(definition: str, package: str) -> list[str]:
    """The message types (`pkg/msg/Name`) a .msg text's fields use, in order, each once.

    Comments, primitives and constants (`TYPE NAME=value`, always of a primitive type) are
    skipped; an unqualified type is of the same package, except `Header`, which is std_msgs'
    (the .msg convention)."""
    found: list[str] = []
    for line in definition.splitlines():
        text = line.split("#", 1)[0].strip()
        if not text:
            continue
        base = _TYPE_SUFFIX.sub("", text.split()[0])  # constants are of primitive types: skipped below
        if base in PRIMITIVE_TYPES:
            continue
        if "/" in base:
            dependency_package, name = split_type_name(base)
        elif base == "Header":
            dependency_package, name = "std_msgs", "Header"
        else:
            dependency_package, name = package, base
        qualified = f"{dependency_package}/msg/{name}"
        if qualified not in found:
            found.append(qualified)
    return found


def message_definition(type_name: str, prefixes: Optional[Sequence[Path]] = None) -> str:
    """The complete `ros2msg` definition of a message type (see the module's docstring)."""
    package, name = split_type_name(type_name)
    top = interface_file(type_name, ".msg", prefixes).read_text()
    parts = [top.rstrip("\n")]
    seen = {f"{package}/msg/{name}"}
    pending = field_types(top, package)
    while pending:
        dependency = pending.pop(0)
        if dependency in seen:
            continue
        seen.add(dependency)
        text = interface_file(dependency, ".msg", prefixes).read_text()
        parts.append(f"{DEFINITION_SEPARATOR}\nMSG: {dependency}\n{text.rstrip(chr(10))}")
        dependency_package, _ = split_type_name(dependency)
        pending.extend(field_types(text, dependency_package))
    return "\n".join(parts) + "\n"


def type_hash(type_name: str, prefixes: Optional[Sequence[Path]] = None) -> str:
    """The type's RIHS01 hash from its type description; "" where the installation has none."""
    package, name = split_type_name(type_name)
    try:
        description = json.loads(interface_file(type_name, ".json", prefixes).read_text())
    except (DefinitionNotFound, OSError, ValueError):
        return ""
    wanted = f"{package}/msg/{name}"
    return next((entry.get("hash_string", "") for entry in description.get("type_hashes", [])
                 if entry.get("type_name") == wanted), "")

