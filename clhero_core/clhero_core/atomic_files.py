"""Files written whole or not at all: a reader (or a crash) never sees half a report."""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path
from typing import Any, Iterator


@contextlib.contextmanager
def replacing(path: Path) -> Iterator[Path]:
    """Yield a temporary path beside `path` (same suffix, for writers that go by it); once the block
    has written it without an exception, rename it over `path`; on an exception, remove it."""
    path = Path(path)
    temporary = path.with_name(f".{path.stem}.tmp{path.suffix}")
    try:
        yield temporary
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def write_bytes_atomically(path: Path, data: bytes) -> None:
    """Write data to a temporary file beside path, flush it to the disk, then rename it over
    path: after a crash or a power cut the file holds the old data or the new, never a mix."""
    with replacing(path) as temporary:
        with open(temporary, "wb") as stream:
            stream.write(data)
            stream.flush()
            os.fsync(stream.fileno())


def write_text_atomically(path: Path, text: str) -> None:
    """write_bytes_atomically of the text (UTF-8)."""
    write_bytes_atomically(path, text.encode())


def write_json_atomically(path: Path, data: Any) -> None:
    write_text_atomically(path, json.dumps(data, indent=2))


def write_figure_atomically(figure: Any, path: Path, dpi: int = 100) -> None:
    """Lay out, save (through `replacing`) and close a matplotlib figure."""
    import matplotlib.pyplot as plt

    figure.tight_layout()
    with replacing(path) as temporary:
        figure.savefig(temporary, dpi=dpi)
    plt.close(figure)
