"""Robots by name or URDF: chain extraction, joint types, limits, kernel agreement, errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from visway import _kernels
from visway.errors import RobotModelError, ScenarioError
from visway.geometry import rpy_deg, transform_from
from visway.io.scenario import parse_scenario
from visway.kinematics.models import (
    CONTINUOUS_LIMITS,
    KNOWN_ROBOTS,
    ROBOT_NAMES,
    arm_model,
    frame_id,
    read_urdf,
    robot_urdf,
)
from visway.kinematics.robot import Robot

pytest.importorskip("example_robot_data")

MOUNT = transform_from(rpy_deg(5, -8, 30), [0.02, 0.05, 0.04])

# A tree with every joint kind visway handles: continuous, unaligned revolute, prismatic,
# fixed joints between them, and a side branch (a finger) off the path to the tip.
MIXED_URDF = """<?xml version="1.0"?>
<robot name="mixed">
  <link name="base"/><link name="l1"/><link name="l1b"/><link name="l2"/><link name="l3"/>
  <link name="l4"/><link name="l5"/><link name="tool"/><link name="finger"/>
  <joint name="j1" type="continuous"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.3" rpy="0 0 0.2"/><axis xyz="0 0 1"/>
    <limit effort="10" velocity="2.0"/></joint>
  <joint name="fixed_a" type="fixed"><parent link="l1"/><child link="l1b"/>
    <origin xyz="0.05 0 0.1" rpy="0.3 0 0"/></joint>
  <joint name="j2" type="revolute"><parent link="l1b"/><child link="l2"/>
    <origin xyz="0 0.1 0.2" rpy="0 0.4 0"/><axis xyz="0.6 0.8 0"/>
    <limit lower="-2" upper="2" effort="10" velocity="1.5"/></joint>
  <joint name="j3" type="prismatic"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.2 0 0" rpy="0 0 0.5"/><axis xyz="1 0 0"/>
    <limit lower="-0.1" upper="0.3" effort="10" velocity="0.5"/></joint>
  <joint name="finger_joint" type="prismatic"><parent link="l2"/><child link="finger"/>
    <origin xyz="0 0.05 0"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="1" velocity="0.1"/></joint>
  <joint name="j4" type="revolute"><parent link="l3"/><child link="l4"/>
    <origin xyz="0.1 0 0.05" rpy="0.1 0.2 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="10" velocity="2.5"/></joint>
  <joint name="j5" type="continuous"><parent link="l4"/><child link="l5"/>
    <origin xyz="0 0 0.15"/><axis xyz="0 0.6 0.8"/><limit effort="10" velocity="3"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="l5"/><child link="tool"/>
    <origin xyz="0 0 0.07" rpy="0 0 1.0"/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def mixed_urdf(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("urdf") / "mixed.urdf"
    path.write_text(MIXED_URDF)
    return path


@pytest.fixture(scope="module")
def ur5() -> Robot:
    return Robot.from_name("ur5", camera_in_flange=MOUNT)


@pytest.fixture(scope="module")
def panda() -> Robot:
    return Robot.from_name("panda", camera_in_flange=MOUNT)


# ----------------------------------------------------------------------------- loading
def test_known_robots_load_with_their_arm_joints() -> None:
    dofs = {"ur5": 6, "ur10": 6, "ur3": 6, "panda": 7, "kinova": 6, "z1": 6, "xarm7": 7}
    for name, dof in dofs.items():
        robot = Robot.from_name(name)
        assert robot.dof == dof, name
        assert robot.name == name
        assert robot.flange_frame == KNOWN_ROBOTS[name].tip_frame
        assert robot.urdf_path == robot_urdf(name).resolve()
        assert robot.model.nq == robot.model.nv == dof
        assert not robot.has_closed_form_ik
    assert list(ROBOT_NAMES) == sorted(KNOWN_ROBOTS)


def test_ur3_is_the_ur3_not_the_ur5() -> None:
    # example-robot-data's own table maps "ur3" to the UR5 loader.
    assert robot_urdf("ur3").name == "ur3_robot.urdf"
    reach_ur3 = np.linalg.norm(Robot.from_name("ur3").flange_pose(np.zeros(6))[:3, 3])
    reach_ur5 = np.linalg.norm(Robot.from_name("ur5").flange_pose(np.zeros(6))[:3, 3])
    assert reach_ur3 < reach_ur5


def test_panda_fingers_are_locked_and_their_frames_kept(panda: Robot) -> None:
    names = [panda.model.names[j] for j in range(1, panda.model.njoints)]
    assert names == [f"panda_joint{i}" for i in range(1, 8)]
    assert panda.model.existFrame("panda_leftfinger")
    full = read_urdf(robot_urdf("panda"))
    fid = frame_id(full, "panda_link8")
    q = np.random.default_rng(0).uniform(panda.limits.lower, panda.limits.upper)
    data = full.createData()
    pin.framesForwardKinematics(full, data, np.concatenate([q, [0.01, 0.02]]))
    np.testing.assert_allclose(panda.flange_pose(q), data.oMf[fid].homogeneous, atol=1e-14)


def test_continuous_joints_become_angles_with_pi_limits() -> None:
    kinova = Robot.from_name("kinova")
    full = read_urdf(robot_urdf("kinova"))
    assert full.nq == 9 and kinova.dof == 6
    continuous = [0, 3, 5]
    np.testing.assert_allclose(kinova.limits.lower[continuous], CONTINUOUS_LIMITS[0])
    np.testing.assert_allclose(kinova.limits.upper[continuous], CONTINUOUS_LIMITS[1])
    wide = Robot.from_name("kinova", lower=np.full(6, -6.0), upper=np.full(6, 6.0))
    np.testing.assert_allclose(wide.limits.upper, 6.0)


def test_urdf_robot_keeps_the_a465_untouched(a465: Robot) -> None:
    assert arm_model(a465.model, "flange") is a465.model
    assert a465.has_closed_form_ik


def test_mixed_chain_extraction(mixed_urdf: Path) -> None:
    robot = Robot.from_urdf(mixed_urdf, "tool", MOUNT)
    assert robot.dof == 5
    assert robot.chain.joint_types.tolist() == [0, 0, 1, 0, 0]
    np.testing.assert_allclose(robot.limits.lower, [-np.pi, -2, -0.1, -2.5, -np.pi])
    np.testing.assert_allclose(robot.limits.velocity, [2.0, 1.5, 0.5, 2.5, 3.0])
    np.testing.assert_allclose(robot.limits.acceleration, 5.0 * robot.limits.velocity)


# ----------------------------------------------------------------------------- kernels
def _original_q(full: pin.Model, arm: pin.Model, q: np.ndarray) -> np.ndarray:
    """The configuration of the full model (cos/sin for continuous joints) for arm angles."""
    out = pin.neutral(full)
    for j in range(1, arm.njoints):
        joint = full.joints[full.getJointId(arm.names[j])]
        if joint.nq == 2:
            out[joint.idx_q : joint.idx_q + 2] = [np.cos(q[j - 1]), np.sin(q[j - 1])]
        else:
            out[joint.idx_q] = q[j - 1]
    return out


def _kernel_agrees(robot: Robot, count: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    lo = np.maximum(robot.limits.lower, -2 * np.pi)
    hi = np.minimum(robot.limits.upper, 2 * np.pi)
    q = rng.uniform(lo, hi, (count, robot.dof))
    c = robot.chain.kernel_chain()
    poses = _kernels.camera_poses(c, q)
    worst_pose = worst_jac = 0.0
    for k in range(count):
        worst_pose = max(worst_pose, float(np.abs(poses[k] - robot.camera_pose(q[k])).max()))
        jac = _kernels.camera_jacobian(c, q[k])
        worst_jac = max(worst_jac, float(np.abs(jac - robot.camera_jacobian(q[k])).max()))
    assert worst_pose < 1e-12
    assert worst_jac < 1e-12


@pytest.mark.parametrize("name", ["ur5", "panda", "a465"])
def test_kernel_matches_pinocchio_at_1000_joint_vectors(name: str) -> None:
    robot = Robot.a465(MOUNT) if name == "a465" else Robot.from_name(name, camera_in_flange=MOUNT)
    _kernel_agrees(robot, 1000, seed=len(name))


def test_kernel_matches_the_original_model_on_every_joint_kind(mixed_urdf: Path) -> None:
    robot = Robot.from_urdf(mixed_urdf, "tool", MOUNT)
    _kernel_agrees(robot, 300, seed=3)
    full = read_urdf(mixed_urdf)
    data = full.createData()
    fid = frame_id(full, "tool")
    for q in np.random.default_rng(4).uniform(robot.limits.lower, robot.limits.upper, (100, 5)):
        pin.framesForwardKinematics(full, data, _original_q(full, robot.model, q))
        np.testing.assert_allclose(robot.flange_pose(q), data.oMf[fid].homogeneous, atol=1e-13)


# ----------------------------------------------------------------------------- errors
def test_unknown_name_lists_the_known_robots() -> None:
    with pytest.raises(RobotModelError, match=r"known robots: .*panda.*ur5") as info:
        Robot.from_name("ur7")
    assert info.value.expected == list(ROBOT_NAMES)


def test_missing_tip_frame_lists_the_frames() -> None:
    with pytest.raises(RobotModelError, match=r"frames: .*tool0") as info:
        Robot.from_name("ur5", "tool9")
    assert "wrist_3_link" in info.value.expected


def test_urdf_that_does_not_parse(tmp_path: Path) -> None:
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'>")
    with pytest.raises(RobotModelError, match="does not parse"):
        Robot.from_urdf(bad, "a")


def test_chain_that_is_not_serial(tmp_path: Path) -> None:
    urdf = MIXED_URDF.replace('name="j3" type="prismatic"', 'name="j3" type="floating"')
    path = tmp_path / "floating.urdf"
    path.write_text(urdf)
    with pytest.raises(RobotModelError, match="not serial: joint 'j3'"):
        Robot.from_urdf(path, "tool")
    # the branch that avoids the floating joint is a fine chain
    assert Robot.from_urdf(path, "finger").dof == 3


def test_frame_fixed_to_the_base(mixed_urdf: Path) -> None:
    with pytest.raises(RobotModelError, match="fixed to the base"):
        Robot.from_urdf(mixed_urdf, "base")


def test_missing_limits_name_the_joints() -> None:
    with pytest.raises(RobotModelError, match=r"joint1 \(velocity\).*give limits") as info:
        Robot.from_name("bravo7_no_ee")
    assert len(info.value.received) == 3
    robot = Robot.from_name("bravo7_no_ee", velocity=np.full(6, 0.5))
    np.testing.assert_allclose(robot.limits.velocity, 0.5)


def test_with_camera_keeps_settings(ur5: Robot) -> None:
    other = ur5.with_camera(np.eye(4))
    assert other.numeric_ik is ur5.numeric_ik
    assert other.dof == 6 and other.name == "ur5"
    np.testing.assert_allclose(other.camera_pose(np.zeros(6)), other.flange_pose(np.zeros(6)))


# ----------------------------------------------------------------------------- scenarios
def _document(robot: dict[str, object]) -> dict[str, object]:
    return {
        "robot": robot,
        "camera": {"preset": "xc_hr70", "focal_length_mm": 8.0},
        "target": {
            "object_in_camera_initial": {"translation_m": [0, 0, 0.5]},
            "object_in_camera_desired": {"translation_m": [0, 0, 0.6]},
            "boxes": [{"size_m": [0.1, 0.1, 0.1]}],
        },
    }


UR5_Q0 = [0, -95, 80, -75, -90, 0]


def test_scenario_names_a_robot() -> None:
    task = parse_scenario(_document({"name": "ur5", "initial_joints_deg": UR5_Q0})).task
    assert task.robot.name == "ur5" and task.robot.flange_frame == "tool0"
    np.testing.assert_allclose(task.q_initial, np.radians(UR5_Q0))


def test_scenario_limits_override_the_model() -> None:
    limits = {"lower_deg": [-180] * 6, "upper_deg": [180] * 6, "velocity_deg_s": [90] * 6}
    doc = _document({"name": "ur5", "initial_joints_deg": UR5_Q0, "limits": limits})
    robot = parse_scenario(doc).task.robot
    np.testing.assert_allclose(robot.limits.upper, np.pi)
    np.testing.assert_allclose(robot.limits.velocity, np.pi / 2)
    np.testing.assert_allclose(robot.limits.acceleration, 5 * np.pi / 2)


@pytest.mark.parametrize(
    ("robot", "key", "text"),
    [
        ({"name": "ur7"}, "robot.name", "not one of .*did you mean 'ur5'"),
        ({"name": "ur5", "builtin": "crs_a465"}, "robot.name", "exactly one of"),
        ({"name": "ur5", "flange_frame": "nope"}, "robot.name", "frames: "),
        ({"name": "bravo7_no_ee"}, "robot.name", "give limits"),
        ({"name": "ur5", "limits": {"lower_deg": [0, 1]}}, "robot.limits.lower_deg", "6 numbers"),
        ({"name": "ur5", "limits": {"upper": [0] * 6}}, "robot.limits", "upper"),
    ],
)
def test_scenario_robot_errors(robot: dict[str, object], key: str, text: str) -> None:
    robot.setdefault("initial_joints_deg", UR5_Q0)
    with pytest.raises(ScenarioError, match=text) as info:
        parse_scenario(_document(robot))
    assert info.value.key.startswith(key)
