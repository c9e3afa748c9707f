r"""The Taylor bound on a straight joint-space line: second and third order, plain twin.

The plain Pinocchio + NumPy twin of the kernel's ``_taylor_coefficients`` and
``_taylor_step`` (see ``docs/guarantees.md``, "The Taylor bound"; the path certificate's
walk now steps with :class:`~visway.vision.series_bound.SeriesBound`, which takes this
module's frames and distance bounds). From a point ``q`` on the line ``q0 -> q1`` of a
chain of revolute joints, the camera-frame vertex ``p(h)`` (``h`` the fraction of the line
travelled from the point) has, with ``Δ = q1 - q0`` and ``e_b = Δ_b z_b x (P - o_b)``,
the exact derivatives

    p'(0) = -R^T sum_b e_b,    p''(0) = R^T sum_b V_b x e_b,    V_b = Δ_b z_b + 2 sum_{a>b} Δ_a z_a

and over a step ``[0, H]`` the bounds ``|p''| <= B(H)`` (:meth:`TaylorBound.curvature`)
and ``|p'''| <= C(H)`` (:meth:`TaylorBound.jerk`). Each border condition "margin ``>=
floor``" is linear in ``p`` while ``Z > 0`` (``l . p >= 0``), and so is the near plane
(``Z - near >= 0``), so over ``[0, h]`` each is at least the second-order bound
``l . p(0) + h l . p'(0) - h^2 |l| B / 2`` and at least the third-order one ``l . p(0) + h
l . p'(0) + h^2 l . p''(0) / 2 - h^3 |l| C / 6``: a stretch on which either stays ``>= 0``
is proven.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from visway._kernels import CUBIC_NEWTON, TAYLOR_ROUNDS, TAYLOR_SAFETY
from visway.errors import InvalidInputError
from visway.kinematics.robot import Robot
from visway.typing import FloatArray
from visway.vision.camera import Camera
from visway.vision.margin_bound import joint_axis, prismatic_joints, reference_coupling

__all__ = ["TaylorBound", "cubic_reach", "lengthened_step"]

Frames = tuple[FloatArray, FloatArray, FloatArray, FloatArray]


def lengthened_step(bounded: Callable[[float], float], rest: float) -> float:
    """A step proven with the bounds over ``rest``, then lengthened in rounds.

    ``bounded(top)`` is the step proven with the bounds taken over ``[0, top]``. After the
    first over ``rest``, :data:`~visway._kernels.TAYLOR_ROUNDS` rounds take the bounds over
    twice the step so far and keep a longer step (the kernel's ``_taylor_step`` and
    ``_series_step``).
    """
    h = bounded(rest)
    for _ in range(TAYLOR_ROUNDS):
        top = min(2.0 * h, rest)
        if top <= h:
            break
        longer = bounded(top)
        if longer <= h:
            break
        h = longer
    return h


class TaylorBound:
    """The second- and third-order bounds of the path certificate on straight lines.

    Args:
        robot: The robot with its camera mount (all joints revolute).
        camera: The camera.
        points_in_base: (P, 3) target vertices in the base frame [m].

    Raises:
        InvalidInputError: The robot has a prismatic joint.
    """

    def __init__(self, robot: Robot, camera: Camera, points_in_base: FloatArray) -> None:
        if prismatic_joints(robot).any():
            raise InvalidInputError(
                "the Taylor bound takes revolute joints only",
                received=[robot.model.joints[i + 1].shortname() for i in range(robot.dof)],
                expected="revolute joints",
            )
        self.robot = robot
        self.camera = camera
        self.points_in_base = np.asarray(points_in_base, dtype=np.float64)
        self._coupling = reference_coupling(robot)

    @classmethod
    def of(cls, robot: Robot, camera: Camera, points_in_base: FloatArray) -> TaylorBound | None:
        """The bound for this robot, or None when it has a prismatic joint."""
        return None if prismatic_joints(robot).any() else cls(robot, camera, points_in_base)

    def frames(self, q: FloatArray) -> Frames:
        """Camera rotation (3, 3) and position (3,), joint axes (n, 3), origins (n, 3) (base)."""
        robot = self.robot
        model = robot.model
        data = model.createData()
        n = robot.dof
        pin.framesForwardKinematics(model, data, np.asarray(q, dtype=np.float64))
        camera_in_base = data.oMf[model.getFrameId(robot.flange_frame)].homogeneous
        camera_in_base = camera_in_base @ robot.camera_in_flange
        origins = np.array([data.oMi[i + 1].translation for i in range(n)])
        axes = np.array(
            [data.oMi[i + 1].rotation @ joint_axis(model.joints[i + 1]) for i in range(n)]
        )
        return camera_in_base[:3, :3], camera_in_base[:3, 3], axes, origins

    def derivatives(
        self, frames: Frames, line: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The vertices (P, 3) [m] in the camera frame and their exact ``p'(0)``, ``p''(0)`` [m].

        Args:
            frames: :meth:`frames` at the point.
            line: (n,) ``Δ = q1 - q0`` [rad] of the line (derivatives per unit fraction).
        """
        rot, pos, axes, origins = frames
        pts = self.points_in_base
        p0: FloatArray = (pts - pos) @ rot  # R^T (P - c)
        e = np.cross(axes[None], pts[:, None, :] - origins[None]) * line[None, :, None]
        spin = line[:, None] * axes  # Δ_b z_b (n, 3)
        v = spin + 2.0 * (np.triu(np.ones((line.size, line.size)), 1) @ spin)  # V_b
        p1: FloatArray = -(e.sum(axis=1) @ rot)
        p2: FloatArray = np.cross(v[None], e).sum(axis=1) @ rot
        return p0, p1, p2

    def _terms(
        self, frames: Frames, geometry: FloatArray, line: FloatArray, h: float
    ) -> tuple[FloatArray, ...]:
        """Per vertex and joint (P, n): ``r_b(h)``, ``|P - o_b|(h)``; per joint the rest."""
        P, n = self.points_in_base.shape[0], line.shape[0]
        axes = frames[2]
        delta = np.abs(line)
        after = np.triu(np.ones((n, n)), 1)  # after[b, a] = 1 for a > b
        shift = delta @ self._coupling  # s_b = sum_{a<b} |Δ_a| C_ab
        turn = delta @ after  # A_b = sum_{a<b} |Δ_a|
        widest = delta + 2.0 * (after @ delta)  # W_b
        here = np.linalg.norm(line[:, None] * axes + 2.0 * (after @ (line[:, None] * axes)), axis=1)
        grows = delta * turn + 2.0 * (after @ (delta * turn))  # U_b
        speed = np.minimum(widest, here + h * grows)  # |V_b| over the step
        dist = geometry[1 + 5 * P : 1 + 5 * P + P * n].reshape(P, n)
        radius = geometry[1 + 5 * P + P * n :].reshape(P, n)
        reach = radius + h * (shift + dist * turn + h * (0.5 * shift * turn))
        return delta, shift, turn, grows, speed, dist + h * shift, reach

    def radius(
        self, frames: Frames, geometry: FloatArray, line: FloatArray, h: float
    ) -> FloatArray:
        """Per vertex and joint (P, n): a bound on the distance to each joint axis over ``[0, h]``.

        The smaller of ``r_b(h)`` (:meth:`curvature`) and ``|P - o_b| + h s_b`` [m].
        """
        *_, dist, reach = self._terms(frames, geometry, line, h)
        out: FloatArray = np.minimum(reach, dist)
        return out

    def curvature(
        self, frames: Frames, geometry: FloatArray, line: FloatArray, h: float
    ) -> FloatArray:
        """Per vertex (P,): a bound ``B(h)`` on ``|p''|`` [m] over the step ``[0, h]``.

        ``sum_b |Δ_b| min(W_b, |V_b| + h U_b) r_b(h)`` (the kernel's ``_curvature``): ``V_b``
        at the point, ``W_b = |Δ_b| + 2 sum_{a>b} |Δ_a|``, ``U_b = |Δ_b| A_b + 2 sum_{a>b}
        |Δ_a| A_a`` and ``r_b(h) = r_b + h (s_b + |P - o_b| A_b) + h^2 s_b A_b / 2``.

        Args:
            frames: :meth:`frames` at the point.
            geometry: The point's row of
                :meth:`~visway.vision.margin_bound.ReferenceBounds.margin_geometry`.
            line: (n,) ``Δ = q1 - q0`` [rad] of the line.
            h: The step [fraction of the line].
        """
        delta, _, _, _, speed, _, reach = self._terms(frames, geometry, line, h)
        out: FloatArray = reach @ (delta * speed)
        return out

    def jerk(
        self, frames: Frames, geometry: FloatArray, line: FloatArray, h: float, bound: FloatArray
    ) -> FloatArray:
        """Per vertex (P,): a bound ``C(h)`` on ``|p'''|`` [m] over the step ``[0, h]``.

        ``sum_b |Δ_b| (min(U_b, |V_b'(0)| + h Y_b) r_b(h) + min(W_b, |V_b| + h U_b) (A_b
        |P - o_b|(h) + s_b)) + min(sum_b |Δ_b|, |w(0)| + h sum_b |Δ_b| A_b) B`` (the
        kernel's ``_jerk``): ``V_b' = Δ_b z_b' + 2 sum_{a>b} Δ_a z_a'`` with ``z_a' =
        w_{<a} x z_a``, ``Y_b = |Δ_b| Z_b + 2 sum_{a>b} |Δ_a| Z_a`` with ``Z_a = sum_{c<a}
        |Δ_c| A_c + A_a^2`` (bounds on ``|V_b''|`` and ``|z_a''|``), ``w = sum_b Δ_b z_b``
        and ``|P - o_b|(h) = |P - o_b| + h s_b``.

        Args:
            frames: :meth:`frames` at the point.
            geometry: Its margin-geometry row.
            line: (n,) ``Δ = q1 - q0`` [rad] of the line.
            h: The step [fraction of the line].
            bound: (P,) a bound on ``|p''|`` over the step (:meth:`curvature`).
        """
        delta, shift, turn, grows, speed, dist, reach = self._terms(frames, geometry, line, h)
        n = line.shape[0]
        after = np.triu(np.ones((n, n)), 1)  # after[b, a] = 1 for a > b
        spin = line[:, None] * frames[2]  # Δ_a z_a
        before = np.cumsum(spin, axis=0) - spin  # w_{<a}
        zdot = np.cross(before, frames[2])
        vdot = np.linalg.norm(line[:, None] * zdot + 2.0 * (after @ (line[:, None] * zdot)), axis=1)
        zdd = (delta * turn) @ after + turn * turn
        wobble = delta * zdd + 2.0 * (after @ (delta * zdd))  # Y_b
        rate = np.minimum(grows, vdot + h * wobble)
        turning = min(
            float(delta.sum()), float(np.linalg.norm(spin.sum(axis=0))) + h * float(delta @ turn)
        )
        out: FloatArray = (rate * reach + speed * (turn * dist + shift)) @ delta
        out += bound * turning
        return out

    def conditions(
        self, frames: Frames, line: FloatArray, floor: float
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Per vertex and condition (P, 5): ``alpha``, ``beta``, ``gamma = |l| / 2``, ``kappa``.

        ``l . p(0)``, ``l . p'(0)`` and ``l . p''(0) / 2`` of the four borders at ``floor``
        [px] and the near plane.
        """
        p0, p1, p2 = self.derivatives(frames, line)
        cam = self.camera
        m = cam.margin_px
        ell = np.array(
            [
                (cam.fx, 0.0, cam.cx - m - floor),
                (-cam.fx, 0.0, cam.width - m - floor - cam.cx),
                (0.0, cam.fy, cam.cy - m - floor),
                (0.0, -cam.fy, cam.height - m - floor - cam.cy),
            ]
        )
        alpha = np.concatenate([p0 @ ell.T, p0[:, 2:] - cam.near_m], axis=1)  # (P, 5)
        beta = np.concatenate([p1 @ ell.T, p1[:, 2:]], axis=1)
        kappa = 0.5 * np.concatenate([p2 @ ell.T, p2[:, 2:]], axis=1)
        gamma = np.concatenate([0.5 * np.linalg.norm(ell, axis=1), [0.5]])
        return alpha, beta, np.broadcast_to(gamma, alpha.shape), kappa

    def _reach(
        self,
        terms: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
        bounds: tuple[FloatArray, FloatArray],
        cap: float,
        backward: bool = False,
    ) -> FloatArray:
        """Per vertex and condition (P, 5): the longer of the second- and third-order stretches."""
        alpha, beta, gamma, kappa = terms
        beta = -beta if backward else beta
        second = quadratic_roots(alpha, beta, gamma * bounds[0][:, None])
        third = cubic_reach(alpha, beta, kappa, gamma * bounds[1][:, None] / 3.0, cap)
        out: FloatArray = np.maximum(second, third)
        return out

    def step(
        self, frames: Frames, geometry: FloatArray, line: FloatArray, floor: float, rest: float
    ) -> float:
        """The longest step (at most ``rest``) over which every margin stays ``>= floor``.

        The twin of ``_kernels._taylor_step``: with the bounds over ``H`` (first ``rest``,
        then :data:`~visway._kernels.TAYLOR_ROUNDS` times twice the step so far), each
        condition's stretch is the longer of the second-order one (the positive root of a
        concave quadratic) and the third-order one (:func:`cubic_reach`); the shortest,
        times :data:`~visway._kernels.TAYLOR_SAFETY`, is a step that holds.

        Args:
            frames: :meth:`frames` at the point.
            geometry: Its margin-geometry row.
            line: (n,) ``Δ = q1 - q0`` [rad] of the line (per unit fraction).
            floor: The margin to prove [px].
            rest: The longest step wanted [fraction of the line].
        """
        terms = self.conditions(frames, line, floor)

        def bounded(top: float) -> float:
            curv = self.curvature(frames, geometry, line, top)
            jerk = self.jerk(frames, geometry, line, top, curv)
            reach = self._reach(terms, (curv, jerk), top / TAYLOR_SAFETY)
            return float(min(top, TAYLOR_SAFETY * float(reach.min())))

        return lengthened_step(bounded, rest)


def quadratic_roots(alpha: FloatArray, beta: FloatArray, c: FloatArray) -> FloatArray:
    """Positive roots of ``alpha + beta h - c h^2`` (``c >= 0``).

    ``inf`` where there is none, 0 where ``alpha <= 0``.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = np.sqrt(beta * beta + 4.0 * c * alpha)
        up = np.where(c <= 0.0, np.inf, (beta + disc) / (2.0 * c))
        down = 2.0 * alpha / (disc - beta)
    out: FloatArray = np.where(alpha > 0.0, np.where(beta >= 0.0, up, down), 0.0)
    return out


def cubic_reach(
    alpha: FloatArray, beta: FloatArray, kappa: FloatArray, c: FloatArray, cap: float
) -> FloatArray:
    """The longest ``s <= cap`` with ``alpha + beta h + kappa h^2 - c h^3 >= 0`` on ``[0, s]``.

    Elementwise, the twin of the kernel's ``_cubic_reach``: 0 where ``alpha <= 0`` or ``c
    <= 0``. The cubic falls to its local minimum ``h_-``, rises to its local maximum ``h_+``
    and falls after; the first root before ``cap`` lies in a bracket on which it falls, and
    split at the inflection when it lies inside, the cubic is convex or concave there, and
    :data:`~visway._kernels.CUBIC_NEWTON` guarded Newton steps from the left end (convex)
    or from above the root (concave) shrink the bracket, whose lower end (where the cubic
    is ``>= 0``) is the answer; the last iterate, moved ``1e-10`` of itself towards zero,
    replaces it where the cubic is ``>= 0`` there too.
    """
    alpha, beta, kappa, c = (np.asarray(v, dtype=np.float64) for v in (alpha, beta, kappa, c))
    alpha, beta, kappa, c = np.broadcast_arrays(alpha, beta, kappa, c)

    def f(h: FloatArray | float) -> FloatArray:
        out: FloatArray = alpha + h * (beta + h * (kappa - c * h))
        return out

    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        disc = kappa * kappa + 3.0 * c * beta
        sq = np.sqrt(np.maximum(disc, 0.0))
        low = (kappa - sq) / (3.0 * c)
        top = (kappa + sq) / (3.0 * c)
        m = np.minimum(low, cap)
        dip = (disc > 0.0) & (low > 0.0) & (f(m) < 0.0)  # the root before the local minimum
        done = ~dip & (f(cap) >= 0.0)
        lo = np.where(dip | (disc <= 0.0), 0.0, np.maximum(top, 0.0))
        hi = np.where(dip, m, cap)
        bend = kappa / (3.0 * c)  # convex before, concave after
        inside = (lo < bend) & (bend < hi)
        above = f(bend) >= 0.0
        lo = np.where(inside & above, bend, lo)
        hi = np.where(inside & ~above, bend, hi)
        # Newton converges monotonically from the left end (convex) or from above the root
        f0 = f(lo)
        d = (f0 / c) ** (1.0 / 3.0)
        s1 = beta + lo * (2.0 * kappa - 3.0 * c * lo)
        s2 = 2.0 * kappa - 6.0 * c * lo
        d = np.where(s1 < 0.0, np.minimum(d, f0 / -s1), d)
        d = np.where(s2 < 0.0, np.minimum(d, np.sqrt(2.0 * f0 / -s2)), d)
        x = np.where(hi <= bend, lo, np.minimum(hi, lo + d))
        active = np.ones(x.shape, dtype=bool)
        for _ in range(CUBIC_NEWTON):
            fx = f(x)
            lo = np.where(active & (fx >= 0.0), x, lo)
            hi = np.where(active & (fx < 0.0), x, hi)
            slope = beta + x * (2.0 * kappa - 3.0 * c * x)
            newton = slope < 0.0
            nx = np.where(newton, x - fx / slope, 0.5 * (lo + hi))
            converged = newton & (np.abs(nx - x) <= 1e-13 * x)  # x is the root to rounding
            nx = np.where((lo < nx) & (nx < hi), nx, 0.5 * (lo + hi))
            x = np.where(active & ~converged, nx, x)
            active &= ~converged
        x = x * (1.0 - 1e-10)
        lo = np.where((x > lo) & (f(x) >= 0.0), x, lo)
    out: FloatArray = np.where((alpha > 0.0) & (c > 0.0), np.where(done, cap, lo), 0.0)
    return out
