"""Object views from image points (issue 8): PnP accuracy, refusals, CSV files, the plan."""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from visway.errors import InvalidInputError, PointFileError, PoseEstimationError, ShapeError
from visway.geometry import inverse, rotation_angle, rpy_deg, transform_from
from visway.io.image_points import (
    ImagePoints,
    ModelPoints,
    format_image_points,
    format_model_points,
    load_task_views,
    match_pixels,
    parse_image_points,
    parse_model_points,
    read_image_points,
    read_model_points,
    write_point_file,
)
from visway.io.scenario import load_scenario, parse_scenario
from visway.planning.planner import plan
from visway.planning.task import Task
from visway.testing import look_at, make_task
from visway.vision.camera import Camera, xc_hr70
from visway.vision.pose_estimation import (
    METHOD,
    ViewEstimates,
    estimate_pose,
    reprojection_residuals,
    task_views_from_images,
)

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
IMAGES = EXAMPLES / "images"
MODEL_CSV = IMAGES / "model.csv"


@pytest.fixture(scope="module")
def task() -> Task:
    return make_task()


@pytest.fixture(scope="module")
def model() -> ModelPoints:
    """The 8 cube vertices and 4 marks on three faces (non-coplanar), from the example."""
    return read_model_points(MODEL_CSV)


def project(camera: Camera, pose: np.ndarray, points: np.ndarray) -> np.ndarray:
    return camera.project(points @ pose[:3, :3].T + pose[:3, 3])


def pose_errors(estimate: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    """Translation error [mm], rotation error [deg]."""
    return (
        1e3 * float(np.linalg.norm(estimate[:3, 3] - truth[:3, 3])),
        math.degrees(rotation_angle(estimate[:3, :3].T @ truth[:3, :3])),
    )


def views(task: Task) -> tuple[np.ndarray, np.ndarray]:
    return task.object_in_camera_initial, task.object_in_camera_desired


# --- accuracy -------------------------------------------------------------------------------


def test_zero_noise_recovers_both_views_exactly(task: Task, model: ModelPoints) -> None:
    for truth in views(task):
        est = estimate_pose(task.camera, model.points, project(task.camera, truth, model.points))
        trans_mm, rot_deg = pose_errors(est.object_in_camera, truth)
        assert trans_mm < 1e-6 and rot_deg < 1e-6
        assert est.reprojection_rms_px < 1e-6 and est.reprojection_max_px < 1e-6
        assert est.points == 12 and est.method == METHOD == "sqpnp+lm"
        assert est.alternative_rms_px is None  # non-coplanar: a single minimum
        assert est.object_in_camera.shape == (4, 4)
        assert not est.object_in_camera.flags.writeable


def test_pose_error_statistics_scale_with_pixel_noise(task: Task, model: ModelPoints) -> None:
    """Monte Carlo over 0.5-2 px: errors grow linearly and match the first-order prediction."""
    camera, pts = task.camera, model.points
    trials = 60
    rms_trans, rms_rot = {}, {}
    for sigma in (0.5, 1.0, 2.0):
        rng = np.random.default_rng(1)
        trans, rot, predicted_mm, predicted_deg = [], [], [], []
        for truth in views(task):
            clean = project(camera, truth, pts)
            for _ in range(trials):
                noisy = clean + rng.normal(0.0, sigma, clean.shape)
                est = estimate_pose(camera, pts, noisy, max_reprojection_px=4 * sigma)
                t_err, r_err = pose_errors(est.object_in_camera, truth)
                trans.append(t_err)
                rot.append(r_err)
                predicted_mm.append(sigma * est.translation_mm_per_px)
                predicted_deg.append(sigma * est.rotation_deg_per_px)
                # RMS distance over 12 points: ~ sigma * sqrt(2) * sqrt(1 - 6 / 24)
                assert est.reprojection_rms_px < 2.5 * sigma
        rms_trans[sigma] = float(np.sqrt(np.mean(np.square(trans))))
        rms_rot[sigma] = float(np.sqrt(np.mean(np.square(rot))))
        assert 0.75 < rms_trans[sigma] / float(np.sqrt(np.mean(np.square(predicted_mm)))) < 1.3
        assert 0.75 < rms_rot[sigma] / float(np.sqrt(np.mean(np.square(predicted_deg)))) < 1.3
        # the accuracy stated in docs/image-points.md: ~0.64 mm and 0.13 deg RMS per px
        assert rms_trans[sigma] < 0.9 * sigma and rms_rot[sigma] < 0.18 * sigma
        assert max(trans) < 4.0 * sigma and max(rot) < 0.8 * sigma
    assert 1.6 < rms_trans[1.0] / rms_trans[0.5] < 2.4
    assert 1.6 < rms_rot[2.0] / rms_rot[1.0] < 2.4


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    distance=st.floats(0.3, 2.0),
    rpy=st.tuples(st.floats(-180, 180), st.floats(-85, 85), st.floats(-180, 180)),
    shift=st.tuples(st.floats(-0.2, 0.2), st.floats(-0.15, 0.15)),
)
def test_any_pose_in_view_is_recovered_at_zero_noise(
    model: ModelPoints, distance: float, rpy: tuple[float, float, float], shift: tuple[float, float]
) -> None:
    camera = xc_hr70(6.0)
    truth = transform_from(rpy_deg(*rpy), [shift[0] * distance, shift[1] * distance, distance])
    pixels = project(camera, truth, model.points)
    inside = (
        (pixels[:, 0] >= 0)
        & (pixels[:, 0] <= camera.width)
        & (pixels[:, 1] >= 0)
        & (pixels[:, 1] <= camera.height)
    )
    depth = (model.points @ truth[:3, :3].T + truth[:3, 3])[:, 2]
    if not (inside.all() and (depth > 0.05).all()):
        return
    est = estimate_pose(camera, model.points, pixels)
    trans_mm, rot_deg = pose_errors(est.object_in_camera, truth)
    assert trans_mm < 1e-4 and rot_deg < 1e-5


def test_planar_target_is_solved_when_unambiguous() -> None:
    """SQPnP handles coplanar points; a clearly oblique view has one good solution."""
    camera = xc_hr70(6.0)
    grid = np.array([[x, y, 0.0] for x in (-0.1, 0.0, 0.1) for y in (-0.1, 0.0, 0.1)])
    rng = np.random.default_rng(3)
    for position, alternative in (((0.3, 0.0, 0.52), False), ((0.52, 0.0, 0.3), True)):
        truth = inverse(look_at(position, (0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0)))
        pixels = project(camera, truth, grid) + rng.normal(0.0, 0.5, (9, 2))
        est = estimate_pose(camera, grid, pixels)
        trans_mm, rot_deg = pose_errors(est.object_in_camera, truth)
        assert trans_mm < 3.0 and rot_deg < 1.0
        # 30 deg oblique: both IPPE starts refine to one minimum; 60 deg: the other
        # planar solution exists but reprojects far worse
        if alternative:
            assert est.alternative_rms_px is not None and est.alternative_rms_px > 10.0
        else:
            assert est.alternative_rms_px is None


# --- the plan from images equals the plan from the true poses -----------------------------


def test_plan_from_images_matches_plan_from_true_poses(task: Task, model: ModelPoints) -> None:
    camera = task.camera
    initial_px = project(camera, task.object_in_camera_initial, model.points)
    desired_px = project(camera, task.object_in_camera_desired, model.points)
    initial, desired, report = task_views_from_images(
        camera, model.points, initial_px, desired_px, 1.0, names=model.names
    )
    assert isinstance(report, ViewEstimates)
    from_images = dataclasses.replace(
        task, object_in_camera_initial=initial, object_in_camera_desired=desired
    )
    np.testing.assert_allclose(
        from_images.pose_chain().object_in_base, task.pose_chain().object_in_base, atol=1e-9
    )
    truth_plan, image_plan = plan(task), plan(from_images)
    assert truth_plan.ibvs is not None  # the task needs virtual-IBVS waypoints
    assert image_plan.chosen_index == truth_plan.chosen_index
    assert len(image_plan.waypoints) == len(truth_plan.waypoints)
    np.testing.assert_allclose(image_plan.waypoints, truth_plan.waypoints, atol=1e-6)
    assert image_plan.visible


def test_example_point_files_give_the_side_view_task() -> None:
    scenario = load_scenario(EXAMPLES / "side_view.toml")
    truth = scenario.task
    initial, desired, report = load_task_views(
        truth.camera, MODEL_CSV, IMAGES / "initial.csv", IMAGES / "reference.csv", 2.0
    )
    for estimate, pose in (
        (initial, truth.object_in_camera_initial),
        (desired, truth.object_in_camera_desired),
    ):
        trans_mm, rot_deg = pose_errors(estimate, pose)
        assert trans_mm < 1.0 and rot_deg < 0.2
    for est in (report.initial, report.desired):
        assert 0.1 < est.reprojection_rms_px < 0.8  # 0.3 px noise per axis
    assert report.initial.source.endswith("initial.csv")
    assert "c_" in report.summary()
    from_images = dataclasses.replace(
        truth, object_in_camera_initial=initial, object_in_camera_desired=desired
    )
    assert plan(from_images).chosen_index == plan(truth).chosen_index


def test_example_scenario_with_image_points_is_otherwise_valid() -> None:
    """What the scenario wiring does: replace target.image_points by the estimated poses."""
    path = IMAGES / "side_view_images.toml"
    doc = tomllib.loads(path.read_text())
    spec = doc["target"].pop("image_points")
    assert set(spec) == {"model", "initial", "desired", "max_reprojection_px"}
    camera = xc_hr70(doc["camera"]["focal_length_mm"])
    initial, desired, _ = load_task_views(
        camera,
        path.parent / spec["model"],
        path.parent / spec["initial"],
        path.parent / spec["desired"],
        spec["max_reprojection_px"],
    )
    for key, pose in (("object_in_camera_initial", initial), ("object_in_camera_desired", desired)):
        doc["target"][key] = {"matrix": pose.tolist()}
    task = parse_scenario(doc, path.parent).task
    assert task.name == "side-view-images"


def test_report_is_json_ready(task: Task, model: ModelPoints) -> None:
    camera = task.camera
    rng = np.random.default_rng(0)
    pixels = [
        project(camera, pose, model.points) + rng.normal(0, 0.5, (12, 2)) for pose in views(task)
    ]
    _, _, report = task_views_from_images(
        camera, model.points, *pixels, 2.0, names=model.names, initial_source="a.csv"
    )
    doc = json.loads(json.dumps(report.to_dict(), allow_nan=False))
    assert doc["method"] == "sqpnp+lm" and doc["max_reprojection_px"] == 2.0
    assert doc["initial"]["source"] == "a.csv"
    assert doc["desired"]["source"] == "reference image"
    assert set(doc["initial"]["residuals_px"]) == set(model.names)
    assert doc["initial"]["worst_point"] in model.names
    assert max(doc["initial"]["residuals_px"].values()) == doc["initial"]["reprojection_max_px"]
    assert np.array(doc["desired"]["object_in_camera"]).shape == (4, 4)
    assert doc["initial"]["translation_mm_per_px"] > 0


# --- refusals -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def clean_pixels(task: Task, model: ModelPoints) -> np.ndarray:
    return project(task.camera, task.object_in_camera_initial, model.points)


def test_fewer_than_four_points_are_refused(task: Task, model: ModelPoints, clean_pixels) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(PoseEstimationError, match="3 points given; a pose needs at least 4"):
        estimate_pose(task.camera, model.points[:3], clean_pixels[:3])


def test_mismatched_counts_are_refused(task: Task, model: ModelPoints, clean_pixels) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ShapeError, match="12 model points but 11 pixels"):
        estimate_pose(task.camera, model.points, clean_pixels[:11])
    with pytest.raises(ShapeError, match=r"shape \(P, 2\)"):
        estimate_pose(task.camera, model.points, model.points)
    with pytest.raises(ShapeError, match="3 names for 12 points"):
        estimate_pose(task.camera, model.points, clean_pixels, names=["a", "b", "c"])


@pytest.mark.parametrize("which", ["model", "pixels"])
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_values_are_refused(  # type: ignore[no-untyped-def]
    task: Task, model: ModelPoints, clean_pixels, which: str, bad: float
) -> None:
    pts, pix = model.points.copy(), clean_pixels.copy()
    (pts if which == "model" else pix)[5, 1] = bad
    with pytest.raises(PoseEstimationError, match=r"non-finite .* rows \[5\]"):
        estimate_pose(task.camera, pts, pix)


def test_collinear_points_are_refused(task: Task) -> None:
    line = np.array([[t, 0.5 * t, -t] for t in np.linspace(-0.1, 0.1, 6)])
    pixels = project(task.camera, task.object_in_camera_initial, line)
    with pytest.raises(PoseEstimationError, match="collinear") as info:
        estimate_pose(task.camera, line, pixels)
    assert isinstance(info.value, InvalidInputError)


def test_coincident_model_points_are_refused(task: Task, model: ModelPoints, clean_pixels) -> None:  # type: ignore[no-untyped-def]
    pts = model.points.copy()
    pts[3] = pts[0]
    with pytest.raises(PoseEstimationError, match="c_nnn and c_npp coincide"):
        estimate_pose(task.camera, pts, clean_pixels, names=model.names)


def test_points_outside_the_image_are_refused(task: Task, model: ModelPoints, clean_pixels) -> None:  # type: ignore[no-untyped-def]
    pix = clean_pixels.copy()
    pix[2] = [-3.0, 100.0]
    pix[7] = [500.0, task.camera.height + 1.0]
    with pytest.raises(PoseEstimationError, match="points c_npn, c_ppp lie outside the 1024x768"):
        estimate_pose(task.camera, model.points, pix, names=model.names)


def test_reprojection_over_the_threshold_is_refused(
    task: Task, model: ModelPoints, clean_pixels
) -> None:  # type: ignore[no-untyped-def]
    pix = clean_pixels.copy()
    pix[[0, 1]] = pix[[1, 0]]  # two points swapped (a labelling mistake)
    with pytest.raises(PoseEstimationError, match="exceeds the 2 px threshold") as info:
        estimate_pose(task.camera, model.points, pix, names=model.names, source="initial.csv")
    assert str(info.value).startswith("initial.csv: RMS reprojection error")
    assert info.value.received["worst_point"] in {"c_nnn", "c_nnp"}
    # the same pixels pass a generous threshold, and the error is then reported
    est = estimate_pose(task.camera, model.points, pix, max_reprojection_px=200.0)
    assert est.reprojection_rms_px > 2.0


def test_threshold_applies_to_each_image(task: Task, model: ModelPoints) -> None:
    camera = task.camera
    rng = np.random.default_rng(5)
    initial = project(camera, task.object_in_camera_initial, model.points)
    desired = project(camera, task.object_in_camera_desired, model.points)
    desired = desired + rng.normal(0.0, 3.0, desired.shape)
    with pytest.raises(PoseEstimationError, match=r"^reference image: RMS reprojection error"):
        task_views_from_images(camera, model.points, initial, desired, 2.0)
    task_views_from_images(camera, model.points, initial, desired, 10.0)


@pytest.mark.parametrize("threshold", [0.0, -1.0, math.nan, math.inf, "two", None])
def test_bad_threshold_is_refused(task: Task, model: ModelPoints, clean_pixels, threshold) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InvalidInputError, match="max_reprojection_px"):
        estimate_pose(task.camera, model.points, clean_pixels, max_reprojection_px=threshold)


def test_ambiguous_planar_view_is_refused() -> None:
    """A small square seen frontally from 3 m: the two planar solutions both fit."""
    camera = xc_hr70(6.0)
    square = np.array([[-0.1, -0.1, 0], [0.1, -0.1, 0], [0.1, 0.1, 0], [-0.1, 0.1, 0.0]])
    truth = inverse(look_at((0.5, 0.0, 2.96), (0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0)))
    pixels = project(camera, truth, square) + np.array(
        [[0.4, -0.3], [-0.5, 0.2], [0.3, 0.6], [0, 0]]
    )
    with pytest.raises(PoseEstimationError, match="ambiguous pose: two solutions"):
        estimate_pose(camera, square, pixels)


def test_three_collinear_of_four_points_is_ambiguous(task: Task) -> None:
    pts = np.array([[-0.1, 0, 0], [0, 0, 0], [0.1, 0, 0], [0, 0.1, 0.05]])
    pixels = project(task.camera, task.object_in_camera_initial, pts)
    with pytest.raises(PoseEstimationError, match="ambiguous"):
        estimate_pose(task.camera, pts, pixels)


def test_frontal_planar_target_far_away_is_refused_as_undetermined() -> None:
    camera = xc_hr70(6.0)
    grid = np.array([[x, y, 0.0] for x in (-0.1, 0.0, 0.1) for y in (-0.1, 0.0, 0.1)])
    truth = transform_from(np.eye(3), [0.0, 0.0, 5.0])
    pixels = project(camera, truth, grid)
    with pytest.raises(PoseEstimationError, match="do not determine the pose"):
        estimate_pose(camera, grid, pixels)


def test_target_a_few_pixels_wide_is_refused(model: ModelPoints) -> None:
    camera = xc_hr70(6.0)
    truth = transform_from(rpy_deg(20, 30, 10), [0.0, 0.0, 150.0])  # the cube is ~2 px wide
    pixels = project(camera, truth, model.points)
    with pytest.raises(PoseEstimationError, match="do not determine the pose"):
        estimate_pose(camera, model.points, pixels)
    near = transform_from(rpy_deg(20, 30, 10), [0.0, 0.0, 20.0])
    est = estimate_pose(camera, model.points, project(camera, near, model.points))
    assert est.condition_number < 1e3
    assert est.translation_mm_per_px > 100  # accepted, but the report shows it is poor


def test_residuals_mark_points_behind_the_camera(
    task: Task, model: ModelPoints, clean_pixels
) -> None:  # type: ignore[no-untyped-def]
    flipped = task.object_in_camera_initial.copy()
    flipped[2, 3] = -0.6
    res = reprojection_residuals(task.camera, flipped, model.points, clean_pixels)
    assert np.all(np.isinf(res))
    good = reprojection_residuals(
        task.camera, task.object_in_camera_initial, model.points, clean_pixels
    )
    assert np.all(good < 1e-9)


# --- CSV files ------------------------------------------------------------------------------


def test_point_files_round_trip(tmp_path: Path, model: ModelPoints) -> None:
    pixels = np.array([[10.0 + i, 20.5 + 2 * i] for i in range(len(model.names))])
    write_point_file(tmp_path / "m.csv", format_model_points(model.names, model.points), "model")
    write_point_file(tmp_path / "i.csv", format_image_points(model.names, pixels))
    back = read_model_points(tmp_path / "m.csv")
    assert back.names == model.names
    np.testing.assert_allclose(back.points, model.points)
    image = read_image_points(tmp_path / "i.csv")
    np.testing.assert_allclose(match_pixels(back, image), pixels)
    assert (tmp_path / "m.csv").read_text().startswith("# model\nname,x_m,y_m,z_m\n")


def test_csv_header_order_comments_blanks_and_matching_by_name() -> None:
    text = "\ufeff# comment\n\n v_px , name, u_px\n 2.5, b ,1\n4,a,3\n\n# end\n"
    image = parse_image_points(text.lstrip("\ufeff"), "img.csv")
    assert image.names == ("b", "a")
    np.testing.assert_allclose(image.pixels, [[1, 2.5], [3, 4]])
    model = ModelPoints(("a", "b"), np.zeros((2, 3)), "m.csv")
    np.testing.assert_allclose(match_pixels(model, image), [[3, 4], [1, 2.5]])


def test_csv_reading_strips_a_byte_order_mark(tmp_path: Path) -> None:
    (tmp_path / "bom.csv").write_text("\ufeffname,u_px,v_px\na,1,2\n", encoding="utf-8")
    assert read_image_points(tmp_path / "bom.csv").names == ("a",)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "empty file"),
        ("# only a comment\n", "empty file"),
        ("name,u_px,v_px\n", "no points after the header"),
        ("name,u,v\na,1,2\n", "header must name the columns name,u_px,v_px"),
        ("name,u_px,v_px,w\na,1,2,3\n", "header must name the columns"),
        ("name,u_px,u_px\na,1,2\n", "header must name the columns"),
        ("name,u_px,v_px\na,1\n", r":2: expected 3 fields"),
        (
            "name,u_px,v_px\na,1,2\nb,3,4\na,5,6\n",
            r":4: duplicate point name 'a' \(first on line 2\)",
        ),
        ("name,u_px,v_px\n,1,2\n", "empty point name"),
        ("name,u_px,v_px\na,1,nan\n", "v_px of 'a' must be a finite number, got 'nan'"),
        ("name,u_px,v_px\na,inf,2\n", "u_px of 'a' must be a finite number"),
        ("name,u_px,v_px\na,1,two\n", "got 'two'"),
    ],
)
def test_malformed_image_files_are_refused(text: str, message: str) -> None:
    with pytest.raises(PointFileError, match=message) as info:
        parse_image_points(text, "img.csv")
    assert str(info.value).startswith("img.csv")
    assert isinstance(info.value, InvalidInputError)


def test_malformed_model_file_is_refused() -> None:
    with pytest.raises(PointFileError, match=r"m.csv:3: z_m of 'b' must be a finite number"):
        parse_model_points("name,x_m,y_m,z_m\na,0,0,0\nb,1,1,NaN\n", "m.csv")
    with pytest.raises(PointFileError, match="header must name the columns name,x_m,y_m,z_m"):
        parse_model_points("name,u_px,v_px\na,1,2\n", "m.csv")


def test_unknown_and_missing_names_are_refused() -> None:
    model = ModelPoints(("a", "b", "c"), np.zeros((3, 3)), "m.csv")
    extra = ImagePoints(("a", "b", "c", "d"), np.zeros((4, 2)), "i.csv")
    with pytest.raises(PointFileError, match=r"i.csv: points d are not in the model m.csv"):
        match_pixels(model, extra)
    missing = ImagePoints(("c", "a"), np.zeros((2, 2)), "i.csv")
    with pytest.raises(PointFileError, match=r"i.csv: model points b of m.csv are missing"):
        match_pixels(model, missing)


def test_missing_file_is_refused(tmp_path: Path) -> None:
    with pytest.raises(PointFileError, match="point file not found"):
        read_image_points(tmp_path / "nope.csv")
    with pytest.raises(PointFileError, match="not found"):
        load_task_views(xc_hr70(6.0), MODEL_CSV, tmp_path / "nope.csv", MODEL_CSV)


def test_unwritable_names_are_refused() -> None:
    with pytest.raises(InvalidInputError, match="cannot be written"):
        format_image_points(["a,b"], [[1.0, 2.0]])
    with pytest.raises(InvalidInputError, match="rows of 2 numbers"):
        format_image_points(["a"], [[1.0, 2.0, 3.0]])
