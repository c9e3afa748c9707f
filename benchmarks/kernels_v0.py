"""Frozen copy of visway._kernels before the issue-5 speed work (for before/after figures).
Compiled without the on-disk cache (it is imported under two module names).

The chain arguments are those of :class:`visway.kinematics.robot.KinematicChain`:
``placements`` (n, 4, 4), ``axes`` (n, 3), ``joint_types`` (n,) int64 (0 revolute,
1 prismatic) and ``tip`` (4, 4), the camera in the last joint frame. Every kernel here
has a plain NumPy/Pinocchio twin in :mod:`visway.vision.visibility` and a test that they agree.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=False, inline="always")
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


@njit(cache=False)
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


@njit(cache=False)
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


@njit(cache=False, inline="always")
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


@njit(cache=False)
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


@njit(cache=False, parallel=True)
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


@njit(cache=False)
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


@njit(cache=False)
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


@njit(cache=False)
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


# ----------------------------------------------------------------------------- virtual IBVS
IBVS_RUNNING = -1
IBVS_CONVERGED = 0
IBVS_LOCAL_MINIMUM = 1
IBVS_JOINT_LIMIT = 2
IBVS_TARGET_LOST = 3
IBVS_DIVERGED = 4
IBVS_ITERATION_CAP = 5


@njit(cache=False)
def dls_inverse(J, epsilon, damping_max, use_dls):
    """Damped least-squares inverse (Chiaverini & Siciliano) and the smallest singular value.

    Damping ``mu^2 = (1 - (s_min / epsilon)^2) * damping_max^2`` when ``s_min < epsilon``,
    zero otherwise. With ``use_dls`` False: the plain pseudo-inverse (cut at 1e-12).
    """
    U, S, Vt = np.linalg.svd(J, full_matrices=False)
    s_min = S[S.shape[0] - 1]
    mu2 = 0.0
    if use_dls and s_min < epsilon:
        ratio = s_min / epsilon
        mu2 = (1.0 - ratio * ratio) * damping_max * damping_max
    k = S.shape[0]
    inv = np.zeros((J.shape[1], J.shape[0]))
    for i in range(k):
        s = S[i]
        if mu2 > 0.0:
            f = s / (s * s + mu2)
        elif s > 1e-12:
            f = 1.0 / s
        else:
            f = 0.0
        for r in range(J.shape[1]):
            vr = Vt[i, r] * f
            for c in range(J.shape[0]):
                inv[r, c] += vr * U[c, i]
    return inv, s_min


@njit(cache=False)
def ibvs_run(
    placements,
    axes,
    types,
    tip,
    q0,
    points,
    target_xy,
    desired_R,
    desired_p,
    gain,
    dt,
    max_iterations,
    lower,
    upper,
    epsilon,
    damping_max,
    use_dls,
    fx,
    fy,
    cx,
    cy,
    width,
    height,
    margin,
    near,
    tol_px,
    tol_position,
    tol_rotation,
    stall_window,
    stall_ratio,
    diverge_ratio,
):
    """Virtual IBVS (eqs. 8-12) integrated in joint space.

    Returns (path (K, n), pixel_rms (K,), sigma_min (K,), status, iterations).
    """
    n = placements.shape[0]
    P = points.shape[0]
    path = np.empty((max_iterations + 1, n))
    rms = np.empty(max_iterations + 1)
    sig = np.empty(max_iterations + 1)
    q = q0.copy()
    R = np.empty((3, 3))
    p = np.empty(3)
    tmp = np.empty((3, 3))
    frames_R = np.empty((n, 3, 3))
    frames_p = np.empty((n, 3))
    J = np.empty((6, n))
    L = np.empty((2 * P, 6))
    e = np.empty(2 * P)
    status = IBVS_ITERATION_CAP
    k = 0
    initial_rms = 0.0
    for k in range(max_iterations + 1):
        for i in range(n):
            path[k, i] = q[i]
        _camera_jacobian_into(placements, axes, types, tip, q, R, p, tmp, frames_R, frames_p, J)
        worst = np.inf
        err2 = 0.0
        behind = False
        for j in range(P):
            dx = points[j, 0] - p[0]
            dy = points[j, 1] - p[1]
            dz = points[j, 2] - p[2]
            X = R[0, 0] * dx + R[1, 0] * dy + R[2, 0] * dz
            Y = R[0, 1] * dx + R[1, 1] * dy + R[2, 1] * dz
            Z = R[0, 2] * dx + R[1, 2] * dy + R[2, 2] * dz
            if near >= Z:
                behind = True
                Z = near
            x = X / Z
            y = Y / Z
            u = fx * x + cx
            v = fy * y + cy
            m = min(u - margin, width - margin - u, v - margin, height - margin - v)
            worst = min(worst, m)
            ex = x - target_xy[j, 0]
            ey = y - target_xy[j, 1]
            e[2 * j] = ex
            e[2 * j + 1] = ey
            err2 += (ex * fx) ** 2 + (ey * fy) ** 2
            L[2 * j, 0] = -1.0 / Z
            L[2 * j, 1] = 0.0
            L[2 * j, 2] = x / Z
            L[2 * j, 3] = x * y
            L[2 * j, 4] = -(1.0 + x * x)
            L[2 * j, 5] = y
            L[2 * j + 1, 0] = 0.0
            L[2 * j + 1, 1] = -1.0 / Z
            L[2 * j + 1, 2] = y / Z
            L[2 * j + 1, 3] = 1.0 + y * y
            L[2 * j + 1, 4] = -x * y
            L[2 * j + 1, 5] = -x
        rms[k] = np.sqrt(err2 / P)
        Jinv, s_min = dls_inverse(J, epsilon, damping_max, use_dls)
        sig[k] = s_min
        if k == 0:
            initial_rms = rms[0]
        if not np.isfinite(rms[k]) or rms[k] > diverge_ratio * max(initial_rms, 1.0):
            status = IBVS_DIVERGED
            break
        if behind or worst < 0.0:
            status = IBVS_TARGET_LOST
            break
        out = False
        for i in range(n):
            if q[i] < lower[i] or q[i] > upper[i]:
                out = True
        if out:
            status = IBVS_JOINT_LIMIT
            break
        if rms[k] < tol_px:
            # camera pose error against the desired pose
            perr = np.sqrt(
                (p[0] - desired_p[0]) ** 2 + (p[1] - desired_p[1]) ** 2 + (p[2] - desired_p[2]) ** 2
            )
            tr = 0.0
            for r in range(3):
                for c in range(3):
                    tr += R[r, c] * desired_R[r, c]
            cos = min(1.0, max(-1.0, (tr - 1.0) / 2.0))
            if perr < tol_position and np.arccos(cos) < tol_rotation:
                status = IBVS_CONVERGED
                break
            status = IBVS_LOCAL_MINIMUM
            break
        if k >= stall_window and rms[k] > stall_ratio * rms[k - stall_window]:
            status = IBVS_LOCAL_MINIMUM
            break
        if k == max_iterations:
            status = IBVS_ITERATION_CAP
            break
        # camera twist v = -gain * L^+ e, via normal equations (L has full column rank)
        A = L.T @ L
        b = L.T @ e
        v = np.linalg.solve(A, b)
        for i in range(6):
            v[i] = -gain * v[i]
        for i in range(n):
            acc = 0.0
            for c in range(6):
                acc += Jinv[i, c] * v[c]
            q[i] += dt * acc
    return path[: k + 1].copy(), rms[: k + 1].copy(), sig[: k + 1].copy(), status, k
