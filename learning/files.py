"""Writing a file atomically: a temporary file beside it, fsync, rename, fsync of the folder.

A temporary file of an unfinished write is named ".<name>.<pid>.<random>.tmp" (`TEMP_RE`) and is
never data.
"""

from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path

# A temporary file of an unfinished atomic write: ".<name>.<pid>.<random>.tmp". Never data.
TEMP_RE = re.compile(r"^\..+\.tmp$")


def check_target(path: str | os.PathLike, overwrite: bool = False, what: str = "file") -> Path:
    """`path` as a Path if a file may be written there (an existing one only if `overwrite`).

    `what` names the kind of file in the error, e.g. "skill file".
    """
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(f"{path}: is a folder; expected a {what} name")
    if path.exists() and not overwrite:
        raise FileExistsError(
            f"{path} exists; pass --overwrite (overwrite=True in Python) to replace it"
        )
    return path


def write_bytes_atomic(path: str | os.PathLike, data: bytes, overwrite: bool = False) -> Path:
    """Write `data` to `path` atomically (see the module docstring); returns the path.

    The folder is created if missing; the file gets the mode an ordinary new file would get.
    """
    path = check_target(path, overwrite)
    folder = path.parent if str(path.parent) else Path(".")
    folder.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp", dir=folder)
    # mkstemp creates the file 0600; give it the mode an ordinary new file would get.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    # The rename itself is only durable once the folder's entry is on disk.
    try:
        dfd = os.open(folder, os.O_RDONLY)
    except OSError:
        return path
    try:
        os.fsync(dfd)
    except OSError:
        pass
    finally:
        os.close(dfd)
    return path
