"""Visibility kernel: FK + vertex projection + border test per sample."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks import kernels_v0
from benchmarks.baselines import naive_margins
from benchmarks.common import _orbit_task, boxes_target, samples, tag
from visway import _kernels
from visway.kinematics.robot import Robot


def _args(checker, q):
    """The positional arguments of the frozen ``kernels_v0`` kernels."""
    return (*checker._chain, q, checker.points_in_base, *checker._intrinsics)


@pytest.mark.parametrize("n", [100, 1_000, 10_000, 100_000])
def test_kernel_one_thread(benchmark, exp1, n):
    checker = exp1.task.checker()
    q = samples(exp1.task, n)
    checker.margins(q[:2])
    tag(benchmark, f"visibility kernel, N={n}", "visway", per=n, unit="sample")
    benchmark(checker.margins, q)


@pytest.mark.parametrize("n", [1_000, 100_000])
def test_kernel_before(benchmark, exp1, n):
    """The kernel as it was before the issue-5 speed work (frozen copy)."""
    checker = exp1.task.checker()
    q = samples(exp1.task, n)
    kernels_v0.margins_along(*_args(checker, q[:2]))
    tag(benchmark, f"visibility kernel, N={n}", "before (kernels_v0)", per=n, unit="sample")
    benchmark(kernels_v0.margins_along, *_args(checker, q))


@pytest.mark.parametrize("n", [1_000])
def test_kernel_naive(benchmark, exp1, n):
    task = exp1.task
    checker = task.checker()
    q = samples(task, n)
    tag(
        benchmark,
        f"visibility kernel, N={n}",
        "baseline: Pinocchio+NumPy loop",
        per=n,
        unit="sample",
    )
    benchmark.pedantic(
        naive_margins, (task.robot, task.camera, checker.points_in_base, q), rounds=5
    )


@pytest.mark.parametrize("boxes", [1, 2, 4, 8])
def test_kernel_vertices(benchmark, boxes):
    task = _orbit_task(Robot.a465(), target=boxes_target(boxes))
    checker = task.checker()
    q = samples(task, 10_000)
    checker.margins(q[:2])
    tag(
        benchmark,
        f"scaling: vertices={8 * boxes} (N=10000)",
        "visway",
        per=10_000,
        unit="sample",
        vertices=8 * boxes,
    )
    benchmark(checker.margins, q)


BATCH, BATCH_N = 8, 20_000


def test_batch_prange(benchmark, exp1):
    checker = exp1.task.checker()
    q = np.stack([samples(exp1.task, BATCH_N, seed=s) for s in range(BATCH)])
    checker.margins_batch(q[:, :2])
    tag(
        benchmark,
        f"batch B={BATCH} x N={BATCH_N}, prange",
        "visway margins_batch (all cores)",
        per=BATCH * BATCH_N,
        unit="sample",
    )
    benchmark(checker.margins_batch, q)


def test_batch_one_thread(benchmark, exp1):
    checker = exp1.task.checker()
    q = np.stack([samples(exp1.task, BATCH_N, seed=s) for s in range(BATCH)])
    checker.margins(q[0, :2])

    def loop():
        return [checker.margins(q[b]) for b in range(BATCH)]

    tag(
        benchmark,
        f"batch B={BATCH} x N={BATCH_N}, prange",
        "baseline: one thread (margins)",
        per=BATCH * BATCH_N,
        unit="sample",
    )
    benchmark(loop)


def test_batch_prange_before(benchmark, exp1):
    checker = exp1.task.checker()
    q = np.stack([samples(exp1.task, BATCH_N, seed=s) for s in range(BATCH)])
    kernels_v0.margins_batch(*_args(checker, q[:, :2]))
    tag(
        benchmark,
        f"batch B={BATCH} x N={BATCH_N}, prange",
        "before (kernels_v0)",
        per=BATCH * BATCH_N,
        unit="sample",
    )
    benchmark(kernels_v0.margins_batch, *_args(checker, q))


def test_results_identical(exp1):
    """Not a benchmark: the sped-up kernel returns exactly the old kernel's margins."""
    checker = exp1.task.checker()
    q = samples(exp1.task, 5_000, spread=0.4)
    np.testing.assert_array_equal(
        _kernels.margins_along(checker._chain, q, checker.points_in_base, checker._intrinsics),
        kernels_v0.margins_along(*_args(checker, q)),
    )
