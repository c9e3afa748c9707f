"""Virtual image-based visual servoing (Section V.B-C, eqs. 8-12), run in simulation.

The loop itself is the Numba kernel :func:`visway._kernels.ibvs_run`; this module holds
its settings, validation, the typed result and a plain NumPy/Pinocchio twin
(:func:`ibvs_reference`) used by the tests.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from visway import _kernels
from visway._checks import integer_at_least, positive_number
from visway.errors import TargetNotVisibleError
from visway.geometry import as_transform
from visway.kinematics.limits import JointLimits
from visway.kinematics.robot import Robot
from visway.typing import FloatArray
from visway.vision.camera import Camera
from visway.vision.target import Target

__all__ = [
    "IBVS_OUTCOMES",
    "IbvsOptions",
    "IbvsResult",
    "desired_normalised_points",
    "dls_inverse",
    "ibvs_reference_step",
    "interaction_matrix",
    "run_ibvs",
]


#: Outcome labels, indexed by the kernel's status code.
IBVS_OUTCOMES = (
    "converged",
    "local_minimum",
    "joint_limit",
    "target_lost",
    "diverged",
    "iteration_cap",
)


@dataclass(frozen=True)
class IbvsOptions:
    """Settings of the virtual IBVS loop.

    Attributes:
        gain: Convergence rate lambda of eq. (9) [1/s].
        dt: Integration step [s]; ``gain * dt`` is the fraction of the error removed per step.
        max_iterations: Iteration cap.
        epsilon: Singular-value threshold below which damping starts (DLS).
        damping_max: Maximum damping factor (DLS), reached at a singularity.
        use_dls: Damped least squares (True) or the plain pseudo-inverse (False).
        tol_px: Converged when the RMS pixel error is below this [px]...
        tol_position_m: ...and the camera is this close to the desired pose [m]...
        tol_rotation_rad: ...and this close in rotation [rad].
        stall_window: Iterations over which progress is judged for local minima.
        stall_ratio: Local minimum when the error after ``stall_window`` steps is above
            this fraction of the error before.
        diverge_ratio: Diverged when the error exceeds this multiple of the initial error.
    """

    gain: float = 1.0
    dt: float = 0.01
    max_iterations: int = 5000
    epsilon: float = 0.05
    damping_max: float = 0.05
    use_dls: bool = True
    tol_px: float = 0.05
    tol_position_m: float = 1e-3
    tol_rotation_rad: float = 1e-3
    stall_window: int = 200
    stall_ratio: float = 0.999
    diverge_ratio: float = 10.0

    def __post_init__(self) -> None:
        for name in (
            "gain",
            "dt",
            "epsilon",
            "damping_max",
            "tol_px",
            "tol_position_m",
            "tol_rotation_rad",
            "stall_ratio",
            "diverge_ratio",
        ):
            object.__setattr__(self, name, positive_number(getattr(self, name), f"IBVS {name}"))
        for name in ("max_iterations", "stall_window"):
            integer_at_least(getattr(self, name), 1, f"IBVS {name}")

    def kernel_params(self, limits: JointLimits) -> _kernels.IbvsParams:
        """These settings and the joint limits the loop stops at, as the kernel takes them."""
        return _kernels.IbvsParams(
            limits.lower,
            limits.upper,
            self.gain,
            self.dt,
            self.max_iterations,
            self.epsilon,
            self.damping_max,
            bool(self.use_dls),
            self.tol_px,
            self.tol_position_m,
            self.tol_rotation_rad,
            self.stall_window,
            self.stall_ratio,
            self.diverge_ratio,
        )


@dataclass(frozen=True, eq=False)
class IbvsResult:
    """A virtual IBVS run.

    Attributes:
        outcome: One of :data:`IBVS_OUTCOMES`.
        iterations: Index of the last iteration.
        path: (K, n) joint path [rad], start first.
        pixel_rms: (K,) RMS pixel error [px] at each path point.
        sigma_min: (K,) smallest singular value of the camera Jacobian at each point.
        damping: ``dls`` or ``pinv``.
    """

    outcome: str
    iterations: int
    path: FloatArray = field(repr=False)
    pixel_rms: FloatArray = field(repr=False)
    sigma_min: FloatArray = field(repr=False)
    damping: str

    @property
    def converged(self) -> bool:
        """Whether the run reached the desired image and pose."""
        return self.outcome == "converged"

    @property
    def min_singular_value(self) -> float:
        """Smallest camera-Jacobian singular value met on the way."""
        return float(np.min(self.sigma_min))

    @property
    def max_joint_step_rad(self) -> float:
        """Largest joint change of one iteration [rad] (large near singularities)."""
        if self.path.shape[0] < 2:
            return 0.0
        return float(np.max(np.abs(np.diff(self.path, axis=0))))


def desired_normalised_points(
    camera: Camera, target: Target, object_in_camera_desired: FloatArray
) -> FloatArray:
    """Normalised image coordinates (P, 2) of the vertices in the desired view.

    Raises:
        TargetNotVisibleError: A vertex of the desired view is not in front of the camera.
    """
    pts = target.vertices_in(object_in_camera_desired)
    if np.any(pts[:, 2] <= camera.near_m):
        raise TargetNotVisibleError(
            "the desired image has vertices behind the camera",
            received=pts[:, 2].tolist(),
            expected=f"depth > {camera.near_m} m",
        )
    return pts[:, :2] / pts[:, 2:3]


def run_ibvs(
    robot: Robot,
    camera: Camera,
    points_in_base: FloatArray,
    target_xy: FloatArray,
    camera_in_base_desired: Any,
    q_initial: FloatArray,
    options: IbvsOptions | None = None,
) -> IbvsResult:
    """Run virtual IBVS from ``q_initial`` towards the desired image.

    Args:
        robot: The robot with its camera mount.
        camera: The camera.
        points_in_base: (P, 3) vertices in the base frame [m].
        target_xy: (P, 2) desired normalised image coordinates.
        camera_in_base_desired: (4, 4) desired camera pose, for the convergence test.
        q_initial: (n,) start joints [rad].
        options: Loop settings.

    Returns:
        The run, with its outcome detected (never guessed).
    """
    opts = options or IbvsOptions()
    desired = as_transform(camera_in_base_desired, "camera_in_base_desired")
    goal = _kernels.IbvsGoal(
        np.ascontiguousarray(points_in_base),
        np.ascontiguousarray(target_xy),
        np.ascontiguousarray(desired[:3, :3]),
        np.ascontiguousarray(desired[:3, 3]),
    )
    path, rms, sig, status, iterations = _kernels.ibvs_run(
        robot.chain.kernel_chain(),
        camera.kernel_intrinsics(),
        opts.kernel_params(robot.limits),
        goal,
        np.ascontiguousarray(q_initial, dtype=np.float64),
    )
    for arr in (path, rms, sig):
        arr.setflags(write=False)
    return IbvsResult(
        IBVS_OUTCOMES[int(status)],
        int(iterations),
        path,
        rms,
        sig,
        "dls" if opts.use_dls else "pinv",
    )


def interaction_matrix(x: float, y: float, depth: float) -> FloatArray:
    """Point interaction matrix (2, 6) of eq. (12) for normalised (x, y) at depth Z [m].

    Maps the camera twist ``[v; w]`` in the camera frame (OpenCV axes) to ``(dx, dy)/dt``.
    """
    return np.array(
        [
            [-1.0 / depth, 0.0, x / depth, x * y, -(1.0 + x * x), y],
            [0.0, -1.0 / depth, y / depth, 1.0 + y * y, -x * y, -x],
        ]
    )


def dls_inverse(
    jacobian: FloatArray, epsilon: float, damping_max: float, use_dls: bool = True
) -> tuple[FloatArray, float]:
    """Plain twin of the kernel's damped least-squares inverse: ``(J^#, sigma_min)``."""
    u, s, vt = np.linalg.svd(jacobian, full_matrices=False)
    s_min = float(s[-1])
    mu2 = (1 - (s_min / epsilon) ** 2) * damping_max**2 if use_dls and s_min < epsilon else 0.0
    if mu2 > 0:
        factors = s / (s**2 + mu2)
    else:
        factors = np.where(s > 1e-12, 1.0 / np.where(s > 1e-12, s, 1.0), 0.0)
    out: FloatArray = (vt.T * factors) @ u.T
    return out, s_min


def ibvs_reference_step(
    robot: Robot,
    points_in_base: FloatArray,
    target_xy: FloatArray,
    q: FloatArray,
    options: IbvsOptions,
) -> FloatArray:
    """One IBVS step with Pinocchio and NumPy (the kernel's twin): the next joints (n,)."""
    camera_in_base = robot.camera_pose(q)
    pts = (points_in_base - camera_in_base[:3, 3]) @ camera_in_base[:3, :3]
    xy = pts[:, :2] / pts[:, 2:3]
    error = (xy - target_xy).reshape(-1)
    stacked = np.vstack(
        [interaction_matrix(x, y, z) for (x, y), z in zip(xy, pts[:, 2], strict=True)]
    )
    twist = -options.gain * np.linalg.lstsq(stacked, error, rcond=None)[0]
    jinv, _ = dls_inverse(
        robot.camera_jacobian(q), options.epsilon, options.damping_max, options.use_dls
    )
    out: FloatArray = q + options.dt * (jinv @ twist)
    return out
