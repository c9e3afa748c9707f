"""Scenario TOML and visway.plan/1 JSON: validation, round trip, atomic writes, the CLI."""

from __future__ import annotations

import json
import os
import tomllib
from pathlib import Path

import numpy as np
import pytest

from visway.cli.main import main
from visway.errors import PlanFileError, ScenarioError
from visway.io.plan_file import PLAN_FORMAT, load_plan_file, write_plan
from visway.io.scenario import load_scenario, parse_scenario
from visway.planning.planner import plan

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "side_view.toml"


def _doc() -> dict:  # type: ignore[type-arg]
    return tomllib.loads(EXAMPLE.read_text())


def test_example_scenario_parses() -> None:
    scenario = load_scenario(EXAMPLE)
    task = scenario.task
    assert task.name == "side-view"
    np.testing.assert_allclose(np.degrees(task.q_initial), [0, 30, 60, 0, 90, 0])
    assert task.camera.fx == pytest.approx(6e-3 / 4.65e-6)


@pytest.mark.parametrize(
    ("mutate", "key", "text"),
    [
        (
            lambda d: d["camera"].update(focal_lenght_mm=8),
            "camera.focal_lenght_mm",
            "did you mean 'focal_length_mm'",
        ),
        (lambda d: d["robot"].pop("initial_joints_deg"), "robot.initial_joints_deg", "missing"),
        (
            lambda d: d["robot"].update(initial_joints_deg=[0, 1]),
            "robot.initial_joints_deg",
            "6 numbers",
        ),
        (lambda d: d["camera"].update(margin_px="ten"), "camera.margin_px", "number"),
        (lambda d: d["camera"].update(margin_px=-1), "camera.margin_px", ">= 0"),
        (
            lambda d: d["planner"].update(interpolation="linear"),
            "planner.interpolation",
            "not one of",
        ),
        (
            lambda d: d["target"]["boxes"][0].update(size_m=[0.2, 0, 0.2]),
            "target.boxes[0].size_m",
            "> 0",
        ),
        (
            lambda d: d["target"].update(
                object_in_camera_initial={
                    "matrix": [[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.5], [0, 0, 0, 1]]
                }
            ),
            "target.object_in_camera_initial",
            "not a rotation",
        ),
        (lambda d: d.update(extra=1), "extra", "unknown key"),
        (lambda d: d["robot"].update(builtin="ur5"), "robot.builtin", "not one of"),
        (lambda d: d["camera"].update(fps=float("nan")), "camera.fps", "finite"),
    ],
)
def test_scenario_errors_name_the_key(mutate, key: str, text: str) -> None:  # type: ignore[no-untyped-def]
    doc = _doc()
    mutate(doc)
    with pytest.raises(ScenarioError) as info:
        parse_scenario(doc)
    assert info.value.key == key
    assert text in str(info.value)


def test_missing_and_broken_scenario_files(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="not found"):
        load_scenario(tmp_path / "nope.toml")
    broken = tmp_path / "broken.toml"
    broken.write_text("[robot\n")
    with pytest.raises(ScenarioError, match="TOML"):
        load_scenario(broken)


@pytest.fixture(scope="module")
def planned(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    task = load_scenario(EXAMPLE).task
    result = plan(task)
    path = write_plan(tmp_path_factory.mktemp("plan") / "plan.json", result, task)
    return task, result, path


def test_plan_file_round_trip(planned) -> None:  # type: ignore[no-untyped-def]
    _task, result, path = planned
    raw = json.loads(path.read_text())
    assert raw["format"] == PLAN_FORMAT
    for key in (
        "robot",
        "camera",
        "target",
        "interpolation",
        "waypoints",
        "samples",
        "candidates",
        "visible",
        "min_margin_px",
        "ibvs",
    ):
        assert key in raw
    assert len(raw["candidates"]) == 8 and raw["ibvs"]["outcome"] == "converged"
    doc = load_plan_file(path)
    np.testing.assert_array_equal(doc.waypoints, result.waypoints)
    np.testing.assert_array_equal(doc.q, result.trajectory.q)
    np.testing.assert_allclose(doc.object_in_base, result.object_in_base)
    assert doc.visible


def test_write_never_overwrites_without_force(planned) -> None:  # type: ignore[no-untyped-def]
    task, result, path = planned
    before = path.read_text()
    with pytest.raises(PlanFileError, match="force"):
        write_plan(path, result, task)
    assert path.read_text() == before


def test_interrupted_write_leaves_the_old_file(planned, monkeypatch: pytest.MonkeyPatch) -> None:  # type: ignore[no-untyped-def]
    task, result, path = planned
    before = path.read_text()

    def boom(*_args: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(KeyboardInterrupt):
        write_plan(path, result, task, force=True)
    assert path.read_text() == before
    assert [p.name for p in path.parent.iterdir()] == ["plan.json"]  # no temp file left


@pytest.mark.parametrize(
    ("content", "text"),
    [
        ("{", "not JSON"),
        ('{"format": "other/1"}', "not a visway.plan/1"),
        ('{"format": "visway.plan/1"}', "malformed"),
        ("[1, 2]", "not a visway.plan/1"),
    ],
)
def test_bad_plan_files(tmp_path: Path, content: str, text: str) -> None:
    bad = tmp_path / "plan.json"
    bad.write_text(content)
    with pytest.raises(PlanFileError, match=text):
        load_plan_file(bad)


def test_plan_with_missing_urdf(planned, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    raw = json.loads(planned[2].read_text())
    raw["robot"]["builtin"] = None
    raw["robot"]["urdf"] = str(tmp_path / "gone.urdf")
    bad = tmp_path / "plan.json"
    bad.write_text(json.dumps(raw))
    with pytest.raises(PlanFileError, match="missing"):
        load_plan_file(bad)


def test_plan_file_restores_the_recorded_limits(planned, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    task = planned[0]
    raw = json.loads(planned[2].read_text())
    assert raw["robot"]["source"] == "builtin"
    assert raw["robot"]["builtin"] == "crs_a465"
    doc = load_plan_file(planned[2])
    for key in ("lower", "upper", "velocity", "acceleration"):
        np.testing.assert_array_equal(
            getattr(doc.robot.limits, key), getattr(task.robot.limits, key)
        )
    raw["robot"]["limits"]["velocity"] = (
        np.asarray(raw["robot"]["limits"]["velocity"]) / 2
    ).tolist()
    slow = tmp_path / "slow.json"
    slow.write_text(json.dumps(raw))
    np.testing.assert_allclose(
        load_plan_file(slow).robot.limits.velocity, task.robot.limits.velocity / 2
    )
    for bad, text in (({"velocity": "fast"}, "robot.limits.velocity"), ([1, 2], "robot.limits")):
        raw["robot"]["limits"] = bad
        slow.write_text(json.dumps(raw))
        with pytest.raises(PlanFileError, match=text):
            load_plan_file(slow)
    raw["robot"]["limits"] = None
    raw["robot"]["source"] = "ftp"
    slow.write_text(json.dumps(raw))
    with pytest.raises(PlanFileError, match=r"robot\.source"):
        load_plan_file(slow)


UR5_EXAMPLE = EXAMPLE.parent / "ur5_scenario.toml"
UR5_LIMITS = """[robot.limits]
lower_deg = [-180, -180, -180, -180, -180, -180]
upper_deg = [180, 180, 180, 180, 180, 180]
velocity_deg_s = [60, 60, 90, 120, 120, 150]
acceleration_deg_s2 = [300, 300, 400, 600, 600, 700]
"""


def test_example_robot_data_plan_reloads_by_name_with_its_limits(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("example_robot_data")
    text = UR5_EXAMPLE.read_text()
    start = text.index("[robot.limits]")
    end = text.index("[camera]")
    scenario = tmp_path / "ur5_custom.toml"
    scenario.write_text(text[:start] + UR5_LIMITS + "\n" + text[end:])
    robot = load_scenario(scenario).task.robot
    np.testing.assert_allclose(robot.limits.velocity, np.radians([60, 60, 90, 120, 120, 150]))
    out = tmp_path / "out"
    assert main(["plan", str(scenario), "--out", str(out)]) == 0
    path = out / "plan.json"
    raw = json.loads(path.read_text())
    assert raw["robot"]["source"] == "example-robot-data"
    assert raw["robot"]["name"] == "ur5" and raw["robot"]["builtin"] is None
    assert raw["robot"]["urdf"]  # the old keys are kept
    doc = load_plan_file(path)
    assert doc.robot.name == "ur5" and doc.robot.flange_frame == "tool0"
    assert doc.robot.urdf_path == robot.urdf_path
    np.testing.assert_array_equal(doc.robot.camera_in_flange, robot.camera_in_flange)
    for key in ("lower", "upper", "velocity", "acceleration"):
        np.testing.assert_array_equal(getattr(doc.robot.limits, key), getattr(robot.limits, key))
    capsys.readouterr()
    assert main(["check", str(path)]) == 0
    assert "PASS" in capsys.readouterr().out
    # by name: the recorded URDF path is not needed (another install of the package)
    moved = tmp_path / "moved.json"
    moved.write_text(json.dumps({**raw, "robot": {**raw["robot"], "urdf": "/elsewhere/ur5.urdf"}}))
    assert load_plan_file(moved).robot.urdf_path == robot.urdf_path
    # a file of the old layout (no source, no limits) still loads, from the URDF path,
    # with the model's limits: then the re-sampled motion differs from the file's
    del raw["robot"]["source"], raw["robot"]["limits"]
    old = tmp_path / "old.json"
    old.write_text(json.dumps(raw))
    doc = load_plan_file(old)
    assert doc.robot.urdf_path == robot.urdf_path and doc.robot.name == "ur5"
    np.testing.assert_array_equal(doc.robot.limits.velocity, doc.robot.model.velocityLimit)
    assert main(["check", str(old)]) == 1
    assert "samples in the file match the waypoints: NO" in capsys.readouterr().out


def test_cli_plan_check_and_tamper(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    assert main(["plan", str(EXAMPLE), "--out", str(out)]) == 0
    assert "reached through waypoints" in capsys.readouterr().out
    assert main(["plan", str(EXAMPLE), "--out", str(out)]) == 2  # exists, no --force
    assert "force" in capsys.readouterr().err
    assert main(["check", str(out / "plan.json")]) == 0
    assert "PASS" in capsys.readouterr().out
    raw = json.loads((out / "plan.json").read_text())
    raw["waypoints"] = [raw["waypoints"][0], raw["waypoints"][-1]]  # drop the IBVS waypoint
    tampered = tmp_path / "tampered.json"
    tampered.write_text(json.dumps(raw))
    assert main(["check", str(tampered)]) == 1
    assert "FAIL" in capsys.readouterr().out
    assert main(["check", str(tmp_path / "none.json")]) == 2
    assert main(["plan", str(EXAMPLE), "--no-waypoints"]) == 1


IMAGES = EXAMPLE.parent / "images"


def test_scenario_from_image_points_plans_like_the_pose_scenario(tmp_path: Path) -> None:
    from_images = load_scenario(IMAGES / "side_view_images.toml")
    assert from_images.pose_estimation is not None
    from_poses = load_scenario(EXAMPLE)
    a, b = plan(from_images.task), plan(from_poses.task)
    assert a.chosen_index == b.chosen_index and a.waypoint_count == b.waypoint_count
    out = tmp_path / "o"
    args = [
        "plan",
        str(IMAGES / "side_view_images.toml"),
        "--out",
        str(out),
        "--initial-image",
        str(IMAGES / "initial.csv"),
        "--desired-image",
        str(IMAGES / "reference.csv"),
    ]
    assert main(args) == 0
    raw = json.loads((out / "plan.json").read_text())
    assert raw["pose_estimation"]["initial"]["reprojection_rms_px"] < 1.0


def test_image_flags_need_model_points_and_exclude_poses() -> None:
    with pytest.raises(ScenarioError, match="not both"):
        load_scenario(EXAMPLE, initial_image=IMAGES / "initial.csv")
    bare = _doc()
    del bare["target"]["object_in_camera_initial"], bare["target"]["object_in_camera_desired"]
    with pytest.raises(ScenarioError, match="model points"):
        parse_scenario(bare, initial_image=IMAGES / "initial.csv")
    doc = tomllib.loads((IMAGES / "side_view_images.toml").read_text())
    doc["target"]["object_in_camera_initial"] = {"translation_m": [0, 0, 0.6]}
    with pytest.raises(ScenarioError, match="not both"):
        parse_scenario(doc, IMAGES)


def test_plan_file_unknown_keys_suggest_the_closest(planned, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    for where, key in (("", "waypionts"), ("camera", "margin"), ("robot", "flange_fram")):
        raw = json.loads(planned[2].read_text())
        (raw if not where else raw[where])[key] = 1
        bad = tmp_path / "plan.json"
        bad.write_text(json.dumps(raw))
        with pytest.raises(PlanFileError, match=r"unknown key \(did you mean"):
            load_plan_file(bad)
