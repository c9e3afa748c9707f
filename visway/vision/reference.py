"""The plain NumPy/Pinocchio twins of the visibility kernels: slow, obvious, trusted.

:func:`reference_projection` and :func:`reference_margins` are what ``visway check`` and
the independent re-check of every plan use; :func:`border_margins` is the margin
definition in NumPy (``min(u - m, W - m - u, v - m, H - m - v)`` [px] over the vertices,
``-inf`` when a vertex is at depth <= ``camera.near_m``).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from visway.kinematics.robot import Robot
from visway.typing import FloatArray
from visway.vision.camera import Camera

__all__ = ["border_margins", "reference_margins", "reference_projection"]


def reference_projection(
    robot: Robot, camera: Camera, points_in_base: FloatArray, q: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Plain Pinocchio + NumPy projection: pixels (N, P, 2) and depths (N, P) [m].

    One ``pinocchio.framesForwardKinematics`` per sample; the camera pose is the flange
    frame times the mount; the points go to the camera frame (``R^T (point - p)``) and
    through the pinhole for all samples at once.
    """
    model = robot.model
    data = model.createData()
    fid = model.getFrameId(robot.flange_frame)
    q = np.atleast_2d(np.asarray(q, dtype=np.float64))
    flange_in_base = np.empty((q.shape[0], 4, 4))
    for k, qk in enumerate(q):
        pin.framesForwardKinematics(model, data, qk)
        flange_in_base[k] = data.oMf[fid].homogeneous
    camera_in_base = flange_in_base @ robot.camera_in_flange
    rot, pos = camera_in_base[:, :3, :3], camera_in_base[:, :3, 3]
    pts = (points_in_base[None, :, :] - pos[:, None, :]) @ rot  # (N, P, 3)
    depth: FloatArray = pts[..., 2]
    pixels: FloatArray = np.stack(
        [camera.fx * pts[..., 0] / depth + camera.cx, camera.fy * pts[..., 1] / depth + camera.cy],
        axis=-1,
    )
    return pixels, depth


def border_margins(camera: Camera, pixels: FloatArray, depth: FloatArray) -> FloatArray:
    """The margin definition in NumPy (the kernels' twin formula, used everywhere else).

    Per view, the smallest distance [px] of any vertex to the forbidden border; ``-inf``
    when a vertex is at depth <= ``camera.near_m``.

    Args:
        camera: The camera (image size, border, near depth).
        pixels: (..., P, 2) vertex pixels.
        depth: (..., P) vertex depths [m].

    Returns:
        Margins of shape (...,) [px].
    """
    m = camera.margin_px
    u, v = pixels[..., 0], pixels[..., 1]
    with np.errstate(invalid="ignore"):
        per_vertex = np.minimum.reduce([u - m, camera.width - m - u, v - m, camera.height - m - v])
    out: FloatArray = np.asarray(per_vertex.min(axis=-1), dtype=np.float64)
    return np.where(np.any(depth <= camera.near_m, axis=-1), -math.inf, out)


def reference_margins(
    robot: Robot, camera: Camera, points_in_base: FloatArray, q: FloatArray
) -> FloatArray:
    """Plain twin of :meth:`VisibilityChecker.margins`: per-sample margins (N,) [px]."""
    pixels, depth = reference_projection(robot, camera, points_in_base, q)
    return border_margins(camera, pixels, depth)
