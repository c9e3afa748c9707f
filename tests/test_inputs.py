"""Bad input gets a specific VisWayError with what was received and what was expected."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from visway import (
    Box,
    Camera,
    ConfigurationError,
    InvalidInputError,
    InvalidRotationError,
    JointLimitError,
    RobotModelError,
    ShapeError,
    Target,
    TargetNotVisibleError,
    VisWayError,
    xc_hr70,
)
from visway.geometry import as_transform
from visway.kinematics.robot import Robot
from visway.planning.ibvs import IbvsOptions
from visway.planning.planner import PlannerOptions
from visway.planning.task import Task
from visway.planning.waypoints import WaypointOptions


def test_error_root_and_payload() -> None:
    with pytest.raises(InvalidRotationError) as info:
        as_transform(np.diag([1.0, 1.0, 2.0, 1.0]), "pose")
    assert isinstance(info.value, VisWayError)
    assert info.value.expected is not None and info.value.received is not None
    assert "pose" in str(info.value)


@pytest.mark.parametrize(
    ("value", "error"),
    [
        (np.eye(3), ShapeError),
        (np.full((4, 4), np.nan), InvalidInputError),
        (np.diag([1.0, 1.0, -1.0, 1.0]), InvalidRotationError),  # reflection
        (np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1.0]]), InvalidInputError),
        ("pose", InvalidInputError),
    ],
)
def test_transform_validation(value: object, error: type[Exception]) -> None:
    with pytest.raises(error):
        as_transform(value, "x")


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-1e3, 1e3), min_size=9, max_size=9))
def test_random_matrices_are_rejected_or_repaired_to_rotations(values: list[float]) -> None:
    mat = np.eye(4)
    mat[:3, :3] = np.reshape(values, (3, 3))
    try:
        out = as_transform(mat, "x")
    except InvalidRotationError:
        return
    np.testing.assert_allclose(out[:3, :3].T @ out[:3, :3], np.eye(3), atol=1e-9)


def test_camera_validation() -> None:
    with pytest.raises(ConfigurationError, match="margin_px"):
        xc_hr70(8.0, margin_px=400.0)  # more than half of 768
    with pytest.raises(InvalidInputError):
        Camera(1024, 768, -1.0, 1.0, 512, 384)
    with pytest.raises(InvalidInputError):
        Camera(0, 768, 1.0, 1.0, 0, 384)
    with pytest.raises(ConfigurationError):
        Camera(100, 100, 50.0, 50.0, 500.0, 50.0)
    with pytest.raises(InvalidInputError):
        xc_hr70(float("nan"))


def test_camera_preset_and_fov() -> None:
    cam = xc_hr70(8.0)
    assert (cam.width, cam.height, cam.fps) == (1024, 768, 30.0)
    assert cam.fx == pytest.approx(8e-3 / 4.65e-6)
    longer = cam.scaled_focal(1.5)
    assert longer.horizontal_fov_rad / cam.horizontal_fov_rad == pytest.approx(0.677, abs=1e-3)


def test_box_validation() -> None:
    with pytest.raises(InvalidInputError, match="> 0"):
        Box(np.array([0.2, -0.1, 0.2]))
    with pytest.raises(ShapeError):
        Box(np.array([0.2, 0.2]))
    with pytest.raises(InvalidInputError):
        Target(())
    target = Target((Box.cube(0.2), Box.cube(0.1)))
    assert target.vertices_in_object().shape == (16, 3)


def test_task_validation(hand_task: Task) -> None:
    with pytest.raises(JointLimitError, match="joint 2"):
        replace(hand_task, q_initial=np.radians([0, 120, 0, 0, 0, 0]))
    with pytest.raises(ShapeError):
        replace(hand_task, q_initial=np.zeros(5))
    with pytest.raises(InvalidInputError):
        replace(hand_task, q_initial=np.array([0, 0, np.nan, 0, 0, 0]))
    behind = hand_task.object_in_camera_desired.copy()
    behind[2, 3] = -behind[2, 3]
    with pytest.raises(TargetNotVisibleError, match="desired"):
        replace(hand_task, object_in_camera_desired=behind)
    off = hand_task.object_in_camera_initial.copy()
    off[0, 3] += 0.5
    with pytest.raises(TargetNotVisibleError, match="initial"):
        replace(hand_task, object_in_camera_initial=off)
    with pytest.raises(InvalidInputError, match="lspb"):
        replace(hand_task, interpolation="lspd")


def test_option_validation() -> None:
    with pytest.raises(InvalidInputError):
        IbvsOptions(gain=0.0)
    with pytest.raises(InvalidInputError):
        IbvsOptions(damping_max=-1.0)
    with pytest.raises(InvalidInputError):
        IbvsOptions(max_iterations=0)
    with pytest.raises(InvalidInputError):
        WaypointOptions(rule="middle")
    with pytest.raises(InvalidInputError):
        PlannerOptions(verify_factor=0.5)


def test_robot_model_errors(tmp_path) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(RobotModelError, match="not found"):
        Robot.from_urdf(tmp_path / "missing.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'>")
    with pytest.raises(RobotModelError):
        Robot.from_urdf(bad)
    with pytest.raises(RobotModelError, match="flange"):
        Robot.from_urdf(Robot.a465().urdf_path, "tool0")  # type: ignore[arg-type]


def test_task_rejects_wrong_types(hand_task: Task) -> None:
    with pytest.raises(InvalidInputError, match="Camera"):
        replace(hand_task, camera={"fx": 1000})
    with pytest.raises(InvalidInputError, match="Target"):
        replace(hand_task, target=Box.cube(0.2))


@pytest.mark.parametrize("value", ["fast", None, True, float("inf"), -1.0])
def test_non_numbers_in_options_are_typed(value: object) -> None:
    with pytest.raises(InvalidInputError):
        IbvsOptions(gain=value)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError):
        Camera(1024, 768, value, 1000.0, 512, 384)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError):
        WaypointOptions(snap_tolerance_rad=value)  # type: ignore[arg-type]
