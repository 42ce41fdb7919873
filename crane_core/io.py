"""Atomic file output for both applications: a failed run never leaves a partial file.

:func:`atomic_write` (and the helpers built on it) creates a temporary file beside the
target, writes, flushes and fsyncs it and renames it into place: the one single-file
writer.  :func:`write_transaction` is the one writer of a set of files (``laydown-opt
plan|envelope|check|batch -o DIR``, ``liftoff simulate|sweep -o DIR``): all of them are
rendered into a hidden staging directory beside ``DIR``
first, then moved into ``DIR`` one by one; if anything fails (or is interrupted)
before the last one is in place, the files already moved are taken out again, any
file they replaced is restored and the staging directory is removed.
"""

from __future__ import annotations

import contextlib
import errno
import io as _io
import os
import shutil
import tempfile
from pathlib import Path

__all__ = ["atomic_write", "atomic_write_bytes", "atomic_write_text", "atomic_savefig",
           "write_transaction"]


def _place(src, dst) -> None:
    """Move a staged file into the output directory (a seam for the failure tests;
    ``os.replace`` is looked up at call time so that patching it works too)."""
    os.replace(src, dst)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "w", **kwargs):
    """Context manager yielding a file object; ``path`` appears only if the block succeeds.

    The data are flushed and fsynced before the rename, so a crash right after the
    rename cannot leave an empty file under the final name.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual mode
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_write(path, "wb") as fh:
        fh.write(data)


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` (UTF-8, newlines as given) to ``path`` atomically."""
    with atomic_write(path, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)


def atomic_savefig(fig, path: str | os.PathLike, **kwargs) -> None:
    """Save a matplotlib figure atomically (format from the suffix of ``path``)."""
    path = Path(path)
    kwargs.setdefault("format", path.suffix.lstrip(".") or "png")
    buf = _io.BytesIO()
    fig.savefig(buf, **kwargs)
    atomic_write_bytes(path, buf.getvalue())


def write_transaction(out_dir: str | os.PathLike, render) -> list[Path]:
    """Write a set of files into ``out_dir`` all together or not at all.

    ``render(staging)`` writes every file into the (empty) directory ``staging`` and
    returns nothing; each regular file it leaves there is then moved to ``out_dir``
    under its name, in sorted order.  ``out_dir`` (and missing parents) is created.
    An earlier run's file of the same name is kept as a hard link (or a copy) in the
    staging directory until every file is in place, so a failure restores it; files
    of ``out_dir`` that ``render`` does not write are left alone.  On any failure,
    including ``KeyboardInterrupt``, no new file remains in ``out_dir`` (and an
    ``out_dir`` this call created is removed again if it is empty), and the
    exception propagates.  Returns the paths written.
    """
    out = Path(out_dir)
    for parent in out.parents:  # a regular file on the way is "not a directory"
        if parent.exists():
            if not parent.is_dir():
                raise NotADirectoryError(errno.ENOTDIR, "Not a directory", str(parent))
            break
    out.parent.mkdir(parents=True, exist_ok=True)
    created = not out.exists()
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".staging", dir=out.parent))
    moved: list[tuple[Path, Path | None]] = []
    try:
        render(staging)
        names = sorted(p.name for p in staging.iterdir() if p.is_file())
        backups = staging / ".replaced"
        backups.mkdir()
        out.mkdir(exist_ok=True)
        for name in names:
            dest = out / name
            backup = None
            if dest.exists() or dest.is_symlink():
                backup = backups / name
                try:
                    os.link(dest, backup, follow_symlinks=False)
                except OSError:
                    shutil.copy2(dest, backup, follow_symlinks=False)
            moved.append((dest, backup))
            _place(staging / name, dest)
        return [out / n for n in names]
    except BaseException:
        for dest, backup in reversed(moved):
            try:
                if backup is not None:
                    os.replace(backup, dest)
                elif dest.exists() or dest.is_symlink():
                    dest.unlink()
            except OSError:
                pass
        if created:
            try:
                out.rmdir()
            except OSError:
                pass
        raise
    finally:
        shutil.rmtree(staging, ignore_errors=True)
