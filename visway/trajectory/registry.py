"""Interpolators by name: :data:`INTERPOLATION_NAMES` and :func:`make_interpolator`."""

from __future__ import annotations

import difflib
from collections.abc import Sequence

from visway.errors import InvalidInputError
from visway.trajectory.base import Interpolator, PiecewiseInterpolator
from visway.trajectory.cartesian import CartesianKinematics, CartesianLinearInterpolator
from visway.trajectory.hermite import HermiteInterpolator
from visway.trajectory.joint_linear import JointLinearInterpolator
from visway.trajectory.joint_sequential import JointSequentialInterpolator
from visway.trajectory.lspb import LSPBInterpolator
from visway.trajectory.quintic import QuinticInterpolator

__all__ = ["INTERPOLATION_NAMES", "make_interpolator"]

_JOINT_SPACE: dict[str, type[PiecewiseInterpolator]] = {
    JointLinearInterpolator.name: JointLinearInterpolator,
    JointSequentialInterpolator.name: JointSequentialInterpolator,
    LSPBInterpolator.name: LSPBInterpolator,
    QuinticInterpolator.name: QuinticInterpolator,
    HermiteInterpolator.name: HermiteInterpolator,
}

#: Names accepted by :func:`make_interpolator`, sorted.
INTERPOLATION_NAMES: tuple[str, ...] = tuple(
    sorted([*_JOINT_SPACE, CartesianLinearInterpolator.name])
)


def make_interpolator(
    name: str,
    kinematics: CartesianKinematics | None = None,
    joint_order: Sequence[int] | None = None,
) -> Interpolator:
    """Build an interpolator (with default options) by its registry name.

    Args:
        name: One of :data:`INTERPOLATION_NAMES`.
        kinematics: Required for ``"cartesian_linear"``, ignored otherwise.
        joint_order: For ``"joint_sequential"``: the order in which the joints move
            (0-based, a permutation of ``0..n-1``); default ``0, 1, ..., n-1``.

    Returns:
        The interpolator.

    Raises:
        InvalidInputError: Unknown name (the message suggests the closest valid one), or
            ``"cartesian_linear"`` without ``kinematics``, or a ``joint_order`` for another
            interpolation than ``"joint_sequential"`` (or not a permutation).
    """
    if not isinstance(name, str) or name not in INTERPOLATION_NAMES:
        guess = difflib.get_close_matches(str(name), INTERPOLATION_NAMES, n=1)
        hint = f" Did you mean '{guess[0]}'?" if guess else ""
        raise InvalidInputError(
            f"unknown interpolation {name!r}; valid names: {', '.join(INTERPOLATION_NAMES)}."
            + hint,
            received=name,
            expected=INTERPOLATION_NAMES,
        )
    if joint_order is not None:
        if name != JointSequentialInterpolator.name:
            raise InvalidInputError(
                f"a joint order applies to 'joint_sequential' only, not to {name!r}",
                received=list(joint_order),
                expected="no joint_order",
            )
        return JointSequentialInterpolator(joint_order)
    if name == CartesianLinearInterpolator.name:
        if kinematics is None:
            raise InvalidInputError(
                "interpolation 'cartesian_linear' needs kinematics (an object with "
                "flange_pose(q) and ik_solutions(flange_in_base))",
                received=None,
                expected="CartesianKinematics",
            )
        return CartesianLinearInterpolator(kinematics)
    return _JOINT_SPACE[name]()
