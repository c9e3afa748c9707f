"""Every kernel agrees with its plain Pinocchio/NumPy twin; Jacobians match finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from visway import _kernels
from visway.geometry import rpy_deg, transform_from
from visway.kinematics.robot import Robot
from visway.planning.ibvs import IbvsOptions, dls_inverse, ibvs_reference_step, interaction_matrix
from visway.vision.camera import Camera, xc_hr70
from visway.vision.reference import reference_margins, reference_projection
from visway.vision.target import Box, Target
from visway.vision.visibility import VisibilityChecker

ROBOT = Robot.a465(transform_from(rpy_deg(5, -8, 30), [0.02, 0.05, 0.04]))
angles = st.lists(st.floats(-3.0, 3.0), min_size=6, max_size=6)


def _checker(q_view: np.ndarray, camera: Camera, distance: float = 0.6) -> VisibilityChecker:
    object_in_camera = transform_from(rpy_deg(10, 20, 30), [0.02, -0.01, distance])
    target = Target(
        (
            Box.cube(0.2),
            Box(np.array([0.05, 0.1, 0.3]), transform_from(rpy_deg(0, 0, 45), [0.1, 0, 0])),
        )
    )
    return VisibilityChecker(ROBOT, camera, target, ROBOT.camera_pose(q_view) @ object_in_camera)


@settings(max_examples=40, deadline=None)
@given(q_view=angles, spread=st.floats(0.0, 0.5), seed=st.integers(0, 2**31))
def test_margins_match_reference(q_view: list[float], spread: float, seed: int) -> None:
    camera = xc_hr70(6.0, margin_px=12.0)
    checker = _checker(np.array(q_view), camera)
    rng = np.random.default_rng(seed)
    q = np.array(q_view) + rng.normal(0.0, spread + 1e-9, (50, 6))
    fast = checker.margins(q)
    slow = reference_margins(ROBOT, camera, checker.points_in_base, q)
    finite = np.isfinite(slow)
    assert np.array_equal(np.isfinite(fast), finite)
    # 1e-9 px, relative 1e-12 for far-off-image projections (|margin| up to ~1e4 px)
    np.testing.assert_allclose(fast[finite], slow[finite], rtol=1e-12, atol=1e-9)
    np.testing.assert_array_equal(fast[~finite], slow[~finite])


@settings(max_examples=25, deadline=None)
@given(q_view=angles)
def test_projection_and_poses_match_reference(q_view: list[float]) -> None:
    camera = xc_hr70(8.0)
    checker = _checker(np.array(q_view), camera)
    q = np.array(q_view) + np.random.default_rng(1).normal(0, 0.2, (20, 6))
    pixels, depth = checker.project(q)
    ref_pixels, ref_depth = reference_projection(ROBOT, camera, checker.points_in_base, q)
    np.testing.assert_allclose(depth, ref_depth, atol=1e-12)
    np.testing.assert_allclose(pixels, ref_pixels, rtol=1e-9, atol=1e-9)
    poses = checker.camera_poses(q)
    for k in range(q.shape[0]):
        np.testing.assert_allclose(poses[k], ROBOT.camera_pose(q[k]), atol=1e-12)


def test_batch_equals_single() -> None:
    camera = xc_hr70(6.0)
    q_view = np.radians([0, 30, 60, 0, 90, 0])
    checker = _checker(q_view, camera)
    q = q_view + np.random.default_rng(2).normal(0, 0.1, (4, 30, 6))
    batch = checker.margins_batch(q)
    for b in range(4):
        np.testing.assert_array_equal(batch[b], checker.margins(q[b]))


def test_visibility_kernels_take_the_namedtuples_or_their_fields() -> None:
    camera = xc_hr70(6.0)
    q_view = np.radians([0, 30, 60, 0, 90, 0])
    checker = _checker(q_view, camera)
    q = q_view + np.random.default_rng(3).normal(0, 0.3, (300, 6))
    chain, cam = ROBOT.chain.kernel_chain(), camera.kernel_intrinsics()
    assert type(checker._chain) is tuple and type(checker._intrinsics) is tuple  # the fast form
    points = checker.points_in_base
    np.testing.assert_array_equal(_kernels.margins_along(chain, q, points, cam), checker.margins(q))
    for named, plain in zip(
        _kernels.project_along(chain, q, points, cam), checker.project(q), strict=True
    ):
        np.testing.assert_array_equal(named, plain)
    np.testing.assert_array_equal(_kernels.camera_poses(chain, q), checker.camera_poses(q))


@settings(max_examples=30, deadline=None)
@given(q=angles)
def test_camera_jacobian_matches_pinocchio_and_finite_differences(q: list[float]) -> None:
    qv = np.array(q)
    jac = _kernels.camera_jacobian(ROBOT.chain.kernel_chain(), qv)
    np.testing.assert_allclose(jac, ROBOT.camera_jacobian(qv), atol=1e-12)
    # finite differences of the camera pose: local twist = log6(T^-1 T(q + h e_i)) / h
    h = 1e-6
    pose = pin.SE3(ROBOT.camera_pose(qv))
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = h
        plus = pin.SE3(ROBOT.camera_pose(qv + dq))
        minus = pin.SE3(ROBOT.camera_pose(qv - dq))
        twist = pin.log6(pose.inverse() * plus).vector - pin.log6(pose.inverse() * minus).vector
        np.testing.assert_allclose(jac[:, i], twist / (2 * h), atol=1e-7)


@settings(max_examples=20, deadline=None)
@given(q_view=angles)
def test_interaction_matrix_times_jacobian_matches_image_motion(q_view: list[float]) -> None:
    """d(x, y)/dq = L(x, y, Z) J_camera(q): checks eq. (12), its sign convention and J."""
    camera = xc_hr70(8.0)
    qv = np.array(q_view)
    checker = _checker(qv, camera)
    point = checker.points_in_base[3]

    def xy(q: np.ndarray) -> np.ndarray:
        cam = ROBOT.camera_pose(q)
        p = cam[:3, :3].T @ (point - cam[:3, 3])
        return np.array([p[0] / p[2], p[1] / p[2]]), p[2]

    (x, y), depth = xy(qv)
    predicted = interaction_matrix(x, y, depth) @ ROBOT.camera_jacobian(qv)
    h = 1e-6
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = h
        numeric = (xy(qv + dq)[0] - xy(qv - dq)[0]) / (2 * h)
        np.testing.assert_allclose(predicted[:, i], numeric, atol=1e-6)


@settings(max_examples=40, deadline=None)
@given(q=angles, use_dls=st.booleans())
def test_dls_inverse_kernel_matches_numpy(q: list[float], use_dls: bool) -> None:
    jac = ROBOT.camera_jacobian(np.array(q))
    fast, s_fast = _kernels.dls_inverse(jac, 0.3, 0.1, use_dls)
    slow, s_slow = dls_inverse(jac, 0.3, 0.1, use_dls)
    np.testing.assert_allclose(fast, slow, atol=1e-8)
    assert abs(s_fast - s_slow) < 1e-12


def test_dls_damping_is_zero_away_from_singularities_and_bounded_at_them() -> None:
    jac = ROBOT.camera_jacobian(np.radians([10, 20, 30, 40, 50, 60]))
    inv, s_min = dls_inverse(jac, 1e-3, 0.1)
    assert s_min > 1e-3
    np.testing.assert_allclose(inv, np.linalg.pinv(jac), atol=1e-9)
    singular = ROBOT.camera_jacobian(np.radians([10, 20, 30, 40, 0.0, 60]))  # q5 = 0
    damped, s_min = dls_inverse(singular, 0.05, 0.1)
    assert s_min < 1e-9
    assert np.linalg.norm(damped, 2) <= 1.0 / (2 * 0.1) + 1e-9  # max of s/(s^2+mu^2)


@pytest.mark.parametrize(
    ("q0_deg", "epsilon", "damping_max"),
    [
        ([0, 30, 60, 0, 90, 0], 0.05, 0.05),  # away from singularities: no damping
        ([0, 30, 60, 0, 1, 0], 0.05, 0.05),  # q5 = 1 deg: damped (s_min < epsilon)
        ([0, 30, 60, 0, 90, 0], 5.0, 0.3),  # damping forced on everywhere
    ],
)
def test_ibvs_kernel_step_matches_reference_step(
    q0_deg: list[float], epsilon: float, damping_max: float
) -> None:
    camera = xc_hr70(6.0)
    q0 = np.radians(q0_deg)
    checker = _checker(q0, camera)
    desired = transform_from(rpy_deg(15, -10, 30), [0.0, 0.0, 0.7])
    target_xy = (
        checker.target.vertices_in(desired)[:, :2] / checker.target.vertices_in(desired)[:, 2:3]
    )
    opts = IbvsOptions(max_iterations=1, epsilon=epsilon, damping_max=damping_max)
    _, s_min = dls_inverse(ROBOT.camera_jacobian(q0), 1.0, 1.0)
    assert (s_min < epsilon) == (q0_deg[4] == 1 or epsilon > 1)  # the damped branch is hit
    cam_des = ROBOT.camera_pose(q0)
    params = _kernels.IbvsParams(
        ROBOT.limits.lower,
        ROBOT.limits.upper,
        opts.gain,
        opts.dt,
        2,
        opts.epsilon,
        opts.damping_max,
        True,
        opts.tol_px,
        opts.tol_position_m,
        opts.tol_rotation_rad,
        50,
        0.999,
        10.0,
    )
    goal = _kernels.IbvsGoal(
        checker.points_in_base, target_xy, cam_des[:3, :3].copy(), cam_des[:3, 3].copy()
    )
    path, *_ = _kernels.ibvs_run(
        ROBOT.chain.kernel_chain(),
        _kernels.Intrinsics(camera.fx, camera.fy, camera.cx, camera.cy, 1024.0, 768.0, 0.0, 0.01),
        params,
        goal,
        q0,
    )
    expected = ibvs_reference_step(ROBOT, checker.points_in_base, target_xy, q0, opts)
    np.testing.assert_allclose(path[1], expected, atol=1e-10)


_DURATION_VALUES = st.one_of(
    st.floats(-10.0, 10.0, allow_nan=False),
    st.sampled_from([0.0, -0.0, np.inf, -np.inf, np.nan, 1e308, -1e308]),
)


@settings(max_examples=300, deadline=None)
@given(
    rows=st.integers(1, 6),
    dof=st.integers(1, 7),
    values=st.lists(_DURATION_VALUES, min_size=42, max_size=42),
    speeds=st.lists(st.floats(1e-3, 10.0), min_size=7, max_size=7),
)
def test_joint_linear_durations_kernel_matches_numpy(
    rows: int, dof: int, values: list[float], speeds: list[float]
) -> None:
    """The kernel times every segment as the NumPy twin does, NaN and infinities included."""
    from visway.kinematics.limits import JointLimits
    from visway.trajectory.joint_linear import (
        joint_linear_durations,
        joint_linear_durations_reference,
    )

    wp = np.array(values[: rows * dof]).reshape(rows, dof)
    limits = JointLimits(
        lower=np.full(dof, -np.pi),
        upper=np.full(dof, np.pi),
        velocity=speeds[:dof],
        acceleration=np.ones(dof),
    )
    with np.errstate(invalid="ignore", over="ignore"):
        want = joint_linear_durations_reference(wp, limits)
    got = joint_linear_durations(wp, limits)
    assert got.shape == want.shape == (rows - 1,)
    np.testing.assert_array_equal(got, want)  # NaN where NaN
    if rows > 1 and np.isfinite(wp).all():
        assert not np.isnan(got).any()


@pytest.mark.parametrize("shape", [(3,), (2, 5), (2, 7), (2, 3, 6)])
def test_joint_linear_durations_rejects_a_wrong_shape(shape: tuple[int, ...]) -> None:
    """The kernel reads every joint of every row: a shape that does not match is an error."""
    from visway.errors import ShapeError
    from visway.trajectory.joint_linear import joint_linear_durations

    limits = Robot.a465().limits
    with pytest.raises(ShapeError) as err:
        joint_linear_durations(np.zeros(shape), limits)
    assert err.value.received == shape
