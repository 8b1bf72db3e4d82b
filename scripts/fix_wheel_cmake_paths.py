"""Point the ROS 2 wheels' exported CMake targets at this interpreter's include directories.

The PyPI wheels' `export_*__rosidl_generator_pyExport.cmake` files name the include directories of
the machine that built them (/opt/python/cp311-cp311/...); CMake refuses non-existent include paths,
so `rosidl_generate_interfaces` fails for our own interface package until they are rewritten
(docs/design-notes.md §4). Idempotent.
"""

import pathlib
import re
import sys
import sysconfig

import numpy


def fix(prefix: pathlib.Path) -> int:
    python_include = sysconfig.get_paths()["include"]
    numpy_include = numpy.get_include()
    patterns = [
        (re.compile(r"/opt/python/cp3\d+-cp3\d+/include/python3\.\d+"), python_include),
        (re.compile(r"/opt/python/cp3\d+-cp3\d+/lib/python3\.\d+/site-packages/numpy/_core/include"), numpy_include),
    ]
    changed = 0
    for export_file in prefix.glob("share/*/cmake/export_*__rosidl_generator_pyExport.cmake"):
        text = export_file.read_text()
        new_text = text
        for pattern, replacement in patterns:
            new_text = pattern.sub(replacement, new_text)
        if new_text != text:
            export_file.write_text(new_text)
            changed += 1
    return changed


if __name__ == "__main__":
    count = fix(pathlib.Path(sys.argv[1]))
    print(f"[clhero setup] rewrote include paths in {count} CMake export files", file=sys.stderr)
