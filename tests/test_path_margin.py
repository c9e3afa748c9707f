"""Issue 15's speed goal: the joint-space certificate advanced on the path in one kernel call.

The kernel (``_kernels.advance_margin`` through ``VisibilityChecker``) against its plain twin
(``reference_advance`` on ``ReferenceBounds``: the same walks, what ``visway check`` runs) and
against the independent rounds over instants (``advancement="instants"``, the algorithm
before): same points as the twin, same verdicts and margins within the tolerance as the
rounds, and never a certified segment with a violation at 1,000 dense instants.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from visway.errors import InvalidInputError
from visway.kinematics.robot import Robot
from visway.planning.certificate import certificate_from
from visway.planning.motion_check import MotionCheckOptions, motion_margin
from visway.planning.path_margin import PATH_INTERPOLATIONS
from visway.testing import make_task, named_robot
from visway.trajectory import make_interpolator
from visway.vision.margin_bound import ReferenceBounds
from visway.vision.target import Box, Target
from visway.vision.visibility import VisibilityChecker

A465 = named_robot("a465")
JOINT_SPACE = sorted(PATH_INTERPOLATIONS)


def _robot(name: str) -> Robot:
    if name != "a465":
        pytest.importorskip("example_robot_data")
    return named_robot(name)


def _case(rng: np.random.Generator, robot: Robot) -> tuple[VisibilityChecker, np.ndarray]:
    """A box 0.3-0.9 m in front of the camera (random lens, border and near plane) and 1-3
    segments of up to 0.06 rad (0.25 rad, one time in three) per joint, within the limits."""
    from visway.vision.camera import xc_hr70

    lo, hi = robot.limits.lower, robot.limits.upper
    q0 = rng.uniform(np.maximum(lo, -2.0), np.minimum(hi, 2.0))
    scale = rng.uniform(0.001, 0.25 if rng.random() < 0.3 else 0.06)
    rows = [q0]
    for _ in range(int(rng.integers(1, 4))):
        rows.append(np.clip(rows[-1] + rng.uniform(-scale, scale, robot.dof), lo, hi))
    if rng.random() < 0.2:
        rows.insert(1, rows[0])  # a segment of zero length
    cam = robot.camera_pose(q0)
    obj = np.eye(4)
    obj[:3, 3] = cam[:3, 3] + cam[:3, 2] * rng.uniform(0.3, 0.9)
    camera = replace(
        xc_hr70(rng.uniform(3.5, 12.0)),
        margin_px=float(rng.uniform(0.0, 40.0)),
        near_m=float(rng.uniform(0.01, 0.3)),
    )
    target = Target((Box(rng.uniform(0.05, 0.25, 3)),))
    return VisibilityChecker(robot, camera, target, obj), np.stack(rows)


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    robot_name=st.sampled_from(["a465", "ur5"]),
    interpolation=st.sampled_from(JOINT_SPACE),
    resolve=st.booleans(),
)
def test_the_kernel_agrees_with_its_twin_and_the_rounds(
    seed: int, robot_name: str, interpolation: str, resolve: bool
) -> None:
    robot = _robot(robot_name)
    rng = np.random.default_rng(seed)
    checker, wp = _case(rng, robot)
    interp = make_interpolator(interpolation, robot)
    ref = ReferenceBounds(robot, checker.camera, checker.points_in_base)
    opts = MotionCheckOptions(resolve_minimum=resolve)
    args = (interp, wp, robot.limits, checker.camera.fps)
    kernel = motion_margin(checker, *args, opts)
    twin = motion_margin(ref, *args, opts)
    rounds = motion_margin(ref, *args, replace(opts, advancement="instants"))
    # the twin: the same walks, hence the same points and bounds
    assert kernel.instants == twin.instants
    np.testing.assert_array_equal(kernel.segment_steps, twin.segment_steps)
    np.testing.assert_allclose(kernel.segment_min_px, twin.segment_min_px, rtol=1e-9, atol=1e-7)
    assert kernel.visible == twin.visible
    assert kernel.worst_time_s == pytest.approx(twin.worst_time_s, abs=1e-9)
    # the rounds over instants: both are proofs; they can only differ where the minimum lies
    # within the tolerance of the border
    tol = opts.tolerance_px
    if rounds.min_margin_px >= tol and rounds.complete:
        assert kernel.visible
    if not rounds.checked_min_margin_px >= 0.0:
        assert not kernel.visible
    if resolve and kernel.visible and rounds.visible:
        assert abs(kernel.min_margin_px - rounds.min_margin_px) <= tol + 1e-9
    # never certified with a violation: 1,000 instants of the real motion
    duration = float(interp.sample(wp, robot.limits, 1.0).t[-1])
    dense = checker.margins(interp.position(wp, robot.limits, np.linspace(0.0, duration, 1000)))
    if kernel.checked_min_margin_px >= 0.0:  # else the violation found is reported as is
        assert kernel.min_margin_px <= dense.min() + 1e-9
    cert = certificate_from(kernel)
    if cert.certified:
        assert dense.min() >= 0.0
    # the reported instant is where the motion passes the worst point's segment
    assert 0.0 <= kernel.worst_time_s <= duration + 1e-9


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    robot_name=st.sampled_from(["a465", "ur5"]),
    interpolation=st.sampled_from(JOINT_SPACE),
    resolve=st.booleans(),
)
def test_a_segment_the_kernel_certifies_has_no_violation_at_1000_samples(
    seed: int, robot_name: str, interpolation: str, resolve: bool
) -> None:
    robot = _robot(robot_name)
    checker, wp = _case(np.random.default_rng(seed), robot)
    wp = wp[-2:]  # one segment
    interp = make_interpolator(interpolation, robot)
    opts = MotionCheckOptions(resolve_minimum=resolve)
    cert = certificate_from(motion_margin(checker, interp, wp, robot.limits, 30.0, opts))
    duration = float(interp.sample(wp, robot.limits, 1.0).t[-1])
    q = interp.position(wp, robot.limits, np.linspace(0.0, duration, 1000))
    dense = checker.margins(q)
    if cert.certified:
        assert dense.min() >= cert.min_margin_px - 1e-9
        assert dense.min() >= 0.0


@pytest.mark.parametrize("interpolation", ["joint_linear", "lspb", "quintic"])
def test_the_worst_instant_is_on_the_worst_point(interpolation: str) -> None:
    """For a line, ``worst_time_s`` inverts the time law: the motion is at the point there."""
    task = make_task(interpolation=interpolation, q_initial_deg=(0, 30, 60, 0, 90, 0))
    rng = np.random.default_rng(9)
    checker, interp = task.checker(), task.interpolator()
    for _ in range(10):
        wp = np.stack([task.q_initial, task.q_initial + rng.uniform(-0.4, 0.4, 6)])
        m = motion_margin(checker, interp, wp, A465.limits, task.camera.fps)
        q = interp.position(wp, A465.limits, [m.worst_time_s])[0]
        f = (q - wp[0]) / (wp[1] - wp[0])
        assert np.ptp(f) < 1e-9  # on the line
        _, plan, _ = interp.checked_plan(wp, A465.limits)  # type: ignore[attr-defined]
        for frac in (0.0, 1e-6, 0.01, 0.3, 0.5, 0.77, 0.999999, 1.0):
            t = plan.time_at(0, frac)
            lead = int(np.argmax(np.abs(wp[1] - wp[0])))
            got = (plan.evaluate(0, np.array([t]))[0, lead] - wp[0, lead]) / (wp[1] - wp[0])[lead]
            assert got == pytest.approx(frac, abs=1e-9)


def test_the_instant_limit_stops_the_walks_and_says_where() -> None:
    rng = np.random.default_rng(21)
    for _ in range(50):
        checker, wp = _case(rng, A465)
        if checker.margins(wp).min() > 5.0:
            break
    interp = make_interpolator("joint_linear", A465)
    ref = ReferenceBounds(A465, checker.camera, checker.points_in_base)
    opts = MotionCheckOptions(max_instants=10)
    for bounds in (checker, ref):
        m = motion_margin(bounds, interp, wp, A465.limits, 30.0, opts)
        full = motion_margin(bounds, interp, wp, A465.limits, 30.0)
        if full.instants <= 10:
            continue
        assert not m.complete and not m.visible and m.instants <= 10
        assert not m.segment_complete.all()
        assert certificate_from(m).failure() is not None


def test_the_kernel_call_and_bad_options() -> None:
    task = make_task()
    checker = task.checker()
    interp = task.interpolator()
    wp = np.stack([task.q_initial, task.q_initial + 0.002])
    none = np.zeros((0, 6))
    out = checker.advance_margin(wp, none, none, np.zeros(0), (0.5, True, 100))
    assert out is not None and out.complete and out.points >= 2
    m = motion_margin(checker, interp, wp, A465.limits, task.camera.fps)
    assert m.proven and m.visible
    with pytest.raises(InvalidInputError, match="advancement"):
        MotionCheckOptions(advancement="frames")
    with pytest.raises(InvalidInputError, match="fps"):
        motion_margin(checker, interp, wp, A465.limits, float("nan"))


@pytest.mark.parametrize("tolerance", [0.5, 0.05, 0.01])
@pytest.mark.parametrize("name", ["paper_experiment_1", "paper_experiment_2"])
def test_long_walks_agree_with_the_twin(name: str, tolerance: float) -> None:
    """Long motions resolved finely: the paper's plans with each segment cut into twelve
    pieces of its line, so the kernel's cache of the points' series (eight slots, round
    robin) evicts and refills; the twin has none."""
    from visway._kernels import SERIES_SLOTS
    from visway.io.scenario import load_scenario
    from visway.planning.planner import plan

    task = load_scenario(name).task
    coarse = plan(task).waypoints
    cut = np.linspace(0.0, 1.0, 13)[:-1, None]
    wp = np.vstack(
        [coarse[j] + cut * (coarse[j + 1] - coarse[j]) for j in range(len(coarse) - 1)]
        + [coarse[-1:]]
    )
    checker = task.checker()
    ref = ReferenceBounds(task.robot, checker.camera, checker.points_in_base)
    opts = MotionCheckOptions(tolerance_px=tolerance)
    args = (task.interpolator(), wp, task.robot.limits, task.camera.fps)
    kernel = motion_margin(checker, *args, opts)
    twin = motion_margin(ref, *args, opts)
    assert kernel.instants == twin.instants
    assert int(kernel.segment_steps.sum()) > SERIES_SLOTS
    np.testing.assert_array_equal(kernel.segment_steps, twin.segment_steps)
    np.testing.assert_allclose(kernel.segment_min_px, twin.segment_min_px, rtol=1e-9, atol=1e-7)
    assert kernel.min_margin_px == pytest.approx(twin.min_margin_px, abs=1e-7)
    assert kernel.checked_min_margin_px - kernel.min_margin_px <= tolerance + 1e-9


def test_a_valley_probe_inside_its_step_splits_the_interval(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """paper_experiment_1's one segment, resolved: the first pass's valley probe lies well
    inside the first step, so it splits that interval and the second pass proves both sides
    of the valley from their ends: 4 points (the twin with the split turned off needs 5, one
    more walk), and the same established margin either way (both are proofs at one floor)."""
    from visway.io.scenario import load_scenario
    from visway.planning import path_margin
    from visway.planning.planner import plan

    task = load_scenario("paper_experiment_1").task
    checker = task.checker()
    ref = ReferenceBounds(task.robot, checker.camera, checker.points_in_base)
    args = (task.interpolator(), plan(task).waypoints, task.robot.limits, task.camera.fps)
    kernel = motion_margin(checker, *args)
    split = motion_margin(ref, *args)
    monkeypatch.setattr(path_margin, "PROBE_SPLIT", 2.0)  # no probe splits its step
    whole = motion_margin(ref, *args)
    assert kernel.instants == split.instants == 4
    assert whole.instants == 5
    assert int(split.segment_steps[0]) == 3  # start - probe - step end - segment end
    assert split.min_margin_px == pytest.approx(whole.min_margin_px, abs=1e-9)
    assert kernel.min_margin_px == pytest.approx(split.min_margin_px, abs=1e-7)
    assert kernel.checked_min_margin_px - kernel.min_margin_px <= 0.5 + 1e-9
