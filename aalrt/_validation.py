"""Input checks shared by the package: every message names the parameter and what is allowed."""

from __future__ import annotations

import numpy as np

MAX_GRADIENT_DEG = 10.0


def show(value, width: int = 80) -> str:
    """``value`` as a message shows it: a NumPy scalar as the plain number (``1``, not
    ``np.int64(1)``), an array as its values (``[1.0, -2.0]``), anything else as its repr,
    cut to ``width`` characters."""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, np.ndarray):
        text = (repr(value.tolist()) if value.size <= 8 else
                np.array2string(value, threshold=8, separator=", ", max_line_width=10**6))
    else:
        text = repr(value)
    return text if len(text) <= width else text[:width - 3] + "..."


def check_nonnegative(name: str, value, *, allow_zero: bool = True) -> np.ndarray:
    """Return ``value`` as a float array, rejecting NaN, infinity, negatives and non-numbers
    (strings, booleans, None)."""
    if isinstance(value, (str, bytes, bool, np.bool_)) or value is None:
        raise TypeError(f"{name} must be a number, got {show(value)} ({type(value).__name__})")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a number or an array of numbers, got "
                        f"{show(value)}") from None
    if np.any(~np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {show(value)}")
    bad = arr < 0 if allow_zero else arr <= 0
    if np.any(bad):
        allowed = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be {allowed}, got {show(value)}")
    return arr


def check_gradient(gradient_deg) -> np.ndarray:
    """Reject NaN gradients and gradients steeper than +/-10 degrees."""
    arr = np.asarray(gradient_deg, dtype=float)
    if np.any(~np.isfinite(arr)):
        raise ValueError(f"gradient_deg must be finite, got {show(gradient_deg)}")
    if np.any(np.abs(arr) > MAX_GRADIENT_DEG):
        raise ValueError(
            f"gradient_deg must lie within +/-{MAX_GRADIENT_DEG:g} degrees "
            f"(an adhesion railway), got {show(gradient_deg)}"
        )
    return arr


def check_choice(name: str, value: str, allowed) -> str:
    """Reject a string option that is not one of ``allowed``."""
    if value not in allowed:
        raise ValueError(f"{name} must be one of {sorted(allowed)}, got {show(value)}")
    return value


def check_number(name: str, value) -> float:
    """Return ``value`` as a float, rejecting strings, booleans, None and non-numbers."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise TypeError(f"{name} must be a number, got {show(value)} ({type(value).__name__})")
    return float(value)


def check_int(name: str, value, minimum: int | None = None) -> int:
    """Return ``value`` as an int, rejecting booleans, non-integral floats and values below
    ``minimum``."""
    if isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be an integer, got {show(value)}")
    if isinstance(value, (int, np.integer)):
        out = int(value)
    elif isinstance(value, (float, np.floating)) and np.isfinite(value) and value == int(value):
        out = int(value)
    else:
        raise TypeError(f"{name} must be an integer, got {show(value)} ({type(value).__name__})")
    if minimum is not None and out < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {show(value)}")
    return out


def check_seeds(seeds) -> list[int]:
    """A non-empty list of non-negative integer seeds from a list, tuple or range.

    Rejects an int (``seeds=5`` is ambiguous: five seeds or seed 5? pass ``range(5)``),
    generators and other one-shot iterators (they would be consumed by the first use),
    strings, an empty collection, negative and non-integral seeds.
    """
    if isinstance(seeds, (bool, int, np.integer)):
        seeds = seeds.item() if isinstance(seeds, np.generic) else seeds
        raise TypeError(f"seeds must be a list or range of seeds, got the integer {seeds!r}; "
                        f"for {seeds!r} seeds pass range({seeds!r}), for seed {seeds!r} "
                        f"pass [{seeds!r}] or seed={seeds!r}")
    if not isinstance(seeds, (list, tuple, range, np.ndarray)):
        raise TypeError(f"seeds must be a list, tuple, range or array of integers, got "
                        f"{type(seeds).__name__} {show(seeds)}")
    out = [check_int(f"seeds[{i}]", s, minimum=0) for i, s in enumerate(seeds)]
    if not out:
        raise ValueError("seeds must name at least one seed, got an empty collection; "
                         "e.g. seeds=range(5)")
    return out


def decode_text(path, raw: bytes, kind: str, encoding: str = "utf-8") -> str:
    """``raw`` decoded as UTF-8 text, or a ValueError naming the file and the first bad byte.

    ``kind`` says what the file should be (e.g. "a line file is CSV text").
    """
    try:
        return raw.decode(encoding)
    except UnicodeDecodeError as err:
        raise ValueError(f"{path}: not a UTF-8 text file (byte {err.start} is "
                         f"{raw[err.start:err.start + 1]!r}); {kind}") from None


ROECKL_MIN_RADIUS_M = {"standard": 30.0, "metre": 20.0, "900mm": 17.0, "750mm": 10.0,
                       "600mm": 5.0}
"""Smallest radius Roeckl's formula holds for, per gauge: the offset of its tightest band
(eq. 2.18 standard gauge: 4.91/(r - 30) for r <= 250 m; eqs. 2.19-2.22 the narrow gauges), where
the formula's resistance becomes infinite. Radii at or below it are refused (by
:func:`roeckl` and, at read time, by :func:`aalrt.io.ttobench.read_track`). [m]"""
