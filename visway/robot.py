"""The robot model: a Pinocchio model of a serial arm, a tip frame and a camera mount.

Pinocchio is the kinematic truth. :class:`Robot` wraps a ``pinocchio.Model`` (it never
patches it) and exports the chain as plain arrays (:class:`KinematicChain`) for the Numba
kernels, which therefore serve any serial chain of revolute and prismatic joints.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from visway.errors import RobotModelError, UnreachablePoseError
from visway.geometry import as_transform, as_vector
from visway.limits import JointLimits

__all__ = [
    "A465_ACCELERATION_DEG",
    "A465_URDF",
    "DEFAULT_CAMERA_IN_FLANGE",
    "JOINT_PRISMATIC",
    "JOINT_REVOLUTE",
    "KinematicChain",
    "Robot",
]

FloatArray = NDArray[np.float64]
IkSolver = Callable[[FloatArray], FloatArray]

#: The bundled A465 URDF (generated from the DH table by ``scripts/make_urdf.py``).
A465_URDF = Path(__file__).resolve().parent / "data" / "crs_a465.urdf"

#: Joint accelerations of the A465 [deg/s^2] (one public model; unconfirmed).
A465_ACCELERATION_DEG = (720.0, 720.0, 720.0, 1430.0, 1430.0, 1430.0)

#: Default camera mount: optical axis along the flange z axis, 6 cm off-axis along the
#: flange y axis and 4 cm in front of the flange plate (a typical side-mounted camera).
DEFAULT_CAMERA_IN_FLANGE: FloatArray = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.06], [0.0, 0.0, 1.0, 0.04], [0.0, 0.0, 0.0, 1.0]]
)

JOINT_REVOLUTE = 0
JOINT_PRISMATIC = 1

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


@dataclass(frozen=True)
class KinematicChain:
    """A serial chain as plain arrays, the form the Numba kernels take.

    Camera pose: ``T = P_1 M_1(q_1) P_2 M_2(q_2) ... P_n M_n(q_n) tip`` where ``P_i`` is
    ``placements[i]`` (joint ``i`` in its parent joint, (4, 4)), ``M_i`` the joint motion
    (rotation about or translation along ``axes[i]``) and ``tip`` the camera in the last
    joint frame.

    Attributes:
        placements: (n, 4, 4) joint placements in the parent joint frame.
        axes: (n, 3) unit joint axes in the joint frame.
        joint_types: (n,) int64, ``JOINT_REVOLUTE`` or ``JOINT_PRISMATIC``.
        tip: (4, 4) pose of the camera in the last joint frame.
    """

    placements: FloatArray = field(repr=False)
    axes: FloatArray = field(repr=False)
    joint_types: NDArray[np.int64] = field(repr=False)
    tip: FloatArray = field(repr=False)


class Robot:
    """A serial arm with a camera on its tip frame.

    Args:
        model: The Pinocchio model (serial chain, one DoF per joint).
        flange_frame: Name of the tip (flange) frame in the model.
        camera_in_flange: (4, 4) camera pose in the flange frame (eHc). OpenCV camera axes.
        limits: Joint limits; default from the model, accelerations ``acceleration`` or
            5x the velocity limit per second.
        acceleration: Acceleration limits (n,) [rad/s^2] when ``limits`` is not given.
        ik_solver: Closed-form IK: flange pose (4, 4) -> all solutions (K, n).
        urdf_path: Where the model came from (recorded in plans).

    Raises:
        RobotModelError: Missing frame, non-serial chain, unsupported joint or missing limits.
    """

    def __init__(
        self,
        model: pin.Model,
        flange_frame: str,
        camera_in_flange: Any = None,
        *,
        limits: JointLimits | None = None,
        acceleration: Any = None,
        ik_solver: IkSolver | None = None,
        urdf_path: Path | None = None,
        name: str = "robot",
    ) -> None:
        if not model.existFrame(flange_frame):
            names = sorted({f.name for f in model.frames})
            raise RobotModelError(
                f"frame '{flange_frame}' is not in the model; frames: {', '.join(names)}",
                received=flange_frame,
                expected=names,
            )
        self._model = model
        self._data = model.createData()
        self.name = name
        self.flange_frame = flange_frame
        self.urdf_path = urdf_path
        self._flange_id = model.getFrameId(flange_frame)
        mount = DEFAULT_CAMERA_IN_FLANGE if camera_in_flange is None else camera_in_flange
        self.camera_in_flange = as_transform(mount, "camera_in_flange")
        self.camera_in_flange.setflags(write=False)
        self._ik_solver = ik_solver
        self._check_serial()
        self.limits = limits if limits is not None else self._limits_from_model(acceleration)
        if self.limits.dof != self.dof:
            raise RobotModelError(
                f"limits have {self.limits.dof} joints, the model has {self.dof}",
                received=self.limits.dof,
                expected=self.dof,
            )
        self._chain = self._export_chain()

    # ----------------------------------------------------------------- construction
    @classmethod
    def from_urdf(
        cls,
        urdf_path: str | Path,
        flange_frame: str = "flange",
        camera_in_flange: Any = None,
        **kwargs: Any,
    ) -> Robot:
        """Load a robot from a URDF file.

        Args:
            urdf_path: Path to the URDF.
            flange_frame: Tip frame name.
            camera_in_flange: (4, 4) camera mount; default :data:`DEFAULT_CAMERA_IN_FLANGE`.
            **kwargs: Passed to :class:`Robot`.

        Returns:
            The robot.

        Raises:
            RobotModelError: The file is missing or does not parse.
        """
        path = Path(urdf_path)
        if not path.is_file():
            raise RobotModelError(
                f"URDF file not found: {path}", received=str(path), expected="an existing file"
            )
        try:
            model = pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as exc:
            raise RobotModelError(
                f"URDF {path} does not parse: {exc}", received=str(path), expected="valid URDF"
            ) from exc
        kwargs.setdefault("name", model.name)
        return cls(model, flange_frame, camera_in_flange, urdf_path=path.resolve(), **kwargs)

    @classmethod
    def a465(cls, camera_in_flange: Any = None) -> Robot:
        """The CRS A465 from the bundled URDF, with its closed-form IK.

        Args:
            camera_in_flange: (4, 4) camera mount; default :data:`DEFAULT_CAMERA_IN_FLANGE`.

        Returns:
            The robot.
        """
        from visway.ik_a465 import a465_ik

        return cls.from_urdf(
            A465_URDF,
            "flange",
            camera_in_flange,
            acceleration=np.radians(A465_ACCELERATION_DEG),
            ik_solver=a465_ik,
            name="crs_a465",
        )

    def with_camera(self, camera_in_flange: Any) -> Robot:
        """A copy of this robot with another camera mount (4, 4)."""
        return Robot(
            self._model,
            self.flange_frame,
            camera_in_flange,
            limits=self.limits,
            ik_solver=self._ik_solver,
            urdf_path=self.urdf_path,
            name=self.name,
        )

    # ----------------------------------------------------------------- properties
    @property
    def model(self) -> pin.Model:
        """The wrapped Pinocchio model (do not modify)."""
        return self._model

    @property
    def dof(self) -> int:
        """Number of joints."""
        return int(self._model.nq)

    @property
    def chain(self) -> KinematicChain:
        """The chain as arrays for the kernels (camera as tip)."""
        return self._chain

    @property
    def has_closed_form_ik(self) -> bool:
        """Whether a closed-form IK solver is attached."""
        return self._ik_solver is not None

    # ----------------------------------------------------------------- kinematics
    def joints(self, q: Any, name: str = "q") -> FloatArray:
        """Validate a joint vector (n,) [rad]."""
        return as_vector(q, self.dof, name)

    def flange_pose(self, q: Any) -> FloatArray:
        """Flange pose in the base frame at joints ``q`` (n,) [rad], as (4, 4)."""
        qv = self.joints(q)
        pin.framesForwardKinematics(self._model, self._data, qv)
        out: FloatArray = self._data.oMf[self._flange_id].homogeneous.copy()
        return out

    def camera_pose(self, q: Any) -> FloatArray:
        """Camera pose in the base frame at joints ``q`` (n,) [rad], as (4, 4)."""
        return self.flange_pose(q) @ self.camera_in_flange

    def camera_jacobian(self, q: Any) -> FloatArray:
        """Camera-frame Jacobian (6, n): ``[v; w]`` of the camera expressed in the camera frame.

        This is the Jacobian IBVS needs: the camera twist in its own axes for joint rates.
        """
        qv = self.joints(q)
        jac_flange = pin.computeFrameJacobian(
            self._model, self._data, qv, self._flange_id, pin.ReferenceFrame.LOCAL
        )
        action = pin.SE3(self.camera_in_flange).inverse().toActionMatrix()
        out: FloatArray = action @ jac_flange
        return out

    def ik_solutions(self, flange_in_base: Any) -> FloatArray:
        """All IK solutions (K, n) [rad] of a flange pose, not filtered by limits.

        Raises:
            UnreachablePoseError: The pose is out of reach.
            RobotModelError: The robot has no closed-form solver.
        """
        if self._ik_solver is None:
            raise RobotModelError(
                f"robot '{self.name}' has no closed-form IK solver",
                received=self.name,
                expected="a robot with ik_solver",
            )
        target = as_transform(flange_in_base, "flange_in_base")
        solutions = self._ik_solver(target)
        if solutions.shape[0] == 0:
            raise UnreachablePoseError(
                "no IK solution for the flange pose", received=target.tolist(), expected="reach"
            )
        return solutions

    # ----------------------------------------------------------------- internals
    def _check_serial(self) -> None:
        model = self._model
        if model.nq != model.nv:
            raise RobotModelError(
                f"model has nq={model.nq} != nv={model.nv}: continuous or free joints are not "
                "supported",
                received=(model.nq, model.nv),
                expected="nq == nv",
            )
        for jid in range(1, model.njoints):
            if model.parents[jid] != jid - 1 or model.joints[jid].nq != 1:
                raise RobotModelError(
                    f"joint '{model.names[jid]}' breaks the serial chain (parent "
                    f"'{model.names[model.parents[jid]]}', nq={model.joints[jid].nq})",
                    received=model.names[jid],
                    expected="a serial chain of 1-DoF joints",
                )
        parent = self._model.frames[self._flange_id].parentJoint
        if parent != model.njoints - 1:
            raise RobotModelError(
                f"frame '{self.flange_frame}' is attached to joint {parent}, not the last joint",
                received=parent,
                expected=model.njoints - 1,
            )

    def _limits_from_model(self, acceleration: Any) -> JointLimits:
        model = self._model
        lower = np.array(model.lowerPositionLimit, dtype=np.float64)
        upper = np.array(model.upperPositionLimit, dtype=np.float64)
        velocity = np.array(model.velocityLimit, dtype=np.float64)
        missing = [
            model.names[i + 1]
            for i in range(self.dof)
            if not (np.isfinite(lower[i]) and np.isfinite(upper[i]) and upper[i] > lower[i])
            or not (np.isfinite(velocity[i]) and velocity[i] > 0)
        ]
        if missing:
            raise RobotModelError(
                f"joints without position or velocity limits: {', '.join(missing)}; "
                "give limits explicitly",
                received=missing,
                expected="finite limits for every joint",
            )
        acc = (
            5.0 * velocity
            if acceleration is None
            else as_vector(acceleration, self.dof, "acceleration")
        )
        return JointLimits(lower, upper, velocity, acc)

    def _export_chain(self) -> KinematicChain:
        model = self._model
        n = self.dof
        placements = np.zeros((n, 4, 4))
        axes = np.zeros((n, 3))
        types = np.zeros(n, dtype=np.int64)
        for i in range(n):
            joint = model.joints[i + 1]
            short = joint.shortname()
            placements[i] = model.jointPlacements[i + 1].homogeneous
            if short.startswith("JointModelR") and short[-1] in _AXES and len(short) == 12:
                axes[i] = _AXES[short[-1]]
                types[i] = JOINT_REVOLUTE
            elif short.startswith("JointModelP") and short[-1] in _AXES and len(short) == 12:
                axes[i] = _AXES[short[-1]]
                types[i] = JOINT_PRISMATIC
            elif short == "JointModelRevoluteUnaligned":
                axes[i] = np.asarray(joint.extract().axis).reshape(3)
                types[i] = JOINT_REVOLUTE
            elif short == "JointModelPrismaticUnaligned":
                axes[i] = np.asarray(joint.extract().axis).reshape(3)
                types[i] = JOINT_PRISMATIC
            else:
                raise RobotModelError(
                    f"joint '{model.names[i + 1]}' of type {short} is not supported",
                    received=short,
                    expected="revolute or prismatic joints",
                )
        frame = model.frames[self._flange_id]
        tip = frame.placement.homogeneous @ self.camera_in_flange
        for arr in (placements, axes, types, tip):
            arr.setflags(write=False)
        return KinematicChain(placements, axes, types, tip)
