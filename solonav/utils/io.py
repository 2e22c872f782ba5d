"""Atomic file output: write to a temporary file beside the target, then rename, so no half-written file remains.

:func:`file_lock` serialises the writers of one folder (processes, not only threads), so that a read-modify-write
of a shared file (a dataset's manifest) loses nothing; :func:`remove_temporaries` clears the temporary files that
a writer killed mid-write leaves behind.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

_TMP = ".tmp"  # atomic_path's temporary files: ".<name>.<random>.tmp<suffix>"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path in the target's folder; on success it replaces ``path`` atomically."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=_TMP + target.suffix, dir=target.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        # mkstemp creates 0600 files; give the result the permissions a plain open() would.
        os.chmod(tmp_path, 0o666 & ~_umask())
        os.replace(tmp_path, target)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())


def remove_temporaries(folder: str | os.PathLike, name: str) -> list[Path]:
    """Delete the temporary files that :func:`atomic_path` left in ``folder`` for targets called ``name`` (a glob
    pattern) when its process was killed; returns them. Only safe while no writer of those targets is running
    (hold their :func:`file_lock`)."""
    stale = [p for p in Path(folder).glob(f".{name}.*{_TMP}*") if p.is_file()]
    for path in stale:
        path.unlink(missing_ok=True)
    return stale


@contextlib.contextmanager
def file_lock(path: str | os.PathLike) -> Iterator[None]:
    """Hold an exclusive lock on ``path`` (created empty if missing) for the ``with`` block, waiting for it.

    An advisory ``flock``: every writer of the guarded files must take it. The kernel releases it when its holder
    ends, however it ends (kill -9 included), so a crashed writer never blocks the next one.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    with open(target, "a+b") as fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))


def check_writable(path: str | os.PathLike, name: str = "output") -> Path:
    """``path`` as a Path if a file can be written there, else ConfigError naming ``name`` and the path: the path is
    a folder, a file stands where a folder should be, or the nearest existing folder refuses a new file (tried
    with a temporary file, removed at once: permission bits say nothing for root or on /proc). Call it before
    the work whose result goes there."""
    from solonav.utils.validation import ConfigError

    target = Path(path)
    if target.is_dir():
        raise ConfigError(f"{name}: {str(path)!r} is a folder, not a file")
    folder = target.parent
    while not folder.exists() and not folder.is_symlink():
        folder = folder.parent
    if not folder.is_dir():
        raise ConfigError(f"{name}: cannot write {str(path)!r}: {str(folder)!r} is not a folder")
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".probe", dir=folder)
    except OSError as exc:
        raise ConfigError(f"{name}: cannot write {str(path)!r}: cannot create a file in {str(folder)!r} "
                          f"({exc.strerror or exc})") from None
    os.close(fd)
    os.unlink(probe)
    return target


def picture_format(path: str | os.PathLike, name: str = "picture") -> str:
    """The matplotlib format named by a picture path's suffix (PNG without one); a suffix that matplotlib cannot
    write, or a path where no file can be written (:func:`check_writable`), raises ConfigError naming ``name`` and
    the path, before any work is done."""
    from matplotlib.backend_bases import FigureCanvasBase

    from solonav.utils.validation import ConfigError

    fmt = Path(path).suffix.lstrip(".").lower() or "png"
    supported = FigureCanvasBase.get_supported_filetypes()
    if fmt not in supported:
        raise ConfigError(f"{name}: cannot write a picture as {fmt!r} ({str(path)!r}); use a suffix of "
                          + ", ".join(f".{s}" for s in sorted(supported)))
    check_writable(path, name)
    return fmt


def save_figure(fig, path: str | os.PathLike, name: str = "picture", **savefig_kwargs) -> Path:
    """Write a matplotlib figure atomically to ``path``, in the format of its suffix (PNG without one)."""
    fmt = picture_format(path, name)
    target = Path(path)
    with atomic_path(target) as tmp:
        fig.savefig(tmp, format=fmt, **savefig_kwargs)
    return target


def nan_to_null(value):
    """A copy of nested dicts and lists with every float NaN as None: JSON has no NaN, so a figure that could not
    be computed (an interval from a single case) is written as ``null``."""
    if isinstance(value, float) and value != value:
        return None
    if isinstance(value, dict):
        return {k: nan_to_null(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [nan_to_null(v) for v in value]
    return value
