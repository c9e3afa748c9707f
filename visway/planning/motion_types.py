"""The values of the continuous-motion margin: its settings, its result, the bound interface.

:func:`visway.planning.motion_check.motion_margin` establishes a :class:`MotionMargin`
under :class:`MotionCheckOptions`, on :class:`MarginBounds` (the kernel or its plain twin);
:mod:`visway.planning.path_margin` is its one-kernel-call path for joint-space motions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np

from visway._checks import integer_at_least, number_in_range
from visway.errors import InvalidInputError
from visway.kinematics.robot import Robot
from visway.typing import BoolArray, FloatArray, IntArray
from visway.vision.camera import Camera

__all__ = [
    "ADVANCEMENTS",
    "MAX_ROUNDS",
    "MAX_SPLIT",
    "MarginBounds",
    "MotionCheckOptions",
    "MotionMargin",
]

#: Where a joint-space motion is advanced (:attr:`MotionCheckOptions.advancement`).
ADVANCEMENTS = ("path", "instants")
#: Most refinement rounds of one motion.
MAX_ROUNDS = 40
#: Most pieces one interval is split into in one round.
MAX_SPLIT = 64


class MarginBounds(Protocol):
    """The margin bound on joint samples: the Numba kernel or its plain twin.

    :class:`visway.vision.visibility.VisibilityChecker` and
    :class:`visway.vision.margin_bound.ReferenceBounds` implement it.
    """

    robot: Robot
    camera: Camera
    points_in_base: FloatArray

    def margin_geometry(self, q: FloatArray) -> FloatArray:
        """(K, G) per-sample geometry of ``q`` (K, n); column 0 is the margin [px]."""
        ...

    def margin_lower(
        self, geometry: FloatArray, q: FloatArray, order: IntArray | None = None
    ) -> FloatArray:
        """(K - 1, 2) lower bound [px] on the margin over each interval, from each end.

        ``order`` lists the rows of ``geometry`` and ``q`` in time order.
        """
        ...

    def cartesian_lower(
        self, geometry: FloatArray, order: IntArray, trans: FloatArray, rot: FloatArray
    ) -> FloatArray:
        """(K - 1, 2) lower bound [px] over each interval of a Cartesian path, from each end.

        ``trans`` and ``rot`` (K - 1,) bound the flange's translation [m] and rotation [rad]
        over each interval.
        """
        ...


@dataclass(frozen=True)
class MotionCheckOptions:
    """Settings of the continuous-motion margin.

    Attributes:
        tolerance_px: Largest amount [px] by which the established margin may lie below the
            true minimum (0.01 to 50).
        max_instants: Most instants checked for one motion (10 to 10,000,000); beyond it
            the motion is not accepted.
        sampling_factor: Start of the refined sampling, as a multiple of the frame rate
            (1 to 1,000).
        resolve_minimum: Split until every interval's bound is within ``tolerance_px`` of
            the smallest checked margin (the default: the reported margin is the minimum to
            the tolerance). False: split only until every bound is ``>= 0`` (a yes/no
            certificate at a fraction of the instants; the reported margin is then a looser
            lower bound). Intervals near a margin below the tolerance are resolved as before.
        advancement: Where a joint-space motion (``joint_linear``, ``lspb``, ``quintic``,
            ``joint_sequential``) is advanced: ``"path"`` (the default) on the path
            parameter from the waypoints (:mod:`visway.planning.path_margin`: one kernel
            call on a :class:`visway.vision.visibility.VisibilityChecker` without a scene,
            its plain twin on any other bound, e.g.
            :class:`visway.vision.margin_bound.ReferenceBounds`); ``"instants"``: the
            rounds over instants from the frames (the algorithm before, kept as an
            independent check and a benchmark baseline).
    """

    tolerance_px: float = 0.5
    max_instants: int = 2_000_000
    sampling_factor: float = 10.0
    resolve_minimum: bool = True
    advancement: str = "path"

    def __post_init__(self) -> None:
        number_in_range(self.tolerance_px, 0.01, 50.0, "tolerance_px")
        integer_at_least(self.max_instants, 10, "max_instants")
        number_in_range(self.max_instants, 10, 10_000_000, "max_instants")
        number_in_range(self.sampling_factor, 1.0, 1000.0, "sampling_factor")
        if not isinstance(self.resolve_minimum, bool):
            raise InvalidInputError(
                f"resolve_minimum must be True or False, got {self.resolve_minimum!r}",
                received=self.resolve_minimum,
                expected="bool",
            )
        if self.advancement not in ADVANCEMENTS:
            raise InvalidInputError(
                f"advancement must be one of {', '.join(ADVANCEMENTS)}, got {self.advancement!r}",
                received=self.advancement,
                expected=ADVANCEMENTS,
            )


class MotionMargin(NamedTuple):
    """The margin of a motion at every instant, and how it was established.

    Attributes:
        method: ``"bound"`` (proven) or ``"refined_sampling"`` (estimated).
        min_margin_px: The margin [px] at every instant is at least this (``bound``), or
            the estimate (``refined_sampling``); ``-inf`` when a vertex goes behind.
        checked_min_margin_px: Smallest margin [px] at the checked instants.
        worst_time_s: Where the established minimum lies [s].
        instants: Number of instants checked (advanced on the path: the checked points of
            the path from the waypoints on, each passed at one instant; not frames).
        tolerance_px: The tolerance [px] used.
        segment_min_px: (M - 1,) established margin of each segment [px] (``inf`` for a
            segment of zero duration).
        complete: False when ``max_instants`` stopped the refinement (then not visible).
        segment_steps: (M - 1,) advancement steps (checked intervals) of each segment.
        segment_complete: (M - 1,) False for a segment whose refinement was stopped.
    """

    method: str
    min_margin_px: float
    checked_min_margin_px: float
    worst_time_s: float
    instants: int
    tolerance_px: float
    segment_min_px: FloatArray
    complete: bool
    segment_steps: IntArray
    segment_complete: BoolArray

    @property
    def visible(self) -> bool:
        """The target stays in view at every instant (as established by ``method``)."""
        return self.complete and self.min_margin_px >= 0.0

    @property
    def proven(self) -> bool:
        """The margin is a proof (``bound``), not an estimate."""
        return self.method == "bound"

    def failing_segments(self) -> list[int]:
        """Segments whose established margin is below zero."""
        return [int(j) for j in np.flatnonzero(~(self.segment_min_px >= 0.0))]

    def to_dict(self) -> dict[str, object]:
        """The ``margin`` object of a plan file."""
        return {
            "method": self.method,
            "proven": self.proven,
            "min_margin_px": _finite(self.min_margin_px),
            "checked_min_margin_px": _finite(self.checked_min_margin_px),
            "worst_time_s": self.worst_time_s,
            "instants": self.instants,
            "tolerance_px": self.tolerance_px,
        }


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None
