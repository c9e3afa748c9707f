"""Fixtures of the benchmarks (``make bench``). Figures only: no goal is asserted here."""

from __future__ import annotations

import pytest

from benchmarks.baselines import peer_available
from benchmarks.common import BenchTask, experiment_1, experiment_2


@pytest.fixture(scope="session")
def exp1() -> BenchTask:
    return experiment_1()


@pytest.fixture(scope="session")
def exp2() -> BenchTask:
    return experiment_2()


@pytest.fixture(scope="session")
def peer() -> None:
    reason = peer_available()
    if reason is not None:
        pytest.skip(f"peer toolchain not installed (pip install '.[bench]'): {reason}")
