"""The plain twin's walk state: the checked points of a path and the bounds from them.

:func:`visway.planning.path_margin.reference_advance` walks each segment as
``_kernels.advance_margin`` does; :class:`Walk` holds what the kernel keeps in its buffers
(each checked point's parameter, segment, joints, geometry and frames) and takes the same
steps: on a line of a revolute chain the series step, the series' intervals from both ends
and its valley probe (:class:`~visway.vision.series_bound.SeriesBound`, each point's series
computed once), else the first-order search.
"""

from __future__ import annotations

import numpy as np

from visway._kernels import PATH_BISECTIONS, PATH_SHORTEST
from visway.planning.motion_types import MarginBounds
from visway.typing import FloatArray
from visway.vision.series_bound import SeriesBound
from visway.vision.taylor_bound import TaylorBound

__all__ = ["Walk", "path_joints"]


def path_joints(
    wp: FloatArray, start: FloatArray, end: FloatArray, seg: int, x: float
) -> FloatArray:
    """Joints (n,) at the path parameter ``x`` of segment ``seg``.

    The arithmetic of ``_kernels._path_joints``: ``q0 + (x - s0) / (s1 - s0) * (q1 - q0)``
    inside a joint's window, exactly ``q0`` before it and ``q1`` after it.
    """
    q0, q1 = wp[seg], wp[seg + 1]
    s0, s1 = start[seg], end[seg]
    with np.errstate(divide="ignore", invalid="ignore"):
        moving = q0 + (x - s0) / (s1 - s0) * (q1 - q0)
    out: FloatArray = np.where(x >= s1, q1, np.where(x <= s0, q0, moving))
    return out


class Walk:
    """The state of :func:`~visway.planning.path_margin.reference_advance`: points, bounds."""

    def __init__(
        self,
        bounds: MarginBounds,
        wp: FloatArray,
        start: FloatArray,
        end: FloatArray,
        spans: FloatArray,
        second: TaylorBound | None,
    ) -> None:
        self.bounds, self.wp, self.start, self.end = bounds, wp, start, end
        self.second = second
        self.series = SeriesBound(second) if second is not None else None
        S = wp.shape[0] - 1
        self.x = [0.0] * S + [float(spans[S - 1])]
        self.owner = [min(k, S - 1) for k in range(S + 1)]
        self.q = [row for row in wp]
        self.geo = list(bounds.margin_geometry(wp))
        self.frames = [second.frames(row) for row in wp] if second is not None else []
        self.sers: dict[tuple[int, int], FloatArray] = {}
        self.checked = float(min(g[0] for g in self.geo))
        self.worst = int(np.argmin([g[0] for g in self.geo]))

    def reaches(self, a: int, seg: int, x: float, floor: float) -> bool:
        """The bound from point ``a`` up to parameter ``x`` of ``seg`` is ``>= floor``."""
        qt = path_joints(self.wp, self.start, self.end, seg, x)
        geo = np.stack([self.geo[a], self.geo[a]])
        low = self.bounds.margin_lower(geo, np.stack([self.q[a], qt]))
        return bool(low[0, 0] >= floor)

    def advance(
        self, a: int, seg: int, xa: float, xe: float, guess: float, floor: float
    ) -> tuple[float, bool, bool]:
        """The twin of ``_kernels._advance``: ``(x, proven, series)``.

        How far, whether the step is proven, and whether it is the series step.
        """
        rest = xe - xa
        if self.series is not None:  # a line of a revolute chain: the series step
            line = self.wp[seg + 1] - self.wp[seg]
            h = self.series.step(
                self.series_at(a, seg), self.frames[a], self.geo[a], line, floor, rest
            )
            if h >= rest:
                return xe, True, True
            if not h > PATH_SHORTEST:
                return xe, False, False
            return xa + h, True, True
        h = min(guess, rest)
        if self.reaches(a, seg, xe if h >= rest else xa + h, floor):
            if h >= rest:
                return xe, True, False
            lo, hi = h, rest
            while True:
                h = min(2.0 * lo, rest)
                if not self.reaches(a, seg, xe if h >= rest else xa + h, floor):
                    hi = h
                    break
                if h >= rest:
                    return xe, True, False
                lo = h
        else:
            hi, ok = h, False
            while not ok and h > PATH_SHORTEST:
                h = 0.5 * h
                ok = self.reaches(a, seg, xa + h, floor)
            if not ok:
                return xe, False, False
            lo = h
        for _ in range(PATH_BISECTIONS):
            mid = 0.5 * (lo + hi)
            if self.reaches(a, seg, xa + mid, floor):
                lo = mid
            else:
                hi = mid
        return xa + lo, True, False

    def floor(self, phase: int, tol: float) -> float:
        """The walk's floor [px]: the smallest checked margin less ``tol`` (at most 0 first)."""
        c = self.checked - tol
        return c if phase == 1 else min(c, 0.0)

    def series_at(self, a: int, seg: int) -> FloatArray:
        """Point ``a``'s series (K, P, 3) on segment ``seg`` (computed once: the kernel's cache)."""
        key = (a, seg)
        if key not in self.sers:
            assert self.series is not None
            line = self.wp[seg + 1] - self.wp[seg]
            self.sers[key] = self.series.coefficients(self.frames[a], line)
        return self.sers[key]

    def joins(self, a: int, t: int, seg: int, floor: float, h: float) -> bool:
        """The series from both ends proves ``floor`` between points ``a`` and ``t``."""
        assert self.series is not None
        line = self.wp[seg + 1] - self.wp[seg]
        ends = (
            (self.series_at(a, seg), self.frames[a], self.geo[a]),
            (self.series_at(t, seg), self.frames[t], self.geo[t]),
        )
        return self.series.interval(ends, line, floor, h)

    def valley(self, a: int, seg: int, top: float) -> tuple[float, float]:
        """The series' smallest margin from point ``a``: ``SeriesBound.valley``."""
        assert self.series is not None
        return self.series.valley(self.series_at(a, seg), top)

    def add(self, seg: int, x: float) -> int:
        """A new checked point; its index."""
        q = path_joints(self.wp, self.start, self.end, seg, x)
        g = self.bounds.margin_geometry(q[None])[0]
        if self.second is not None:
            self.frames.append(self.second.frames(q))
        self.x.append(x)
        self.owner.append(seg)
        self.q.append(q)
        self.geo.append(g)
        if g[0] < self.checked:
            self.checked, self.worst = float(g[0]), len(self.geo) - 1
        return len(self.geo) - 1

    def interval(
        self, a: int, b: int, seg: int, xa: float, xb: float, proven: float
    ) -> list[float]:
        """An interval row as the kernel keeps it: ends, segment, parameters, bound, fall.

        ``proven`` is the floor the walk's step proved (``-inf`` if none).
        """
        low = self.bounds.margin_lower(
            np.stack([self.geo[a], self.geo[b]]), np.stack([self.q[a], self.q[b]])
        )[0]
        ma, mb = float(self.geo[a][0]), float(self.geo[b][0])
        lower = min(max(max(low[0], low[1]), proven), min(ma, mb))
        with np.errstate(invalid="ignore"):
            fa, fb = ma - low[0], mb - low[1]
        fall = max(fa, fb) if np.isfinite(fa) and np.isfinite(fb) else np.inf
        return [a, b, seg, xa, xb, float(lower), float(fall)]
