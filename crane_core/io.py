"""Atomic, locked file output for both applications: a failed run never leaves a partial
file, and no reader ever sees a mix of two runs.

* :func:`atomic_write` (and the helpers built on it) creates a temporary file beside the
  target, writes, flushes and fsyncs it and renames it into place: the one single-file
  writer.
* :func:`output_lock` is the exclusive lock on an output directory that every writing
  command holds for its whole run (``laydown-opt plan|envelope|check|batch -o DIR``,
  ``liftoff simulate|sweep -o DIR``): a POSIX record lock on ``.DIR.lock`` beside ``DIR``,
  released by the kernel when the process dies, the file removed on release.  A second
  writer gets :class:`OutputLockedError` (an ``OSError``: exit 2 with one line) or waits
  up to ``wait`` seconds.  Taking the lock first repairs what a killed run left behind
  (:func:`repair_output_dir`).
* :func:`write_transaction` is the one writer of a set of files.  The next version of
  ``DIR`` is built in a hidden staging directory beside it (hard links of the files of
  ``DIR`` that this run does not replace, then the rendered files) and committed in one
  step: ``renameat2(RENAME_EXCHANGE)`` swaps the two directories atomically on Linux;
  elsewhere two renames under a journal (``.DIR.commit``) that the next run completes or
  rolls back after a crash.  Only where a directory cannot be renamed (``DIR`` is a mount
  point or holds the current working directory) are the files moved in one by one, with
  the earlier files restored on failure.  The commit and the clean-up run with SIGINT and
  SIGTERM deferred (:func:`crane_core.signals.deferred`), so a second Ctrl-C cannot cut
  them short, and an interrupt recorded before the commit aborts it.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import io as _io
import json
import logging
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

from . import signals

__all__ = ["atomic_write", "atomic_write_bytes", "atomic_write_text", "atomic_savefig",
           "write_transaction", "output_lock", "OutputLockedError", "repair_output_dir",
           "committed_outputs", "NonFiniteError", "require_finite", "dumps_strict",
           "check_finite_file"]

log = logging.getLogger(__name__)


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
        with signals.deferred():
            signals.check_interrupted()  # an interrupt swallowed by native code: no file
            os.replace(tmp, path)
    except BaseException:
        with signals.deferred(), contextlib.suppress(FileNotFoundError):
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


# ----------------------------------------------------------------- nothing non-finite
class NonFiniteError(RuntimeError):
    """A value to be written is NaN or infinite: nothing is written (exit 1)."""


def require_finite(names, table, what: str, limits: dict | None = None) -> None:
    """Raise :class:`NonFiniteError` unless every value of the 2-D ``table`` (columns
    ``names``) is finite, and, for a column named in ``limits``, ``|value| <= limit``.
    The message names the file or object ``what``, the column, the first bad row and
    how many rows are bad."""
    import numpy as np

    a = np.asarray(table, dtype=float)
    if a.ndim == 1:
        a = a[:, None]
    bad = ~np.isfinite(a)
    for j, name in enumerate(names):
        rows = np.flatnonzero(bad[:, j])
        if rows.size:
            raise NonFiniteError(
                f"refusing to write {what}: column {name} is {float(a[rows[0], j])!r} at row "
                f"{rows[0]} ({rows.size} of {a.shape[0]} rows not finite)")
    for name, lim in (limits or {}).items():
        if name in names and lim is not None:
            j = list(names).index(name)
            rows = np.flatnonzero(np.abs(a[:, j]) > lim)
            if rows.size:
                raise NonFiniteError(
                    f"refusing to write {what}: column {name} = {a[rows[0], j]:.6g} at row "
                    f"{rows[0]} exceeds the stated maximum {lim:g} ({rows.size} rows)")


def _json_path_of_nonfinite(obj, path="$"):
    import math

    if isinstance(obj, float) and not math.isfinite(obj):
        return path, obj
    items = (obj.items() if isinstance(obj, dict)
             else enumerate(obj) if isinstance(obj, (list, tuple)) else ())
    for k, v in items:
        hit = _json_path_of_nonfinite(v, f"{path}.{k}" if isinstance(obj, dict)
                                      else f"{path}[{k}]")
        if hit:
            return hit
    return None


def dumps_strict(doc, what: str = "JSON", **kwargs) -> str:
    """``json.dumps(doc, allow_nan=False)``: strict JSON; a NaN or infinity raises
    :class:`NonFiniteError` naming its key path."""
    try:
        return json.dumps(doc, allow_nan=False, **kwargs)
    except ValueError:
        hit = _json_path_of_nonfinite(doc)
        where = f" at {hit[0]} ({hit[1]!r})" if hit else ""
        raise NonFiniteError(f"refusing to write {what}: a value is not finite{where}"
                             ) from None


_NONFINITE = {"nan", "+nan", "-nan", "inf", "+inf", "-inf", "infinity", "+infinity",
              "-infinity"}


class _Constant(Exception):
    pass


def _refuse_constant(token):
    raise _Constant(token)


def check_finite_file(path: str | os.PathLike) -> None:
    """The gate every file of a transaction passes before its commit: a ``.csv`` may hold no
    ``nan``/``inf`` cell (``#`` lines are metadata, checked as JSON where they are), a
    ``.json`` must be strict JSON.  Raises :class:`NonFiniteError`."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".csv", ".json"):
        return
    if suffix == ".json":
        def const(tok):
            raise NonFiniteError(f"refusing to write {path.name}: {tok} is not JSON")
        json.loads(path.read_text(encoding="utf-8"), parse_constant=const)
        return
    with path.open("r", encoding="utf-8", errors="replace") as fh:
        for i, line in enumerate(fh, 1):
            if line.startswith("#"):  # metadata: JSON values must be strict JSON
                key, sep, value = line[1:].partition(": ")
                value = value.strip()
                if sep and ("NaN" in value or "Infinity" in value) and (
                        value[:1] in "[{" or value in ("NaN", "Infinity", "-Infinity")):
                    try:
                        json.loads(value, parse_constant=_refuse_constant)
                    except _Constant as exc:
                        raise NonFiniteError(f"refusing to write {path.name}: metadata "
                                             f"{key.strip()} holds {exc}") from None
                    except ValueError:
                        pass  # a plain string value, not JSON
                continue
            low = line.lower()
            if "n" not in low and "i" not in low:
                continue
            for j, cell in enumerate(low.strip().split(",")):
                if cell.strip() in _NONFINITE:
                    raise NonFiniteError(f"refusing to write {path.name}: line {i}, field "
                                         f"{j + 1} is {cell.strip()}")


# ----------------------------------------------------------------- the output lock
class OutputLockedError(BlockingIOError):
    """Another run holds the lock of the output directory (an ``OSError``: exit 2)."""

    def __str__(self) -> str:
        return f"{self.filename}: {self.strerror}"


_held: dict[str, list] = {}      # lock path -> [fd, depth, parents this lock created]
_committed: list[Path] = []


def committed_outputs(clear: bool = False) -> list[Path]:
    """Output directories committed by :func:`write_transaction` in this process (since the
    last ``clear``): an interrupted command says whether its output was already complete."""
    done = list(_committed)
    if clear:
        _committed.clear()
    return done


def _resolve(out_dir) -> Path:
    out = Path(os.path.realpath(os.fspath(out_dir)))
    if out.parent == out:
        raise IsADirectoryError(errno.EISDIR, "the output directory cannot be the root",
                                str(out))
    return out


def _side(out: Path, what: str) -> Path:
    """A hidden path beside ``out``: ``.NAME.lock``, ``.NAME.commit``."""
    return out.parent / f".{out.name}.{what}"


def _make_parents(out: Path) -> list[Path]:
    for parent in reversed(out.parents):  # a regular file on the way is "not a directory"
        if parent.exists() and not parent.is_dir():
            raise NotADirectoryError(errno.ENOTDIR, "Not a directory", str(parent))
    made = []
    p = out.parent
    while not p.exists():
        made.append(p)
        p = p.parent
    out.parent.mkdir(parents=True, exist_ok=True)
    return made


def _holder(path: Path) -> str:
    try:
        pid = path.read_text(encoding="utf-8", errors="replace").strip()[:20]
    except OSError:
        pid = ""
    return f" (pid {pid})" if pid.isdigit() else ""


@contextlib.contextmanager
def output_lock(out_dir: str | os.PathLike, wait: float | None = 0.0):
    """Hold the exclusive lock of the output directory ``out_dir`` for the block.

    ``wait`` seconds to wait for another run to release it (``None``: as long as it
    takes; 0: refuse at once).  Re-entrant within a process.  The first acquisition
    repairs a directory a killed run left half-committed (:func:`repair_output_dir`).
    Missing parents of ``out_dir`` are created (the lock file lives beside it).

    Raises
    ------
    OutputLockedError
        When another process holds the lock after ``wait`` seconds.
    """
    import fcntl

    out = _resolve(out_dir)
    lock = _side(out, "lock")
    key = str(lock)
    if key in _held:
        _held[key][1] += 1
        try:
            yield out
        finally:
            _held[key][1] -= 1
        return
    made = _make_parents(out)
    deadline = None if wait is None else time.monotonic() + max(0.0, float(wait))
    fd = None
    try:
        while True:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
            try:
                # a POSIX record lock: not inherited by forked workers, dropped by the
                # kernel when this process dies (so a SIGKILL leaves no stale lock)
                fcntl.lockf(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                os.close(fd)
                fd = None
                if exc.errno not in (errno.EACCES, errno.EAGAIN):
                    raise
                if deadline is not None and time.monotonic() >= deadline:
                    raise OutputLockedError(
                        errno.EBUSY, f"the output directory is being written by another "
                        f"run{_holder(lock)}; wait for it to finish (or give --wait SECONDS)",
                        str(out)) from None
                time.sleep(0.05)
                continue
            try:  # the holder before us may have removed the file: lock the current one
                same = os.fstat(fd).st_ino == os.stat(lock).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
            fd = None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        _held[key] = [fd, 1, made]
        try:
            repair_output_dir(out, _locked=True)
            yield out
        finally:
            del _held[key]
            with signals.deferred():
                with contextlib.suppress(OSError):
                    os.unlink(lock)      # unlinked while locked: the next one retries
                os.close(fd)
                fd = None
    finally:
        if fd is not None:
            os.close(fd)


# ----------------------------------------------------------------- repair after a crash
def repair_output_dir(out_dir: str | os.PathLike, *, _locked: bool = False) -> list[str]:
    """Complete or roll back a commit that a killed run left half done, and remove the
    staging directories of killed runs beside ``out_dir``.  Returns what was done (empty
    when nothing was left).  Runs under the output lock (taken here unless held), so no
    live writer owns what it removes."""
    out = _resolve(out_dir)
    if not _locked:
        with output_lock(out):
            return []  # output_lock repaired it on acquisition
    done = []
    journal = _side(out, "commit")
    with signals.deferred():
        if journal.exists():
            try:
                rec = json.loads(journal.read_text(encoding="utf-8"))
                old, new = Path(rec["old"]), Path(rec["new"])
            except (OSError, ValueError, KeyError, TypeError):
                old = new = None
            if old is not None and not out.exists():
                if new.is_dir():             # the new version was complete: finish
                    os.rename(new, out)
                    done.append(f"completed the interrupted commit of {out}")
                elif old.is_dir():           # roll back to the earlier run
                    os.rename(old, out)
                    done.append(f"restored the earlier contents of {out}")
            with contextlib.suppress(OSError):
                journal.unlink()
        if out.parent.is_dir():
            prefix = f".{out.name}."
            for p in out.parent.iterdir():
                if p.name.startswith(prefix) and p.name.endswith(".staging"):
                    shutil.rmtree(p, ignore_errors=True)
                    done.append(f"removed the leftover {p.name}")
    for msg in done:
        log.warning("%s", msg)
        print(f"note: {msg} (left by an earlier run that was killed)", file=sys.stderr)
    return done


# ----------------------------------------------------------------- the transaction
_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Swap the directories ``a`` and ``b`` in one atomic step (Linux ``renameat2``);
    False where the platform or file system cannot."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                   ctypes.c_uint]
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _link_or_copy(src, dst, *, follow_symlinks=False):
    try:
        os.link(src, dst, follow_symlinks=False)
    except OSError:
        shutil.copy2(src, dst, follow_symlinks=False)
    return dst


def _carry_over(out: Path, nxt: Path, skip: set[str]) -> None:
    """Hard links (or copies) in ``nxt`` of every entry of ``out`` not named in ``skip``."""
    for e in os.scandir(out):
        if e.name in skip:
            continue
        dst = nxt / e.name
        if e.is_symlink():
            os.symlink(os.readlink(e.path), dst)
        elif e.is_dir():
            shutil.copytree(e.path, dst, symlinks=True, copy_function=_link_or_copy)
        else:
            _link_or_copy(e.path, dst)


def _fsync_dir(d: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(d, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _renamable(out: Path) -> bool:
    """False when ``out`` is a mount point or holds the working directory (a rename would
    fail, or leave this process's shell in the replaced directory)."""
    if out.exists() and os.path.ismount(out):
        return False
    try:
        cwd = Path(os.getcwd()).resolve()
    except OSError:
        return True
    return not (cwd == out or out in cwd.parents)


def write_transaction(out_dir: str | os.PathLike, render, drop=()) -> list[Path]:
    """Write a set of files into ``out_dir`` all together or not at all, in one commit.

    ``render(staging)`` writes every file into the (empty) directory ``staging`` and
    returns nothing; each regular file it leaves there goes into ``out_dir`` under its
    name.  Files of ``out_dir`` that ``render`` does not write are kept, except those named
    in ``drop`` (an earlier run's files that would no longer match: removed in the same
    commit).  ``out_dir`` (and missing parents) is created.  The output lock is taken
    for the call unless this process holds it already (:func:`output_lock`).

    The commit is one atomic directory swap (see the module docstring), so a reader sees
    the earlier contents or the new ones, never a mix.  On any failure, including
    ``KeyboardInterrupt`` and SIGTERM, and also when an interrupt was recorded by
    :mod:`crane_core.signals` before the commit, ``out_dir`` is left as it was (an
    ``out_dir`` this call would have created does not appear), no staging directory
    remains, and the exception propagates.  Returns the paths written.
    """
    with output_lock(out_dir) as out:
        return _transaction(out, render, set(drop))


def _transaction(out: Path, render, drop: set[str]) -> list[Path]:
    if out.exists() and not out.is_dir():
        raise FileExistsError(errno.EEXIST, "File exists", str(out))
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".staging", dir=out.parent))
    try:
        work = staging / "render"
        work.mkdir()
        render(work)
        names = sorted(p.name for p in work.iterdir() if p.is_file())
        for name in names:  # nothing NaN or infinite is ever committed
            check_finite_file(work / name)
        signals.check_interrupted()
        if not _renamable(out):
            _commit_per_file(out, work, names, drop, staging)
        else:
            nxt = staging / "next"
            mode = (out.stat().st_mode & 0o7777) if out.exists() else 0o777 & ~_umask()
            nxt.mkdir()
            os.chmod(nxt, mode)
            if out.exists():
                _carry_over(out, nxt, set(names) | drop)
            for name in names:
                _place(work / name, nxt / name)
            _fsync_dir(nxt)
            with signals.deferred():
                signals.check_interrupted()      # the last moment to abort
                _commit_swap(out, nxt, staging)
                _committed.append(out)
        return [out / n for n in names]
    finally:
        with signals.deferred():
            shutil.rmtree(staging, ignore_errors=True)


def _commit_swap(out: Path, nxt: Path, staging: Path) -> None:
    """Make ``nxt`` the directory ``out`` in one step (signals deferred by the caller)."""
    if not out.exists():
        os.rename(nxt, out)
    elif not _exchange(nxt, out):
        # no atomic exchange here: two renames under a journal the next run completes
        old = staging / "old"
        journal = _side(out, "commit")
        atomic_write_text(journal, json.dumps({"old": str(old), "new": str(nxt)}))
        os.rename(out, old)
        os.rename(nxt, out)
        journal.unlink()
    _fsync_dir(out.parent)


def _commit_per_file(out: Path, work: Path, names: list[str], drop: set[str],
                     staging: Path) -> None:
    """Move the files in one by one, restoring the earlier ones on failure (``out`` is a
    mount point or holds the working directory, so it cannot be swapped)."""
    backups = staging / "replaced"
    backups.mkdir()
    created = not out.exists()
    out.mkdir(exist_ok=True)
    moved: list[tuple[Path, Path | None]] = []
    try:
        for name in names:
            dest = out / name
            backup = None
            if dest.exists() or dest.is_symlink():
                backup = backups / name
                _link_or_copy(dest, backup)
            moved.append((dest, backup))
            _place(work / name, dest)
        with signals.deferred():
            signals.check_interrupted()
            for name in sorted(drop - set(names)):
                with contextlib.suppress(FileNotFoundError):
                    (out / name).unlink()
            _committed.append(out)
    except BaseException:
        with signals.deferred():
            for dest, backup in reversed(moved):
                try:
                    if backup is not None:
                        os.replace(backup, dest)
                    elif dest.exists() or dest.is_symlink():
                        dest.unlink()
                except OSError:
                    pass
            if created:
                with contextlib.suppress(OSError):
                    out.rmdir()
        raise
