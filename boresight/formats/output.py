"""File output: every file boresight writes is written atomically (a temporary file in the same folder,
then a rename), so a reader never sees half a file and a failed run leaves the old file in place."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

__all__ = ["atomic_write_text"]


def atomic_write_text(path, text: str) -> None:
    """Write a text file atomically: a temporary file in the same folder, then a rename. The file gets
    the usual permissions (0666 less the umask), not mkstemp's private 0600. A failure (permissions, a
    folder in the way, a full disk) is an ``OSError`` naming ``path`` as given, not the temporary file."""
    shown = os.fspath(path)
    path = Path(path)
    try:
        _write(path, text)
    except OSError as e:
        if path.is_dir():
            raise IsADirectoryError(e.errno, "is a folder, not a file", shown) from None
        raise type(e)(e.errno, e.strerror or str(e), shown) from None


def _write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
