"""The series bound of the path certificate on straight joint-space lines (issue 15).

:class:`~visway.vision.series_bound.SeriesBound` and the kernel's ``_series_step`` against
plain numbers: the kernel's Taylor coefficients against the twin's, their first orders
against the exact derivatives of :class:`~visway.vision.taylor_bound.TaylorBound`, the
polynomial against Pinocchio's forward kinematics with the remainder bound never exceeded
at dense instants (the largest measured / bound ratio is printed), the step against the
margin at dense instants (kernel and twin take the same step, never shorter than the
Taylor bound's), the intervals proven from both ends against dense margins, and the valley
probe against the dense minimum.
``tests/test_path_margin.py`` checks the walks that use them.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_taylor_bound import _in_camera, _setup

from visway import _kernels
from visway.io.scenario import load_scenario
from visway.planning.planner import plan
from visway.vision.margin_bound import ReferenceBounds, reference_coupling
from visway.vision.series_bound import SeriesBound, series_remainder

REMAINDER_RATIOS: list[float] = []
LONGER: list[float] = []


def _kernel_args(setup):  # type: ignore[no-untyped-def]
    checker = setup.checker
    return (
        checker.robot.chain.kernel_chain().astuple(),
        checker.points_in_base,
        checker.camera.kernel_intrinsics().astuple(),
    )


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), robot_name=st.sampled_from(["a465", "ur5"]))
def test_the_series_is_exact_and_its_remainder_bound_holds(seed: int, robot_name: str) -> None:
    s = _setup(seed, robot_name)
    series = SeriesBound(s.second)
    coef = series.coefficients(s.frames, s.line)  # (K, P, 3)
    K = series.order
    chain, points, cam = _kernel_args(s)
    kernel = _kernels.series_coefficients(chain, points, cam, np.stack([s.q, s.q + s.line]), 0.0)
    scale = max(1.0, float(np.abs(coef).max()))
    np.testing.assert_allclose(kernel, coef.transpose(1, 0, 2), rtol=0, atol=1e-12 * scale)
    # the first orders are the exact derivatives of the Taylor bound
    p0, p1, p2 = s.second.derivatives(s.frames, s.line)
    np.testing.assert_allclose(coef[0], p0, atol=1e-12)
    np.testing.assert_allclose(coef[1], p1, atol=1e-12 * max(1.0, np.abs(p1).max()))
    np.testing.assert_allclose(coef[2], 0.5 * p2, atol=1e-11 * max(1.0, np.abs(p2).max()))
    # the polynomial against forward kinematics: within the remainder bound over the step
    h = float(s.rng.choice([0.05, 0.3, 1.0]))
    radius = s.second.radius(s.frames, s.geometry, s.line, h)
    bound = series_remainder(radius, s.line, K)  # (P,) on |p^(K)| / K! over [0, h]
    worst = 0.0
    for t in np.linspace(0.0, h, 41)[1:]:
        poly = sum(coef[k] * t**k for k in range(K))
        error = np.linalg.norm(
            _in_camera(s.robot, s.checker.points_in_base, s.q + t * s.line) - poly, axis=1
        )
        allowed = bound * t**K
        assert np.all(error <= allowed + 1e-12)
        tight = allowed > 1e-9  # where rounding does not dominate the measured error
        if tight.any():
            worst = max(worst, float((error[tight] / allowed[tight]).max()))
    REMAINDER_RATIOS.append(worst)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), robot_name=st.sampled_from(["a465", "ur5"]))
def test_the_series_step_keeps_the_margin_at_dense_instants(seed: int, robot_name: str) -> None:
    s = _setup(seed, robot_name)
    margin = float(s.geometry[0])
    if not margin > 0.0:
        return  # the walk starts from checked points at or above the floor
    floor = float(s.rng.uniform(-20.0, margin))
    rest = float(s.rng.choice([0.05, 0.3, 1.0]))
    series = SeriesBound(s.second)
    coef = series.coefficients(s.frames, s.line)
    h = series.step(coef, s.frames, s.geometry, s.line, floor, rest)
    assert 0.0 <= h <= rest
    chain, points, cam = _kernel_args(s)
    kernel = _kernels.series_step(
        chain,
        points,
        cam,
        reference_coupling(s.robot),
        np.stack([s.q, s.q + s.line]),
        0.0,
        floor,
        rest,
    )
    assert kernel == pytest.approx(h, rel=1e-9, abs=1e-15)
    taylor = s.second.step(s.frames, s.geometry, s.line, floor, rest)
    assert h >= taylor * (1.0 - 1e-9)  # the walk's step replaces the Taylor step
    LONGER.append(h / max(taylor, 1e-300))
    dense = s.checker.margins(s.q + np.linspace(0.0, h, 400)[:, None] * s.line)
    assert dense.min() >= floor - 1e-9


INTERVALS: list[float] = []


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), robot_name=st.sampled_from(["a465", "ur5"]))
def test_an_interval_proven_from_both_ends_keeps_the_margin(seed: int, robot_name: str) -> None:
    s = _setup(seed, robot_name)
    h = float(s.rng.choice([0.02, 0.1, 0.4, 1.0]))
    qb = s.q + h * s.line
    ref = ReferenceBounds(s.robot, s.checker.camera, s.checker.points_in_base)
    geo_b = ref.margin_geometry(qb[None])[0]
    low = min(float(s.geometry[0]), float(geo_b[0]))
    if not low > 0.0:
        return
    floor = float(s.rng.uniform(-20.0, low))
    series = SeriesBound(s.second)
    frames_b = s.second.frames(qb)
    ends = (
        (series.coefficients(s.frames, s.line), s.frames, s.geometry),
        (series.coefficients(frames_b, s.line), frames_b, geo_b),
    )
    if series.interval(ends, s.line, floor, h):
        INTERVALS.append(h)
        dense = s.checker.margins(s.q + np.linspace(0.0, h, 400)[:, None] * s.line)
        assert dense.min() >= floor - 1e-9


def test_the_valley_probe_finds_the_smallest_margin() -> None:
    """On the first paper experiment's line the series from the start puts the smallest
    margin where 2,001 dense instants do, to within 1/200 of the line."""
    task = load_scenario("paper_experiment_1").task
    wp = plan(task).waypoints
    checker = task.checker()
    from visway.vision.taylor_bound import TaylorBound

    taylor = TaylorBound(task.robot, checker.camera, checker.points_in_base)
    series = SeriesBound(taylor)
    line = wp[1] - wp[0]
    coef = series.coefficients(taylor.frames(wp[0]), line)
    top = 0.5
    at, value = series.valley(coef, top)
    f = np.linspace(0.0, top, 2001)
    dense = checker.margins(wp[0] + f[:, None] * line)
    assert 0.0 < at < top
    assert at == pytest.approx(float(f[np.argmin(dense)]), abs=5e-3)
    assert value == pytest.approx(float(dense.min()), abs=0.2)
    # no interior minimum on a stretch where the margin only falls
    assert series.valley(coef, float(f[np.argmin(dense)]) * 0.9) == (-1.0, math.inf)


def test_report_the_series_ratios() -> None:
    if REMAINDER_RATIOS:
        print(
            f"\nlargest measured |p - T_K-1| / remainder bound: {max(REMAINDER_RATIOS):.3g} "
            f"over {len(REMAINDER_RATIOS)} steps"
        )
    if LONGER:
        print(f"series step / Taylor step: median {np.median(LONGER):.3f} ({len(LONGER)})")
    print(f"intervals proven from both ends: {len(INTERVALS)}")
