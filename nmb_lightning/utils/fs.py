"""Atomic file writes: a killed process never leaves a half-written file that is trusted."""

from __future__ import annotations

import contextlib
import errno
import io
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np

_UMASK = os.umask(0)
os.umask(_UMASK)

# what a full disk, a quota or a file-size limit says when a write does not fit
NO_SPACE = frozenset({errno.ENOSPC, errno.EFBIG, errno.EDQUOT})


class DiskFullError(OSError):
    """A write that did not fit (:data:`NO_SPACE`), naming the file it was for. What was
    written before stays valid (every file is written atomically), so the same command run
    again after freeing space completes the work."""

    def __str__(self) -> str:
        return (
            f"{self.filename}: not written, the disk is full ({self.strerror}); what was "
            "written before is kept: free space and run the same command again"
        )


def no_space(exc: BaseException) -> bool:
    return isinstance(exc, OSError) and exc.errno in NO_SPACE


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it is renamed onto ``path``.

    The rename is atomic on POSIX file systems, so readers see either the old file or the
    complete new one. On any exception the temporary file is removed and ``path`` is untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; a written file gets the usual mode
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        with open(tmp_path, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp_path, path)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        if no_space(exc) and not isinstance(exc, DiskFullError):
            raise DiskFullError(exc.errno, exc.strerror, str(path)) from None
        raise


@contextlib.contextmanager
def atomic_dir(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary folder beside ``path``; on success it replaces ``path`` whole.

    A folder filled in steps (a generated dataset, a report's records) is never seen half
    written; on any exception the temporary folder is removed and ``path`` is untouched.
    """
    import shutil

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=path.parent))
    try:
        yield tmp
        if path.exists():
            shutil.rmtree(path)
        tmp.rename(path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def atomic_torch_save(obj, path: str | os.PathLike) -> None:
    """``torch.save`` atomically; serialised in memory first, because torch's zip writer turns
    a failed write (a full disk) into a RuntimeError where a plain write raises the OSError
    that :func:`atomic_path` names."""
    import io

    import torch

    buf = io.BytesIO()
    torch.save(obj, buf)
    with atomic_path(path) as tmp:
        tmp.write_bytes(buf.getbuffer())


def atomic_write_text(path: str | os.PathLike, text: str, encoding: str = "utf-8") -> None:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding=encoding)


class FolderBusyError(ValueError):
    """Another process holds an output folder's lock: a one-line user error."""


@contextlib.contextmanager
def folder_lock(folder: str | os.PathLike) -> Iterator[None]:
    """Hold ``folder/.lock`` for the block, refusing at once when another process holds it:
    two commands writing one output folder would mix their files (a BVH of one, a GIF of the
    other), so the second stops before any work instead of waiting or racing."""
    path = Path(folder) / ".lock"
    with contextlib.ExitStack() as held:
        try:
            held.enter_context(file_lock(path, wait=False))
        except BlockingIOError:
            raise FolderBusyError(
                f"{folder}: another process is writing this folder (its lock {path} is held); "
                "wait for it or pass another out_dir="
            ) from None
        yield


@contextlib.contextmanager
def file_lock(path: str | os.PathLike, wait: bool = True) -> Iterator[None]:
    """An exclusive inter-process lock on ``path`` (created if missing), held for the block:
    parallel sweep jobs that find the same data folder empty generate it once, not racing.
    ``wait=False``: BlockingIOError at once when another process holds it."""
    import fcntl

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def save_npy(path: str | os.PathLike, array: np.ndarray) -> None:
    """``np.save`` through :func:`atomic_path`."""
    buf = io.BytesIO()
    np.save(buf, array)
    with atomic_path(path) as tmp:
        tmp.write_bytes(buf.getvalue())


def save_npz(path: str | os.PathLike, **arrays: np.ndarray) -> None:
    """``np.savez`` through :func:`atomic_path`."""
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    with atomic_path(path) as tmp:
        tmp.write_bytes(buf.getvalue())
