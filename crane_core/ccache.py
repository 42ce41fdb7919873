"""Shared libraries compiled from generated C with the system compiler, cached on disk.

Generic: the caller passes the C sources (text) and compiler flags; this module
compiles them once, keeps the library in a user cache directory and returns its path.
It imports nothing of the applications (and no CasADi).

* **Where**: ``$CRANE_CACHE`` if set, else ``$XDG_CACHE_HOME/laydown-opt`` (default
  ``~/.cache/laydown-opt``), one sub-directory per user of the cache; never inside the
  package.
* **Key**: SHA-256 of the sources, the flags, the compiler's path and any ``key`` strings
  the caller adds (e.g. the CasADi version): the generated sources hold the whole
  formulation, so any change of it gives a new library.
* **Concurrency**: each process compiles in its own temporary directory in the cache
  directory and publishes with ``os.replace`` (atomic on POSIX); two processes compiling
  at once both succeed, the last rename wins and both files are complete.
* **Integrity**: a sidecar ``<name>.sha256`` holds the library's digest, written after
  it; a library whose digest does not match (truncated, corrupted) or that fails to load
  is rebuilt, not trusted.
* **Fallback**: without a C compiler (``CC``, ``cc``, ``gcc``, ``clang`` on ``PATH``) or
  when compiling fails, :func:`shared_library` returns None with a log line; the caller
  then uses its uncompiled path.
* **Switch**: ``CRANE_COMPILE=0`` disables compiling (and loading cached libraries):
  :func:`compile_allowed` is False.  The test suite sets it (tests/conftest.py) so that
  short-lived test processes do not compile; the tests of the compiled paths switch it
  back on for themselves.
"""

from __future__ import annotations

import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

__all__ = ["cache_dir", "compile_allowed", "find_compiler", "library_key", "shared_library",
           "trusted", "compile_library", "CACHE_ENV", "COMPILE_ENV"]

log = logging.getLogger(__name__)

CACHE_ENV = "CRANE_CACHE"
COMPILE_ENV = "CRANE_COMPILE"


def cache_dir(sub: str) -> Path:
    """The cache directory of ``sub``'s compiled libraries (not created here)."""
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env) / sub
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "laydown-opt" / sub


def compile_allowed() -> bool:
    """False when ``CRANE_COMPILE=0`` disables compiled paths in this environment."""
    return os.environ.get(COMPILE_ENV, "").strip() != "0"


def find_compiler() -> str | None:
    """Path of the system C compiler (``$CC``, ``cc``, ``gcc``, ``clang``), or None."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name:
            path = shutil.which(name)
            if path:
                return path
    return None


def library_key(sources: dict[str, str], flags: list[str], cc: str, key=()) -> str:
    """SHA-256 (24 hex digits) of everything that decides the library's bytes."""
    h = hashlib.sha256()
    for part in (cc, *flags, *key):
        h.update(str(part).encode())
        h.update(b"\0")
    for name in sorted(sources):
        h.update(name.encode())
        h.update(b"\0")
        h.update(sources[name].encode())
        h.update(b"\0")
    return h.hexdigest()[:24]


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def trusted(so: Path) -> bool:
    """True when ``so`` exists and matches the digest in its ``.sha256`` sidecar."""
    side = so.with_suffix(".sha256")
    try:
        return so.exists() and side.exists() and side.read_text().strip() == _digest(so)
    except OSError:
        return False


def compile_library(sources: dict[str, str], flags: list[str], cc: str, target: Path,
                    opt: str = "-O2") -> None:
    """Compile ``sources`` (file name -> C text) into the shared library ``target`` in a
    private temporary directory beside it, then publish it and its digest sidecar by
    ``os.replace``; raises ``RuntimeError`` (with the compiler's message) or ``OSError``."""
    target.parent.mkdir(parents=True, exist_ok=True)
    tmpdir = Path(tempfile.mkdtemp(prefix=f".build-{target.stem}-", dir=target.parent))
    try:
        files = []
        for name, text in sources.items():
            (tmpdir / name).write_text(text)
            files.append(str(tmpdir / name))
        so_tmp = tmpdir / target.name
        cmd = [cc, opt, "-fPIC", "-shared", "-o", str(so_tmp), *files, *flags]
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed: {res.stderr.strip()[:500]}")
        dig = _digest(so_tmp)
        os.replace(so_tmp, target)       # atomic publish; a concurrent writer wrote the same
        side_tmp = tmpdir / "sha"
        side_tmp.write_text(dig)
        os.replace(side_tmp, target.with_suffix(".sha256"))
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)


def shared_library(sub: str, tag: str, sources: dict[str, str], flags: list[str], key=(),
                   load=None, build: bool = True):
    """Compile (or find in the cache) the library of ``sources`` and return ``load(path)``
    (``load`` defaults to returning the path), or None when compiling is disabled, no
    compiler exists or compiling fails (with a log line, except when disabled).

    ``sub`` is the cache sub-directory, ``tag`` a readable file-name prefix, ``flags``
    the compiler's extra arguments (after the sources: libraries, defines), ``key``
    extra strings for the cache key.  ``load`` may raise ``OSError`` for a library that
    does not load: a cached one is then rebuilt once.  ``build=False`` only looks in the
    cache: None (no log line) when the library is not there yet.
    """
    load = load or (lambda p: p)
    if not compile_allowed():
        return None
    cc = find_compiler()
    if cc is None:
        log.info("no C compiler found (CC, cc, gcc, clang): %s uses its uncompiled path "
                 "(slower)", sub)
        return None
    so = cache_dir(sub) / f"{tag}-{library_key(sources, flags, cc, key)}.so"
    if trusted(so):
        try:
            return load(so)
        except OSError as exc:
            log.warning("compiled library %s does not load (%s): rebuilding", so, exc)
    elif so.exists():
        if not build:
            return None
        log.warning("compiled library %s fails its checksum: rebuilding", so)
    if not build:
        return None
    try:
        compile_library(sources, flags, cc, so)
        return load(so)
    except (OSError, RuntimeError) as exc:
        log.warning("compiling %s failed (%s): using the uncompiled path", so.name, exc)
        return None
