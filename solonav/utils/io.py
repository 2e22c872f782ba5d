"""Atomic file output: write to a temporary file beside the target, then rename, so no half-written file remains."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path in the target's folder; on success it replaces ``path`` atomically."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp" + target.suffix, dir=target.parent)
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


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))


def picture_format(path: str | os.PathLike, name: str = "picture") -> str:
    """The matplotlib format named by a picture path's suffix (PNG without one); a suffix that matplotlib cannot
    write raises ConfigError naming ``name`` and the path, before any work is done."""
    from matplotlib.backend_bases import FigureCanvasBase

    from solonav.utils.validation import ConfigError

    fmt = Path(path).suffix.lstrip(".").lower() or "png"
    supported = FigureCanvasBase.get_supported_filetypes()
    if fmt not in supported:
        raise ConfigError(f"{name}: cannot write a picture as {fmt!r} ({str(path)!r}); use a suffix of "
                          + ", ".join(f".{s}" for s in sorted(supported)))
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
