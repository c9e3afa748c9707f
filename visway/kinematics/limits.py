"""Joint limits of a serial arm: position, velocity and acceleration, per joint."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from visway.errors import InvalidInputError, JointLimitError, ShapeError
from visway.typing import FloatArray

__all__ = ["JointLimits"]


def _vector(value: Any, name: str) -> FloatArray:
    arr = np.array(value, dtype=np.float64).reshape(-1)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class JointLimits:
    """Per-joint limits, all arrays of shape (n,).

    Attributes:
        lower: Lower position limits [rad] (or [m] for prismatic joints).
        upper: Upper position limits [rad].
        velocity: Maximum speed magnitude [rad/s], strictly positive.
        acceleration: Maximum acceleration magnitude [rad/s^2], strictly positive.
    """

    lower: FloatArray = field(repr=False)
    upper: FloatArray = field(repr=False)
    velocity: FloatArray = field(repr=False)
    acceleration: FloatArray = field(repr=False)

    def __post_init__(self) -> None:
        arrays = {}
        for name in ("lower", "upper", "velocity", "acceleration"):
            arr = _vector(getattr(self, name), name)
            object.__setattr__(self, name, arr)
            arrays[name] = arr
        n = arrays["lower"].shape[0]
        for name, arr in arrays.items():
            if arr.shape != (n,):
                raise ShapeError(
                    f"joint limit '{name}' has {arr.shape[0]} entries, expected {n}",
                    received=arr.shape,
                    expected=(n,),
                )
            if not np.all(np.isfinite(arr)):
                raise InvalidInputError(
                    f"joint limit '{name}' must be finite, got {arr.tolist()}",
                    received=arr.tolist(),
                    expected="finite values",
                )
        if np.any(arrays["lower"] > arrays["upper"]):
            raise InvalidInputError(
                "joint lower limits exceed upper limits",
                received={"lower": arrays["lower"].tolist(), "upper": arrays["upper"].tolist()},
                expected="lower <= upper",
            )
        for name in ("velocity", "acceleration"):
            if np.any(arrays[name] <= 0):
                raise InvalidInputError(
                    f"joint {name} limits must be > 0, got {arrays[name].tolist()}",
                    received=arrays[name].tolist(),
                    expected="> 0",
                )

    @property
    def dof(self) -> int:
        """Number of joints."""
        return int(self.lower.shape[0])

    def within(self, q: Any, tolerance: float = 1e-9) -> bool:
        """Whether every row of ``q`` ((n,) or (N, n)) [rad] is inside the position limits."""
        arr = np.asarray(q, dtype=np.float64)
        return bool(np.all(arr >= self.lower - tolerance) and np.all(arr <= self.upper + tolerance))

    def violations(self, q: Any, tolerance: float = 1e-9) -> list[int]:
        """Indices (0-based) of joints of ``q`` (n,) outside the position limits."""
        arr = np.asarray(q, dtype=np.float64)
        bad = (arr < self.lower - tolerance) | (arr > self.upper + tolerance)
        return [int(i) for i in np.flatnonzero(bad)]

    def require_within(self, q: Any, name: str = "q", tolerance: float = 1e-9) -> None:
        """Raise :class:`JointLimitError` if ``q`` (n,) [rad] is outside the limits."""
        bad = self.violations(q, tolerance)
        if bad:
            arr = np.asarray(q, dtype=np.float64)
            detail = ", ".join(
                f"joint {i + 1} = {np.degrees(arr[i]):.2f} deg not in "
                f"[{np.degrees(self.lower[i]):.1f}, {np.degrees(self.upper[i]):.1f}]"
                for i in bad
            )
            raise JointLimitError(
                f"{name} is outside the joint limits: {detail}",
                received=arr.tolist(),
                expected={"lower": self.lower.tolist(), "upper": self.upper.tolist()},
            )
