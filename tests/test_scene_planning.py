"""Obstacles in planning: the fast checker vs its twin, every stage, files, bad input."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from visway.errors import (
    CameraInObstacleError,
    MeshFileError,
    NoVisiblePlanError,
    ObstacleError,
    ObstacleTargetError,
    ScenarioError,
    StartInCollisionError,
    TargetNotVisibleError,
    UnreachablePoseError,
    VisWayError,
)
from visway.io.plan_check import check_plan
from visway.io.plan_file import load_plan_file, write_plan
from visway.io.scenario import load_scenario, parse_scenario
from visway.kinematics.collision import self_collision_pairs
from visway.kinematics.robot import Robot, load_robot
from visway.planning.options import PlannerOptions
from visway.planning.planner import plan
from visway.planning.selection import evaluate_candidates
from visway.planning.verify import verify_motion
from visway.testing import random_task
from visway.vision.obstacles import (
    BoxObstacle,
    CylinderObstacle,
    MeshObstacle,
    Scene,
    SphereObstacle,
)
from visway.vision.scene import FREE
from visway.vision.scene_reference import ReferenceScene

A465 = Robot.a465()
DIRECT = PlannerOptions(strategies=("direct",))


def _at(xyz) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, 3] = xyz
    return pose


def _random_obstacles(rng: np.random.Generator, task, count: int) -> list:
    """Obstacles scattered around the segment from the start camera to the object."""
    camera = task.robot.camera_pose(task.q_initial)[:3, 3]
    obj = task.pose_chain().object_in_base[:3, 3]
    out = []
    for _ in range(count):
        where = camera + rng.uniform(0.1, 0.9) * (obj - camera) + rng.normal(0, 0.15, 3)
        kind = rng.integers(3)
        if kind == 0:
            out.append(BoxObstacle(rng.uniform(0.02, 0.12, 3), _at(where)))
        elif kind == 1:
            out.append(SphereObstacle(rng.uniform(0.01, 0.06), _at(where)))
        else:
            out.append(
                CylinderObstacle(rng.uniform(0.01, 0.05), rng.uniform(0.05, 0.3), _at(where))
            )
    return out


def _task(rng: np.random.Generator, robot: Robot, interpolations: list[str]):
    """A random task (retried until ``random_task`` draws a valid one)."""
    for _ in range(50):
        try:
            return random_task(rng, robot, interpolations)
        except VisWayError:
            continue
    raise AssertionError("no random task")


def _with_scene(task, obstacles, **kw):
    """The task in a cell, or None when the cell is refused (camera or target inside)."""
    try:
        return replace(task, scene=Scene(tuple(obstacles), **kw))
    except (
        CameraInObstacleError,
        ObstacleTargetError,
        StartInCollisionError,
        TargetNotVisibleError,
    ):
        return None


@pytest.mark.parametrize("safety", [0.0, 0.005])  # 0: through the broad phase
@pytest.mark.parametrize("name", ["crs_a465", "ur5"])
def test_checker_agrees_with_the_plain_twin(name, safety) -> None:
    robot = A465 if name == "crs_a465" else load_robot("ur5")
    rng = np.random.default_rng(3)
    task = _task(rng, robot, ["joint_linear"])
    low = min(
        task.robot.camera_pose(task.q_initial)[2, 3], task.checker().points_in_base[:, 2].min()
    )
    for _attempt in range(20):
        obstacles = _random_obstacles(rng, task, 6)
        scene_task = _with_scene(task, obstacles, floor_z_m=min(low - 0.05, -0.01), safety_m=safety)
        if scene_task is not None:
            break
    assert scene_task is not None
    fast = scene_task.scene_checker()
    twin = scene_task.reference_scene()
    lim = robot.limits
    q = rng.uniform(lim.lower, lim.upper, size=(300, robot.dof))
    near = task.q_initial + rng.normal(0, 0.3, size=(300, robot.dof))
    q = np.vstack([q, np.clip(near, lim.lower, lim.upper)])
    a, b = fast.status(q), twin.status(q)
    assert np.array_equal(a, b)
    assert len(set(a.tolist())) == 3  # free, occluded and colliding samples all occur


def test_ur5_self_collision_pairs_skip_srdf_and_adjacent_links() -> None:
    from visway.kinematics.collision import geometry_links, robot_geometry

    robot = load_robot("ur5")
    geometry = robot_geometry(robot)
    links = geometry_links(robot, geometry)
    pairs = {frozenset((links[i], links[j])) for i, j in self_collision_pairs(robot, geometry)}
    assert frozenset(("forearm_link", "wrist_1_link")) not in pairs  # adjacent
    assert frozenset(("forearm_link", "wrist_3_link")) not in pairs  # SRDF
    assert frozenset(("base_link", "forearm_link")) in pairs


def test_a465_collision_geometry_and_paper_starts_are_free() -> None:
    for name in ("paper_experiment_1", "paper_experiment_2"):
        task = load_scenario(name).task
        scene_task = replace(task, scene=Scene(floor_z_m=0.0))
        assert scene_task.scene_checker().status(task.q_initial)[0] == FREE
        assert len(scene_task.scene_checker().world.geometry.collisionPairs) > 10


def test_experiment_3_takes_the_other_candidate(tmp_path) -> None:
    scenario = load_scenario("paper_experiment_3")
    first = plan(load_scenario("paper_experiment_1").task)
    result = plan(scenario.task, scenario.planner)
    assert result.chosen_index != first.chosen_index
    assert result.candidates[first.chosen_index].verdict == "occluded"
    out = write_plan(tmp_path / "plan.json", result, scenario.task)
    raw = json.loads(out.read_text())
    assert raw["scene"]["obstacles"][0]["kind"] == "sphere"
    assert check_plan(load_plan_file(out)).passed
    # the same file with experiment 1's choice is refused by the check
    raw["waypoints"] = first.waypoints.tolist()
    raw["samples"] = {"t": first.trajectory.t.tolist(), "q": first.trajectory.q.tolist()}
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(raw))
    check = check_plan(load_plan_file(bad))
    assert not check.passed and check.verification.occluded_samples > 0


def _visible_sets(big):
    """Visible candidate indices without the cell, with its first obstacle, with all."""
    small = replace(big, scene=Scene(big.scene.obstacles[:1], floor_z_m=big.scene.floor_z_m))
    out = []
    for t in (replace(big, scene=None), small, big):
        sols = t.robot.ik_solutions(t.pose_chain().flange_in_base_desired)
        cands, _ = evaluate_candidates(
            t.q_initial, sols, t.robot.limits, t.interpolator(), t.checker(), t.camera.fps
        )
        out.append({c.index for c in cands if c.visible})
    return out


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000))
def test_adding_an_obstacle_only_removes_candidates(seed) -> None:
    big = _cell_task(seed)
    if big is None or len(big.scene.obstacles) < 2:
        return
    free, one, both = _visible_sets(big)
    assert both <= one <= free


@pytest.mark.slow
def test_obstacles_do_remove_candidates() -> None:
    """The metamorphic test is not vacuous: over fixed seeds obstacles remove candidates."""
    removed = compared = 0
    for seed in range(80):
        big = _cell_task(seed)
        if big is None or len(big.scene.obstacles) < 2:
            continue
        free, one, both = _visible_sets(big)
        assert both <= one <= free
        compared += 1
        removed += len(free - both)
    assert compared >= 5 and removed >= 2, (compared, removed)


def _shape(rng: np.random.Generator, where: np.ndarray):
    kind = rng.integers(3)
    if kind == 0:
        return BoxObstacle(rng.uniform(0.02, 0.08, 3), _at(where))
    if kind == 1:
        return SphereObstacle(rng.uniform(0.01, 0.04), _at(where))
    return CylinderObstacle(rng.uniform(0.01, 0.03), rng.uniform(0.05, 0.2), _at(where))


def _cell_task(seed: int):
    """A random task with a visible direct motion, in a cell of up to 2 obstacles placed near
    the sight lines halfway along that motion (so that they matter); None if there is none.
    """
    rng = np.random.default_rng(seed)
    task = _task(rng, A465, ["joint_linear", "lspb"])
    try:
        sols = task.robot.ik_solutions(task.pose_chain().flange_in_base_desired)
    except UnreachablePoseError:
        return None
    cands, trajs = evaluate_candidates(
        task.q_initial, sols, A465.limits, task.interpolator(), task.checker(), task.camera.fps
    )
    visible = [c for c in cands if c.visible]
    if not visible:
        return None
    traj = trajs[visible[0].index]
    camera = task.checker().camera_poses(traj.q[traj.q.shape[0] // 2])[0, :3, 3]
    points = task.checker().points_in_base
    floor = min(0.0, points[:, 2].min(), A465.camera_pose(task.q_initial)[2, 3]) - 0.05
    obstacles: list = []
    for _ in range(20):
        if len(obstacles) == 2:
            break
        where = camera + rng.uniform(0.2, 0.8) * (points.mean(0) - camera) + rng.normal(0, 0.08, 3)
        shape = _shape(rng, where)
        if _with_scene(task, [*obstacles, shape], floor_z_m=floor) is not None:
            obstacles.append(shape)
    return _with_scene(task, obstacles, floor_z_m=floor)


def _free_at_10x(scene_task, result, factor: float = 10.0) -> None:
    twin = ReferenceScene(A465, scene_task.target, result.object_in_base, scene_task.scene)
    check = verify_motion(
        A465,
        scene_task.camera,
        scene_task.checker().points_in_base,
        scene_task.interpolator(),
        result.waypoints,
        factor,
        twin,
    )
    assert check.passed and check.occluded_samples == check.colliding_samples == 0


OPTIONS = PlannerOptions(strategies=("direct", "sampling"), time_budget_s=1.0)


@pytest.mark.slow
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000))
def test_visible_plans_are_free_at_10x_under_the_reference(seed) -> None:
    scene_task = _cell_task(seed)
    if scene_task is None:
        return
    try:
        result = plan(scene_task, OPTIONS)
    except NoVisiblePlanError:
        return
    assert result.visible
    _free_at_10x(scene_task, result)


@pytest.mark.slow
def test_obstacles_matter_on_random_tasks() -> None:
    """The property above is not vacuous: over fixed seeds plans are made, obstacles block
    candidates, and every plan is free at 10x."""
    planned = blocked = proven = 0
    for seed in range(80):
        scene_task = _cell_task(seed)
        if scene_task is None:
            continue
        try:
            result = plan(scene_task, OPTIONS)
        except NoVisiblePlanError as exc:
            cands = exc.partial if isinstance(exc.partial, tuple) else exc.partial["candidates"]
            blocked += sum(c.verdict in ("occluded", "collides") for c in cands)
            continue
        planned += 1
        blocked += sum(c.verdict in ("occluded", "collides") for c in result.candidates)
        _free_at_10x(scene_task, result)
        assert result.scene_clearance is not None
        if result.scene_clearance.proven:  # then free at 100x as well
            proven += 1
            _free_at_10x(scene_task, result, 100.0)
    assert planned >= 3 and blocked >= 3 and proven >= 1, (planned, blocked, proven)


def test_bad_obstacles(tmp_path) -> None:
    with pytest.raises(ObstacleError, match="positive"):
        BoxObstacle([0.1, 0.0, 0.1])
    with pytest.raises(ObstacleError, match="positive"):
        SphereObstacle(-1.0)
    with pytest.raises(ObstacleError, match="positive"):
        CylinderObstacle(0.1, float("nan"))
    with pytest.raises(MeshFileError, match="not found"):
        MeshObstacle(tmp_path / "missing.stl")
    (tmp_path / "bad.obj").write_text("v 0 0 0\nv 1 0 0\nf 1 2 9\n")
    with pytest.raises(MeshFileError, match="line 3"):
        MeshObstacle(tmp_path / "bad.obj")
    (tmp_path / "bad.stl").write_bytes(b"\xff\xfe not an stl")
    with pytest.raises(MeshFileError, match="STL"):
        MeshObstacle(tmp_path / "bad.stl")
    (tmp_path / "ok.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\n")
    with pytest.raises(ObstacleError, match="scale"):
        MeshObstacle(tmp_path / "ok.obj", [1.0, 0.0, 1.0])
    task = load_scenario("paper_experiment_1").task
    camera = task.robot.camera_pose(task.q_initial)[:3, 3]
    with pytest.raises(CameraInObstacleError, match="optical centre"):
        replace(task, scene=Scene((SphereObstacle(0.02, _at(camera)),)))
    obj = task.pose_chain().object_in_base[:3, 3]
    with pytest.raises(ObstacleTargetError, match="target box 0"):
        replace(task, scene=Scene((BoxObstacle([0.05] * 3, _at(obj + np.array([0.1, 0, 0]))),)))
    with pytest.raises(ObstacleTargetError, match="floor"):
        replace(task, scene=Scene(floor_z_m=obj[2]))
    column = _at([0.0, 0.0, 0.2])  # around the A465's first link
    with pytest.raises(StartInCollisionError, match="collides at the start"):
        replace(task, scene=Scene((CylinderObstacle(0.2, 0.1, column),)))
    between = _at(camera + 0.5 * (obj - camera))
    with pytest.raises(TargetNotVisibleError, match="occluded in the initial view"):
        replace(task, scene=Scene((SphereObstacle(0.05, between),)))


def _document(extra: dict) -> dict:
    import tomllib
    from importlib import resources

    text = resources.files("visway.data").joinpath("paper_experiment_1.toml").read_text()
    return {**tomllib.loads(text), **extra}


def test_scenario_obstacles_and_their_errors(tmp_path) -> None:
    (tmp_path / "part.obj").write_text(
        "v 0 0 0\nv 100 0 0\nv 0 100 0\nv 0 0 100\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n"
    )
    obstacles = [
        {
            "kind": "box",
            "size_m": [0.1, 0.1, 0.1],
            "obstacle_in_base": {"translation_m": [0.0, 0.6, 0.3]},
        },
        {
            "kind": "mesh",
            "file": "part.obj",
            "scale": 0.001,
            "obstacle_in_base": {"translation_m": [0.0, -0.6, 0.3]},
        },
    ]
    doc = _document({"obstacles": obstacles, "scene": {"floor_z_m": 0.0, "safety_m": 0.01}})
    scenario = parse_scenario(doc, tmp_path)
    scene = scenario.task.scene
    assert scene is not None and scene.safety_m == 0.01 and len(scene.obstacles) == 2
    assert isinstance(scene.obstacles[1], MeshObstacle)
    np.testing.assert_allclose(scene.obstacles[1].vertices.max(axis=0), [0.1, 0.1, 0.1])
    bad = [{**obstacles[0], "size_m": [0.1, -0.1, 0.1]}]
    with pytest.raises(ObstacleError, match=r"obstacles\[0\]"):
        parse_scenario(_document({"obstacles": bad}), tmp_path)
    with pytest.raises(ScenarioError, match="radius_m"):
        parse_scenario(_document({"obstacles": [{"kind": "sphere"}]}), tmp_path)
    with pytest.raises(ScenarioError, match="unknown key"):
        parse_scenario(_document({"scene": {"floor": 0.0}}), tmp_path)
    with pytest.raises(MeshFileError):
        parse_scenario(_document({"obstacles": [{"kind": "mesh", "file": "nope.stl"}]}), tmp_path)


def test_preview_draws_the_obstacles_and_sight_lines(tmp_path) -> None:
    import base64
    import re

    import umsgpack

    from visway.preview import static_preview
    from visway.preview._sightlines import blocked_per_frame

    scenario = load_scenario("paper_experiment_3")
    path = write_plan(tmp_path / "plan.json", plan(scenario.task, scenario.planner), scenario.task)
    html, drawn = static_preview(path)
    blobs = re.findall(r'handle_command_bytearray\(b64\("([A-Za-z0-9+/=]+)"\)\)', html)
    commands = [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]
    objects = {c["path"] for c in commands if c["type"] == "set_object"}
    assert {"/meshcat/obstacles/0", "/meshcat/obstacles/floor"} <= objects
    assert {"/meshcat/sight/free/v0", "/meshcat/sight/blocked/v7"} <= objects
    assert drawn.first_blocked_frame is None  # a visible plan: every line free
    # experiment 1's motion in this cell: blocked from some frame on, as the re-check says
    first = plan(load_scenario("paper_experiment_1").task)
    raw = json.loads(path.read_text())
    raw["waypoints"] = first.waypoints.tolist()
    raw["samples"] = {"t": first.trajectory.t.tolist(), "q": first.trajectory.q.tolist()}
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(raw))
    blocked = blocked_per_frame(load_plan_file(bad))
    assert blocked is not None and blocked.any()
    _, drawn = static_preview(bad)
    assert drawn.first_blocked_frame == int(np.flatnonzero(blocked.any(axis=1))[0])
    from visway.preview import save_figures

    files = save_figures(bad, tmp_path / "figures")  # occluded samples crossed out
    assert files["image_trajectories"].stat().st_size > 0


def test_benchmark_cell_has_ten_boxes_and_a_5000_triangle_mesh(tmp_path) -> None:
    from benchmarks.scene import MESH_TRIANGLES, cluttered, sphere_stl

    stl = sphere_stl(tmp_path / "sphere.stl")
    assert MeshObstacle(stl).triangles.shape[0] == MESH_TRIANGLES
    task = cluttered(load_scenario("paper_experiment_1").task, stl)
    kinds = [o.kind for o in task.scene.obstacles]
    assert kinds.count("box") == 10 and kinds.count("mesh") == 1


def test_an_obstacle_seen_only_between_frames_is_caught() -> None:
    """A 3 mm ball on a sight line half-way between two frames of experiment 1's choice."""
    from visway.planning.selection import simulate_segment

    task = load_scenario("paper_experiment_1").task
    sols = task.robot.ik_solutions(task.pose_chain().flange_in_base_desired)
    waypoints = np.stack([task.q_initial, sols[6]])
    fine = simulate_segment(task.interpolator(), waypoints, A465.limits, 300.0)  # 10x
    camera = task.checker().camera_poses(fine.q[15:16])[0, :3, 3]  # between frames 1 and 2
    vertex = task.checker().points_in_base[0]
    cell = replace(task, scene=Scene((SphereObstacle(0.003, _at((camera + vertex) / 2)),)))
    frames = simulate_segment(task.interpolator(), waypoints, A465.limits, 30.0)
    assert np.all(cell.checker().margins(frames.q) >= 0)  # every frame sees the target
    result = plan(cell, DIRECT)
    assert result.chosen_index == 2
    assert result.candidates[6].verdict == "occluded"
    # caught by the proof's checked points when one lands in the shadow, else by the re-check
    # at 10x (whose sample 15 is the ball's instant); either way between two frames
    detail = result.candidates[6].detail
    assert "occluded between frames" in detail or "occluded samples" in detail


def test_a_task_in_a_cell_pickles() -> None:
    """Tasks travel to worker processes: the checkers are rebuilt, not pickled."""
    import pickle

    task = load_scenario("paper_experiment_3").task
    task.checker()
    copy = pickle.loads(pickle.dumps(task))
    assert copy.scene is not None and len(copy.scene.obstacles) == 1
    assert plan(copy, DIRECT).chosen_index == plan(task, DIRECT).chosen_index


def test_virtual_ibvs_ends_where_its_path_is_occluded() -> None:
    from visway.testing import make_task

    task = make_task()
    free = plan(task, PlannerOptions(strategies=("direct", "ibvs")))
    assert free.ibvs is not None
    path = np.asarray(free.ibvs.path)
    cam = task.robot.camera_pose(path[path.shape[0] // 2])
    obj = task.pose_chain().object_in_base[:3, 3]
    pose = np.eye(4)
    pose[:3, 3] = cam[:3, 3] + 0.3 * (obj - cam[:3, 3])  # on the sight lines mid-path
    blocked = replace(task, scene=Scene(obstacles=(SphereObstacle(0.03, pose),)))
    with pytest.raises(NoVisiblePlanError) as info:
        plan(blocked, PlannerOptions(strategies=("direct", "ibvs")))
    assert info.value.reason == "ibvs_occluded"
    assert "virtual IBVS path occluded at path point" in str(info.value)
    # the later strategies still look for a way around it, and whatever they return is free
    try:
        result = plan(blocked)
    except NoVisiblePlanError:
        return
    _, codes = blocked.checker().status(result.trajectory.q)
    assert np.all(codes == FREE)


def test_face_samples_see_an_obstacle_that_hides_only_a_faces_middle() -> None:
    from visway.errors import TargetNotVisibleError
    from visway.vision.scene import SceneChecker
    from visway.vision.scene_geometry import face_points

    task = load_scenario("paper_experiment_1").task
    obj = task.pose_chain().object_in_base
    box = task.target.boxes[0]
    camera = task.robot.camera_pose(task.q_initial)[:3, 3]
    centres, normals = face_points(obj @ box.center_in_object, box.size, 1)
    front = int(np.argmax(np.einsum("ij,ij->i", normals, camera - centres)))
    pose = np.eye(4)
    pose[:3, 3] = camera + 0.5 * (centres[front] - camera)  # halfway to the front face's centre
    ball = SphereObstacle(0.004, pose)
    assert replace(task, scene=Scene(obstacles=(ball,))).checker() is not None  # vertices free
    _, start = replace(task, scene=Scene(obstacles=(ball,))).checker().status(task.q_initial[None])
    assert start[0] == FREE
    with pytest.raises(TargetNotVisibleError):
        replace(task, scene=Scene(obstacles=(ball,), face_samples=1))
    # the fast checker and the plain twin agree with face samples, sample by sample
    scene = Scene(obstacles=(ball,), face_samples=3)
    fast = SceneChecker(task.robot, task.target, obj, scene)
    twin = ReferenceScene(task.robot, task.target, obj, scene)
    rng = np.random.default_rng(4)
    q = task.q_initial + rng.normal(0.0, 0.05, (40, task.robot.dof))
    codes = fast.status(q)
    np.testing.assert_array_equal(codes, twin.status(q))
    assert (codes != FREE).any() and (codes == FREE).any()  # both verdicts occur


def test_face_samples_are_validated_read_and_recorded() -> None:
    from visway.errors import ObstacleError
    from visway.io.obstacle_fields import scene_from_record, scene_record

    for bad in (-1, 17, 1.5, True):
        with pytest.raises(ObstacleError, match="face_samples"):
            Scene(face_samples=bad)  # type: ignore[arg-type]
    again = scene_from_record(json.loads(json.dumps(scene_record(Scene(face_samples=2)))))
    assert again is not None and again.face_samples == 2
    text = load_scenario("paper_experiment_3").task
    assert text.scene is not None and text.scene.face_samples == 0
