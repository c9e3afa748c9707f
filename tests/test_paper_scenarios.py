"""The built-in paper scenarios reproduce Sections IV.D and V.E of the paper.

The scenarios were found by ``scripts/find_paper_scenario.py`` (see
``docs/scenario-search.md``); these tests pin the properties the paper reports.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from visway.errors import NoVisiblePlanError
from visway.io.scenario import load_scenario
from visway.planning.planner import PlannerOptions, plan
from visway.planning.task import Task, view_margin

#: Smallest margin [px] the visible candidates of experiment 1 must keep (robustness).
VISIBLE_MARGIN_PX = 3.0
#: Margin [px] the views of experiment 2 keep inside the smaller image.
VIEW_MARGIN_2_PX = 20.0


@pytest.fixture(scope="module")
def exp1():
    return load_scenario("paper_experiment_1")


@pytest.fixture(scope="module")
def exp2():
    return load_scenario("paper_experiment_2")


def _candidates_without_waypoints(task: Task):
    try:
        return plan(task, PlannerOptions(use_waypoints=False)).candidates
    except NoVisiblePlanError as exc:
        return exc.partial


def test_experiment_1_candidate_split(exp1):
    task = exp1.task
    assert task.interpolation == "joint_linear"
    p = plan(task)
    cands = p.candidates
    assert len(cands) == 8
    out = [c for c in cands if not c.within_limits]
    inside = [c for c in cands if c.within_limits]
    assert len(out) == 4
    assert all(c.verdict == "out_of_limits" for c in out)
    visible = [c for c in inside if c.visible]
    losing = [c for c in inside if not c.visible]
    assert len(visible) == 2
    assert len(losing) == 2
    assert all(c.verdict == "loses_target" for c in losing)
    # Robust verdicts: the visible ones keep a margin, the losing ones fail clearly.
    assert min(c.min_margin_px for c in visible) >= VISIBLE_MARGIN_PX
    assert all(c.min_margin_px <= -15.0 for c in losing)
    chosen = min(visible, key=lambda c: c.joint_distance)
    assert p.chosen_index == chosen.index
    assert p.visible
    assert p.verification is not None and p.verification.passed
    assert p.min_margin_px >= VISIBLE_MARGIN_PX


def test_experiment_1_views(exp1):
    task = exp1.task
    cam = task.camera
    assert (cam.width, cam.height) == (1024, 768)
    assert cam.fps == pytest.approx(30.0)
    assert cam.margin_px == pytest.approx(10.0)
    focal_mm = cam.fx * 4.65e-3
    assert 4.0 - 1e-9 <= focal_mm <= 12.0
    box = task.target.boxes
    assert len(box) == 1 and np.allclose(box[0].size, 0.2)
    chain = task.pose_chain()
    # The cube rests above the base plane, the initial camera looks roughly down.
    assert chain.object_in_base[2, 3] - 0.1 >= 0.0
    camera0 = task.robot.camera_pose(task.q_initial)
    assert np.degrees(np.arccos(-camera0[2, 2])) <= 20.0
    # Significant out-of-plane and in-plane rotation between the views.
    rel = camera0[:3, :3].T @ chain.camera_in_base_desired[:3, :3]
    assert np.degrees(np.arccos(np.clip(rel[2, 2], -1, 1))) >= 30.0
    twist = np.degrees(np.arctan2(rel[1, 0] - rel[0, 1], rel[0, 0] + rel[1, 1]))
    assert abs(twist) >= 30.0


@pytest.mark.parametrize(
    ("focal_factor", "joint_offset_deg"),
    [(0.99, 0.0), (1.01, 0.0), (1.0, 0.1), (1.0, -0.1)],
)
def test_experiment_1_verdicts_survive_small_changes(exp1, focal_factor, joint_offset_deg):
    task = exp1.task
    q0 = task.q_initial + np.radians(joint_offset_deg) * np.array([0, 1, -1, 1, 1, -1])
    changed = replace(task, camera=task.camera.scaled_focal(focal_factor), q_initial=q0)
    cands = _candidates_without_waypoints(changed)
    assert [c.verdict for c in cands] == [c.verdict for c in _candidates_without_waypoints(task)]


def test_experiment_2_is_experiment_1_with_a_longer_lens(exp1, exp2):
    t1, t2 = exp1.task, exp2.task
    ratio = t2.camera.fx / t1.camera.fx
    assert ratio == pytest.approx(1.5, abs=0.05)
    assert (t2.camera.width, t2.camera.height) == (t1.camera.width, t1.camera.height)
    fov = t2.camera.horizontal_fov_rad / t1.camera.horizontal_fov_rad
    assert 0.6 <= fov <= 0.72
    assert 0.6 <= t2.camera.vertical_fov_rad / t1.camera.vertical_fov_rad <= 0.72
    np.testing.assert_allclose(t2.q_initial, t1.q_initial)
    np.testing.assert_allclose(t2.robot.camera_in_flange, t1.robot.camera_in_flange)
    np.testing.assert_allclose(t2.object_in_camera_initial, t1.object_in_camera_initial)
    np.testing.assert_allclose(t2.object_in_camera_desired, t1.object_in_camera_desired)
    assert t2.interpolation == "joint_linear"


def test_experiment_2_every_candidate_loses_the_target(exp2):
    task = exp2.task
    with pytest.raises(NoVisiblePlanError) as info:
        plan(task, PlannerOptions(use_waypoints=False))
    assert info.value.reason == "all_candidates_lose_target"
    cands = info.value.partial
    assert len(cands) == 8
    inside = [c for c in cands if c.within_limits]
    assert len(inside) == 4
    assert all(not c.visible and c.verdict == "loses_target" for c in inside)
    assert all(c.min_margin_px <= -15.0 for c in inside)


@pytest.mark.parametrize(
    ("focal_factor", "joint_offset_deg"),
    [(0.99, 0.0), (1.01, 0.0), (1.0, 0.1), (1.0, -0.1)],
)
def test_experiment_2_verdicts_survive_small_changes(exp2, focal_factor, joint_offset_deg):
    task = exp2.task
    q0 = task.q_initial + np.radians(joint_offset_deg) * np.array([0, 1, -1, 1, 1, -1])
    changed = replace(task, camera=task.camera.scaled_focal(focal_factor), q_initial=q0)
    cands = _candidates_without_waypoints(changed)
    assert sum(c.within_limits for c in cands) == 4
    assert not any(c.visible for c in cands)


def test_experiment_2_views_visible_with_room(exp2):
    task = exp2.task
    for pose in (task.object_in_camera_initial, task.object_in_camera_desired):
        assert view_margin(task.camera, task.target, pose) >= VIEW_MARGIN_2_PX
