"""Settings of the constrained virtual IBVS (:mod:`visway.planning.constrained_ibvs`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from visway._checks import integer_at_least, number_in_range, positive_number
from visway.errors import InvalidInputError

__all__ = ["ConstrainedIbvsOptions"]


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
        pose_weight: Weight of the pose term (its residual in m and rad) at zero image
            error; 0 turns it off and restores the paper's convergence test.
        pose_blend_px: The pose term fades in linearly below this RMS pixel error [px].
    """

    gain: float = 2.0
    dt: float = 0.01
    max_iterations: int = 5000
    tol_px: float = 0.05
    tol_position_m: float = 1e-3
    tol_rotation_rad: float = 1e-3
    stall_window: int = 200
    stall_ratio: float = 0.999
    diverge_ratio: float = 10.0
    joint_influence_rad: float = 0.2
    joint_safety_rad: float = 1e-3
    joint_damper: float = 0.1
    image_influence_px: float = 30.0
    image_safety_px: float = 2.0
    image_damper: float = 0.1
    max_joint_step_rad: float = 0.05
    regularisation: float = 1e-4
    pose_weight: float = 1.0
    pose_blend_px: float = 1.0

    def __post_init__(self) -> None:
        for name, high, unit, zero_ok in _RANGES:
            label = f"constrained IBVS {name}"
            value = number_in_range(getattr(self, name), 0.0, high, label, unit)
            if not zero_ok:
                positive_number(value, label)
            object.__setattr__(self, name, value)
        for name in ("max_iterations", "stall_window"):
            integer_at_least(getattr(self, name), 1, f"constrained IBVS {name}")
        for kind, unit in (("joint", "rad"), ("image", "px")):
            far = getattr(self, f"{kind}_influence_{unit}")
            near = getattr(self, f"{kind}_safety_{unit}")
            if not far > near:
                raise InvalidInputError(
                    f"constrained IBVS {kind} influence ({far:g} {unit}) must exceed its "
                    f"safety distance ({near:g} {unit})",
                    received={"influence": far, "safety": near},
                    expected="influence > safety",
                )


#: Float settings: name, largest plausible value, unit, whether 0 is allowed (else > 0).
_RANGES = (
    ("gain", 1e6, "1/s", False),
    ("dt", 10.0, "s", False),
    ("tol_px", 1e4, "px", False),
    ("tol_position_m", 10.0, "m", False),
    ("tol_rotation_rad", math.pi, "rad", False),
    ("stall_ratio", 1e3, "", False),
    ("diverge_ratio", 1e6, "", False),
    ("joint_influence_rad", 2 * math.pi, "rad", False),
    ("joint_safety_rad", math.pi, "rad", True),
    ("joint_damper", 1.0, "", False),
    ("image_influence_px", 1e4, "px", False),
    ("image_safety_px", 1e4, "px", True),
    ("image_damper", 1.0, "", False),
    ("max_joint_step_rad", math.pi, "rad", False),
    ("regularisation", 1e6, "1/rad^2", False),
    ("pose_weight", 1e6, "", True),
    ("pose_blend_px", 1e4, "px", False),
)
