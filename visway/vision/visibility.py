"""Visibility of a target along a sampled joint trajectory.

:class:`VisibilityChecker` wraps the Numba kernels of :mod:`visway._kernels` behind typed
methods. Their plain NumPy/Pinocchio twins are in :mod:`visway.vision.reference`.

Margin of a sample: the smallest signed distance [px] of any vertex to the forbidden
border, ``min(u - m, W - m - u, v - m, H - m - v)``; ``-inf`` when a vertex is not in front
of the camera (depth <= ``camera.near_m``). The target is visible at a sample iff its
margin is >= 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from visway import _kernels
from visway.errors import ShapeError
from visway.geometry import as_transform
from visway.kinematics.chain import axis_coupling
from visway.kinematics.robot import Robot
from visway.typing import BoolArray, FloatArray, IntArray
from visway.vision.camera import Camera
from visway.vision.scene import SceneChecker
from visway.vision.target import Target

__all__ = [
    "PathAdvance",
    "VisibilityChecker",
    "VisibilityReport",
]


@dataclass(frozen=True, eq=False)
class VisibilityReport:
    """Verdict for one sampled trajectory.

    Attributes:
        margins_px: (N,) per-sample margin [px] (``-inf`` when a vertex is behind).
        visible: True iff every sample has margin >= 0.
        min_margin_px: The smallest margin [px].
        worst_index: Sample index of the smallest margin.
        first_exit_index: First sample with margin < 0, or None.
    """

    margins_px: FloatArray = field(repr=False)
    visible: bool
    min_margin_px: float
    worst_index: int
    first_exit_index: int | None

    @classmethod
    def from_margins(cls, margins: FloatArray) -> VisibilityReport:
        """Summarise (N,) per-sample margins [px]."""
        margins = np.asarray(margins, dtype=np.float64)
        margins.setflags(write=False)
        worst = int(np.argmin(margins))
        bad = np.flatnonzero(~(margins >= 0.0))
        return cls(
            margins_px=margins,
            visible=bad.size == 0,
            min_margin_px=float(margins[worst]),
            worst_index=worst,
            first_exit_index=int(bad[0]) if bad.size else None,
        )


class PathAdvance(NamedTuple):
    """What :meth:`VisibilityChecker.advance_margin` established over a joint-space motion.

    Attributes:
        segment_min_px: (S,) smallest proven bound per segment [px] (``inf`` for a segment
            of zero length; ``-inf`` when a vertex may reach the near plane).
        segment_steps: (S,) checked intervals per segment.
        segment_complete: (S,) False for a segment whose refinement a limit stopped.
        checked_min_margin_px: Smallest margin [px] at the checked path points.
        min_margin_px: The proven margin [px] of the motion (the checked minimum when a
            checked point is below zero).
        worst_segment: Segment of the established minimum.
        worst_parameter: Its path parameter in that segment (the start of its interval).
        points: Path points checked (each one instant of the motion).
        complete: False when a limit stopped the refinement.
    """

    segment_min_px: FloatArray
    segment_steps: IntArray
    segment_complete: BoolArray
    checked_min_margin_px: float
    min_margin_px: float
    worst_segment: int
    worst_parameter: float
    points: int
    complete: bool


class VisibilityChecker:
    """Fast visibility tests of one target seen by one robot-mounted camera.

    Args:
        robot: The robot (its chain and camera mount are captured now).
        camera: The camera.
        target: The target.
        object_in_base: (4, 4) object pose in the robot base frame.
        scene: Occlusion and collision of the cell, or None. With one, every margin of a
            sample that passes the field-of-view test (margin >= 0) becomes ``-inf`` when
            the sample is occluded or collides (:mod:`visway.vision.scene`): the
            field-of-view kernel stays the first, cheap filter.
    """

    def __init__(
        self,
        robot: Robot,
        camera: Camera,
        target: Target,
        object_in_base: Any,
        scene: SceneChecker | None = None,
    ) -> None:
        self.robot = robot
        self.scene = scene
        self.camera = camera
        self.target = target
        self.object_in_base = as_transform(object_in_base, "object_in_base")
        self.points_in_base = np.ascontiguousarray(target.vertices_in(self.object_in_base))
        # Plain tuples, not the NamedTuples: Numba types them faster (see visway._kernels).
        self._chain = robot.chain.kernel_chain().astuple()
        self._intrinsics = camera.kernel_intrinsics().astuple()
        self._coupling = np.ascontiguousarray(
            axis_coupling(robot.chain, robot.limits.lower, robot.limits.upper)
        )

    def _q(self, q: Any) -> FloatArray:
        arr = np.ascontiguousarray(q, dtype=np.float64)
        if arr.ndim == 1:
            arr = arr[None, :]
        if arr.ndim != 2 or arr.shape[1] != self.robot.dof:
            raise ShapeError(
                f"joint trajectory must have shape (N, {self.robot.dof}), got {arr.shape}",
                received=arr.shape,
                expected=("N", self.robot.dof),
            )
        return arr

    def margins(self, q: Any) -> FloatArray:
        """Per-sample margins (N,) [px] for joint samples ``q`` (N, n) [rad]."""
        arr = self._q(q)
        out = _kernels.margins_along(self._chain, arr, self.points_in_base, self._intrinsics)
        return self._blocked(arr, out)

    def _blocked(self, q: FloatArray, margins: FloatArray) -> FloatArray:
        """``margins`` with ``-inf`` where a sample in view is occluded or collides."""
        if self.scene is None:
            return margins
        seen = np.flatnonzero(margins >= 0.0)
        if seen.size:
            codes = self.scene.status(q[seen])
            margins = np.array(margins, dtype=np.float64)
            margins[seen[codes != 0]] = -math.inf
        return margins

    def status(self, q: Any) -> tuple[FloatArray, IntArray]:
        """Field-of-view margins (N,) [px] and scene codes (N,) of ``q`` (N, n) [rad].

        Codes are :data:`visway.vision.scene.FREE`, ``OCCLUDED`` or ``COLLIDES``; a sample
        out of view (margin < 0) is not tested and gets ``FREE``.
        """
        arr = self._q(q)
        margins = _kernels.margins_along(self._chain, arr, self.points_in_base, self._intrinsics)
        codes = np.zeros(arr.shape[0], dtype=np.int64)
        seen = np.flatnonzero(margins >= 0.0)
        if self.scene is not None and seen.size:
            codes[seen] = self.scene.status(arr[seen])
        return margins, codes

    def margins_batch(self, q: Any) -> FloatArray:
        """Margins (B, N) [px] for a batch of trajectories (B, N, n), in parallel threads."""
        arr = np.ascontiguousarray(q, dtype=np.float64)
        if arr.ndim != 3 or arr.shape[2] != self.robot.dof:
            raise ShapeError(
                f"trajectory batch must have shape (B, N, {self.robot.dof}), got {arr.shape}",
                received=arr.shape,
                expected=("B", "N", self.robot.dof),
            )
        out = _kernels.margins_batch(self._chain, arr, self.points_in_base, self._intrinsics)
        if self.scene is not None:
            out = np.stack([self._blocked(arr[b], out[b]) for b in range(arr.shape[0])])
        return out

    def margin_geometry(self, q: Any) -> FloatArray:
        """Per-sample geometry of the margin bound (K, 1 + 5P + 2Pn) for ``q`` (K, n) [rad].

        Column 0 is the margin [px]; see :mod:`visway.vision.margin_bound` for the rest.
        """
        arr = self._q(q)
        out: FloatArray = _kernels.margin_geometry(
            self._chain, arr, self.points_in_base, self._intrinsics
        )
        if self.scene is not None:
            out[:, 0] = self._blocked(arr, out[:, 0])
        return out

    def margin_lower(
        self, geometry: FloatArray, q: Any, order: IntArray | None = None
    ) -> FloatArray:
        """Lower bound [px] on the margin over each interval (K - 1, 2), from each end.

        Args:
            geometry: :meth:`margin_geometry` of ``q``.
            q: (K, n) joint samples [rad]; consecutive samples (in ``order``) must be joined
                by a path on which every joint moves monotonically.
            order: Rows of ``geometry`` and ``q`` in time order (default as given).
        """
        arr = self._q(q)
        rows = np.arange(arr.shape[0]) if order is None else np.ascontiguousarray(order)
        out: FloatArray = _kernels.margin_lower(
            np.ascontiguousarray(geometry),
            arr,
            rows.astype(np.int64, copy=False),
            self._chain[2],
            self._coupling,
            self.camera.near_m,
        )
        return out

    def cartesian_lower(
        self, geometry: FloatArray, order: IntArray, trans: FloatArray, rot: FloatArray
    ) -> FloatArray:
        """Lower bound [px] on the margin over each interval (K - 1, 2) of a Cartesian path.

        Args:
            geometry: :meth:`margin_geometry` of the instants.
            order: Rows of ``geometry`` in time order.
            trans: (K - 1,) longest flange translation [m] over each interval.
            rot: (K - 1,) largest flange rotation [rad] over each interval.
        """
        out: FloatArray = _kernels.cartesian_lower(
            np.ascontiguousarray(geometry),
            np.ascontiguousarray(order).astype(np.int64, copy=False),
            np.ascontiguousarray(trans, dtype=np.float64),
            np.ascontiguousarray(rot, dtype=np.float64),
            float(np.linalg.norm(self.robot.camera_in_flange[:3, 3])),
            self.robot.dof,
            self._intrinsics,
        )
        return out

    def advance_margin(
        self,
        waypoints: FloatArray,
        move_start: FloatArray,
        move_end: FloatArray,
        spans: FloatArray,
        refine: tuple[float, bool, int],
    ) -> PathAdvance | None:
        """The margin of a joint-space motion at every instant, in one kernel call.

        Conservative advancement on the path parameter (``_kernels.advance_margin``); None
        with a scene (its blocked samples go through :meth:`margin_geometry`).

        Args:
            waypoints: (M, n) joints [rad].
            move_start: (M - 1, n) path parameter at which each joint starts moving.
            move_end: (M - 1, n) path parameter at which it stops.
            spans: (M - 1,) path parameter range of each segment (0: no motion). With no
                rows in the three, straight lines over ``[0, 1]``.
            refine: ``(tolerance_px, resolve_minimum, max_instants)``.
        """
        if self.scene is not None:
            return None
        tol, resolve, most = refine
        out = _kernels.advance_margin(
            self._chain,
            self.points_in_base,
            self._intrinsics,
            self._coupling,
            np.ascontiguousarray(waypoints, dtype=np.float64),
            np.ascontiguousarray(move_start, dtype=np.float64),
            np.ascontiguousarray(move_end, dtype=np.float64),
            np.ascontiguousarray(spans, dtype=np.float64),
            float(tol),
            bool(resolve),
            int(most),
        )
        return PathAdvance(*out)

    def edge_min_margin(self, qa: FloatArray, qb: FloatArray, count: int) -> float:
        """Smallest margin [px] at ``count + 1`` evenly spaced joints from ``qa`` to ``qb`` (n,).

        One kernel call, no arrays built in Python: the joint-space search's edge test
        (with a scene, the samples go through :meth:`margins`).
        """
        if self.scene is not None:
            s = np.linspace(0.0, 1.0, max(int(count), 1) + 1)[:, None]
            a, b = np.asarray(qa, dtype=np.float64), np.asarray(qb, dtype=np.float64)
            return float(self.margins(a + s * (b - a)).min())
        return float(
            _kernels.edge_min_margin(
                self._chain,
                np.ascontiguousarray(qa, dtype=np.float64),
                np.ascontiguousarray(qb, dtype=np.float64),
                max(int(count), 1),
                self.points_in_base,
                self._intrinsics,
            )
        )

    def sequential_edge_min_margin(
        self,
        qa: FloatArray,
        qb: FloatArray,
        order: IntArray,
        step: float,
        limits: tuple[FloatArray, FloatArray],
        floor: float,
    ) -> float | None:
        """``_kernels.sequential_edge_min_margin`` [px] of the joint-by-joint move ``qa -> qb``.

        One kernel call for the search's edge test of a ``joint_sequential`` controller
        (joints 0-based in ``order``, samples at most ``step`` [rad] apart, ``-inf`` off
        ``limits``; it stops below ``floor`` [px]). None with a scene.
        """
        if self.scene is not None:
            return None
        return float(
            _kernels.sequential_edge_min_margin(
                self._chain,
                np.ascontiguousarray(qa, dtype=np.float64),
                np.ascontiguousarray(qb, dtype=np.float64),
                np.ascontiguousarray(order, dtype=np.int64),
                float(step),
                np.ascontiguousarray(limits[0], dtype=np.float64),
                np.ascontiguousarray(limits[1], dtype=np.float64),
                float(floor),
                self.points_in_base,
                self._intrinsics,
            )
        )

    def joint_window(
        self, q: FloatArray, joint: int, step: float, limits: tuple[float, float], floor: float
    ) -> tuple[float, float] | None:
        """``_kernels.joint_window`` [rad] of ``joint`` alone from ``q`` (n,); None with a scene."""
        if self.scene is not None:
            return None
        args = (joint, step, limits[0], limits[1], floor, self.points_in_base, self._intrinsics)
        q = np.ascontiguousarray(q, dtype=np.float64)
        low, high = _kernels.joint_window(self._chain, q, *args)
        return float(low), float(high)

    def tracked_edge_margin(
        self, qa: FloatArray, qb: FloatArray, fps: float, inputs: tuple[Any, ...], floor_px: float
    ) -> float | None:
        """Smallest margin [px] of the Cartesian motion ``qa -> qb`` (6,) in the edge check.

        One call of :func:`visway._kernels.cartesian_edge_margin`; ``inputs`` from
        :meth:`visway.trajectory.cartesian.CartesianLinearInterpolator.edge_inputs` (line,
        grid, limits, IK parameters, settings), ``fps`` [1/s]. ``-inf`` when the motion
        cannot be produced or leaves the position limits; None when the kernel cannot say (a
        scene, a pose it does not take, a zero duration). The check stops at the first group
        of samples below ``floor_px`` [px] and returns that group's smallest margin.
        """
        if self.scene is not None:
            return None
        line, grid, limits, ik_params, settings = inputs
        a, b = (np.ascontiguousarray(q, dtype=np.float64) for q in (qa, qb))
        status, margin = _kernels.cartesian_edge_margin(
            line, a, b, grid, limits, float(fps), ik_params, settings,
            self._chain, self.points_in_base, self._intrinsics, float(floor_px),
        )  # fmt: skip
        return None if status == _kernels.CARTESIAN_EDGE_PYTHON else float(margin)

    def path_penalty(
        self, waypoints: FloatArray, order: IntArray, per_leg: int, want_px: float
    ) -> tuple[float, FloatArray]:
        """A smooth penalty of the geometric path through ``waypoints`` and its gradient.

        Args:
            waypoints: (M, n) joint states [rad].
            order: (n,) 0-based joint order of a joint-by-joint controller, or empty for
                straight joint-space lines.
            per_leg: Samples per leg.
            want_px: Margin every sample should keep [px].

        Returns:
            ``(penalty, gradient (M, n))``; the penalty is 0 exactly when every sample keeps
            ``want_px`` and every vertex is 5 cm in front of the camera
            (``_kernels.path_penalty``; a 5 px hinge).
        """
        value, grad = _kernels.path_penalty(
            self._chain,
            np.ascontiguousarray(waypoints, dtype=np.float64),
            np.ascontiguousarray(order, dtype=np.int64),
            int(per_leg),
            self.points_in_base,
            self._intrinsics,
            float(want_px),
            5.0,
            0.05,
        )
        return float(value), grad

    def report(self, q: Any) -> VisibilityReport:
        """Visibility verdict for joint samples ``q`` (N, n) [rad]."""
        return VisibilityReport.from_margins(self.margins(q))

    def margin_at(self, q: Any) -> float:
        """Margin [px] at one configuration ``q`` (n,)."""
        return float(self.margins(q)[0])

    def project(self, q: Any) -> tuple[FloatArray, FloatArray]:
        """Pixels (N, P, 2) and depths (N, P) [m] of every vertex along ``q`` (N, n)."""
        return _kernels.project_along(
            self._chain, self._q(q), self.points_in_base, self._intrinsics
        )

    def camera_poses(self, q: Any) -> FloatArray:
        """Camera poses in the base frame (N, 4, 4) along ``q`` (N, n)."""
        return _kernels.camera_poses(self._chain, self._q(q))
