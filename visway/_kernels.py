"""Numba kernels (private). Arrays and scalars in, arrays out; no Pinocchio objects.

The chain arguments are those of :class:`visway.robot.KinematicChain`:
``placements`` (n, 4, 4), ``axes`` (n, 3), ``joint_types`` (n,) int64 (0 revolute,
1 prismatic) and ``tip`` (4, 4), the camera in the last joint frame. Every kernel here
has a plain NumPy/Pinocchio twin in :mod:`visway.visibility` and a test that they agree.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True, inline="always")
def _apply_joint(R, p, placement, axis, jtype, qi, tmp):
    # p <- p + R @ placement_t ; R <- R @ placement_R
    for r in range(3):
        p[r] += R[r, 0] * placement[0, 3] + R[r, 1] * placement[1, 3] + R[r, 2] * placement[2, 3]
    for r in range(3):
        for c in range(3):
            tmp[r, c] = (
                R[r, 0] * placement[0, c] + R[r, 1] * placement[1, c] + R[r, 2] * placement[2, c]
            )
    if jtype == 0:
        ax, ay, az = axis[0], axis[1], axis[2]
        s = np.sin(qi)
        co = np.cos(qi)
        if ax == 0.0 and ay == 0.0 and az == 1.0:
            for r in range(3):
                c0 = tmp[r, 0]
                c1 = tmp[r, 1]
                R[r, 0] = co * c0 + s * c1
                R[r, 1] = -s * c0 + co * c1
                R[r, 2] = tmp[r, 2]
        else:
            k = 1.0 - co
            m00 = co + k * ax * ax
            m01 = k * ax * ay - s * az
            m02 = k * ax * az + s * ay
            m10 = k * ay * ax + s * az
            m11 = co + k * ay * ay
            m12 = k * ay * az - s * ax
            m20 = k * az * ax - s * ay
            m21 = k * az * ay + s * ax
            m22 = co + k * az * az
            for r in range(3):
                a0 = tmp[r, 0]
                a1 = tmp[r, 1]
                a2 = tmp[r, 2]
                R[r, 0] = a0 * m00 + a1 * m10 + a2 * m20
                R[r, 1] = a0 * m01 + a1 * m11 + a2 * m21
                R[r, 2] = a0 * m02 + a1 * m12 + a2 * m22
    else:
        for r in range(3):
            for c in range(3):
                R[r, c] = tmp[r, c]
        for r in range(3):
            p[r] += (R[r, 0] * axis[0] + R[r, 1] * axis[1] + R[r, 2] * axis[2]) * qi


@njit(cache=True)
def _camera_pose(placements, axes, types, tip, q, R, p, tmp, frames_R, frames_p):
    """Camera pose into R, p; if frames_R has n rows, also the joint frames (after motion)."""
    n = placements.shape[0]
    for r in range(3):
        p[r] = 0.0
        for c in range(3):
            R[r, c] = 1.0 if r == c else 0.0
    store = frames_R.shape[0] == n
    for i in range(n):
        _apply_joint(R, p, placements[i], axes[i], types[i], q[i], tmp)
        if store:
            for r in range(3):
                frames_p[i, r] = p[r]
                for c in range(3):
                    frames_R[i, r, c] = R[r, c]
    for r in range(3):
        p[r] += R[r, 0] * tip[0, 3] + R[r, 1] * tip[1, 3] + R[r, 2] * tip[2, 3]
    for r in range(3):
        for c in range(3):
            tmp[r, c] = R[r, 0] * tip[0, c] + R[r, 1] * tip[1, c] + R[r, 2] * tip[2, c]
    for r in range(3):
        for c in range(3):
            R[r, c] = tmp[r, c]


@njit(cache=True)
def camera_poses(placements, axes, types, tip, q):
    N = q.shape[0]
    out = np.zeros((N, 4, 4))
    R = np.empty((3, 3))
    p = np.empty(3)
    tmp = np.empty((3, 3))
    none_R = np.empty((0, 3, 3))
    none_p = np.empty((0, 3))
    for k in range(N):
        _camera_pose(placements, axes, types, tip, q[k], R, p, tmp, none_R, none_p)
        for r in range(3):
            for c in range(3):
                out[k, r, c] = R[r, c]
            out[k, r, 3] = p[r]
        out[k, 3, 3] = 1.0
    return out


@njit(cache=True, inline="always")
def _sample_margin(R, p, points, fx, fy, cx, cy, width, height, margin, near):
    worst = np.inf
    for j in range(points.shape[0]):
        dx = points[j, 0] - p[0]
        dy = points[j, 1] - p[1]
        dz = points[j, 2] - p[2]
        X = R[0, 0] * dx + R[1, 0] * dy + R[2, 0] * dz
        Y = R[0, 1] * dx + R[1, 1] * dy + R[2, 1] * dz
        Z = R[0, 2] * dx + R[1, 2] * dy + R[2, 2] * dz
        if near >= Z:
            return -np.inf
        u = fx * X / Z + cx
        v = fy * Y / Z + cy
        m = min(u - margin, width - margin - u, v - margin, height - margin - v)
        if m < worst:
            worst = m
    return worst


@njit(cache=True)
def margins_along(
    placements, axes, types, tip, q, points, fx, fy, cx, cy, width, height, margin, near
):
    N = q.shape[0]
    out = np.empty(N)
    R = np.empty((3, 3))
    p = np.empty(3)
    tmp = np.empty((3, 3))
    none_R = np.empty((0, 3, 3))
    none_p = np.empty((0, 3))
    for k in range(N):
        _camera_pose(placements, axes, types, tip, q[k], R, p, tmp, none_R, none_p)
        out[k] = _sample_margin(R, p, points, fx, fy, cx, cy, width, height, margin, near)
    return out


@njit(cache=True, parallel=True)
def margins_batch(
    placements, axes, types, tip, q, points, fx, fy, cx, cy, width, height, margin, near
):
    B = q.shape[0]
    N = q.shape[1]
    out = np.empty((B, N))
    for b in prange(B):
        R = np.empty((3, 3))
        p = np.empty(3)
        tmp = np.empty((3, 3))
        none_R = np.empty((0, 3, 3))
        none_p = np.empty((0, 3))
        for k in range(N):
            _camera_pose(placements, axes, types, tip, q[b, k], R, p, tmp, none_R, none_p)
            out[b, k] = _sample_margin(R, p, points, fx, fy, cx, cy, width, height, margin, near)
    return out


@njit(cache=True)
def project_along(placements, axes, types, tip, q, points, fx, fy, cx, cy):
    N = q.shape[0]
    P = points.shape[0]
    pixels = np.empty((N, P, 2))
    depth = np.empty((N, P))
    R = np.empty((3, 3))
    p = np.empty(3)
    tmp = np.empty((3, 3))
    none_R = np.empty((0, 3, 3))
    none_p = np.empty((0, 3))
    for k in range(N):
        _camera_pose(placements, axes, types, tip, q[k], R, p, tmp, none_R, none_p)
        for j in range(P):
            dx = points[j, 0] - p[0]
            dy = points[j, 1] - p[1]
            dz = points[j, 2] - p[2]
            X = R[0, 0] * dx + R[1, 0] * dy + R[2, 0] * dz
            Y = R[0, 1] * dx + R[1, 1] * dy + R[2, 1] * dz
            Z = R[0, 2] * dx + R[1, 2] * dy + R[2, 2] * dz
            depth[k, j] = Z
            pixels[k, j, 0] = fx * X / Z + cx
            pixels[k, j, 1] = fy * Y / Z + cy
    return pixels, depth


@njit(cache=True)
def _camera_jacobian_into(placements, axes, types, tip, q, R, p, tmp, frames_R, frames_p, J):
    """Camera pose into R, p and the camera-frame (LOCAL) Jacobian (6, n) into J."""
    n = placements.shape[0]
    _camera_pose(placements, axes, types, tip, q, R, p, tmp, frames_R, frames_p)
    for i in range(n):
        # joint axis in the base frame
        w0 = (
            frames_R[i, 0, 0] * axes[i, 0]
            + frames_R[i, 0, 1] * axes[i, 1]
            + frames_R[i, 0, 2] * axes[i, 2]
        )
        w1 = (
            frames_R[i, 1, 0] * axes[i, 0]
            + frames_R[i, 1, 1] * axes[i, 1]
            + frames_R[i, 1, 2] * axes[i, 2]
        )
        w2 = (
            frames_R[i, 2, 0] * axes[i, 0]
            + frames_R[i, 2, 1] * axes[i, 1]
            + frames_R[i, 2, 2] * axes[i, 2]
        )
        if types[i] == 0:
            rx = p[0] - frames_p[i, 0]
            ry = p[1] - frames_p[i, 1]
            rz = p[2] - frames_p[i, 2]
            v0 = w1 * rz - w2 * ry
            v1 = w2 * rx - w0 * rz
            v2 = w0 * ry - w1 * rx
            a0, a1, a2 = w0, w1, w2
        else:
            v0, v1, v2 = w0, w1, w2
            a0, a1, a2 = 0.0, 0.0, 0.0
        # express in the camera frame: R^T
        for r in range(3):
            J[r, i] = R[0, r] * v0 + R[1, r] * v1 + R[2, r] * v2
            J[3 + r, i] = R[0, r] * a0 + R[1, r] * a1 + R[2, r] * a2


@njit(cache=True)
def camera_jacobian(placements, axes, types, tip, q):
    n = placements.shape[0]
    R = np.empty((3, 3))
    p = np.empty(3)
    tmp = np.empty((3, 3))
    frames_R = np.empty((n, 3, 3))
    frames_p = np.empty((n, 3))
    J = np.empty((6, n))
    _camera_jacobian_into(placements, axes, types, tip, q, R, p, tmp, frames_R, frames_p, J)
    return J
