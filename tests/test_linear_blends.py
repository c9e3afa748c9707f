"""Blended corners of linear moves: no pose inside a certified flange region loses the target."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from curves import bezier, triangle_curve
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from program_readers import READERS

from visway.errors import BlendTooLargeError, InterpolationError
from visway.geometry import inverse, rotation_angle, slerp_rotation
from visway.io.export import export_program
from visway.io.plan_check import check_plan
from visway.io.plan_file import load_plan_file, write_plan
from visway.kinematics.robot import Robot
from visway.planning import plan
from visway.planning.linear_blends import (
    ABB_ORIENTATION_ZONES,
    branch_tracker,
    certify_flange_triangle,
    certify_linear_corners,
    linear_region,
)
from visway.preview import static_preview
from visway.preview._corners import corner_clouds
from visway.testing import make_task, random_corner_checker
from visway.trajectory.cartesian import CartesianLinearInterpolator
from visway.trajectory.profiles import ControllerProfile
from visway.vision.margin_bound import ReferenceBounds
from visway.vision.reference import border_margins
from visway.vision.visibility import VisibilityChecker

PROFILES = {
    "ur": ControllerProfile("ur", blend=0.02),
    "abb": ControllerProfile("abb", blend=20),
    "kuka": ControllerProfile("kuka", blend=20),
}


@pytest.fixture(scope="module")
def linear() -> dict:
    """``make_task`` with linear moves (3 waypoints), planned for three blending profiles."""
    base = make_task(interpolation="cartesian_linear")
    out = {}
    for name, profile in PROFILES.items():
        task = replace(base, controller=profile)
        out[name] = (task, plan(task))
    return out


def _quaternion(rotation: np.ndarray) -> np.ndarray:
    return np.asarray(pin.Quaternion(rotation).coeffs(), dtype=np.float64)  # x, y, z, w


def _rotation(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q / np.linalg.norm(q)
    return np.asarray(pin.Quaternion(w, x, y, z).toRotationMatrix())


def _in_ball(center: np.ndarray, radius: float, direction: list[float], share: float):
    axis = np.asarray(direction) + 1e-9
    return center @ pin.exp3(axis / np.linalg.norm(axis) * radius * share)


def _pose_margins(checker: VisibilityChecker, poses: np.ndarray) -> np.ndarray:
    """The margin (K,) [px] of flange poses (K, 4, 4): projection only, no joints."""
    points = checker.points_in_base
    pixels, depth = [], []
    for pose in poses:
        cam = pose @ checker.robot.camera_in_flange
        pts = (inverse(cam) @ np.c_[points, np.ones(len(points))].T).T[:, :3]
        pixels.append(checker.camera.project(pts))
        depth.append(pts[:, 2])
    return border_margins(checker.camera, np.array(pixels), np.array(depth))


def _random_curve(corner, rotation: np.ndarray, inner, turns) -> np.ndarray:
    """Flange poses (K, 4, 4): a Bezier of positions from the entry through random points of
    the triangle to the exit, and a quaternion Bezier (normalised) of random orientations of
    the ball."""
    region = corner.flange_region
    s = np.linspace(0.0, 1.0, 300)
    positions = triangle_curve(region, inner, s.shape[0])
    rho = corner.orientation_radius_rad
    q_w = _quaternion(rotation)
    quats = []
    for direction, share in turns:
        q = _quaternion(_in_ball(rotation, rho, direction, share))
        quats.append(q if q @ q_w >= 0 else -q)  # the waypoint's hemisphere
    orientations = bezier(np.array(quats), s)
    poses = np.repeat(np.eye(4)[None], s.shape[0], axis=0)
    for k in range(s.shape[0]):
        poses[k, :3, :3] = _rotation(orientations[k])
        poses[k, :3, 3] = positions[k]
        # the normalised combination stays in the ball (the module's convexity argument)
        assert rotation_angle(rotation.T @ poses[k, :3, :3]) <= rho + 1e-9
    return poses


_TURNS = st.lists(
    st.tuples(st.lists(st.floats(-1, 1), min_size=3, max_size=3), st.floats(0, 1)),
    min_size=2,
    max_size=4,
)
_INNER = st.lists(st.lists(st.floats(0, 1), min_size=3, max_size=3), min_size=1, max_size=3)


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(controller=st.sampled_from(sorted(PROFILES)), inner=_INNER, turns=_TURNS)
def test_random_curves_inside_certified_linear_corners_never_lose_the_target(
    linear: dict, controller: str, inner: list, turns: list
) -> None:
    task, result = linear[controller]
    (corner,) = result.corners
    assert corner.blended and corner.space == "flange"
    rotation = task.robot.flange_pose(result.waypoints[1])[:3, :3]
    poses = _random_curve(corner, rotation, inner, turns)
    margins = _pose_margins(task.checker(), poses)
    assert np.min(margins) >= corner.min_margin_px - 1e-9 >= -1e-9


def test_the_region_is_the_blend_distance_along_the_lines(linear: dict) -> None:
    for name, (task, result) in linear.items():
        (corner,) = result.corners
        poses = [task.robot.flange_pose(q) for q in result.waypoints]
        p = np.array([pose[:3, 3] for pose in poses])
        length = np.linalg.norm(np.diff(p, axis=0), axis=1)
        np.testing.assert_allclose(corner.flange_region[1], p[1], atol=1e-12)
        for end, share, line in ((0, corner.fraction_in, 0), (2, corner.fraction_out, 1)):
            np.testing.assert_allclose(
                np.linalg.norm(corner.flange_region[end] - p[1]), corner.distance_m, atol=1e-12
            )
            assert share == pytest.approx(corner.distance_m / length[line], abs=1e-12)
            assert 0 < share <= 0.5
        # the recorded joints are the path's own at the entry and exit
        for end in (0, 2):
            fk = task.robot.flange_pose(corner.region[end])[:3, 3]
            np.testing.assert_allclose(fk, corner.flange_region[end], atol=1e-7)
        size = corner.certified
        if name == "ur":
            assert corner.distance_m == pytest.approx(size)
        elif name == "abb":
            assert corner.distance_m == pytest.approx(size / 1000.0)
            _, ori_deg = ABB_ORIENTATION_ZONES[int(size)]
            assert corner.orientation_radius_rad >= math.radians(ori_deg) - 1e-12
        else:  # kuka: % of half the shorter line
            assert corner.distance_m == pytest.approx(size / 100 * 0.5 * length.min())
        if name != "abb":  # orientation over the same share of the lines as the position
            theta = [rotation_angle(poses[1][:3, :3].T @ poses[j][:3, :3]) for j in (0, 2)]
            expected = max(corner.fraction_in * theta[0], corner.fraction_out * theta[1])
            assert corner.orientation_radius_rad == pytest.approx(expected, abs=1e-12)


def test_kernel_and_plain_twin_certify_linear_corners_alike(linear: dict) -> None:
    task, result = linear["abb"]
    (corner,) = result.corners
    poses = tuple(task.robot.flange_pose(q) for q in result.waypoints)
    region = linear_region(task.controller, poses, corner.certified)
    track = branch_tracker(task.interpolator(), task.robot)
    points = task.target.vertices_in(result.object_in_base)
    for bounds in (task.checker(), ReferenceBounds(task.robot, task.camera, points)):
        proof = certify_flange_triangle(bounds, track, region, corner.region[0])
        assert proof.certified
        assert proof.min_margin_px == pytest.approx(corner.min_margin_px, abs=1e-6)


def test_a_larger_ball_or_blend_that_loses_the_target_is_shrunk(linear: dict) -> None:
    for _, result in linear.values():
        (corner,) = result.corners
        assert corner.note.startswith("shrunk from") and corner.certified < corner.requested


def test_a_blend_beyond_half_a_line_is_a_typed_error() -> None:
    task = replace(
        make_task(interpolation="cartesian_linear"), controller=ControllerProfile("ur", blend=0.3)
    )
    with pytest.raises(BlendTooLargeError) as info:
        plan(task)
    assert info.value.received["blend_radius_m"] == 0.3
    assert info.value.expected == "at most 0.5 of each neighbouring segment"


def test_visway_check_re_proves_linear_corners_and_refuses_a_changed_region(
    linear: dict, tmp_path: Path
) -> None:
    task, result = linear["kuka"]
    path = write_plan(tmp_path / "plan.json", result, task)
    checked = check_plan(load_plan_file(path), 10.0)
    (corner,) = result.corners
    assert checked.passed and checked.corners_hold
    assert checked.corners[0][1] == pytest.approx(corner.min_margin_px, abs=1e-6)
    raw = json.loads(path.read_text())
    for key, change in (
        ("orientation_radius_rad", lambda v: v * 0.5),
        ("flange_region_m", lambda v: (np.asarray(v) * 0.999).tolist()),
        ("min_margin_px", lambda v: v + 1.0),
    ):
        tampered = json.loads(json.dumps(raw))
        c = tampered["controller"]["corners"][0]
        c[key] = change(c[key])
        bad = tmp_path / f"bad_{key}.json"
        bad.write_text(json.dumps(tampered))
        again = check_plan(load_plan_file(bad), 10.0)
        assert not again.corners_hold and not again.passed


def test_programs_carry_the_certified_linear_blends(linear: dict, tmp_path: Path) -> None:
    expected = {"ur": "r=0.010000", "abb": ", z10, tool0", "kuka": " C_DIS ; move 1"}
    for name, (task, result) in linear.items():
        path = write_plan(tmp_path / f"{name}.json", result, task)
        text = export_program(load_plan_file(path), name)
        assert expected[name] in text
        moves = READERS[name](text)
        (corner,) = result.corners
        blends = [b for _, _, b in moves]
        size = corner.distance_m * 1000.0 if name == "kuka" else corner.certified
        assert blends == pytest.approx([0.0, size, 0.0], abs=1e-6)
        assert [k for k, _, _ in moves] == ["joint", "linear", "linear"]
    # FANUC: L ... CNTn where a corner of that size is certified
    task, result = linear["ur"]
    raw = json.loads(write_plan(tmp_path / "f.json", result, task).read_text())
    raw["controller"].update(name="fanuc", blend=50, blend_parameter="cnt")
    raw["controller"]["corners"][0]["certified"] = 50.0
    fanuc = tmp_path / "fanuc.json"
    fanuc.write_text(json.dumps(raw))
    moves = READERS["fanuc"](export_program(load_plan_file(fanuc), "fanuc"))
    assert [b for _, _, b in moves] == [0.0, 50.0, 0.0]


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), share=st.floats(0.05, 0.45))
def test_property_random_linear_corners_hold_on_random_curves(seed: int, share: float) -> None:
    rng = np.random.default_rng(seed)
    robot = Robot.a465()
    checker, wp = random_corner_checker(rng, robot)
    if not checker.margin_at(wp[1]) >= 0:
        return
    interp = CartesianLinearInterpolator(robot)
    p = np.array([robot.flange_pose(q)[:3, 3] for q in wp])
    radius = share * float(np.linalg.norm(np.diff(p, axis=0), axis=1).min())
    profile = ControllerProfile("ur", blend=round(radius, 4)).resolved(robot.limits)
    if profile.blend <= 0:
        return
    try:
        (corner,) = certify_linear_corners(profile, robot, checker, wp, interp)
    except InterpolationError:  # the random lines are not trackable: no corner to test
        return
    if not corner.blended:
        assert corner.note.startswith("stop point")
        return
    rotation = robot.flange_pose(wp[1])[:3, :3]
    for _ in range(3):
        inner = rng.uniform(0, 1, (2, 3)).tolist()
        turns = [(rng.uniform(-1, 1, 3).tolist(), rng.uniform(0, 1)) for _ in range(3)]
        poses = _random_curve(corner, rotation, inner, turns)
        margins = _pose_margins(checker, poses)
        assert np.min(margins) >= corner.min_margin_px - 1e-9 >= -1e-9
    # the lines' own orientations near the waypoint are inside the ball
    for other, share_ in ((wp[0], corner.fraction_in), (wp[2], corner.fraction_out)):
        turned = slerp_rotation(rotation, robot.flange_pose(other)[:3, :3], share_)
        assert rotation_angle(rotation.T @ turned) <= corner.orientation_radius_rad + 1e-9


def test_the_preview_draws_the_linear_corner_as_camera_positions(
    linear: dict, tmp_path: Path
) -> None:
    import base64
    import re

    import umsgpack

    task, result = linear["ur"]
    path = write_plan(tmp_path / "plan.json", result, task)
    (corner,) = result.corners
    (cloud,) = corner_clouds(load_plan_file(path))
    flange = task.robot.flange_pose(result.waypoints[1])
    for position in corner.flange_region:  # the triangle's corners, at the waypoint's turn
        pose = flange.copy()
        pose[:3, 3] = position
        camera = (pose @ task.robot.camera_in_flange)[:3, 3]
        assert np.min(np.linalg.norm(cloud - camera, axis=1)) < 1e-12
    html, _ = static_preview(path)
    blobs = re.findall(r'handle_command_bytearray\(b64\("([A-Za-z0-9+/=]+)"\)\)', html)
    commands = [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]
    drawn = [c for c in commands if c["type"] == "set_object" and "/corners/" in c["path"]]
    assert len(drawn) == 1
