r"""The series bound on a straight joint-space line: exact Taylor terms to order K - 1, plain twin.

The plain NumPy twin of the kernel's ``_series_step`` (see ``docs/guarantees.md``, "The
series bound"). From a point ``q`` on the line ``q0 -> q1`` of a chain of revolute joints,
the joints at the fraction ``h`` travelled from it are ``q + h Δ`` (``Δ = q1 - q0``), and by
the product of exponentials at ``q`` the camera-frame vertex is

    p(h) = R^T (G_n(-Δ_n h) ... G_1(-Δ_1 h) P - c)

with ``G_b(φ)`` the rotation by ``φ`` about joint ``b``'s axis (direction ``z_b`` through
``o_b``, both in the base at ``q``) and ``R``, ``c`` the camera's rotation and position
there. Each rotation is ``u -> o + u' + (cos φ - 1) (u' - z (z . u')) + sin φ z x u'`` with
``u' = u - o``, whose sine and cosine are power series in ``h``: so the Taylor coefficients
``p_k`` of ``p(h)`` for ``k < K`` are exact products of truncated series
(:meth:`SeriesBound.coefficients`). The remainder after them is bounded by the chain's
geometry: ``d/dh = sum_b Δ_b ∂/∂θ_b`` and ``∂^k p`` (``k`` a multi-index of total order
``K``) is a rotation's derivative applied to the point (norm: its distance ``r_i`` to the
axis of the first joint ``i`` differentiated) followed by isometries and rotation
derivatives of norm at most 1, so

    |p^(K)| <= sum_i r_i (S_i^K - S_{i+1}^K),    S_i = sum_{b >= i} |Δ_b|

(the multinomial sum over the multi-indices whose first nonzero entry is ``i``; for ``K =
2`` it is the curvature bound of :class:`~visway.vision.taylor_bound.TaylorBound`), with
``r_i`` bounded over the step as there. Each border condition (``l . p >= 0``) is then at
least ``alpha + beta h + kappa h^2 - c h^3`` on ``[0, H]``, ``c = -c_3 + sum_{3 < k < K}
max(0, -c_k) H^(k-3) + |l| E H^(K-3) / K!`` (``c_k = l . p_k``, ``E`` the remainder
bound), whose first root (:func:`~visway.vision.taylor_bound.cubic_reach`) ends the step.
"""

from __future__ import annotations

import math

import numpy as np

from visway._kernels import SERIES_GRID, SERIES_ORDER, TAYLOR_SAFETY
from visway.typing import FloatArray
from visway.vision.camera import Camera
from visway.vision.taylor_bound import Frames, TaylorBound, cubic_reach, lengthened_step

__all__ = ["SeriesBound", "series_remainder"]


def _rotation_series(delta: float, order: int) -> tuple[FloatArray, FloatArray]:
    """Coefficients (order,) of ``cos(Δ h) - 1`` and ``sin(-Δ h)`` in powers of ``h``."""
    cm = np.zeros(order)
    sn = np.zeros(order)
    term = 1.0
    for k in range(1, order):
        term = term * delta / k  # Δ^k / k!
        if k % 2 == 0:
            cm[k] = term if k % 4 == 0 else -term
        else:
            sn[k] = -term if k % 4 == 1 else term
    return cm, sn


def series_remainder(radius: FloatArray, line: FloatArray, order: int) -> FloatArray:
    """Per vertex (P,): a bound on ``|p^(K)| / K!`` [m] over a step, ``K = order``.

    Args:
        radius: (P, n) bounds on each vertex's distance to each joint axis over the step [m].
        line: (n,) ``Δ`` [rad].
        order: ``K``.
    """
    s = np.cumsum(np.abs(line)[::-1])[::-1]  # S_i = sum_{b >= i} |Δ_b|
    after = np.append(s[1:], 0.0)
    weight = (s**order - after**order) / math.factorial(order)
    out: FloatArray = radius @ weight
    return out


class SeriesBound:
    """The series bound of the path certificate on straight lines of a revolute chain.

    Args:
        taylor: The Taylor bound of the same chain, camera and vertices (its bounds on the
            distances to the axes over a step).
        order: ``K``: the Taylor coefficients below it are exact, the remainder bounded.
    """

    def __init__(self, taylor: TaylorBound, order: int = SERIES_ORDER) -> None:
        self.taylor = taylor
        self.camera: Camera = taylor.camera
        self.points_in_base = taylor.points_in_base
        self.order = int(order)

    def coefficients(self, frames: Frames, line: FloatArray) -> FloatArray:
        """The exact Taylor coefficients (K, P, 3) [m] of the camera-frame vertices in ``h``.

        Args:
            frames: :meth:`~visway.vision.taylor_bound.TaylorBound.frames` at the point.
            line: (n,) ``Δ = q1 - q0`` [rad] (``h``: fraction of the line).
        """
        rot, pos, axes, origins = frames
        K = self.order
        y = np.zeros((K, *self.points_in_base.shape))
        y[0] = self.points_in_base
        for b in range(line.shape[0]):
            if line[b] == 0.0:
                continue
            z, o = axes[b], origins[b]
            u = y.copy()
            u[0] -= o
            d = u @ z
            v = u - d[..., None] * z
            w = np.cross(z, u)
            cm, sn = _rotation_series(float(line[b]), K)
            out = u.copy()
            for k in range(1, K):
                for i in range(1, k + 1):
                    out[k] += cm[i] * v[k - i] if i % 2 == 0 else sn[i] * w[k - i]
            out[0] += o
            y = out
        y[0] -= pos
        p: FloatArray = y @ rot
        return p

    def _normals(self, floor: float) -> FloatArray:
        """The five conditions' ``l`` (5, 3) at ``floor`` [px]; the near plane's is ``z``."""
        cam = self.camera
        m = cam.margin_px
        return np.array(
            [
                (cam.fx, 0.0, cam.cx - m - floor),
                (-cam.fx, 0.0, cam.width - m - floor - cam.cx),
                (0.0, cam.fy, cam.cy - m - floor),
                (0.0, -cam.fy, cam.height - m - floor - cam.cy),
                (0.0, 0.0, 1.0),
            ]
        )

    def cubics(
        self, series: FloatArray, remainder: FloatArray, floor: float, top: float
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Per vertex and condition (P, 5): the cubic ``alpha + beta h + kappa h^2 - c h^3``.

        A lower bound on ``l . p(h)`` over ``[0, top]`` for the four borders at ``floor``
        [px] and the near plane.

        Args:
            series: :meth:`coefficients` (K, P, 3).
            remainder: (P,) :func:`series_remainder` over ``[0, top]``.
            floor: The margin to prove [px].
            top: The step's bound [fraction of the line].
        """
        ell = self._normals(floor)
        c = np.einsum("kpi,ci->pck", series, ell)  # (P, 5, K)
        c[:, 4, 0] -= self.camera.near_m
        K = self.order
        norm = np.linalg.norm(ell, axis=1)
        powers = top ** np.arange(1, K - 3)
        tail = np.maximum(-c[:, :, 4:], 0.0) @ powers if K > 4 else 0.0
        cubic = -c[:, :, 3] + tail + norm[None] * remainder[:, None] * top ** (K - 3)
        cubic = np.maximum(cubic, 1e-9 * norm[None])
        return c[:, :, 0], c[:, :, 1], c[:, :, 2], cubic

    def bounded(self, series: FloatArray, remainder: FloatArray, floor: float, top: float) -> float:
        """The longest step ``<= top`` over which every condition is proven ``>= floor``.

        Args:
            series: :meth:`coefficients` (K, P, 3).
            remainder: (P,) :func:`series_remainder` over ``[0, top]``.
            floor: The margin to prove [px].
            top: The step's bound [fraction of the line].
        """
        cap = top / TAYLOR_SAFETY
        reach = cubic_reach(*self.cubics(series, remainder, floor, top), cap)
        if float(reach.min()) >= cap:
            return top
        return float(min(top, TAYLOR_SAFETY * float(reach.min())))

    def interval(
        self,
        ends: tuple[tuple[FloatArray, Frames, FloatArray], tuple[FloatArray, Frames, FloatArray]],
        line: FloatArray,
        floor: float,
        h: float,
    ) -> bool:
        """Both ends' series prove every margin ``>= floor`` between two points ``h`` apart.

        The twin of ``_kernels._series_interval``: for every vertex and condition, the
        stretch proven forward from the first point and the one proven backward from the
        second (its series in ``-h``: the odd coefficients negated) overlap.

        Args:
            ends: ``(series, frames, geometry)`` of the two points, in path order.
            line: (n,) ``Δ`` [rad].
            floor: The margin to prove [px].
            h: The points' distance [fraction of the line].
        """
        cap = h / TAYLOR_SAFETY
        reaches = []
        for (series, frames, geometry), sign in zip(ends, (1.0, -1.0), strict=True):
            if sign < 0.0:
                series = series * (-1.0) ** np.arange(series.shape[0])[:, None, None]
            radius = self.taylor.radius(frames, geometry, line, h)
            remainder = series_remainder(radius, line, self.order)
            reaches.append(cubic_reach(*self.cubics(series, remainder, floor, h), cap))
        return bool(np.all(TAYLOR_SAFETY * (reaches[0] + reaches[1]) >= h))

    def valley(self, series: FloatArray, top: float) -> tuple[float, float]:
        """Where the series' margin is smallest inside ``(0, top)``: ``(h, margin)`` [-, px].

        The twin of ``_kernels._series_valley``: an estimate (a probe for a point to check),
        from the Taylor polynomials at :data:`~visway._kernels.SERIES_GRID` + 1 even steps,
        refined by the parabola through the smallest and its neighbours (its vertex and
        value); ``(-1, inf)`` when the smallest lies at an end.

        Args:
            series: :meth:`coefficients` (K, P, 3) at the point.
            top: The stretch searched [fraction of the line].
        """
        cam = self.camera
        K = series.shape[0]
        values = []
        for i in range(SERIES_GRID + 1):
            h = top * i / SERIES_GRID
            p = series[K - 1]
            for k in range(K - 2, -1, -1):
                p = p * h + series[k]
            X, Y, Z = p[:, 0], p[:, 1], p[:, 2]
            if np.any(cam.near_m >= Z):
                values.append(-np.inf)
                continue
            u = cam.fx * X / Z + cam.cx
            v = cam.fy * Y / Z + cam.cy
            m = cam.margin_px
            values.append(
                float(
                    np.min(np.minimum.reduce([u - m, cam.width - m - u, v - m, cam.height - m - v]))
                )
            )
        at = int(np.argmin(values))
        best = values[at]
        if at in (0, SERIES_GRID) or not np.isfinite(best):
            return -1.0, np.inf
        lo, hi = values[at - 1], values[at + 1]
        shift = 0.0
        curve = lo - 2.0 * best + hi
        if np.isfinite(curve) and curve > 0.0:
            shift = min(max(0.5 * (lo - hi) / curve, -0.5), 0.5)
            best += shift * (0.5 * (hi - lo) + 0.5 * shift * curve)
        return top * (at + shift) / SERIES_GRID, best

    def step(
        self,
        series: FloatArray,
        frames: Frames,
        geometry: FloatArray,
        line: FloatArray,
        floor: float,
        rest: float,
    ) -> float:
        """The longest step (at most ``rest``) over which every margin stays ``>= floor``.

        The twin of ``_kernels._series_step``: the bound over ``rest``, then
        :data:`~visway._kernels.TAYLOR_ROUNDS` times over twice the step so far.

        Args:
            series: :meth:`coefficients` (K, P, 3) at the point.
            frames: The point's frames.
            geometry: Its margin-geometry row (the distances to the axes and joint origins).
            line: (n,) ``Δ`` [rad].
            floor: The margin to prove [px].
            rest: The longest step wanted [fraction of the line].
        """

        def at(top: float) -> float:
            radius = self.taylor.radius(frames, geometry, line, top)
            return self.bounded(series, series_remainder(radius, line, self.order), floor, top)

        return lengthened_step(at, rest)
