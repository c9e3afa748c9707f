"""Cold start: a fresh process, ``import visway`` and the first plan."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile

from benchmarks.common import ROOT, tag

SCRIPT = (
    "import visway\n"
    "from benchmarks.common import experiment_1\n"
    "from visway.planning.planner import plan, PlannerOptions\n"
    "plan(experiment_1().task, PlannerOptions(verify_factor=None))\n"
)


def _run(env: dict[str, str]) -> None:
    subprocess.run([sys.executable, "-c", SCRIPT], check=True, env=env, cwd=ROOT)


def test_cold_start_warm_cache(benchmark):
    env = dict(os.environ)
    _run(env)  # make sure the Numba cache is warm
    tag(benchmark, "cold start, fresh process", "visway, Numba cache warm")
    benchmark.pedantic(_run, (env,), rounds=5)


def test_cold_start_empty_cache(benchmark):
    dirs: list[tempfile.TemporaryDirectory[str]] = []

    def setup():
        d = tempfile.TemporaryDirectory()
        dirs.append(d)
        return ({**os.environ, "NUMBA_CACHE_DIR": d.name},), {}

    tag(benchmark, "cold start, fresh process", "visway, Numba cache empty")
    benchmark.pedantic(_run, setup=setup, rounds=2)
    for d in dirs:
        d.cleanup()
