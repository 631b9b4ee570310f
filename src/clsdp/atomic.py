"""Atomic file output: write beside the target under a hidden temporary name, then rename.

A reader never sees a half-written file, and an interrupted writer leaves only the hidden
temporary (removed on any exception).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


class OutputPathError(ValueError):
    """An output whose folder cannot be made (a file is in the way); the message names both."""


@contextmanager
def atomic_output(path: Path) -> Iterator[Path]:
    """Yield a temporary path beside `path` (same suffix); it replaces `path` when the block ends."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        blocking = next(p for p in path.parents if p.exists() and not p.is_dir())
        raise OutputPathError(f"cannot write {path}: {blocking} is a file, not a folder") from None
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.partial{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def atomic_write(path: Path, data: str | bytes) -> None:
    """Write text or bytes to `path` atomically."""
    with atomic_output(path) as tmp:
        if isinstance(data, bytes):
            tmp.write_bytes(data)
        else:
            tmp.write_text(data)


def atomic_write_outputs(out: Path, files: dict[str, str | bytes]) -> None:
    """Write `<out><suffix>` for every suffix -> data (e.g. ".md", ".json"), each atomically; every
    file is rendered before the first is written, so bad input leaves none behind."""
    for suffix, data in files.items():
        atomic_write(out.with_name(out.name + suffix), data)


def check_output_folder(path: Path, flag: str) -> None:
    """Raise ValueError when `path` (or a folder above it) is an existing file: a command's output
    folder given as `flag` (e.g. `--out`) could not be made there."""
    for part in (Path(path), *Path(path).parents):
        if part.exists():
            if not part.is_dir():
                raise ValueError(f"{flag} {path}: {part} is a file, not a folder")
            return
