"""Baselines: what a user would write without visway.

1. ``naive_*``: the same steps with Pinocchio and NumPy, one sample (one IBVS step) at a
   time. The IK enumeration and the controller's sampling are shared with visway (both
   are the same few calls either way); what differs is the per-sample forward kinematics,
   projection and border test, and the IBVS loop.
2. ``peer_*``: Robotics Toolbox for Python (the A465 as a ``DHRobot`` from the reference DH
   table, ``analytic_ik().solve``, ``jtraj``, ``fkine``) with Machine Vision Toolbox
   (``CentralCamera.project_point``). Optional: :func:`peer_available` says why not.
"""

from __future__ import annotations

import math
from functools import cache
from typing import Any

import numpy as np
import pinocchio as pin

from visway.kinematics.robot import Robot
from visway.planning.ibvs import IbvsOptions, desired_normalised_points, ibvs_reference_step
from visway.planning.task import Task
from visway.planning.waypoints import half_distance_index
from visway.trajectory import make_interpolator
from visway.vision.camera import Camera


# ----------------------------------------------------------------------------- 1. naive
def naive_margins(
    robot: Robot, camera: Camera, points_in_base: np.ndarray, q: np.ndarray
) -> np.ndarray:
    """Per-sample ``pinocchio.framesForwardKinematics`` + NumPy projection + border test."""
    model = robot.model
    data = model.createData()
    fid = model.getFrameId(robot.flange_frame)
    mount = robot.camera_in_flange
    m, w, h = camera.margin_px, camera.width, camera.height
    out = np.empty(q.shape[0])
    for k in range(q.shape[0]):
        pin.framesForwardKinematics(model, data, q[k])
        cam = data.oMf[fid].homogeneous @ mount
        pts = (points_in_base - cam[:3, 3]) @ cam[:3, :3]
        if np.any(pts[:, 2] <= camera.near_m):
            out[k] = -math.inf
            continue
        u = camera.fx * pts[:, 0] / pts[:, 2] + camera.cx
        v = camera.fy * pts[:, 1] / pts[:, 2] + camera.cy
        out[k] = min((u - m).min(), (w - m - u).min(), (v - m).min(), (h - m - v).min())
    return out


def naive_candidates(task: Task) -> list[tuple[np.ndarray, bool, float]]:
    """IK, limits and one simulation per in-limit candidate: ``(q, visible, min margin)``."""
    robot, camera = task.robot, task.camera
    chain = task.pose_chain()
    points = task.target.vertices_in(chain.object_in_base)
    interpolator = make_interpolator(task.interpolation, robot)
    out = []
    for q in robot.ik_solutions(chain.flange_in_base_desired):
        if not robot.limits.within(q):
            continue
        traj = interpolator.sample(np.stack([task.q_initial, q]), robot.limits, camera.fps)
        margins = naive_margins(robot, camera, points, traj.q)
        out.append((q, bool(np.all(margins >= 0)), float(margins.min())))
    return out


def naive_plan_1(task: Task) -> np.ndarray | None:
    """Experiment 1 without visway: the nearest visible candidate (None when there is none)."""
    visible = [c for c in naive_candidates(task) if c[1]]
    if not visible:
        return None
    return min(visible, key=lambda c: float(np.linalg.norm(c[0] - task.q_initial)))[0]


def naive_ibvs(task: Task, options: IbvsOptions | None = None) -> tuple[np.ndarray, int]:
    """The IBVS loop one Pinocchio/NumPy step at a time: (path (K, n), iterations)."""
    opts = options or IbvsOptions()
    robot, camera = task.robot, task.camera
    chain = task.pose_chain()
    points = task.target.vertices_in(chain.object_in_base)
    target_xy = desired_normalised_points(camera, task.target, task.object_in_camera_desired)
    q = np.array(task.q_initial, dtype=np.float64)
    path = [q]
    for k in range(opts.max_iterations):
        cam = robot.camera_pose(q)
        pts = (points - cam[:3, 3]) @ cam[:3, :3]
        xy = pts[:, :2] / pts[:, 2:3]
        err = (xy - target_xy) * [camera.fx, camera.fy]
        if math.sqrt(float((err**2).sum()) / len(points)) < opts.tol_px:
            return np.array(path), k
        q = ibvs_reference_step(robot, points, target_xy, q, opts)
        path.append(q)
    return np.array(path), opts.max_iterations


def naive_plan_2(task: Task, max_depth: int = 8, factor: float = 1.0) -> np.ndarray:
    """Experiment 2 without visway: IBVS, goal snapping and the waypoint recursion."""
    robot, camera = task.robot, task.camera
    chain = task.pose_chain()
    points = task.target.vertices_in(chain.object_in_base)
    interpolator = make_interpolator(task.interpolation, robot)
    path, _ = naive_ibvs(task)
    solutions = [q for q in robot.ik_solutions(chain.flange_in_base_desired)]
    in_limits = [q for q in solutions if robot.limits.within(q)]
    path = path.copy()
    path[-1] = min(in_limits, key=lambda q: float(np.max(np.abs(q - path[-1]))))
    indices = [0, path.shape[0] - 1]
    for _ in range(max_depth + 1):
        waypoints = path[indices]
        dense = interpolator.sample(waypoints, robot.limits, camera.fps * factor)
        margins = naive_margins(robot, camera, points, dense.q)
        bad = np.flatnonzero(~(margins >= 0))
        if bad.size == 0:
            return waypoints
        segs = sorted(
            {
                min(
                    max(int(np.searchsorted(dense.waypoint_indices, s, "right")) - 1, 0),
                    len(indices) - 2,
                )
                for s in bad
            }
        )
        new = set(indices)
        for j in segs:
            k = half_distance_index(path, indices[j], indices[j + 1])
            new.add(k)
        if sorted(new) == indices:
            break
        indices = sorted(new)
    return path[indices]


# ----------------------------------------------------------------------------- 2. peer
@cache
def peer_available() -> str | None:
    """None when Robotics Toolbox + Machine Vision Toolbox import, else the reason."""
    try:
        import machinevisiontoolbox  # noqa: F401
        import roboticstoolbox  # noqa: F401
        import sympy  # noqa: F401  (analytic_ik needs it)
    except Exception as exc:  # ImportError, or a binary incompatibility
        return f"{type(exc).__name__}: {exc}"
    return None


@cache
def peer_robot() -> Any:
    """The A465 as a ``DHRobot`` from :data:`visway.kinematics.dh.A465_DH`."""
    from roboticstoolbox import DHRobot, RevoluteDH

    from visway.kinematics.dh import A465_DH

    return DHRobot(
        [RevoluteDH(a=r.a, alpha=r.alpha, d=r.d, offset=r.offset) for r in A465_DH], name="A465"
    )


@cache
def peer_ik_solver() -> Any:
    """``analytic_ik()`` of the peer robot (built once: SymPy derivation takes seconds)."""
    return peer_robot().analytic_ik()


def peer_ik(pose: np.ndarray) -> np.ndarray:
    """All IK solutions (K, 6) of a flange pose with ``analytic_ik().solve``."""
    from spatialmath import SE3

    sol = peer_ik_solver().solve(SE3(pose, check=False), joint_limits=False)
    return np.atleast_2d(np.asarray(sol.q))


def peer_camera(camera: Camera) -> Any:
    """The camera as a Machine Vision Toolbox ``CentralCamera``."""
    from machinevisiontoolbox import CentralCamera

    return CentralCamera(
        f=1.0,
        rho=(1.0 / camera.fx, 1.0 / camera.fy),
        pp=(camera.cx, camera.cy),
        imagesize=(camera.width, camera.height),
    )


def peer_plan_1(task: Task) -> np.ndarray | None:
    """Experiment 1 with the peer toolchain: IK, limits, ``jtraj`` + ``fkine`` + projection."""
    from roboticstoolbox import jtraj
    from spatialmath import SE3

    robot, camera = task.robot, task.camera
    chain = task.pose_chain()
    points = task.target.vertices_in(chain.object_in_base)
    rtb_robot = peer_robot()
    cam = peer_camera(camera)
    mount = SE3(robot.camera_in_flange, check=False)
    m, w, h = camera.margin_px, camera.width, camera.height
    best, best_d = None, math.inf
    for q in peer_ik(chain.flange_in_base_desired):
        if not robot.limits.within(q):
            continue
        duration = float(np.max(np.abs(q - task.q_initial) / robot.limits.velocity))
        steps = max(2, math.ceil(duration * camera.fps) + 1)
        traj = jtraj(task.q_initial, q, steps)
        visible = True
        for pose in rtb_robot.fkine(traj.q):
            uv, behind = cam.project_point(points.T, pose=pose * mount, behind=True), None
            del behind
            if not np.all(np.isfinite(uv)):
                visible = False
                break
            u, v = uv
            if min((u - m).min(), (w - m - u).min(), (v - m).min(), (h - m - v).min()) < 0:
                visible = False
                break
        d = float(np.linalg.norm(q - task.q_initial))
        if visible and d < best_d:
            best, best_d = q, d
    return best
