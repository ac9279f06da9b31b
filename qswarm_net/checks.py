"""The range checks every settings object uses: one wording for one kind of bad value.

Each check returns the value in its plain Python type (a numpy scalar becomes a float or
an int) and raises ConfigError(field, reason) naming the field and what it allows.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from qswarm_net.errors import ConfigError

__all__ = ["check_number", "check_one_of", "check_pair", "check_whole"]

_REALS = (int, float, np.integer, np.floating)


def _rule(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> str:
    low = "" if lo is None or lo == -math.inf else (f"> {lo:g}" if lo_open else f">= {lo:g}")
    high = "" if hi is None or hi == math.inf else (f"< {hi:g}" if hi_open else f"<= {hi:g}")
    return " and ".join(part for part in (low, high) if part)


def check_number(
    field: str,
    value: Any,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    what: str = "finite number",
    alternative: str | None = None,
) -> float:
    """`value` as a float, if it is a finite real number within [lo, hi] (an open end with
    `lo_open` / `hi_open`; None: unbounded). Raises ConfigError(field, ...) otherwise, whose
    reason calls the value `what` ("... is not a probability >= 0 and <= 1") and ends with
    `alternative`, if given ("..., or none for no MTU")."""
    ok = not isinstance(value, bool) and isinstance(value, _REALS)
    f = float(value) if ok else math.nan
    ok = ok and math.isfinite(f)
    ok = ok and (lo is None or (f > lo if lo_open else f >= lo))
    ok = ok and (hi is None or (f < hi if hi_open else f <= hi))
    if not ok:
        rule = _rule(lo, hi, lo_open, hi_open)
        other = f", or {alternative}" if alternative else ""
        raise ConfigError(field, f"{value!r} is not a {what}{' ' if rule else ''}{rule}{other}")
    return f


def check_whole(
    field: str, value: Any, lo: int, hi: int | None = None, *, alternative: str | None = None
) -> int:
    """`value` as an int, if it is a whole number (not a bool) in lo..hi (None: no upper
    bound). Raises ConfigError(field, ...) otherwise (ending with `alternative`, if given)."""
    ok = not isinstance(value, bool) and isinstance(value, (int, np.integer))
    ok = ok and lo <= value and (hi is None or value <= hi)
    if not ok:
        span = f">= {lo}" if hi is None else f"in {lo}..{hi}"
        other = f", or {alternative}" if alternative else ""
        raise ConfigError(field, f"{value!r} is not a whole number {span}{other}")
    return int(value)


def check_one_of(field: str, value: Any, allowed: Iterable[str]) -> str:
    """`value`, if it is one of `allowed`; raises ConfigError(field, ...) listing them."""
    names = tuple(allowed)
    if not isinstance(value, str) or value not in names:
        raise ConfigError(field, f"{value!r} is not one of {', '.join(names)}")
    return str(value)


def check_pair(field: str, value: Any) -> tuple[float, float]:
    """`value` as (x, y) floats, if it is a pair of finite numbers (metres in every config
    that has one). Raises ConfigError(field, ...) otherwise."""
    try:
        x, y = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ConfigError(field, f"{value!r} is not a pair of numbers (x, y) in m") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ConfigError(field, f"{value!r} is not a pair of finite numbers")
    return x, y
