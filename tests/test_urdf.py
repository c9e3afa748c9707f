"""The URDF is the DH table: Pinocchio's flange equals direct DH FK everywhere."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

from visway.kinematics.dh import A465_DH, dh_forward
from visway.kinematics.robot import A465_URDF, Robot

ROOT = Path(__file__).resolve().parents[1]


def test_flange_matches_dh_at_1000_random_joint_vectors() -> None:
    model = pin.buildModelFromUrdf(str(ROOT / "urdf" / "crs_a465.urdf"))
    data = model.createData()
    fid = model.getFrameId("flange")
    rng = np.random.default_rng(0)
    worst = 0.0
    for q in rng.uniform(-np.pi, np.pi, (1000, 6)):
        pin.framesForwardKinematics(model, data, q)
        worst = max(worst, float(np.abs(data.oMf[fid].homogeneous - dh_forward(A465_DH, q)).max()))
    assert worst < 1e-9


def test_zero_pose_points_straight_up() -> None:
    flange = Robot.a465().flange_pose(np.zeros(6))
    np.testing.assert_allclose(flange[:3, 3], [0.0, 0.0, 1.0414], atol=1e-12)
    np.testing.assert_allclose(flange[:3, :3], np.eye(3), atol=1e-12)


def test_limits_match_reference_table() -> None:
    robot = Robot.a465()
    np.testing.assert_allclose(np.degrees(robot.limits.upper), [175, 90, 110, 180, 105, 180])
    np.testing.assert_allclose(np.degrees(robot.limits.lower), [-175, -90, -110, -180, -105, -180])
    np.testing.assert_allclose(np.degrees(robot.limits.velocity), [180, 180, 180, 171, 173, 171])
    np.testing.assert_allclose(np.degrees(robot.limits.acceleration), [720] * 3 + [1430] * 3)


def test_committed_urdf_is_what_the_generator_writes() -> None:
    spec = importlib.util.spec_from_file_location("make_urdf", ROOT / "scripts" / "make_urdf.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["make_urdf"] = module
    spec.loader.exec_module(module)
    assert module.build() == (ROOT / "urdf" / "crs_a465.urdf").read_text()
    assert A465_URDF.read_text() == (ROOT / "urdf" / "crs_a465.urdf").read_text()


def test_urdf_has_visuals_for_every_link() -> None:
    model = pin.buildModelFromUrdf(str(A465_URDF))
    geom = pin.buildGeomFromUrdf(model, str(A465_URDF), pin.GeometryType.VISUAL)
    parents = {model.frames[g.parentFrame].name for g in geom.geometryObjects}
    for name in ["base_link", *(f"link{i}" for i in range(1, 7))]:
        assert name in parents
