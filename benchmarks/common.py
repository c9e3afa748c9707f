"""Shared set-up of the benchmarks: tasks, samples and the machine description.

The two paper scenarios (``paper_experiment_1`` / ``_2``) are used when the package ships
them; until then experiment 1 falls back to a hand-made task whose nearest IK solution
keeps the target in view, and experiment 2 to ``examples/side_view.toml`` (IBVS waypoints).
"""

from __future__ import annotations

import os
import platform
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from visway.geometry import inverse
from visway.io.scenario import load_scenario
from visway.kinematics.robot import Robot
from visway.planning.task import Task
from visway.vision.camera import xc_hr70
from visway.vision.target import Box, Target

ROOT = Path(__file__).resolve().parent.parent
SIDE_VIEW = ROOT / "examples" / "side_view.toml"


@dataclass(frozen=True)
class BenchTask:
    """A task and where it came from."""

    task: Task
    source: str


def _orbit_task(robot: Robot, yaw_deg: float = 12.0, target: Target | None = None) -> Task:
    """Goal: the initial view orbited by ``yaw_deg`` about the vertical through the object."""
    q0 = np.radians([0.0, 30.0, 60.0, 0.0, 90.0, 0.0])
    cam0 = robot.camera_pose(q0)
    obj = np.eye(4)
    obj[:3, 3] = cam0[:3, 3] + cam0[:3, 2] * 0.6
    c, s = np.cos(np.radians(yaw_deg)), np.sin(np.radians(yaw_deg))
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    cam1 = np.eye(4)
    cam1[:3, :3] = rz @ cam0[:3, :3]
    cam1[:3, 3] = obj[:3, 3] + rz @ (cam0[:3, 3] - obj[:3, 3])
    return Task(
        robot,
        xc_hr70(6.0),
        target or Target.cube(0.2),
        q0,
        inverse(cam0) @ obj,
        inverse(cam1) @ obj,
        "joint_linear",
        "bench-orbit",
    )


def experiment_1() -> BenchTask:
    """First experiment: a direct motion (an IK solution keeps the target in view)."""
    try:
        return BenchTask(load_scenario("paper_experiment_1").task, "paper_experiment_1")
    except Exception:  # the built-in scenario is not shipped yet
        return BenchTask(_orbit_task(Robot.a465()), "fallback: 12 deg orbit of the start view")


def experiment_2() -> BenchTask:
    """Second experiment: no IK solution keeps the target in view (IBVS waypoints)."""
    try:
        return BenchTask(load_scenario("paper_experiment_2").task, "paper_experiment_2")
    except Exception:
        return BenchTask(load_scenario(SIDE_VIEW).task, "fallback: examples/side_view.toml")


def boxes_target(count: int) -> Target:
    """A union of ``count`` boxes (8 vertices each) around the object origin."""
    boxes = [Box.cube(0.2)]
    for k in range(1, count):
        pose = np.eye(4)
        pose[:3, 3] = [0.03 * np.cos(k), 0.03 * np.sin(k), 0.01 * k]
        boxes.append(Box(np.array([0.1, 0.12, 0.08]), pose))
    return Target(tuple(boxes))


def samples(task: Task, n: int, seed: int = 0, spread: float = 0.05) -> np.ndarray:
    """(n, 6) joint samples around the start (mostly visible)."""
    rng = np.random.default_rng(seed)
    return np.ascontiguousarray(task.q_initial + rng.normal(0.0, spread, (n, task.robot.dof)))


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine() -> dict[str, str]:
    """CPU, cores, Python, NumPy, Numba, Pinocchio and load at the time of the call."""
    import numba
    import pinocchio

    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    info = {
        "cpu": _cpu_name(),
        "cores": str(os.cpu_count()),
        "numba_threads": str(numba.config.NUMBA_NUM_THREADS),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "pinocchio": pinocchio.__version__,
        "platform": platform.platform(),
        "load_avg": " / ".join(f"{x:.2f}" for x in load),
    }
    from importlib.metadata import version

    for name in ("roboticstoolbox-python", "machinevision-toolbox-python", "pytest-benchmark"):
        try:
            info[name] = version(name)
        except Exception:
            info[name] = "not installed"
    try:
        top = subprocess.run(
            ["ps", "-eo", "pcpu,comm", "--sort=-pcpu"], capture_output=True, text=True, timeout=5
        ).stdout.splitlines()[1:4]
        info["top_processes"] = "; ".join(" ".join(t.split()) for t in top)
    except Exception:
        pass
    return info


def tag(benchmark, case: str, variant: str, per: int = 1, unit: str = "call", **extra) -> None:
    """Label a benchmark for ``benchmarks/report.py``."""
    benchmark.extra_info.update(case=case, variant=variant, per=per, unit=unit, **extra)
