"""Writing files so that a reader, a kill at any instant or a full disk never leaves half of one:
through a temporary file beside it, renamed over it; a failed write raises `WriteError`, which
names the path and the free space, and leaves the old file as it was."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path


class WriteError(OSError):
    """A file that could not be written (full disk, I/O error, no permission)."""


def writable_folder(folder: Path) -> bool:
    """Whether `folder` exists or can be made, and takes a file (tried, not inferred from its
    mode: root, read-only mounts)."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
        return True
    except OSError:
        return False


def free_space(path: str | Path) -> int | None:
    """Bytes free on the file system of `path` (or of its nearest existing parent)."""
    p = Path(path).resolve()
    while not p.exists() and p != p.parent:
        p = p.parent
    try:
        return shutil.disk_usage(p).free
    except OSError:
        return None


def describe_free(path: str | Path) -> str:
    free = free_space(path)
    return "free space unknown" if free is None else f"{free / 1e6:,.1f} MB free there"


def write_atomic(path: str | Path, data: str | bytes) -> None:
    """Write `data` to `path` through `path.tmp`, renamed over it (WriteError on failure)."""

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
            f.flush()
            os.fsync(f.fileno())

    replace_via(Path(path), write)


def replace_via(path: Path, write, tmp: Path | None = None) -> None:
    """`write(tmp)` to a temporary file beside `path` (default `path.tmp`), then rename it over
    `path`; on failure the temporary file is removed and WriteError names `path`."""
    replace_all_via([(path, write, tmp)])


def replace_all_via(items) -> None:
    """`replace_via` for a set of files, items (path, write, tmp or None): every temporary
    written in order, then renamed in reverse order, so that where the first path (a set's
    marker: a model beside its statistics) stands, the others stand too; on failure no file of
    the set is touched beyond what was renamed, the temporaries are removed and WriteError
    names the path that failed."""
    staged = []
    try:
        for path, write, tmp in items:
            current, tmp = path, tmp or path.with_name(path.name + ".tmp")
            staged.append((tmp, path))
            write(tmp)
        for tmp, path in reversed(staged):
            current = path
            tmp.replace(path)
    except OSError as exc:
        for tmp, _ in staged:
            tmp.unlink(missing_ok=True)
        raise WriteError(exc.errno, f"could not write {current}: {exc.strerror or exc} "
                                    f"({describe_free(current)})") from exc
