"""Figures of a freshly planned task: the paper's Fig. 3 (candidates) and Figs. 4-6."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from visway.planning.results import Candidate, Plan
from visway.planning.selection import simulate_segment
from visway.planning.task import Task
from visway.preview.figures import save_image_trajectories

__all__ = ["candidate_figure", "waypoint_figures"]


def candidate_figure(
    task: Task, result: Plan | None, path: Path, candidates: tuple[Candidate, ...] | None = None
) -> Path:
    """The paper's Fig. 3: image trajectories of every in-limit candidate (2 x 2 grid)."""
    checker = task.checker()
    interpolator = task.interpolator()
    cands = result.candidates if result is not None else (candidates or ())
    panels = []
    for c in cands:
        if not c.within_limits or c.min_margin_px is None:
            continue
        traj = simulate_segment(
            interpolator, np.stack([task.q_initial, c.q]), task.robot.limits, task.camera.fps
        )
        pixels, depth = checker.project(traj.q)
        mark = " (chosen)" if result is not None and c.index == result.chosen_index else ""
        title = f"IK solution {c.index}: {c.verdict.replace('_', ' ')}{mark}"
        panels.append((title, pixels, depth, checker.margins(traj.q)))
    return save_image_trajectories(
        path, task.camera, panels, f"{task.name}: {task.interpolation} to each in-limit IK solution"
    )


def waypoint_figures(task: Task, result: Plan, out: Path) -> list[Path]:
    """The paper's Figs. 4-6 for a waypoint plan.

    The failing direct motion, the IBVS image trajectory and the waypoint motion's image
    trajectory, one PNG each.
    """
    ibvs = result.ibvs
    if ibvs is None or ibvs.path is None:
        return []
    checker = task.checker()
    interpolator = task.interpolator()
    camera = task.camera
    direct = simulate_segment(
        interpolator, np.stack([task.q_initial, result.chosen.q]), task.robot.limits, camera.fps
    )
    paths = []
    for name, title, q in (
        (
            "fig4_direct.png",
            f"{task.interpolation} straight to IK solution {result.chosen_index}: loses the target",
            direct.q,
        ),
        ("fig5_ibvs.png", f"virtual IBVS ({ibvs.path_points} points, {ibvs.outcome})", ibvs.path),
        (
            "fig6_waypoints.png",
            f"{task.interpolation} through {result.waypoint_count} waypoints",
            result.trajectory.q,
        ),
    ):
        pixels, depth = checker.project(q)
        paths.append(
            save_image_trajectories(
                out / name,
                camera,
                [(title, pixels, depth, checker.margins(q))],
                task.name,
                columns=1,
            )
        )
    return paths
