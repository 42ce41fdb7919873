"""Per-stage functions compiled with the system C compiler and cached on disk.

The stage functions of :mod:`.stages` (a few hundred lines of C each) are generated once per
:class:`~.stages.Structure`, compiled into one shared object and loaded with
``casadi.external``; later processes load the library and do no symbolic work.

* **Where**: ``$LAYDOWN_OPT_CACHE`` if set, else ``$XDG_CACHE_HOME/laydown-opt`` (default
  ``~/.cache/laydown-opt``); never inside the package.
* **Key**: SHA-256 of the structure, the CasADi version, the source text of the modules
  the stage functions are built from (stages, geometry, dynamics, rope, compiled), read once
  per process, and the values of the constants they import (g, the family list, the
  touch-down ramp, the elastic weight, the phi overshoot), so any change of the formulation
  gives a new library.
* **Concurrency**: each process compiles in its own temporary directory and publishes with
  ``os.replace`` (atomic on POSIX): two processes compiling at once both succeed, the last
  rename wins and both files are complete.
* **Integrity**: a sidecar ``<key>.sha256`` holds the library's digest, written after it;
  a library whose digest does not match (truncated, corrupted) is rebuilt, not trusted.
* **Fallback**: without a C compiler (``CC``, ``cc``, ``gcc``, ``clang`` on ``PATH``) or
  when compiling fails, the SX functions themselves are used (same values, slower), with a
  log line.
* **Switch**: ``LAYDOWN_OPT_COMPILE=0`` in the environment disables compiling machine-wide
  (as if no compiler were present; no log line): for short-lived processes where a first
  compile (tens of seconds) would cost more than it saves, such as a test suite on a fresh
  machine.  Any other value, or none, leaves ``SolverOptions.compile`` in charge.
"""

from __future__ import annotations

import hashlib
import logging
import os
from pathlib import Path

from crane_core import ccache
from crane_core.ccache import find_compiler  # the one compiler search; re-exported here
from laydown_opt.planner.stages import FUNCTION_NAMES, Structure

log = logging.getLogger(__name__)

__all__ = ["cache_dir", "find_compiler", "stage_functions", "cache_key", "compile_allowed"]

_SOURCES = ("planner/stages.py", "model/geometry.py", "model/dynamics.py", "model/rope.py",
            "planner/compiled.py")
"""Modules whose source text keys the cache.  The constants the stage functions import from
elsewhere key it by value (:func:`_constants`): an edit of a default or a docstring in
options.py does not force every structure to be compiled again."""
_LOADED: dict = {}


def cache_dir() -> Path:
    """The user cache directory of the compiled stage libraries (created on demand)."""
    env = os.environ.get("LAYDOWN_OPT_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "laydown-opt"


def compile_allowed() -> bool:
    """False when ``LAYDOWN_OPT_COMPILE=0`` disables compiling in this environment."""
    return os.environ.get("LAYDOWN_OPT_COMPILE", "").strip() != "0"


_SOURCE_DIGEST: list = []


def _source_digest() -> bytes:
    """Digest of the formulation's sources, read once per process, when the modules that
    build the functions are imported: a long-lived process whose source files are edited
    under it keeps the key of the code it runs (reading them at every call would publish
    the old functions under the new sources' key)."""
    if not _SOURCE_DIGEST:
        import laydown_opt.model.dynamics  # noqa: F401  (imported with their sources)
        import laydown_opt.model.geometry  # noqa: F401
        import laydown_opt.model.rope  # noqa: F401

        root = Path(__file__).resolve().parent.parent
        h = hashlib.sha256()
        for rel in _SOURCES:
            h.update((root / rel).read_bytes())
        h.update(_constants().encode())
        _SOURCE_DIGEST.append(h.digest())
    return _SOURCE_DIGEST[0]


def _constants() -> str:
    """The values the stage functions take from config, constraints and options."""
    from laydown_opt import config
    from laydown_opt.model import constraints
    from laydown_opt.planner import options

    return repr((config.G, tuple(constraints.FAMILIES), constraints.TOUCHDOWN_RAMP,
                 options.ELASTIC_WEIGHT, options.PHI_OVERSHOOT))


def cache_key(s: Structure) -> str:
    import casadi as ca

    h = hashlib.sha256()
    h.update(f"{ca.__version__}|{s!r}".encode())
    h.update(_source_digest())
    return h.hexdigest()[:24]


def _load(so: Path) -> dict:
    import casadi as ca

    return {n: ca.external(n, str(so)) for n in FUNCTION_NAMES}


def _compile(s: Structure, key: str, cc: str, target: Path) -> None:
    """Generate the C of ``s``'s stage functions and compile it into ``target``
    (:func:`crane_core.ccache.compile_library`: private build directory, atomic publish,
    digest sidecar)."""
    import casadi as ca

    from laydown_opt.planner.stages import build_functions

    fns = build_functions(s)
    cname = f"laydown_stages_{key}.c"
    cg = ca.CodeGenerator(cname, {"with_header": False})
    for n in FUNCTION_NAMES:
        cg.add(fns[n])
    ccache.compile_library({cname: cg.dump()}, ["-lm"], cc, target, opt="-O1")


def stage_functions(s: Structure, compiled: bool = True) -> tuple[dict, str]:
    """The block functions of :mod:`.stages` for ``s``: (name -> Function, how).

    ``how`` is ``"compiled (cached)"``, ``"compiled"`` or ``"uncompiled"``.
    """
    if not compiled or not compile_allowed():
        key = ("sx", s)
        if key not in _LOADED:
            from laydown_opt.planner.stages import build_functions

            _LOADED[key] = build_functions(s)
        return _LOADED[key], "uncompiled"
    if ("so", s) in _LOADED:
        return _LOADED[("so", s)], "compiled (cached)"
    key = cache_key(s)
    so = cache_dir() / f"{s.tag()}-{key}.so"
    try:
        if ccache.trusted(so):
            fns = _load(so)
            _LOADED[("so", s)] = fns
            return fns, "compiled (cached)"
        if so.exists():
            log.warning("compiled stage library %s fails its checksum: rebuilding", so)
    except (OSError, RuntimeError) as exc:
        log.warning("compiled stage library %s unusable (%s): rebuilding", so, exc)
    cc = find_compiler()
    if cc is None:
        log.info("no C compiler found (CC, cc, gcc, clang): using the uncompiled stage "
                 "functions (slower evaluations)")
        return stage_functions(s, compiled=False)
    try:
        _compile(s, key, cc, so)
        fns = _load(so)
    except (OSError, RuntimeError) as exc:
        log.warning("compiling the stage functions failed (%s): using the uncompiled path",
                    exc)
        return stage_functions(s, compiled=False)
    _LOADED[("so", s)] = fns
    return fns, "compiled"
