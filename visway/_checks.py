"""Scalar validation shared by the public value classes (private).

Each check raises :class:`visway.errors.InvalidInputError` naming the value, what was received
and what was expected; never a bare ``TypeError``/``ValueError`` from ``float()``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from visway.errors import InvalidInputError

__all__ = ["integer_at_least", "integer_in_range", "number_in_range", "positive_number"]


def positive_number(value: Any, name: str) -> float:
    """``value`` as a finite float > 0.

    Args:
        value: The value received.
        name: How the message names it (e.g. ``"camera fx"``).

    Returns:
        The float.

    Raises:
        InvalidInputError: Not a number, not finite, or not > 0.
    """
    if isinstance(value, bool):
        out = math.nan
    else:
        try:
            out = float(value)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(
                f"{name} must be a number, got {value!r}", received=value, expected="number"
            ) from exc
    if not math.isfinite(out) or out <= 0:
        raise InvalidInputError(
            f"{name} must be finite and > 0, got {value!r}", received=value, expected="> 0"
        )
    return out


def number_in_range(value: Any, low: float, high: float, name: str, unit: str = "") -> float:
    """``value`` as a finite float in ``[low, high]`` (a plausible range for it).

    Args:
        value: The value received.
        low: Smallest accepted value.
        high: Largest accepted value.
        name: How the message names it.
        unit: Unit shown in the message (e.g. ``"fps"``, ``"px"``).

    Raises:
        InvalidInputError: Not a number, not finite, or outside the range.
    """
    out = math.nan if isinstance(value, bool) else _as_float(value, name)
    if not (math.isfinite(out) and low <= out <= high):
        u = f" {unit}" if unit else ""
        raise InvalidInputError(
            f"{name} must be between {low:g} and {high:g}{u}, got {value!r}",
            received=value,
            expected=f"[{low:g}, {high:g}]{u}",
        )
    return out


def _as_float(value: Any, name: str) -> float:
    try:
        return float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            f"{name} must be a number, got {value!r}", received=value, expected="number"
        ) from exc


def integer_at_least(value: Any, minimum: int, name: str) -> int:
    """``value`` as an int >= ``minimum`` (booleans refused).

    Raises:
        InvalidInputError: Not an integer, or below ``minimum``.
    """
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise InvalidInputError(
            f"{name} must be an integer >= {minimum}, got {value!r}",
            received=value,
            expected=f"integer >= {minimum}",
        )
    return int(value)


def integer_in_range(value: Any, low: int, high: int, name: str) -> int:
    """``value`` as an int in ``[low, high]`` (booleans refused).

    Raises:
        InvalidInputError: Not an integer, or outside the range.
    """
    if (
        isinstance(value, bool)
        or not isinstance(value, int | np.integer)
        or not low <= value <= high
    ):
        raise InvalidInputError(
            f"{name} must be an integer from {low} to {high}, got {value!r}",
            received=value,
            expected=f"integer in [{low}, {high}]",
        )
    return int(value)
