"""Constrained virtual IBVS (issue 12, strategy 3): one small QP per iteration.

The image-space servo of eq. (9) becomes the least-squares objective of a quadratic
program in the joint step ``dq`` (n,) [rad]; joint limits and the image border become
velocity dampers (Faverjon and Tournassoux) instead of failure conditions::

    minimise    (1/P) || L J dq + gain dt e ||^2 + regularisation ||dq||^2
    subject to  |dq_j| <= max_joint_step_rad
                dq_j >= -joint_damper (q_j - lower_j - s_q)   when q_j - lower_j < d_q
                dq_j <=  joint_damper (upper_j - q_j - s_q)   when upper_j - q_j < d_q
                grad_m . dq >= -image_damper (m - s_m)          when m < d_m

with ``e`` (2P,) and ``L`` (2P, 6) the normalised image error and stacked interaction
matrix of eq. (12) (as in :mod:`visway.planning.ibvs`), ``J`` (6, n) the camera-frame
Jacobian, ``m`` [px] the distance of one vertex to one of the four border lines (the
``camera.margin_px`` border already subtracted) and ``grad_m`` its gradient from the
pixel Jacobian ``f L_i J``. ``d`` is an influence distance and ``s`` a safety distance;
``joint_damper = xi / (d - s)`` in Faverjon-Tournassoux terms, so a distance shrinks by at
most that fraction of its slack per step and never crosses its safety distance (exactly
for the joints, to first order for the image). An infeasible QP is relaxed step by step
(:data:`RELAXATIONS`) and the level is recorded for every step.

The loop ends with the outcomes of :data:`visway.planning.ibvs.IBVS_OUTCOMES`, tested in
the same order and with the same tolerances as the kernel of the paper's IBVS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import daqp  # type: ignore[import-not-found,import-untyped,unused-ignore]
import numpy as np

from visway._checks import integer_at_least, number_in_range, positive_number
from visway.errors import InvalidInputError
from visway.geometry import as_transform
from visway.kinematics.robot import Robot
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


@dataclass(frozen=True)
class ConstrainedIbvsOptions:
    """Settings of the constrained virtual IBVS loop.

    Attributes:
        gain: Convergence rate lambda of eq. (9) [1/s].
        dt: Integration step [s]; ``gain * dt`` is the fraction of the error to remove per step.
        max_iterations: Iteration cap.
        tol_px: Converged when the RMS pixel error is below this [px]...
        tol_position_m: ...and the camera is this close to the desired pose [m]...
        tol_rotation_rad: ...and this close in rotation [rad].
        stall_window: Iterations over which progress is judged for local minima.
        stall_ratio: Local minimum when the error after ``stall_window`` steps is above
            this fraction of the error before.
        diverge_ratio: Diverged when the error exceeds this multiple of the initial error.
        joint_influence_rad: A joint's damper acts within this distance of a limit [rad].
        joint_safety_rad: Distance to a limit a joint never enters [rad].
        joint_damper: Largest fraction in (0, 1] of its slack (distance minus safety) a
            damped joint may close in one step.
        image_influence_px: A vertex's damper acts within this distance of a border line [px].
        image_safety_px: Distance to the border a vertex does not enter [px] (it absorbs
            the linearisation error of the projection).
        image_damper: Largest fraction in (0, 1] of its slack a damped margin may lose per step.
        max_joint_step_rad: Bound on every joint's change in one step [rad].
        regularisation: Weight of ``||dq||^2`` [1/rad^2] against the mean squared
            normalised image residual; plays the role of the DLS damping.
    """

    gain: float = 1.0
    dt: float = 0.01
    max_iterations: int = 5000
    tol_px: float = 0.05
    tol_position_m: float = 1e-3
    tol_rotation_rad: float = 1e-3
    stall_window: int = 200
    stall_ratio: float = 0.999
    diverge_ratio: float = 10.0
    joint_influence_rad: float = 0.2
    joint_safety_rad: float = 0.02
    joint_damper: float = 0.1
    image_influence_px: float = 30.0
    image_safety_px: float = 2.0
    image_damper: float = 0.1
    max_joint_step_rad: float = 0.05
    regularisation: float = 1e-4

    def __post_init__(self) -> None:
        for name in (
            "gain",
            "dt",
            "tol_px",
            "tol_position_m",
            "tol_rotation_rad",
            "stall_ratio",
            "diverge_ratio",
            "joint_influence_rad",
            "image_influence_px",
            "regularisation",
        ):
            value = positive_number(getattr(self, name), f"constrained IBVS {name}")
            object.__setattr__(self, name, value)
        for name in ("max_iterations", "stall_window"):
            integer_at_least(getattr(self, name), 1, f"constrained IBVS {name}")
        for name, high, unit in (
            ("joint_safety_rad", math.pi, "rad"),
            ("image_safety_px", 1e4, "px"),
            ("joint_damper", 1.0, ""),
            ("image_damper", 1.0, ""),
            ("max_joint_step_rad", math.pi, "rad"),
        ):
            value = number_in_range(getattr(self, name), 0.0, high, f"constrained IBVS {name}", unit)
            object.__setattr__(self, name, value)
        for name in ("joint_damper", "image_damper", "max_joint_step_rad"):
            positive_number(getattr(self, name), f"constrained IBVS {name}")
        for kind in ("joint", "image"):
            unit = "rad" if kind == "joint" else "px"
            influence = getattr(self, f"{kind}_influence_{unit}")
            safety = getattr(self, f"{kind}_safety_{unit}")
            if not influence > safety:
                raise InvalidInputError(
                    f"constrained IBVS {kind}_influence_{unit} ({influence:g}) must exceed "
                    f"{kind}_safety_{unit} ({safety:g})",
                    received={"influence": influence, "safety": safety},
                    expected="influence > safety",
                )


@dataclass(frozen=True, eq=False)
class ConstrainedIbvsResult(IbvsResult):
    """A constrained virtual IBVS run (an :class:`IbvsResult`, ``damping == "qp"``).

    Attributes:
        margin_px: (K,) margin [px] at each path point (smallest vertex distance to the
            border; ``-inf`` with a vertex behind the camera).
        relaxation: (K - 1,) relaxation level (index into :data:`RELAXATIONS`) of each step.
    """

    margin_px: FloatArray = field(default_factory=lambda: np.empty(0), repr=False)
    relaxation: IntArray = field(default_factory=lambda: np.empty(0, np.int64), repr=False)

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
        opts: ConstrainedIbvsOptions,
    ) -> None:
        self.robot, self.camera, self.opts = robot, camera, opts
        self.points = np.ascontiguousarray(points_in_base, dtype=np.float64)
        self.target = np.ascontiguousarray(target_xy, dtype=np.float64)
        self.P = self.points.shape[0]
        self.n = robot.dof
        self.lower, self.upper = robot.limits.lower, robot.limits.upper
        self.L = np.zeros((2 * self.P, 6))
        self.reg = opts.regularisation * np.eye(self.n)
        self.scale = np.array([camera.fx, -camera.fx, camera.fy, -camera.fy])
        self.box_lo = np.full(self.n, -opts.max_joint_step_rad)
        self.box_hi = np.full(self.n, opts.max_joint_step_rad)

    def measure(self, q: FloatArray) -> tuple[float, float, bool, float]:
        """Project at ``q``: ``(rms_px, margin_px, behind, sigma_min)``; fills the buffers."""
        cam = self.camera
        pose = self.robot.camera_pose(q)
        self.R, self.p = pose[:3, :3], pose[:3, 3]
        pts = (self.points - self.p) @ self.R
        depth = pts[:, 2]
        behind = bool(np.any(depth <= cam.near_m))
        z = np.maximum(depth, cam.near_m)
        x, y = pts[:, 0] / z, pts[:, 1] / z
        u, v = cam.fx * x + cam.cx, cam.fy * y + cam.cy
        mg = cam.margin_px
        self.m = np.stack([u - mg, cam.width - mg - u, v - mg, cam.height - mg - v], axis=1)
        ex, ey = x - self.target[:, 0], y - self.target[:, 1]
        self.e = np.stack([ex, ey], axis=1).reshape(-1)
        rms = math.sqrt(float(np.sum((ex * cam.fx) ** 2 + (ey * cam.fy) ** 2)) / self.P)
        iz, L = 1.0 / z, self.L
        L[0::2, 0] = -iz
        L[0::2, 2] = x * iz
        L[0::2, 3] = x * y
        L[0::2, 4] = -(1.0 + x * x)
        L[0::2, 5] = y
        L[1::2, 1] = -iz
        L[1::2, 2] = y * iz
        L[1::2, 3] = 1.0 + y * y
        L[1::2, 4] = -x * y
        L[1::2, 5] = -x
        self.J = self.robot.camera_jacobian(q)
        gram = self.J @ self.J.T if self.n >= 6 else self.J.T @ self.J
        sigma = math.sqrt(max(float(np.linalg.eigvalsh(gram)[0]), 0.0))
        return rms, float(np.min(self.m)), behind, sigma

    def pose_error(self, desired: FloatArray) -> tuple[float, float]:
        """Distance [m] and angle [rad] from the measured camera pose to ``desired`` (4, 4)."""
        perr = float(np.linalg.norm(self.p - desired[:3, 3]))
        cos = (float(np.sum(self.R * desired[:3, :3])) - 1.0) / 2.0
        return perr, math.acos(min(1.0, max(-1.0, cos)))

    def step(self, q: FloatArray) -> QpStep:
        """Solve the step's QP at ``q`` (after :meth:`measure` at ``q``), relaxing if needed."""
        o, n = self.opts, self.n
        LJ = self.L @ self.J
        H = LJ.T @ LJ
        H *= 1.0 / self.P
        H += self.reg
        f = LJ.T @ self.e
        f *= o.gain * o.dt / self.P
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
        grad = LJ[2 * rows[0] + rows[1] // 2] * self.scale[rows[1]][:, None]
        slack = m - o.image_safety_px
        for level in range(len(RELAXATIONS)):
            if level == 0:
                A, b = grad, -o.image_damper * slack
            elif level == 1:
                A, b = grad, -np.maximum(m, 0.0)
            elif level == 2:
                A, b = grad[:0], m[:0]
            else:
                A, b, lo, hi = grad[:0], m[:0], self.box_lo, self.box_hi
            bl = np.concatenate([lo, b])
            bu = np.concatenate([hi, np.full(b.shape[0], _INF)])
            dq, _, flag, _ = daqp.solve(H, f, np.ascontiguousarray(A), bu, bl)
            if flag > 0 and np.all(np.isfinite(dq)):
                return QpStep(np.asarray(dq, dtype=np.float64), level, int(A.shape[0]))
        return QpStep(np.zeros(n), len(RELAXATIONS) - 1, 0)  # pragma: no cover - box-only QP


def constrained_ibvs_step(
    robot: Robot,
    camera: Camera,
    points_in_base: FloatArray,
    target_xy: FloatArray,
    q: FloatArray,
    options: ConstrainedIbvsOptions | None = None,
) -> QpStep:
    """The QP step of :func:`run_constrained_ibvs` at one configuration.

    Args:
        robot: The robot with its camera mount.
        camera: The camera.
        points_in_base: (P, 3) vertices in the base frame [m].
        target_xy: (P, 2) desired normalised image coordinates.
        q: (n,) joints [rad].
        options: Loop settings.

    Returns:
        The step ``dq`` [rad] and the relaxation it needed.
    """
    servo = _Servo(robot, camera, points_in_base, target_xy, options or ConstrainedIbvsOptions())
    qv = robot.joints(q)
    servo.measure(qv)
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
    desired = as_transform(camera_in_base_desired, "camera_in_base_desired")
    servo = _Servo(robot, camera, points_in_base, target_xy, o)
    size = o.max_iterations + 1
    path = np.empty((size, servo.n))
    rms, sig, margin = np.empty(size), np.empty(size), np.empty(size)
    relax = np.zeros(size - 1, dtype=np.int64)
    q = robot.joints(q_initial).copy()
    status, k = _OUT["iteration_cap"], 0
    for k in range(size):
        path[k] = q
        rms[k], margin[k], behind, sig[k] = servo.measure(q)
        if behind:
            margin[k] = -math.inf
        if not math.isfinite(rms[k]) or rms[k] > o.diverge_ratio * max(rms[0], 1.0):
            status = _OUT["diverged"]
        elif behind or margin[k] < 0.0:
            status = _OUT["target_lost"]
        elif np.any(q < servo.lower) or np.any(q > servo.upper):
            status = _OUT["joint_limit"]
        elif rms[k] < o.tol_px:
            perr, rerr = servo.pose_error(desired)
            near = perr < o.tol_position_m and rerr < o.tol_rotation_rad
            status = _OUT["converged" if near else "local_minimum"]
        elif k >= o.stall_window and rms[k] > o.stall_ratio * rms[k - o.stall_window]:
            status = _OUT["local_minimum"]
        elif k == o.max_iterations:
            status = _OUT["iteration_cap"]
        else:
            qp = servo.step(q)
            relax[k] = qp.relaxation
            q += qp.dq
            continue
        break
    arrays = tuple(
        a[:end].copy() for a, end in zip((path, rms, sig, margin, relax), (k + 1,) * 4 + (k,))
    )
    for arr in arrays:
        arr.setflags(write=False)
    return ConstrainedIbvsResult(
        IBVS_OUTCOMES[status], k, arrays[0], arrays[1], arrays[2], "qp", arrays[3], arrays[4]
    )
