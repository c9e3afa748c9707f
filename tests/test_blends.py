"""Blended corners: any curve inside a certified corner region keeps the target in view."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from curves import triangle_curve
from hypothesis import given, settings
from hypothesis import strategies as st
from program_readers import READERS

from visway.io.export import export_program, program_moves
from visway.io.plan_check import check_plan
from visway.io.plan_file import load_plan_file, write_plan
from visway.io.scenario import builtin_scenario
from visway.planning import plan
from visway.planning.blends import certify_triangle, corner_ends
from visway.trajectory.profiles import ControllerProfile
from visway.vision.margin_bound import ReferenceBounds
from visway.vision.reference import reference_margins


@pytest.fixture(scope="module")
def blended() -> dict:
    sc = builtin_scenario("paper_experiment_2")
    out = {}
    for profile in (ControllerProfile("ur", blend=0.02), ControllerProfile("kuka", blend=50)):
        task = replace(sc.task, controller=profile)
        result = plan(task, sc.planner)
        out[profile.name] = (task, result)
    return out


def _assert_curve_keeps_the_margin(task, result, corner, inner: list[list[float]]) -> None:
    curve = triangle_curve(corner.region, inner)
    points = task.target.vertices_in(result.object_in_base)
    margins = reference_margins(task.robot, task.camera, points, curve)
    assert np.min(margins) >= corner.min_margin_px - 1e-9 >= -1e-9


@settings(max_examples=60, deadline=None)
@given(
    controller=st.sampled_from(["ur", "kuka"]),
    inner=st.lists(st.lists(st.floats(0, 1), min_size=3, max_size=3), min_size=1, max_size=3),
)
def test_random_curves_inside_certified_corners_never_lose_the_target(
    blended: dict, controller: str, inner: list[list[float]]
) -> None:
    task, result = blended[controller]
    (corner,) = result.corners
    assert corner.blended and corner.note == "certified"
    _assert_curve_keeps_the_margin(task, result, corner, inner)


def test_the_region_is_entry_waypoint_exit(blended: dict) -> None:
    for _, result in blended.values():
        (corner,) = result.corners
        wp = result.waypoints
        a = wp[1] + corner.fraction_in * (wp[0] - wp[1])
        b = wp[1] + corner.fraction_out * (wp[2] - wp[1])
        np.testing.assert_allclose(corner.region, np.stack([a, wp[1], b]), atol=1e-12)
        assert 0 < corner.fraction_in <= 0.5 and 0 < corner.fraction_out <= 0.5
    kuka = blended["kuka"][1].corners[0]
    assert kuka.fraction_in == kuka.fraction_out == 0.25  # C_PTP 50 %: a quarter of each


def test_kernel_and_plain_twin_certify_alike(blended: dict) -> None:
    task, result = blended["ur"]
    (corner,) = result.corners
    points = task.target.vertices_in(result.object_in_base)
    ok, margin, _ = certify_triangle(
        ReferenceBounds(task.robot, task.camera, points), *corner.region
    )
    assert ok and margin == pytest.approx(corner.min_margin_px, abs=1e-6)


def test_an_uncertifiable_corner_falls_back_to_a_stop_point() -> None:
    sc = builtin_scenario("paper_experiment_2")
    task = replace(sc.task, controller=ControllerProfile("fanuc", blend=50))
    (corner,) = plan(task, sc.planner).corners
    assert not corner.blended and corner.note.startswith("stop point")
    assert math.isnan(corner.min_margin_px)


@pytest.fixture(scope="module")
def sequential() -> dict:
    """``paper_experiment_2`` one joint at a time, planned for KUKA and FANUC blends."""
    sc = builtin_scenario("paper_experiment_2")
    # no stage may depend on the clock (a cold Numba cache or a loaded machine): budgets far
    # above what the task needs, so the waypoint optimisation ends on its own
    options = replace(
        sc.planner,
        time_budget_s=300.0,
        sampling=replace(sc.planner.sampling, optimise_time_s=120.0),
    )
    out = {}
    for profile in (ControllerProfile("kuka", blend=50), ControllerProfile("fanuc", blend=50)):
        task = replace(sc.task, interpolation="joint_sequential", controller=profile)
        out[profile.name] = (task, plan(task, options))
    return out


def test_joint_sequential_corners_join_the_last_and_the_first_joint_move(
    sequential: dict,
) -> None:
    for name, (_, result) in sequential.items():
        wp = result.waypoints
        assert len(result.corners) == wp.shape[0] - 2 >= 2
        for corner in result.corners:
            assert corner.blended and corner.space == "joint", corner.note
            k = corner.waypoint
            a, w, b = corner.region
            order = range(wp.shape[1])
            last = [i for i in order if wp[k - 1, i] != wp[k, i]][-1]
            first = next(i for i in order if wp[k + 1, i] != wp[k, i])
            assert np.flatnonzero(a != w).tolist() == [last]
            assert np.flatnonzero(b != w).tolist() == [first]
            share = 0.25 if name == "kuka" else 0.5  # C_PTP 50 %: a quarter of the move
            assert a[last] - w[last] == pytest.approx(share * (wp[k - 1, last] - w[last]))
            assert b[first] - w[first] == pytest.approx(share * (wp[k + 1, first] - w[first]))
            assert corner_ends("joint_sequential", wp, k) is not None


@settings(max_examples=40, deadline=None)
@given(
    controller=st.sampled_from(["kuka", "fanuc"]),
    which=st.integers(0, 10),
    inner=st.lists(st.lists(st.floats(0, 1), min_size=3, max_size=3), min_size=1, max_size=3),
)
def test_random_curves_inside_joint_sequential_corners_never_lose_the_target(
    sequential: dict, controller: str, which: int, inner: list[list[float]]
) -> None:
    task, result = sequential[controller]
    corner = result.corners[which % len(result.corners)]
    _assert_curve_keeps_the_margin(task, result, corner, inner)


def test_joint_sequential_blends_reach_the_program_check_and_velocities(
    sequential: dict, tmp_path: Path
) -> None:
    task, result = sequential["kuka"]
    path = write_plan(tmp_path / "plan.json", result, task)
    doc = load_plan_file(path)
    checked = check_plan(doc, 10.0)
    assert checked.passed and checked.corners_hold
    assert len(checked.corners) == len(result.corners) == result.waypoint_count - 2 >= 2
    spec = program_moves(doc, "kuka")
    moves = READERS["kuka"](export_program(doc, "kuka"))
    certified = {c.waypoint: c.certified for c in result.corners}
    expected = [certified.get(m.waypoint, 0.0) if m.waypoint else 0.0 for m in spec.moves]
    assert [blend for _, _, blend in moves] == expected
    assert sum(expected) == 50.0 * sum(c.blended for c in result.corners) > 0.0
    for v in result.waypoint_velocities:
        if v.waypoint in certified:
            assert v.at == "blend_entry_exit"
            assert np.linalg.norm(v.before) > 0 and np.linalg.norm(v.after) > 0
    raw = json.loads(path.read_text())
    raw["controller"]["corners"][1]["fraction_in"] = 0.3
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(raw))
    assert not check_plan(load_plan_file(bad), 10.0).corners_hold


def test_a_radius_blend_larger_than_half_a_joint_move_is_shrunk_or_dropped() -> None:
    sc = builtin_scenario("paper_experiment_2")
    task = replace(
        sc.task, interpolation="joint_sequential", controller=ControllerProfile("ur", blend=0.02)
    )
    for corner in plan(task, sc.planner).corners:  # joint 6 (the flange's) moves last
        assert not corner.blended
        assert corner.note == "stop point: every blend size takes more than half of a joint move"
