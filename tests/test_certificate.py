"""Issue 15: per-segment certificates over the whole continuous motion."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from visway.cli.main import main
from visway.errors import CertificationError, InterpolationError
from visway.io.plan_check import check_plan
from visway.io.plan_file import load_plan_file, write_plan
from visway.io.scenario import load_scenario
from visway.kinematics.robot import Robot
from visway.planning.certificate import certificate_from
from visway.planning.motion_check import CERTIFIABLE_INTERPOLATIONS, motion_margin
from visway.planning.options import PlannerOptions
from visway.planning.planner import plan
from visway.testing import check_random_segment, random_segment_checker
from visway.trajectory import make_interpolator
from visway.vision.margin_bound import ReferenceBounds

HERE = Path(__file__).resolve().parent
A465 = Robot.a465()
JOINT_SPACE = sorted(CERTIFIABLE_INTERPOLATIONS - {"cartesian_linear"})


def _robot(name: str) -> Robot:
    if name == "ur5":
        pytest.importorskip("example_robot_data")
        return Robot.from_name("ur5")
    return A465


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    robot_name=st.sampled_from(["a465", "ur5"]),
    interpolation=st.sampled_from(JOINT_SPACE),
)
def test_a_certified_segment_has_no_violation_at_1000_instants(
    seed: int, robot_name: str, interpolation: str
) -> None:
    """The fast form of scripts/certify_segments.py (10,000 segments: docs/guarantees.md)."""
    row = check_random_segment(np.random.default_rng(seed), _robot(robot_name), interpolation)
    if row.certified:
        assert row.dense_min_px >= row.certified_margin_px - 1e-9
        assert row.dense_min_px >= 0.0
    if math.isfinite(row.rate_ratio):
        assert row.rate_ratio <= 1.0 + 1e-9
    if row.dense_min_px >= 5.0:  # not uselessly conservative: clear segments are certified
        assert row.certified


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    robot_name=st.sampled_from(["a465", "ur5"]),
    interpolation=st.sampled_from(JOINT_SPACE),
)
def test_a_certified_long_segment_has_no_violation_at_5000_instants(
    seed: int, robot_name: str, interpolation: str
) -> None:
    """Up to 1.5 rad per joint, where the series bound takes long steps (the script's
    ``--spread 1.5 --dense 5000``: 40,000 segments in docs/guarantees.md)."""
    rng = np.random.default_rng(seed)
    row = check_random_segment(rng, _robot(robot_name), interpolation, 5000, 1.5)
    if row.certified:
        assert row.dense_min_px >= row.certified_margin_px - 1e-9
        assert row.dense_min_px >= 0.0
    if row.dense_min_px >= 5.0:
        assert row.certified


@pytest.mark.slow
def test_ten_thousand_random_segments() -> None:
    """10,000 segments (A465 and UR5, the joint-space interpolations), as in the script."""
    pytest.importorskip("example_robot_data")
    robots = [A465, Robot.from_name("ur5")]
    rng = np.random.default_rng(15)
    rows = [
        check_random_segment(rng, robots[k % 2], JOINT_SPACE[k // 2 % len(JOINT_SPACE)])
        for k in range(10_000)
    ]
    assert not [r for r in rows if r.certified and r.dense_min_px < r.certified_margin_px - 1e-9]
    assert max(r.rate_ratio for r in rows if math.isfinite(r.rate_ratio)) <= 1.0
    clear = [r for r in rows if r.dense_min_px >= 5.0]
    assert sum(r.certified for r in clear) >= 0.9 * len(clear)


@pytest.mark.parametrize("robot_name", ["a465", "ur5"])
def test_cartesian_kernel_matches_its_twin(robot_name: str) -> None:
    robot = _robot(robot_name)
    rng = np.random.default_rng(4)
    for _ in range(20):
        checker, wp = random_segment_checker(rng, robot)
        q = wp[0] + np.linspace(0.0, 1.0, 15)[:, None] * (wp[1] - wp[0])
        ref = ReferenceBounds(robot, checker.camera, checker.points_in_base)
        order = rng.permutation(q.shape[0])
        g_kernel = checker.margin_geometry(q[order])
        trans, rot = rng.uniform(0.0, 0.05, 14), rng.uniform(0.0, 0.1, 14)
        inverse = np.argsort(order)
        low_kernel = checker.cartesian_lower(g_kernel, inverse, trans, rot)
        low_ref = ref.cartesian_lower(ref.margin_geometry(q[order]), inverse, trans, rot)
        np.testing.assert_allclose(low_kernel, low_ref, rtol=1e-9, atol=1e-8)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), robot_name=st.sampled_from(["a465", "ur5"]))
def test_the_cartesian_bound_holds_along_the_line(seed: int, robot_name: str) -> None:
    """One interval, the whole segment: the margin at 1,000 instants stays above the bound."""
    robot = _robot(robot_name)
    rng = np.random.default_rng(seed)
    checker, wp = random_segment_checker(rng, robot)
    interp = make_interpolator("cartesian_linear", robot)
    try:
        segment = interp.plan(wp, robot.limits)  # type: ignore[attr-defined]
    except InterpolationError:
        return
    line = segment.lines[0]
    if line is None:
        return
    import pinocchio as pin

    trans = np.array([np.linalg.norm(line.dp) + 1e-8])
    rot = np.array([np.linalg.norm(pin.log3(line.r0.T @ line.r1))])
    low = checker.cartesian_lower(checker.margin_geometry(wp), np.arange(2), trans, rot)
    duration = float(segment.durations[0])
    dense = checker.margins(interp.position(wp, robot.limits, np.linspace(0, duration, 1000)))
    assert dense.min() >= low.max() - 1e-9


def test_paper_plans_carry_a_certificate_and_are_unchanged() -> None:
    sc = load_scenario("paper_experiment_2")
    result = plan(sc.task, sc.planner)
    cert = result.certificate
    assert cert is not None and cert.level == "certified" and cert.certified
    assert result.uncertainty is None
    assert len(cert.segments) == result.waypoint_count - 1
    # every interval ends at a checked point; a probe (docs/guarantees.md, "The series
    # bound") is a checked point inside an interval
    assert 1 <= sum(s.steps for s in cert.segments) <= cert.instants - 1
    assert cert.min_margin_px == result.min_margin_px
    assert min(s.min_margin_px for s in cert.segments) == pytest.approx(cert.min_margin_px)
    again = plan(sc.task, replace(sc.planner, certify=True))
    np.testing.assert_array_equal(again.waypoints, result.waypoints)


def test_a_failing_segment_is_named_with_its_bound() -> None:
    task = load_scenario(HERE / "scenarios" / "between_samples.toml").task
    raw = json.loads((HERE / "scenarios" / "between_samples_old_waypoints.json").read_text())
    wp = np.array(raw["waypoints"])
    margin = motion_margin(
        task.checker(), task.interpolator(), wp, task.robot.limits, task.camera.fps
    )
    cert = certificate_from(margin)
    assert not cert.certified and cert.level == "uncertified"
    error = cert.failure()
    assert isinstance(error, CertificationError)
    assert error.segment in margin.failing_segments()
    assert error.bound == "image_border"
    assert f"segment {error.segment}" in str(error)
    with pytest.raises(CertificationError):
        cert.require()


def test_hermite_is_sampled_only() -> None:
    sc = load_scenario("paper_experiment_1")
    task = replace(sc.task, interpolation="hermite")
    with pytest.raises(CertificationError) as info:
        plan(task, PlannerOptions(certify=True))
    assert info.value.bound == "sampled_only" and info.value.segment is None
    result = plan(task, sc.planner)
    assert result.certificate is not None
    assert result.certificate.level == "sampled" and not result.certificate.certified
    assert {s.failed_bound for s in result.certificate.segments} == {"sampled_only"}


def test_certificate_in_plan_json_and_check_certify(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main(["plan", "paper_experiment_1", "--certify", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "certificate: certified over the whole continuous motion" in printed
    path = out / "plan.json"
    raw = json.loads(path.read_text())
    cert = raw["certificate"]
    assert cert["level"] == "certified" and cert["method"] == "conservative_advancement"
    assert cert["segments"][0]["certified"] and cert["segments"][0]["steps"] > 0
    doc = load_plan_file(path)
    result = check_plan(doc, certify=True)
    assert result.passed and result.certificate.certified
    assert main(["check", str(path), "--certify"]) == 0
    # a file that overstates a segment's certified margin fails the check
    cert["segments"][0]["min_margin_px"] += 50.0
    tampered = tmp_path / "tampered.json"
    tampered.write_text(json.dumps(raw))
    assert not check_plan(load_plan_file(tampered)).margin_claim_holds
    assert main(["check", str(tampered)]) == 1


def test_check_certify_fails_a_sampled_plan(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sc = load_scenario("paper_experiment_1")
    task = replace(sc.task, interpolation="hermite")
    path = write_plan(tmp_path / "plan.json", plan(task, sc.planner), task)
    assert main(["check", str(path)]) == 0
    capsys.readouterr()
    assert main(["check", str(path), "--certify"]) == 1
    printed = capsys.readouterr().out
    assert "SAMPLED ONLY" in printed and "sampled only" in printed and "FAIL" in printed
    assert main(["plan", "paper_experiment_1", "--interpolation", "hermite", "--certify"]) == 1
    assert "not certified" in capsys.readouterr().err
