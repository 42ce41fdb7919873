"""Validation shared by both applications: ``G``, :class:`ConfigError`, number and range
checks, key checking and TOML reading.

Every option object of ``laydown_opt`` and ``liftoff`` validates its fields on
construction with these checks, so a bad value raises one :class:`ConfigError` (a
:class:`ValueError`) whose message names the key as the TOML file or CLI spells it,
the offending value and the valid range, whichever door it came in by.
"""

from __future__ import annotations

import errno
import math
import os
import stat
import tomllib
from pathlib import Path
from typing import Any, Callable

__all__ = ["G", "ConfigError", "number", "integer", "positive", "in_range", "fraction",
           "range_or_number", "choice", "boolean", "check_keys", "read_toml", "short_repr",
           "MAX_CONFIG_BYTES"]

G = 9.81
"""Standard gravity used throughout, m/s^2."""

MAX_CONFIG_BYTES = 1 << 20
"""Largest configuration file read, bytes (a task file is a few hundred bytes)."""

_MAX_REPR = 80


def short_repr(value: Any, limit: int = _MAX_REPR) -> str:
    """``repr(value)`` cut to ``limit`` characters, so a huge value gives a short message."""
    try:
        if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 200:
            return f"<integer of about {int(value.bit_length() * 0.30103)} digits>"
        r = repr(value)
    except Exception:  # noqa: BLE001 - a value whose repr fails still gets a message
        r = f"<{type(value).__name__}>"
    return r if len(r) <= limit else r[: limit - 20] + f"... ({len(r)} chars)"


class ConfigError(ValueError):
    """A value is missing, unknown, of the wrong type or out of range.

    ``key`` is the dotted key path as the TOML file or CLI spells it
    (``limits.trolley.max_jerk``, ``solver.n_intervals``), ``value`` the offending value
    (``None`` when missing) and ``valid`` the rule it broke.  The one error class of both
    applications: ``laydown_opt.ConfigError is liftoff.ConfigError``.
    """

    def __init__(self, key: str, value: Any, valid: str):
        self.key = key
        self.value = value
        self.valid = valid
        super().__init__(f"{key} = {short_repr(value)} is invalid: {valid}")


# ----------------------------------------------------------------- scalar checks
def number(key: str, value: Any) -> float:
    """A finite real number (bool and strings are refused)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(key, value, "must be a number")
    try:
        v = float(value)
    except OverflowError:
        raise ConfigError(key, value, "must be a finite number") from None
    if not math.isfinite(v):
        raise ConfigError(key, value, "must be a finite number")
    return v


def integer(key: str, value: Any, lo: int | None = None, hi: int | None = None) -> int:
    """An integer in ``[lo, hi]`` (either bound optional)."""
    if isinstance(value, bool) or not isinstance(value, int):
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        else:
            raise ConfigError(key, value, "must be an integer")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        rng = (f"must lie in [{lo}, {hi}]" if lo is not None and hi is not None
               else f"must be >= {lo}" if lo is not None else f"must be <= {hi}")
        raise ConfigError(key, value, rng)
    return int(value)


def positive(key: str, value: Any, unit: str = "", upper: float | None = None) -> float:
    """A number > 0 (and <= ``upper`` when given)."""
    v = number(key, value)
    if v <= 0.0 or (upper is not None and v > upper):
        rng = f"must be > 0 and <= {upper:g}" if upper is not None else "must be > 0"
        raise ConfigError(key, value, rng + (f" ({unit})" if unit else ""))
    return v


def in_range(key: str, value: Any, lo: float, hi: float, unit: str = "",
             lo_open: bool = True, hi_open: bool = False) -> float:
    """A number in the interval from ``lo`` to ``hi`` (open or closed at each end)."""
    v = number(key, value)
    ok_lo = v > lo if lo_open else v >= lo
    ok_hi = v < hi if hi_open else v <= hi
    if not (ok_lo and ok_hi):
        a = "(" if lo_open else "["
        b = ")" if hi_open else "]"
        raise ConfigError(key, value, f"must lie in {a}{lo:g}, {hi:g}{b}"
                          + (f" ({unit})" if unit else ""))
    return v


def fraction(key: str, value: Any, low_open: bool, high: float, high_open: bool) -> float:
    """A number in ``(0|[0, high)|high]``."""
    v = number(key, value)
    ok_low = v > 0.0 if low_open else v >= 0.0
    ok_high = v < high if high_open else v <= high
    if not (ok_low and ok_high):
        lo = "(0" if low_open else "[0"
        hi = f"{high:g})" if high_open else f"{high:g}]"
        raise ConfigError(key, value, f"must lie in {lo}, {hi}")
    return v


def range_or_number(key: str, value: Any, check: Callable[[str, Any], float]
                    ) -> tuple[float, float]:
    """A scalar, or a two-element ``[low, high]`` range of scalars; returns ``(low, high)``."""
    if isinstance(value, (list, tuple)):
        if len(value) != 2:
            raise ConfigError(key, value, "a range must have exactly two elements [low, high]")
        lo = check(f"{key}[0]", value[0])
        hi = check(f"{key}[1]", value[1])
        if hi < lo:
            raise ConfigError(key, value, "a range must satisfy low <= high")
        return lo, hi
    v = check(key, value)
    return v, v


def choice(key: str, value: Any, options) -> Any:
    """One of ``options``."""
    if value not in tuple(options):
        raise ConfigError(key, value, f"must be one of {', '.join(map(str, options))}")
    return value


def boolean(key: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(key, value, "must be true or false")
    return value


# ----------------------------------------------------------------- tables and files
def check_keys(data: Any, schema: dict, prefix: str = "", extra_ok: set[str] = frozenset(),
               optional_sections: set[str] = frozenset()) -> None:
    """Refuse unknown keys and report missing required ones.

    ``schema`` maps a key to ``True`` (required), ``False`` (optional) or a nested schema
    dict (a section; required unless its top-level name is in ``optional_sections``).
    """
    if not isinstance(data, dict):
        raise ConfigError(prefix or "<file>", data, "must be a table")
    for k in data:
        if k not in schema and k not in extra_ok:
            path = f"{prefix}.{k}" if prefix else k
            raise ConfigError(path, data[k],
                              f"unknown key; valid keys here: {', '.join(sorted(schema))}")
    for k, sub in schema.items():
        path = f"{prefix}.{k}" if prefix else k
        if isinstance(sub, dict):
            if k not in data:
                if path in optional_sections:
                    continue
                raise ConfigError(path, None, "required section is missing")
            check_keys(data[k], sub, path, set(), optional_sections)
        elif sub and k not in data:
            raise ConfigError(path, None, "required key is missing")


def read_toml(path: str | os.PathLike) -> dict:
    """Read a TOML file as a dict, turning every way a file can be unusable into a
    :class:`ConfigError` naming the file: not a regular file (a FIFO, ``/dev/zero``),
    larger than :data:`MAX_CONFIG_BYTES`, not UTF-8, not TOML, nested too deeply.

    Raises ``FileNotFoundError`` / ``PermissionError`` (``OSError``) as they come.
    """
    path = Path(path)
    st = os.stat(path)
    if stat.S_ISDIR(st.st_mode):
        raise IsADirectoryError(errno.EISDIR, "Is a directory", str(path))
    if not stat.S_ISREG(st.st_mode):
        raise ConfigError(str(path), "<file>", "must be a regular file (not a FIFO or device)")
    if st.st_size > MAX_CONFIG_BYTES:
        raise ConfigError(str(path), f"<{st.st_size} bytes>",
                          f"a configuration file must be at most {MAX_CONFIG_BYTES} bytes")
    with path.open("rb") as fh:
        raw = fh.read(MAX_CONFIG_BYTES + 1)
    if len(raw) > MAX_CONFIG_BYTES:
        raise ConfigError(str(path), "<file>",
                          f"a configuration file must be at most {MAX_CONFIG_BYTES} bytes")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(str(path), "<file>",
                          f"is not UTF-8 text (byte {exc.start}: {raw[exc.start]:#04x}); "
                          "save it as UTF-8") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(str(path), "<file>", f"is not valid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(str(path), "<file>", "is nested too deeply to be a configuration"
                          ) from None
