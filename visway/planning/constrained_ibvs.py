"""Constrained virtual IBVS (issue 12, strategy 3): one small QP per iteration.

The image-space servo of eq. (9) becomes the least-squares objective of a quadratic
program in the joint step ``dq`` (n,) [rad], and the joint limits and the image border
become velocity dampers (Faverjon and Tournassoux) instead of failure conditions::

    minimise    (1/P) ||L J dq + gain dt e||^2 + regularisation ||dq||^2
                + w ||J dq - dt v_pose||^2
    subject to  |dq_j| <= max_joint_step_rad
                dq_j >= -joint_damper (q_j - lower_j - s_q)   where q_j - lower_j < d_q
                dq_j <=  joint_damper (upper_j - q_j - s_q)   where upper_j - q_j < d_q
                grad_m . dq >= -image_damper (m - s_m)          where m < d_m

``e`` (2P,) and ``L`` (2P, 6) are the normalised image error and the stacked interaction
matrix of eq. (12), as in :mod:`visway.planning.ibvs`; ``J`` (6, n) is the camera-frame
Jacobian. ``m`` [px] is the distance of one vertex to one of the four border lines (the
``camera.margin_px`` border already subtracted) and ``grad_m`` its gradient from the pixel
Jacobian ``f L_i J``. ``d`` is an influence distance and ``s`` a safety distance; in
Faverjon-Tournassoux terms ``xi = damper (d - s)``: a distance loses at most that fraction
of its slack per step and never crosses its safety distance (exactly for the joints, to
first order for the image). The image safety distance of a vertex stays below half its
margin in the desired image, so the barrier never keeps a vertex from its goal. The pose
term (``v_pose`` the position-based twist towards the desired camera pose) fades in below
``pose_blend_px`` of RMS error, where the image alone pins down the pose weakly.

An infeasible QP is relaxed step by step (:data:`RELAXATIONS`); the level of every step is
recorded. The loop ends with the outcomes of :data:`visway.planning.ibvs.IBVS_OUTCOMES`,
tested in the kernel's order with its tolerances, with one difference: with the pose term
on, an image matched to ``tol_px`` whose camera is not yet at the desired pose goes on
(the paper's loop stops there with ``local_minimum``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, TypeVar

import daqp
import numpy as np
import pinocchio as pin

from visway import _kernels
from visway.errors import ShapeError
from visway.geometry import as_transform
from visway.kinematics.robot import Robot
from visway.planning.constrained_options import ConstrainedIbvsOptions
from visway.planning.ibvs import IBVS_OUTCOMES, IbvsResult
from visway.typing import FloatArray, IntArray
from visway.vision.camera import Camera

__all__ = [
    "RELAXATIONS",
    "ConstrainedIbvsOptions",
    "ConstrainedIbvsResult",
    "QpStep",
    "constrained_ibvs_step",
    "run_constrained_ibvs",
]

#: Relaxation levels of one step's QP, mildest first: all constraints; image barrier down
#: to the border line itself (safety distance and damper dropped); no image barrier; no
#: joint dampers either (only the step box).
RELAXATIONS = ("none", "image_to_border", "image_dropped", "joints_dropped")

_INF = 1e30  # daqp's infinite bound
_OUT = {name: code for code, name in enumerate(IBVS_OUTCOMES)}


@dataclass(frozen=True, eq=False)
class ConstrainedIbvsResult(IbvsResult):
    """A constrained virtual IBVS run (an :class:`IbvsResult`, ``damping == "qp"``).

    Attributes:
        margin_px: (K,) margin [px] at each path point (smallest vertex distance to the
            border; ``-inf`` with a vertex behind the camera).
        relaxation: (K - 1,) relaxation level (index into :data:`RELAXATIONS`) of each step.
    """

    margin_px: FloatArray = field(repr=False)
    relaxation: IntArray = field(repr=False)

    @property
    def relaxed_steps(self) -> int:
        """Number of steps whose QP had to be relaxed."""
        return int(np.count_nonzero(self.relaxation))


@dataclass(frozen=True, eq=False)
class QpStep:
    """One solved step.

    Attributes:
        dq: (n,) joint step [rad].
        relaxation: Index into :data:`RELAXATIONS` of the QP that was solved.
        image_rows: Number of image-barrier rows of that QP.
    """

    dq: FloatArray = field(repr=False)
    relaxation: int
    image_rows: int


class _Servo:
    """Preallocated buffers and the per-configuration quantities of one run."""

    def __init__(
        self,
        robot: Robot,
        camera: Camera,
        points_in_base: FloatArray,
        target_xy: FloatArray,
        camera_in_base_desired: Any,
        opts: ConstrainedIbvsOptions,
    ) -> None:
        self.robot, self.camera, self.opts = robot, camera, opts
        self.desired = as_transform(camera_in_base_desired, "camera_in_base_desired")
        self.pose_w = 0.0
        self.points = np.ascontiguousarray(points_in_base, dtype=np.float64)
        self.target = np.ascontiguousarray(target_xy, dtype=np.float64)
        self.P = self.points.shape[0]
        if self.points.shape != (self.P, 3) or self.target.shape != (self.P, 2):
            raise ShapeError(
                f"points_in_base must be (P, 3) and target_xy (P, 2), got "
                f"{self.points.shape} and {self.target.shape}",
                received=(self.points.shape, self.target.shape),
                expected=(("P", 3), ("P", 2)),
            )
        self.n = robot.dof
        self.chain = robot.chain.kernel_chain().astuple()
        self.intrinsics = camera.kernel_intrinsics().astuple()
        self.pose = np.eye(4)
        self._pose_R, self._pose_p = self.pose[:3, :3], self.pose[:3, 3]
        self.R, self.p = self._pose_R, self._pose_p
        self.lower, self.upper = robot.limits.lower, robot.limits.upper
        self.L = np.zeros((2 * self.P, 6))
        self.e = np.empty(2 * self.P)
        self.zero = np.zeros(self.P)
        self.m = np.empty((self.P, 4))
        self.pixel = np.tile([camera.fx, camera.fy], self.P)
        self.reg = opts.regularisation * np.eye(self.n)
        # d(distance)/d(x, y) of the four border lines: +-fx on x, +-fy on y
        self.sign_f = np.array([camera.fx, -camera.fx, camera.fy, -camera.fy])
        self.box_lo = np.full(self.n, -opts.max_joint_step_rad)
        self.box_hi = np.full(self.n, opts.max_joint_step_rad)
        # a vertex's safety distance stays below its margin in the desired image
        u = camera.fx * self.target[:, 0] + camera.cx
        v = camera.fy * self.target[:, 1] + camera.cy
        goal = self._border_distances(u, v, np.empty((self.P, 4)))
        self.safety = np.minimum(opts.image_safety_px, 0.5 * np.maximum(goal, 0.0))
        o = opts
        self._settings = (
            o.gain * o.dt / self.P,
            o.regularisation,
            o.joint_safety_rad,
            o.joint_influence_rad,
            o.joint_damper,
            o.max_joint_step_rad,
            o.image_influence_px,
        )
        self._no_upper = np.full(4 * self.P, _INF)  # the image rows' upper bounds

    def _border_distances(self, u: FloatArray, v: FloatArray, out: FloatArray) -> FloatArray:
        """Distances (P, 4) [px] of pixels ``u``, ``v`` (P,) to the four border lines."""
        cam, mg = self.camera, self.camera.margin_px
        out[:, 0] = u - mg
        out[:, 1] = cam.width - mg - u
        out[:, 2] = v - mg
        out[:, 3] = cam.height - mg - v
        return out

    def measure(self, q: FloatArray, jacobian: FloatArray) -> tuple[float, float, bool]:
        """Project at ``q`` and fill the buffers: ``(rms_px, margin_px, behind)``.

        One kernel call (``_kernels.servo_measure``); :meth:`measure_reference` is its twin.

        Args:
            q: (n,) joints [rad].
            jacobian: (6, n) buffer that receives the camera Jacobian at ``q``.
        """
        rms, low, behind = _kernels.servo_measure(
            self.chain,
            np.ascontiguousarray(q, dtype=np.float64),
            self.points,
            self.target,
            self.intrinsics,
            self.L,
            self.e,
            self.m,
            jacobian,
            self.pose,
        )
        self.R, self.p = self._pose_R, self._pose_p  # views of the pose just filled
        self.J = jacobian
        self.pose_w = self.opts.pose_weight * max(0.0, 1.0 - rms / self.opts.pose_blend_px)
        return float(rms), float(low), bool(behind)

    def measure_reference(self, q: FloatArray, jacobian: FloatArray) -> tuple[float, float, bool]:
        """The plain Pinocchio + NumPy twin of :meth:`measure` (tests compare them).

        Args:
            q: (n,) joints [rad].
            jacobian: (6, n) buffer that receives the camera Jacobian at ``q``.
        """
        cam = self.camera
        pose = self.robot.camera_pose(q)
        self.R, self.p = pose[:3, :3], pose[:3, 3]
        pts = (self.points - self.p) @ self.R
        depth = pts[:, 2]
        behind = bool((depth <= cam.near_m).any())
        z = np.maximum(depth, cam.near_m)
        x, y = pts[:, 0] / z, pts[:, 1] / z
        self._border_distances(cam.fx * x + cam.cx, cam.fy * y + cam.cy, self.m)
        e = self.e
        np.subtract(x, self.target[:, 0], out=e[0::2])
        np.subtract(y, self.target[:, 1], out=e[1::2])
        rms = math.sqrt(float(((e * self.pixel) ** 2).sum()) / self.P)
        iz, xy, zero = 1.0 / z, x * y, self.zero
        self.L[0::2] = np.stack([-iz, zero, x * iz, xy, -(1.0 + x * x), y], axis=1)
        self.L[1::2] = np.stack([zero, -iz, y * iz, 1.0 + y * y, -xy, -x], axis=1)
        jacobian[:] = self.robot.camera_jacobian(q)
        self.J = jacobian
        self.pose_w = self.opts.pose_weight * max(0.0, 1.0 - rms / self.opts.pose_blend_px)
        return rms, float(self.m.min()), behind

    def at_desired_pose(self) -> bool:
        """Whether the measured camera pose is within tolerance of the desired one."""
        perr = float(np.linalg.norm(self.p - self.desired[:3, 3]))
        cos = (float(np.sum(self.R * self.desired[:3, :3])) - 1.0) / 2.0
        angle = math.acos(min(1.0, max(-1.0, cos)))
        return perr < self.opts.tol_position_m and angle < self.opts.tol_rotation_rad

    def step(self, q: FloatArray) -> QpStep:
        """Solve the step's QP at ``q`` (after :meth:`measure` at ``q``), relaxing if needed.

        The QP's terms come from one kernel call (``_kernels.servo_qp_terms``);
        :meth:`step_reference` builds them with NumPy (its twin).
        """
        _, H, f, lo, hi, grad, slack, m = _kernels.servo_qp_terms(
            self.L,
            self.J,
            self.e,
            self.m,
            q,
            self.lower,
            self.upper,
            self.safety,
            self.sign_f,
            self._settings,
        )
        return self._solve(H, f, lo, hi, grad, slack, m)

    def step_reference(self, q: FloatArray) -> QpStep:
        """:meth:`step` with the QP's terms built by NumPy (the kernel's twin)."""
        o, LJ = self.opts, self.L @ self.J
        H = LJ.T @ LJ / self.P + self.reg
        f = (o.gain * o.dt / self.P) * (LJ.T @ self.e)
        # joint velocity dampers inside the box
        slack_lo = q - self.lower - o.joint_safety_rad
        slack_hi = self.upper - q - o.joint_safety_rad
        span = o.joint_influence_rad - o.joint_safety_rad
        damp_lo = np.where(slack_lo < span, -o.joint_damper * slack_lo, -_INF)
        damp_hi = np.where(slack_hi < span, o.joint_damper * slack_hi, _INF)
        step = o.max_joint_step_rad
        lo = np.minimum(np.maximum(self.box_lo, damp_lo), step)
        hi = np.maximum(np.minimum(self.box_hi, damp_hi), -step)
        # image barrier rows for margins inside the influence distance
        near = self.m < o.image_influence_px
        rows = np.nonzero(near)
        m = self.m[near]
        grad = LJ[2 * rows[0] + rows[1] // 2] * self.sign_f[rows[1]][:, None]
        return self._solve(H, f, lo, hi, grad, m - self.safety[near], m)

    def _solve(
        self,
        H: FloatArray,
        f: FloatArray,
        lo: FloatArray,
        hi: FloatArray,
        grad: FloatArray,
        slack: FloatArray,
        m: FloatArray,
    ) -> QpStep:
        """Add the pose term, then solve with daqp, relaxing (:data:`RELAXATIONS`) if needed."""
        o = self.opts
        if self.pose_w > 0.0:
            # pull towards the desired pose near convergence: ||J dq - dt v_pose||^2
            Rd, pd = self.desired[:3, :3], self.desired[:3, 3]
            twist = np.concatenate([self.R.T @ (self.p - pd), pin.log3(Rd.T @ self.R)])
            H = H + self.pose_w * (self.J.T @ self.J)
            f = f + (self.pose_w * o.gain * o.dt) * (self.J.T @ twist)
        A = np.ascontiguousarray(grad)
        rows = A.shape[0]
        for level in range(len(RELAXATIONS)):  # built only when the one before failed
            if level == 0:
                bl = np.concatenate([lo, -o.image_damper * slack])
            elif level == 1:
                bl = np.concatenate([lo, -np.maximum(m, 0.0)])
            else:
                A, rows = A[:0], 0
                bl = (lo if level == 2 else self.box_lo).copy()
            bu = np.concatenate([hi if level < 3 else self.box_hi, self._no_upper[:rows]])
            dq, _, flag, _ = daqp.solve(H, f, A, bu, bl)
            if flag > 0 and math.isfinite(float(dq.sum())):
                return QpStep(np.asarray(dq, dtype=np.float64), level, rows)
        return QpStep(np.zeros(self.n), len(RELAXATIONS) - 1, 0)  # pragma: no cover


def constrained_ibvs_step(
    robot: Robot,
    camera: Camera,
    points_in_base: FloatArray,
    target_xy: FloatArray,
    camera_in_base_desired: Any,
    q: FloatArray,
    options: ConstrainedIbvsOptions | None = None,
) -> QpStep:
    """The QP step of :func:`run_constrained_ibvs` at one configuration.

    Args:
        robot: The robot with its camera mount.
        camera: The camera.
        points_in_base: (P, 3) vertices in the base frame [m].
        target_xy: (P, 2) desired normalised image coordinates.
        camera_in_base_desired: (4, 4) desired camera pose (the pose term near convergence).
        q: (n,) joints [rad].
        options: Loop settings.

    Returns:
        The step ``dq`` [rad] and the relaxation it needed.
    """
    opts = options or ConstrainedIbvsOptions()
    servo = _Servo(robot, camera, points_in_base, target_xy, camera_in_base_desired, opts)
    qv = robot.joints(q)
    servo.measure(qv, np.empty((6, robot.dof)))
    return servo.step(qv)


def run_constrained_ibvs(
    robot: Robot,
    camera: Camera,
    points_in_base: FloatArray,
    target_xy: FloatArray,
    camera_in_base_desired: Any,
    q_initial: FloatArray,
    options: ConstrainedIbvsOptions | None = None,
) -> ConstrainedIbvsResult:
    """Run constrained virtual IBVS from ``q_initial`` towards the desired image.

    Same inputs and outcomes as :func:`visway.planning.ibvs.run_ibvs`; the result can
    stand in for its :class:`IbvsResult` (``damping == "qp"``).

    Args:
        robot: The robot with its camera mount.
        camera: The camera.
        points_in_base: (P, 3) vertices in the base frame [m].
        target_xy: (P, 2) desired normalised image coordinates.
        camera_in_base_desired: (4, 4) desired camera pose, for the convergence test.
        q_initial: (n,) start joints [rad].
        options: Loop settings.

    Returns:
        The run: path (K, n) [rad], pixel RMS (K,) [px], smallest singular value of the
        camera Jacobian (K,), margin (K,) [px] and relaxation level (K - 1,) per step.
    """
    o = options or ConstrainedIbvsOptions()
    servo = _Servo(robot, camera, points_in_base, target_xy, camera_in_base_desired, o)
    size = o.max_iterations + 1
    path = np.empty((size, servo.n))
    rms, margin = np.empty(size), np.empty(size)
    jacobians = np.empty((size, 6, servo.n))
    relax = np.zeros(size - 1, dtype=np.int64)
    q = robot.joints(q_initial).copy()
    status, k = _OUT["iteration_cap"], 0
    lower, upper, window, diverge = servo.lower, servo.upper, o.stall_window, math.inf
    for k in range(size):
        path[k] = q
        r, low, behind = servo.measure(q, jacobians[k])
        if behind:
            low = -math.inf
        rms[k], margin[k] = r, low
        if k == 0:
            diverge = o.diverge_ratio * max(r, 1.0)
        if not math.isfinite(r) or r > diverge:
            status = _OUT["diverged"]
        elif behind or low < 0.0:
            status = _OUT["target_lost"]
        elif (q < lower).any() or (q > upper).any():
            status = _OUT["joint_limit"]
        elif r < o.tol_px and servo.at_desired_pose():
            status = _OUT["converged"]
        elif r < o.tol_px and o.pose_weight == 0.0:
            status = _OUT["local_minimum"]  # the paper's test; the pose term would go on
        elif k >= window and r > o.stall_ratio * rms[k - window]:
            status = _OUT["local_minimum"]
        elif k == o.max_iterations:
            status = _OUT["iteration_cap"]
        else:
            qp = servo.step(q)
            relax[k] = qp.relaxation
            q += qp.dq
            continue
        break
    # smallest singular value of each camera Jacobian, from its (6, 6) or (n, n) Gram matrix
    jac = jacobians[: k + 1]
    gram = jac @ jac.transpose(0, 2, 1) if servo.n >= 6 else jac.transpose(0, 2, 1) @ jac
    sig: FloatArray = np.sqrt(np.maximum(np.linalg.eigvalsh(gram)[:, 0], 0.0))
    return ConstrainedIbvsResult(
        IBVS_OUTCOMES[status],
        k,
        _frozen(path, k + 1),
        _frozen(rms, k + 1),
        _frozen(sig, k + 1),
        "qp",
        _frozen(margin, k + 1),
        _frozen(relax, k),
    )


_Array = TypeVar("_Array", FloatArray, IntArray)


def _frozen(a: _Array, end: int) -> _Array:
    """A read-only copy of ``a[:end]``."""
    out: _Array = a[:end].copy()
    out.setflags(write=False)
    return out
