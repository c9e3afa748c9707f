"""The sampled joint trajectory: times, joint values and where the waypoints are reached.

What every interpolator returns (:meth:`visway.trajectory.Interpolator.sample`); the
sampling rule that produces it is in :mod:`visway.trajectory.base`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from visway.errors import InvalidInputError, ShapeError
from visway.typing import FloatArray, IntArray

__all__ = ["FloatArray", "IntArray", "Trajectory"]


def _readonly(arr: NDArray[np.generic]) -> None:
    arr.setflags(write=False)


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A joint trajectory sampled in time. Arrays are copied and made read-only.

    Attributes:
        t: Sample times [s], shape (N,), non-decreasing, ``t[0] == 0``.
        q: Joint values [rad], shape (N, n).
        waypoint_indices: Shape (M,) int: the sample index at which each waypoint is
            reached, non-decreasing, first 0 and last ``N - 1``.
        interpolation: Name of the interpolator that produced the samples.

    Raises:
        ShapeError: Inconsistent array shapes.
        InvalidInputError: Non-finite values, ``t`` not starting at 0 or decreasing,
            bad waypoint indices.
    """

    t: FloatArray
    q: FloatArray
    waypoint_indices: IntArray
    interpolation: str

    def __post_init__(self) -> None:
        t = np.array(self.t, dtype=np.float64)
        q = np.array(self.q, dtype=np.float64)
        raw_idx = np.array(self.waypoint_indices)
        if t.ndim != 1 or t.shape[0] < 1:
            raise ShapeError(
                f"trajectory t must have shape (N,) with N >= 1, got {t.shape}",
                received=t.shape,
                expected="(N,), N >= 1",
            )
        n_samples = t.shape[0]
        if q.ndim != 2 or q.shape[0] != n_samples or q.shape[1] < 1:
            raise ShapeError(
                f"trajectory q must have shape ({n_samples}, n), got {q.shape}",
                received=q.shape,
                expected=(n_samples, "n"),
            )
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
            raise InvalidInputError(
                "trajectory t and q must be finite", received="non-finite", expected="finite"
            )
        if t[0] != 0.0 or np.any(np.diff(t) < 0.0):
            raise InvalidInputError(
                "trajectory t must start at 0 and be non-decreasing",
                received={"t0": float(t[0]), "min_step": float(np.min(np.diff(t), initial=0.0))},
                expected="t[0] == 0 and diff(t) >= 0",
            )
        if raw_idx.ndim != 1 or raw_idx.shape[0] < 1:
            raise ShapeError(
                f"waypoint_indices must have shape (M,) with M >= 1, got {raw_idx.shape}",
                received=raw_idx.shape,
                expected="(M,), M >= 1",
            )
        if not np.issubdtype(raw_idx.dtype, np.integer):
            raise InvalidInputError(
                f"waypoint_indices must be integers, got dtype {raw_idx.dtype}",
                received=str(raw_idx.dtype),
                expected="integer dtype",
            )
        idx = raw_idx.astype(np.int64)
        if idx[0] != 0 or idx[-1] != n_samples - 1 or np.any(np.diff(idx) < 0):
            raise InvalidInputError(
                "waypoint_indices must be non-decreasing from 0 to N - 1",
                received=idx.tolist(),
                expected=f"non-decreasing, first 0, last {n_samples - 1}",
            )
        if not isinstance(self.interpolation, str):
            raise InvalidInputError(
                "interpolation must be a string",
                received=repr(self.interpolation),
                expected="str",
            )
        for name, arr in (("t", t), ("q", q), ("waypoint_indices", idx)):
            _readonly(arr)
            object.__setattr__(self, name, arr)

    @property
    def duration(self) -> float:
        """Total duration [s] (the last sample time)."""
        return float(self.t[-1])

    @property
    def dof(self) -> int:
        """Number of joints n."""
        return int(self.q.shape[1])

    @property
    def waypoint_times(self) -> FloatArray:
        """Times [s] at which the waypoints are reached, shape (M,)."""
        out: FloatArray = self.t[self.waypoint_indices]
        return out
