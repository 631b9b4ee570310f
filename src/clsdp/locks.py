"""One writer per output: an exclusive lock held while a command writes a run folder or results file.

The lock is `fcntl.flock` on a small file, taken without waiting: a second writer of the same
output fails at once with `OutputInUse` naming the output, instead of mixing its files with the
first's. The kernel drops the lock when its process ends, a kill included, so no stale lock is left.
By default the lock file lives under `LOCK_DIR`, named after the output's absolute path, so that
outputs (committed results folders among them) get no extra files.
"""

from __future__ import annotations

import fcntl
import hashlib
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

LOCK_DIR = Path(tempfile.gettempdir()) / "clsdp-locks"


class OutputInUse(ValueError):
    """Another process is writing the output."""


def lock_file_of(output: Path) -> Path:
    """The default lock file of `output` (one per absolute path, on this machine)."""
    key = hashlib.sha1(str(Path(output).resolve()).encode()).hexdigest()[:20]
    return LOCK_DIR / f"{key}.lock"


@contextmanager
def writing(output: Path, lock_file: Path | None = None) -> Iterator[None]:
    """Hold `output`'s lock for the block (raises `OutputInUse` when another process holds it)."""
    lock_file = lock_file or lock_file_of(output)
    lock_file.parent.mkdir(parents=True, exist_ok=True)
    with open(lock_file, "w") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise OutputInUse(f"{output} is being written by another process: wait for it to end, "
                              "or write elsewhere") from None
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
