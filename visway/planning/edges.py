"""Edges between joint states: does the controller's motion between them see the target?

Two checks, one cheap and one strict:

* :meth:`EdgeChecker.quick` samples the geometric path the controller's interpolation takes
  between two states (the straight joint-space line for ``joint_linear``, ``lspb``,
  ``quintic`` and, as a proxy, ``hermite``; the joint-by-joint polyline for
  ``joint_sequential``; the tracked flange line for ``cartesian_linear``) with every joint
  step at most ``step_rad``, through the Numba margin kernel, and asks every sample for at
  least ``floor_px`` of margin. It filters the candidates of the search. For the straight
  line, the joint-by-joint polyline (:func:`visway._kernels.sequential_edge_min_margin`,
  the samples of :meth:`EdgeChecker.path_samples`) and ``cartesian_linear`` on the A465
  (tracking, timing, sampling and margins in :func:`visway._kernels.cartesian_edge_margin`),
  it is one kernel call per edge without a scene.
* :meth:`EdgeChecker.proven` runs the default guarantee
  (:func:`visway.planning.motion_check.motion_margin`) on the interpolator's real motion
  through a list of waypoints. Every plan is accepted only through it.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from visway.errors import InterpolationError, VisWayError
from visway.kinematics.limits import JointLimits
from visway.planning.motion_check import MotionCheckOptions, MotionMargin, motion_margin
from visway.trajectory import CartesianLinearInterpolator, Interpolator, JointSequentialInterpolator
from visway.typing import BoolArray, FloatArray, IntArray
from visway.vision.visibility import VisibilityChecker

__all__ = ["EdgeChecker"]

#: Interpolations whose path between two waypoints is the straight joint-space line.
_LINE = frozenset({"joint_linear", "lspb", "quintic", "hermite"})

#: Cartesian edge verdicts kept per checker.
_KNOWN_EDGES = 8192


class EdgeChecker:
    """Visibility of states and of the controller's motion between them.

    Args:
        checker: The task's visibility checker (kernel).
        interpolator: The controller's interpolation.
        limits: Joint limits.
        fps: Camera frame rate [1/s].
        motion: Settings of the proven check.
        step_rad: Largest joint step between two samples of :meth:`quick` [rad].
        floor_px: Margin every sample of :meth:`quick` (and every state) must keep [px].
    """

    def __init__(
        self,
        checker: VisibilityChecker,
        interpolator: Interpolator,
        limits: JointLimits,
        fps: float,
        motion: MotionCheckOptions | None = None,
        step_rad: float = 0.02,
        floor_px: float = 1.0,
    ) -> None:
        self.checker = checker
        self.interpolator = interpolator
        self.limits = limits
        self.fps = fps
        self.motion = motion or MotionCheckOptions()
        self.step_rad = step_rad
        self.floor_px = floor_px
        self.quick_calls = 0
        self.proven_calls = 0
        self._order: list[int] | None = None
        #: Verdicts of :meth:`quick` on Cartesian motions, by the two states' bytes (the
        #: search's stages check some edges again; a Cartesian check costs ~0.1-0.3 ms).
        self._cartesian_known: dict[tuple[bytes, bytes], bool] = {}
        if isinstance(interpolator, JointSequentialInterpolator):
            self._order = [int(i) for i in interpolator.order_for(limits.dof)]
        self._sequence = np.array(self._order or [], dtype=np.int64)

    @property
    def sequential_order(self) -> IntArray | None:
        """The 0-based joint order of a joint-by-joint controller, None for other motions."""
        return None if self._order is None else np.array(self._order, dtype=np.int64)

    # ------------------------------------------------------------------ states
    def states_ok(self, q: FloatArray) -> BoolArray:
        """Which states (K, n) are within the limits and see the target with the floor margin.

        Returns:
            (K,) booleans.
        """
        q = np.atleast_2d(np.asarray(q, dtype=np.float64))
        lim = self.limits
        inside = np.all((q >= lim.lower) & (q <= lim.upper), axis=1)
        ok = np.zeros(q.shape[0], dtype=bool)
        if inside.any():
            ok[inside] = self.checker.margins(q[inside]) >= self.floor_px
        return ok

    def state_ok(self, q: FloatArray) -> bool:
        """One state (n,): within the limits and sees the target with the floor margin."""
        return bool(self.states_ok(q)[0])

    # ------------------------------------------------------------------- edges
    def path_samples(self, qa: FloatArray, qb: FloatArray) -> FloatArray | None:
        """Samples (K, n) of the geometric path from ``qa`` to ``qb``, or None if unplannable."""
        qa = np.asarray(qa, dtype=np.float64)
        qb = np.asarray(qb, dtype=np.float64)
        name = self.interpolator.name
        if name in _LINE:
            return _line(qa, qb, self.step_rad)
        if self._order is not None:
            corners = [qa]
            q = qa.copy()
            for j in self._order:
                if q[j] != qb[j]:
                    q = q.copy()
                    q[j] = qb[j]
                    corners.append(q)
            pieces = [_line(a, b, self.step_rad)[1:] for a, b in itertools.pairwise(corners)]
            return np.concatenate([qa[None], *pieces]) if pieces else qa[None]
        # Cartesian: the interpolator's own samples, dense enough for the step
        try:
            traj = self.interpolator.sample(np.stack([qa, qb]), self.limits, self.fps)
            span = float(np.max(np.abs(np.diff(traj.q, axis=0)), initial=0.0))
            if span > self.step_rad:
                rate = self.fps * min(math.ceil(span / self.step_rad), 200)
                traj = self.interpolator.sample(np.stack([qa, qb]), self.limits, rate)
        except (InterpolationError, VisWayError):
            return None
        return np.asarray(traj.q, dtype=np.float64)

    def quick(self, qa: FloatArray, qb: FloatArray) -> bool:
        """The cheap edge test: sampled path within limits, every sample above the floor."""
        self.quick_calls += 1
        if self.interpolator.name in _LINE:  # a box is convex: the line stays in the limits
            span = float(np.max(np.abs(np.asarray(qb) - np.asarray(qa)), initial=0.0))
            count = max(1, math.ceil(span / self.step_rad))
            return self.checker.edge_min_margin(qa, qb, count) >= self.floor_px
        if isinstance(self.interpolator, CartesianLinearInterpolator):
            qa = np.asarray(qa, dtype=np.float64)
            qb = np.asarray(qb, dtype=np.float64)
            key = (qa.tobytes(), qb.tobytes())
            known = self._cartesian_known.get(key)
            if known is None:
                known = self._cartesian_quick(self.interpolator, qa, qb)
                if len(self._cartesian_known) >= _KNOWN_EDGES:
                    self._cartesian_known.clear()
                self._cartesian_known[key] = known
            return known
        if self._order is not None:
            lim = self.limits
            low = self.checker.sequential_edge_min_margin(
                qa, qb, self._sequence, self.step_rad, (lim.lower, lim.upper), self.floor_px
            )
            if low is not None:
                return low >= self.floor_px
        samples = self.path_samples(qa, qb)
        if samples is None:
            return False
        return bool(np.all(self.states_ok(samples)))

    def _cartesian_quick(
        self, interpolator: CartesianLinearInterpolator, qa: FloatArray, qb: FloatArray
    ) -> bool:
        """:meth:`quick` of a Cartesian motion: one kernel call on the A465, else the path."""
        inputs = interpolator.edge_inputs(qa, qb, self.limits, self.step_rad)
        if inputs is not None:
            margin = self.checker.tracked_edge_margin(qa, qb, self.fps, inputs, self.floor_px)
            if margin is not None:
                return margin >= self.floor_px
        samples = self.path_samples(qa, qb)
        return samples is not None and bool(np.all(self.states_ok(samples)))

    def proven(self, waypoints: FloatArray) -> MotionMargin | None:
        """The default guarantee on the real motion through ``waypoints`` (M, n).

        Returns:
            The established margin, or None when the interpolator cannot produce the
            motion or it leaves the joint limits.
        """
        self.proven_calls += 1
        wp = np.asarray(waypoints, dtype=np.float64)
        try:
            dense = self.interpolator.sample(wp, self.limits, self.fps * 10.0)
        except (InterpolationError, VisWayError):
            return None
        if not self.limits.within(dense.q):
            return None
        return motion_margin(
            self.checker, self.interpolator, wp, self.limits, self.fps, self.motion
        )

    def proven_ok(self, waypoints: FloatArray) -> bool:
        """:meth:`proven` is visible."""
        margin = self.proven(waypoints)
        return margin is not None and margin.visible


def _line(qa: FloatArray, qb: FloatArray, step: float) -> FloatArray:
    count = max(1, math.ceil(float(np.max(np.abs(qb - qa), initial=0.0)) / step))
    s = np.linspace(0.0, 1.0, count + 1)[:, None]
    out: FloatArray = qa + s * (qb - qa)
    return out
