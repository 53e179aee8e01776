"""Atomic writes: a reader never sees a half-written file or a folder of mixed runs, and an
interrupted write leaves the previous file or folder in place."""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "w") -> Iterator[IO]:
    """Opens a temporary file beside `path` and renames it over `path` on success.

    On any exception the temporary file is removed and `path` is untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp's 0600 would hide the file from other users
    try:
        with os.fdopen(fd, mode) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    with atomic_open(path, "wb") as f:
        f.write(data)


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    with atomic_open(path, "w") as f:
        f.write(text)


def check_writable_dir(path: str | os.PathLike, flag: str = "--out") -> Path:
    """`path` as a folder that `staged_folder` can write, checked without creating
    anything: it is a folder or does not exist yet, and its nearest existing parent is
    writable.

    Raises:
        NotADirectoryError, PermissionError: naming `flag` and the path.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise NotADirectoryError(f"{flag} {path}: a file is there, not a folder")
    probe = path if path.exists() else next(p for p in path.absolute().parents if p.exists())
    try:  # a folder made and removed at once: what the staged write will need (root
        # passes os.access for /proc, where nothing can be made)
        os.rmdir(tempfile.mkdtemp(prefix=".write-test-", dir=probe))
    except OSError as e:
        raise PermissionError(
            f"{flag} {path}: cannot write there ({e.strerror or e} in {probe})"
        ) from None
    return path


@contextlib.contextmanager
def staged_folder(target: str | os.PathLike) -> Iterator[Path]:
    """A new, empty folder beside `target` to write a whole set of files into. When the
    block ends without an exception it takes `target`'s place in one step (a folder
    already there is removed only after); on any exception, an interrupt included, it is
    removed and `target` is exactly as it was. So a reader never sees a folder with some
    files of one run and some of another.

    Between the two renames of the swap `target` is briefly absent; a folder left then
    by a hard kill, ``.<name>.*.old``, is put back by the next `staged_folder`.
    """
    target = Path(target)
    parent = target.parent
    parent.mkdir(parents=True, exist_ok=True)
    _restore_interrupted_swap(target)
    stage = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".partial", dir=parent))
    try:
        yield stage
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    old = None
    if target.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=parent))
        os.rmdir(old)
        os.rename(target, old)
    os.rename(stage, target)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _restore_interrupted_swap(target: Path) -> None:
    if target.exists():
        return
    left = sorted(target.parent.glob(f".{target.name}.*.old"))
    if len(left) == 1 and left[0].is_dir():
        os.rename(left[0], target)
