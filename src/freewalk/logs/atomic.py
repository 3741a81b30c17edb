"""Write files so that they are never left half-written: a temporary name, then rename."""

from __future__ import annotations

import os
import tempfile
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

_UMASK_LOCK = threading.Lock()


def current_umask() -> int:
    """The process umask: from /proc on Linux, else by setting and restoring it."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    with _UMASK_LOCK:
        mask = os.umask(0o077)
        os.umask(mask)
    return mask


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it over ``path`` on success.

    The file gets the mode an ordinary ``open`` would give it (0666 less the umask;
    mkstemp alone makes it 0600).  On an exception the temporary file is removed and
    ``path`` is left untouched.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        os.fchmod(fd, 0o666 & ~current_umask())
    finally:
        os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write text (UTF-8) to ``path`` atomically; returns the path."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def write_bytes_atomic(path: str | Path, data: bytes) -> Path:
    """Write bytes to ``path`` atomically; returns the path."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def claim_output_folder(path: str | Path, force: bool = False) -> Path:
    """A folder to write a run into: new, empty, or (only with ``force``) one to overwrite.

    Never destroys a user's files unasked: an existing non-empty folder, or a file in the
    way, is an InputError that says to give a new folder or ``--force``.
    """
    from freewalk.errors import InputError

    p = Path(path)
    if p.exists() and not p.is_dir():
        raise InputError("is a file, not a folder; give a new output folder", path=p)
    if p.is_dir() and any(p.iterdir()) and not force:
        raise InputError(
            "is not empty; give a new output folder, or --force to overwrite what is in it",
            path=p,
        )
    return p
