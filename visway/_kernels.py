"""Numba kernels (private). Arrays, scalars and NamedTuples in, arrays out; no Pinocchio objects.

Arguments that travel together come as the NamedTuples below (Numba passes them as
structs): :class:`Chain` is :meth:`visway.kinematics.robot.KinematicChain.kernel_chain`,
:class:`Intrinsics` is :meth:`visway.vision.camera.Camera.kernel_intrinsics`. They are
defined here, not in another module, so that the on-disk cache sees when they change.

The kernels unpack these tuples by position, never by name, so they take a plain tuple
of the same fields as well (``astuple()``). Numba types a NamedTuple argument on every
call by reading its class and field names (about 0.6 us), a plain tuple by its items
alone, so the wrappers that call kernels often and for microseconds each,
:class:`visway.vision.visibility.VisibilityChecker` (once per trajectory) and
:class:`visway.kinematics.ik_numeric.NumericIkSolver` (once per IK query), keep and pass
plain tuples.

Every kernel here has a plain NumPy/Pinocchio twin and a test that they agree;
``_kernels.pyi`` gives mypy their signatures (it cannot see through ``njit``).
"""

from __future__ import annotations

# First: choose a writable folder for Numba's cache before numba is imported (a read-only
# installation); CACHE is False when there is none.
from visway._numba_cache import CACHE  # isort: skip

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from visway.typing import FloatArray, IntArray


class Chain(NamedTuple):
    """A serial chain as arrays (:class:`visway.kinematics.robot.KinematicChain`).

    Attributes:
        placements: (n, 4, 4) joint placements in the parent joint frame.
        axes: (n, 3) unit joint axes in the joint frame.
        types: (n,) int64 joint types, 0 revolute, 1 prismatic.
        tip: (4, 4) pose of the camera (or the flange) in the last joint frame.
    """

    placements: FloatArray
    axes: FloatArray
    types: IntArray
    tip: FloatArray

    def astuple(self) -> tuple[FloatArray, FloatArray, IntArray, FloatArray]:
        """The fields as a plain tuple (faster for Numba to type; see the module text)."""
        return tuple(self)


class Intrinsics(NamedTuple):
    """A pinhole camera and its visibility box (:class:`visway.vision.camera.Camera`).

    Attributes:
        fx: Focal length along u [px].
        fy: Focal length along v [px].
        cx: Principal point u [px].
        cy: Principal point v [px].
        width: Image width [px].
        height: Image height [px].
        margin: Forbidden border inside the image [px].
        near: Smallest depth of a visible point [m].
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: float
    height: float
    margin: float
    near: float

    def astuple(self) -> tuple[float, float, float, float, float, float, float, float]:
        """The fields as a plain tuple (faster for Numba to type; see the module text)."""
        return tuple(self)


class IbvsParams(NamedTuple):
    """Settings of :func:`ibvs_run` (:class:`visway.planning.ibvs.IbvsOptions`).

    Attributes:
        lower: (n,) lower joint limits [rad]; the loop stops outside them.
        upper: (n,) upper joint limits [rad].
        gain: Convergence rate lambda [1/s].
        dt: Integration step [s].
        max_iterations: Iteration cap.
        epsilon: Singular value below which damping starts.
        damping_max: Damping factor at a singularity.
        use_dls: Damped least squares (True) or the plain pseudo-inverse.
        tol_px: Converged below this RMS pixel error [px]...
        tol_position: ...and this camera position error [m]...
        tol_rotation: ...and this camera rotation error [rad].
        stall_window: Iterations over which progress is judged.
        stall_ratio: Local minimum when the error is above this fraction of the error
            ``stall_window`` iterations before.
        diverge_ratio: Diverged above this multiple of the initial error (at least 1 px).
    """

    lower: FloatArray
    upper: FloatArray
    gain: float
    dt: float
    max_iterations: int
    epsilon: float
    damping_max: float
    use_dls: bool
    tol_px: float
    tol_position: float
    tol_rotation: float
    stall_window: int
    stall_ratio: float
    diverge_ratio: float


class IbvsGoal(NamedTuple):
    """What :func:`ibvs_run` servoes to.

    Attributes:
        points: (P, 3) target vertices in the base frame [m].
        target_xy: (P, 2) their desired normalised image coordinates.
        desired_rotation: (3, 3) desired camera rotation in the base frame (convergence test).
        desired_position: (3,) desired camera position in the base frame [m].
    """

    points: FloatArray
    target_xy: FloatArray
    desired_rotation: FloatArray
    desired_position: FloatArray


class DlsParams(NamedTuple):
    """Settings of :func:`ik_dls_runs` (:class:`visway.kinematics.ik_numeric.NumericIk`).

    Attributes:
        lower: (n,) lower joint limits [rad or m]; every step is clamped to them.
        upper: (n,) upper joint limits [rad or m].
        window: (n,) start of the turn [rad] each revolute joint is wrapped into.
        tolerance: Accepted position [m] and rotation [rad] error.
        max_iterations: Iterations per run.
        damping: Weight ``w`` of the damping ``lambda = w e^T e + 1e-12``.
        max_step: Longest joint step per iteration [rad]; longer steps are scaled down.
    """

    lower: FloatArray
    upper: FloatArray
    window: FloatArray
    tolerance: float
    max_iterations: int
    damping: float
    max_step: float

    def astuple(self) -> tuple[FloatArray, FloatArray, FloatArray, float, int, float, float]:
        """The fields as a plain tuple (faster for Numba to type; see the module text)."""
        return tuple(self)


@njit(cache=CACHE, inline="always")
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


@njit(cache=CACHE, inline="always")
def _camera_pose(chain, q, R, p, tmp, frames_R, frames_p):
    """Camera pose into R, p; if frames_R has n rows, also the joint frames (after motion)."""
    placements, axes, types, tip = chain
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
    _apply_tip(R, p, tip, tmp)


@njit(cache=CACHE, inline="always")
def _apply_tip(R, p, tip, tmp):
    """The flange-to-camera transform ``tip`` (4, 4) applied to the pose ``(R, p)``."""
    for r in range(3):
        p[r] += R[r, 0] * tip[0, 3] + R[r, 1] * tip[1, 3] + R[r, 2] * tip[2, 3]
    for r in range(3):
        for c in range(3):
            tmp[r, c] = R[r, 0] * tip[0, c] + R[r, 1] * tip[1, c] + R[r, 2] * tip[2, c]
    for r in range(3):
        for c in range(3):
            R[r, c] = tmp[r, c]


@njit(cache=CACHE)
def camera_poses(chain, q):
    N = q.shape[0]
    out = np.zeros((N, 4, 4))
    R = np.empty((3, 3))
    p = np.empty(3)
    tmp = np.empty((3, 3))
    none_R = np.empty((0, 3, 3))
    none_p = np.empty((0, 3))
    for k in range(N):
        _camera_pose(chain, q[k], R, p, tmp, none_R, none_p)
        for r in range(3):
            for c in range(3):
                out[k, r, c] = R[r, c]
            out[k, r, 3] = p[r]
        out[k, 3, 3] = 1.0
    return out


@njit(cache=CACHE, inline="always")
def _in_camera(R, p, points, j):
    """Vertex ``j`` of ``points`` (P, 3) [m] in the camera frame: ``R^T (point - p)`` [m]."""
    dx = points[j, 0] - p[0]
    dy = points[j, 1] - p[1]
    dz = points[j, 2] - p[2]
    X = R[0, 0] * dx + R[1, 0] * dy + R[2, 0] * dz
    Y = R[0, 1] * dx + R[1, 1] * dy + R[2, 1] * dz
    Z = R[0, 2] * dx + R[1, 2] * dy + R[2, 2] * dz
    return X, Y, Z


@njit(cache=CACHE, inline="always")
def _pixel_margin(cam, X, Y, Z):
    """Pixel ``(u, v)`` [px] of a camera-frame point [m] and its margin [px] to the border.

    The margin is ``min(u - m, W - m - u, v - m, H - m - v)``; the caller tests the depth
    ``Z`` against ``near``. Every projection and margin of the kernels is this arithmetic.
    """
    fx, fy, cx, cy, width, height, margin, _ = cam
    u = fx * X / Z + cx
    v = fy * Y / Z + cy
    return u, v, min(u - margin, width - margin - u, v - margin, height - margin - v)


@njit(cache=CACHE, inline="always")
def _sample_margin(R, p, points, cam):
    """Margin [px] of the camera pose ``(R, p)``: the per-sample form of ``_block_margins``."""
    worst = np.inf
    for j in range(points.shape[0]):
        X, Y, Z = _in_camera(R, p, points, j)
        if cam[7] >= Z:
            return -np.inf
        m = _pixel_margin(cam, X, Y, Z)[2]
        if m < worst:
            worst = m
    return worst


# ----------------------------------------------------------------------------- margins, blocked
# The margin kernels run a block of samples at a time, joint by joint, so that the arithmetic
# vectorises across samples (sin/cos stay scalar libm calls: they are the floor). Every value
# goes through exactly the operations of ``_apply_joint`` / ``_sample_margin`` in the same order,
# so the results are bit-identical to the per-sample path; ``error_model="numpy"`` only lets a
# division by a zero depth (whose sample is -inf anyway) through without a Python exception.
_KIND_REVOLUTE_Z = 0
_KIND_REVOLUTE = 1
_KIND_PRISMATIC = 2
#: Samples per block (state: 16 x 256 doubles = 32 KiB, plus sin/cos).
MARGIN_BLOCK = 256


@njit(cache=CACHE)
def _joint_kinds(axes, types):
    n = types.shape[0]
    kinds = np.empty(n, dtype=np.int64)
    for i in range(n):
        if types[i] == 0:
            if axes[i, 0] == 0.0 and axes[i, 1] == 0.0 and axes[i, 2] == 1.0:
                kinds[i] = _KIND_REVOLUTE_Z
            else:
                kinds[i] = _KIND_REVOLUTE
        else:
            kinds[i] = _KIND_PRISMATIC
    return kinds


@njit(cache=CACHE, inline="always", error_model="numpy")
def _block_pre(st, kk, pl, i):
    """``p + R t`` and ``R @ placement_R`` of sample ``kk`` (the first half of a joint)."""
    r00 = st[0, kk]
    r01 = st[1, kk]
    r02 = st[2, kk]
    r10 = st[3, kk]
    r11 = st[4, kk]
    r12 = st[5, kk]
    r20 = st[6, kk]
    r21 = st[7, kk]
    r22 = st[8, kk]
    t0 = pl[i, 0, 3]
    t1 = pl[i, 1, 3]
    t2 = pl[i, 2, 3]
    p0 = st[9, kk] + (r00 * t0 + r01 * t1 + r02 * t2)
    p1 = st[10, kk] + (r10 * t0 + r11 * t1 + r12 * t2)
    p2 = st[11, kk] + (r20 * t0 + r21 * t1 + r22 * t2)
    a00 = r00 * pl[i, 0, 0] + r01 * pl[i, 1, 0] + r02 * pl[i, 2, 0]
    a01 = r00 * pl[i, 0, 1] + r01 * pl[i, 1, 1] + r02 * pl[i, 2, 1]
    a02 = r00 * pl[i, 0, 2] + r01 * pl[i, 1, 2] + r02 * pl[i, 2, 2]
    a10 = r10 * pl[i, 0, 0] + r11 * pl[i, 1, 0] + r12 * pl[i, 2, 0]
    a11 = r10 * pl[i, 0, 1] + r11 * pl[i, 1, 1] + r12 * pl[i, 2, 1]
    a12 = r10 * pl[i, 0, 2] + r11 * pl[i, 1, 2] + r12 * pl[i, 2, 2]
    a20 = r20 * pl[i, 0, 0] + r21 * pl[i, 1, 0] + r22 * pl[i, 2, 0]
    a21 = r20 * pl[i, 0, 1] + r21 * pl[i, 1, 1] + r22 * pl[i, 2, 1]
    a22 = r20 * pl[i, 0, 2] + r21 * pl[i, 1, 2] + r22 * pl[i, 2, 2]
    return p0, p1, p2, a00, a01, a02, a10, a11, a12, a20, a21, a22


@njit(cache=CACHE, inline="always", error_model="numpy")
def _block_joint(st, sc, placements, axes, kind, i, q, start, count):
    """Apply joint ``i`` to the block state ``st`` (rows: R row-major 0-8, p 9-11)."""
    if kind == _KIND_REVOLUTE_Z:
        for kk in range(count):
            p0, p1, p2, a00, a01, a02, a10, a11, a12, a20, a21, a22 = _block_pre(
                st, kk, placements, i
            )
            s = sc[0, kk]
            co = sc[1, kk]
            st[0, kk] = co * a00 + s * a01
            st[1, kk] = -s * a00 + co * a01
            st[2, kk] = a02
            st[3, kk] = co * a10 + s * a11
            st[4, kk] = -s * a10 + co * a11
            st[5, kk] = a12
            st[6, kk] = co * a20 + s * a21
            st[7, kk] = -s * a20 + co * a21
            st[8, kk] = a22
            st[9, kk] = p0
            st[10, kk] = p1
            st[11, kk] = p2
    elif kind == _KIND_REVOLUTE:
        ax = axes[i, 0]
        ay = axes[i, 1]
        az = axes[i, 2]
        for kk in range(count):
            p0, p1, p2, a00, a01, a02, a10, a11, a12, a20, a21, a22 = _block_pre(
                st, kk, placements, i
            )
            s = sc[0, kk]
            co = sc[1, kk]
            kc = 1.0 - co
            m00 = co + kc * ax * ax
            m01 = kc * ax * ay - s * az
            m02 = kc * ax * az + s * ay
            m10 = kc * ay * ax + s * az
            m11 = co + kc * ay * ay
            m12 = kc * ay * az - s * ax
            m20 = kc * az * ax - s * ay
            m21 = kc * az * ay + s * ax
            m22 = co + kc * az * az
            st[0, kk] = a00 * m00 + a01 * m10 + a02 * m20
            st[1, kk] = a00 * m01 + a01 * m11 + a02 * m21
            st[2, kk] = a00 * m02 + a01 * m12 + a02 * m22
            st[3, kk] = a10 * m00 + a11 * m10 + a12 * m20
            st[4, kk] = a10 * m01 + a11 * m11 + a12 * m21
            st[5, kk] = a10 * m02 + a11 * m12 + a12 * m22
            st[6, kk] = a20 * m00 + a21 * m10 + a22 * m20
            st[7, kk] = a20 * m01 + a21 * m11 + a22 * m21
            st[8, kk] = a20 * m02 + a21 * m12 + a22 * m22
            st[9, kk] = p0
            st[10, kk] = p1
            st[11, kk] = p2
    else:
        ax = axes[i, 0]
        ay = axes[i, 1]
        az = axes[i, 2]
        for kk in range(count):
            p0, p1, p2, a00, a01, a02, a10, a11, a12, a20, a21, a22 = _block_pre(
                st, kk, placements, i
            )
            qi = q[start + kk, i]
            st[0, kk] = a00
            st[1, kk] = a01
            st[2, kk] = a02
            st[3, kk] = a10
            st[4, kk] = a11
            st[5, kk] = a12
            st[6, kk] = a20
            st[7, kk] = a21
            st[8, kk] = a22
            st[9, kk] = p0 + (a00 * ax + a01 * ay + a02 * az) * qi
            st[10, kk] = p1 + (a10 * ax + a11 * ay + a12 * az) * qi
            st[11, kk] = p2 + (a20 * ax + a21 * ay + a22 * az) * qi


@njit(cache=CACHE, inline="always", error_model="numpy")
def _block_margins(chain, kinds, q, start, count, points, cam, st, sc, out):
    """Margins of samples ``q[start:start + count]`` into ``out[start:start + count]``."""
    placements, axes, _, tip = chain
    near = cam[7]
    n = placements.shape[0]
    for kk in range(count):
        st[0, kk] = 1.0
        st[1, kk] = 0.0
        st[2, kk] = 0.0
        st[3, kk] = 0.0
        st[4, kk] = 1.0
        st[5, kk] = 0.0
        st[6, kk] = 0.0
        st[7, kk] = 0.0
        st[8, kk] = 1.0
        st[9, kk] = 0.0
        st[10, kk] = 0.0
        st[11, kk] = 0.0
    for i in range(n):
        kind = kinds[i]
        if kind != _KIND_PRISMATIC:
            for kk in range(count):
                qi = q[start + kk, i]
                sc[0, kk] = np.sin(qi)
                sc[1, kk] = np.cos(qi)
        _block_joint(st, sc, placements, axes, kind, i, q, start, count)
    t0 = tip[0, 3]
    t1 = tip[1, 3]
    t2 = tip[2, 3]
    b00 = tip[0, 0]
    b01 = tip[0, 1]
    b02 = tip[0, 2]
    b10 = tip[1, 0]
    b11 = tip[1, 1]
    b12 = tip[1, 2]
    b20 = tip[2, 0]
    b21 = tip[2, 1]
    b22 = tip[2, 2]
    for kk in range(count):
        r00 = st[0, kk]
        r01 = st[1, kk]
        r02 = st[2, kk]
        r10 = st[3, kk]
        r11 = st[4, kk]
        r12 = st[5, kk]
        r20 = st[6, kk]
        r21 = st[7, kk]
        r22 = st[8, kk]
        st[9, kk] += r00 * t0 + r01 * t1 + r02 * t2
        st[10, kk] += r10 * t0 + r11 * t1 + r12 * t2
        st[11, kk] += r20 * t0 + r21 * t1 + r22 * t2
        st[0, kk] = r00 * b00 + r01 * b10 + r02 * b20
        st[1, kk] = r00 * b01 + r01 * b11 + r02 * b21
        st[2, kk] = r00 * b02 + r01 * b12 + r02 * b22
        st[3, kk] = r10 * b00 + r11 * b10 + r12 * b20
        st[4, kk] = r10 * b01 + r11 * b11 + r12 * b21
        st[5, kk] = r10 * b02 + r11 * b12 + r12 * b22
        st[6, kk] = r20 * b00 + r21 * b10 + r22 * b20
        st[7, kk] = r20 * b01 + r21 * b11 + r22 * b21
        st[8, kk] = r20 * b02 + r21 * b12 + r22 * b22
        st[12, kk] = np.inf  # worst margin so far
        st[13, kk] = 0.0  # 1.0 once a vertex is not in front of the camera
    for j in range(points.shape[0]):
        w0 = points[j, 0]
        w1 = points[j, 1]
        w2 = points[j, 2]
        for kk in range(count):
            dx = w0 - st[9, kk]
            dy = w1 - st[10, kk]
            dz = w2 - st[11, kk]
            X = st[0, kk] * dx + st[3, kk] * dy + st[6, kk] * dz
            Y = st[1, kk] * dx + st[4, kk] * dy + st[7, kk] * dz
            Z = st[2, kk] * dx + st[5, kk] * dy + st[8, kk] * dz
            m = _pixel_margin(cam, X, Y, Z)[2]
            worst = st[12, kk]
            st[12, kk] = m if m < worst else worst
            st[13, kk] = 1.0 if near >= Z else st[13, kk]
    for kk in range(count):
        out[start + kk] = -np.inf if st[13, kk] != 0.0 else st[12, kk]


@njit(cache=CACHE, error_model="numpy")
def margins_along(chain, q, points, cam):
    N = q.shape[0]
    out = np.empty(N)
    _, axes, types, _ = chain
    kinds = _joint_kinds(axes, types)
    st = np.empty((14, MARGIN_BLOCK))
    sc = np.empty((2, MARGIN_BLOCK))
    for start in range(0, N, MARGIN_BLOCK):
        count = min(MARGIN_BLOCK, N - start)
        _block_margins(chain, kinds, q, start, count, points, cam, st, sc, out)
    return out


@njit(cache=CACHE, parallel=True, error_model="numpy")
def margins_batch(chain, q, points, cam):
    B = q.shape[0]
    N = q.shape[1]
    out = np.empty((B, N))
    _, axes, types, _ = chain
    kinds = _joint_kinds(axes, types)
    for b in prange(B):
        st = np.empty((14, MARGIN_BLOCK))
        sc = np.empty((2, MARGIN_BLOCK))
        qb = q[b]
        ob = out[b]
        for start in range(0, N, MARGIN_BLOCK):
            count = min(MARGIN_BLOCK, N - start)
            _block_margins(chain, kinds, qb, start, count, points, cam, st, sc, ob)
    return out


@njit(cache=CACHE)
def project_along(chain, q, points, cam):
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
        _camera_pose(chain, q[k], R, p, tmp, none_R, none_p)
        for j in range(P):
            X, Y, Z = _in_camera(R, p, points, j)
            u, v, _ = _pixel_margin(cam, X, Y, Z)
            depth[k, j] = Z
            pixels[k, j, 0] = u
            pixels[k, j, 1] = v
    return pixels, depth


@njit(cache=CACHE)
def _camera_jacobian_into(chain, q, R, p, tmp, frames_R, frames_p, J):
    """Camera pose into R, p and the camera-frame (LOCAL) Jacobian (6, n) into J."""
    _, axes, types, _ = chain
    n = axes.shape[0]
    _camera_pose(chain, q, R, p, tmp, frames_R, frames_p)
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


@njit(cache=CACHE)
def _jacobian_buffers(n):
    """Scratch arrays of ``_camera_jacobian_into`` for an n-joint chain: R, p, tmp, frames, J."""
    return (
        np.empty((3, 3)),
        np.empty(3),
        np.empty((3, 3)),
        np.empty((n, 3, 3)),
        np.empty((n, 3)),
        np.empty((6, n)),
    )


@njit(cache=CACHE)
def camera_jacobian(chain, q):
    n = chain[0].shape[0]
    R, p, tmp, frames_R, frames_p, J = _jacobian_buffers(n)
    _camera_jacobian_into(chain, q, R, p, tmp, frames_R, frames_p, J)
    return J


# ----------------------------------------------------------------------------- virtual IBVS
IBVS_RUNNING = -1
IBVS_CONVERGED = 0
IBVS_LOCAL_MINIMUM = 1
IBVS_JOINT_LIMIT = 2
IBVS_TARGET_LOST = 3
IBVS_DIVERGED = 4
IBVS_ITERATION_CAP = 5


@njit(cache=CACHE)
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


@njit(cache=CACHE)
def _damping(J, epsilon, damping_max, use_dls):
    """Smallest singular value of J (via the smaller Gram matrix) and the DLS damping mu^2."""
    gram = J @ J.T if J.shape[1] >= J.shape[0] else J.T @ J
    return _damping_from_gram(gram, epsilon, damping_max, use_dls)


@njit(cache=CACHE)
def _damping_from_gram(gram, epsilon, damping_max, use_dls):
    """Like :func:`_damping`, from the Gram matrix ``J J^T`` (or ``J^T J``)."""
    s_min = np.sqrt(max(np.linalg.eigvalsh(gram)[0], 0.0))
    mu2 = 0.0
    if use_dls and s_min < epsilon:
        ratio = s_min / epsilon
        mu2 = (1.0 - ratio * ratio) * damping_max * damping_max
    return s_min, mu2


@njit(cache=CACHE)
def _dls_apply(J, v, s_min, mu2, epsilon, damping_max, use_dls):
    """``J^# v`` with the damped least-squares inverse, without an SVD.

    ``J^T (J J^T + mu^2 I)^-1 v`` (or ``(J^T J + mu^2 I)^-1 J^T v`` for fewer joints than
    6), which equals :func:`dls_inverse` ``@ v``; exact pseudo-inverse when mu = 0 and J has
    full rank. Falls back to the SVD form where the plain pseudo-inverse meets rank loss.
    """
    if mu2 == 0.0 and s_min < 1e-9:
        inv, _ = dls_inverse(J, epsilon, damping_max, use_dls)
        return inv @ v
    m = J.shape[0]
    n = J.shape[1]
    if n >= m:
        gram = J @ J.T
        for i in range(m):
            gram[i, i] += mu2
        return J.T @ np.linalg.solve(gram, v)
    gram = J.T @ J
    for i in range(n):
        gram[i, i] += mu2
    return np.linalg.solve(gram, J.T @ v)


@njit(cache=CACHE)
def ibvs_run(chain, cam, params, goal, q0):
    """Virtual IBVS (eqs. 8-12) integrated in joint space from ``q0`` (n,) [rad].

    Returns (path (K, n), pixel_rms (K,), sigma_min (K,), status, iterations).
    """
    fx, fy, _, _, _, _, _, near = cam
    (
        lower, upper, gain, dt, max_iterations, epsilon, damping_max, use_dls,
        tol_px, tol_position, tol_rotation, stall_window, stall_ratio, diverge_ratio,
    ) = params  # fmt: skip
    points, target_xy, desired_R, desired_p = goal
    n = chain[0].shape[0]
    P = points.shape[0]
    path = np.empty((max_iterations + 1, n))
    rms = np.empty(max_iterations + 1)
    sig = np.empty(max_iterations + 1)
    q = q0.copy()
    R, p, tmp, frames_R, frames_p, J = _jacobian_buffers(n)
    L = np.empty((2 * P, 6))
    e = np.empty(2 * P)
    A6 = np.empty((6, 6))
    b6 = np.empty(6)
    status = IBVS_ITERATION_CAP
    k = 0
    initial_rms = 0.0
    for k in range(max_iterations + 1):
        for i in range(n):
            path[k, i] = q[i]
        _camera_jacobian_into(chain, q, R, p, tmp, frames_R, frames_p, J)
        worst = np.inf
        err2 = 0.0
        behind = False
        for j in range(P):
            X, Y, Z = _in_camera(R, p, points, j)
            if near >= Z:
                behind = True
                Z = near
            x = X / Z
            y = Y / Z
            worst = min(worst, _pixel_margin(cam, X, Y, Z)[2])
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
        gram = J @ J.T if n >= 6 else J.T @ J
        s_min, mu2 = _damping_from_gram(gram, epsilon, damping_max, use_dls)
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
        for r in range(6):
            acc = 0.0
            for i2 in range(2 * P):
                acc += L[i2, r] * e[i2]
            b6[r] = acc
            for c in range(r, 6):
                acc = 0.0
                for i2 in range(2 * P):
                    acc += L[i2, r] * L[i2, c]
                A6[r, c] = acc
                A6[c, r] = acc
        v = np.linalg.solve(A6, b6)
        for i in range(6):
            v[i] = -gain * v[i]
        if mu2 == 0.0 and s_min < 1e-9:
            qdot = _dls_apply(J, v, s_min, mu2, epsilon, damping_max, use_dls)
        else:
            for i2 in range(gram.shape[0]):
                gram[i2, i2] += mu2
            qdot = J.T @ np.linalg.solve(gram, v) if n >= 6 else np.linalg.solve(gram, J.T @ v)
        for i in range(n):
            q[i] += dt * qdot[i]
    return path[: k + 1].copy(), rms[: k + 1].copy(), sig[: k + 1].copy(), status, k


# ----------------------------------------------------------------------------- A465 closed-form IK
# Twin of :func:`visway.kinematics.ik_a465.a465_ik_reference` (pure Python ``math``): same algorithm, branch
# order, tolerances, singular handling and FK check of every candidate. The scalar ``np.*`` calls
# lower to the same libm functions as ``math.*`` (``hypot`` is libm's here, CPython has its own:
# they can differ by 1 ulp). ``params`` is ``_KERNEL_PARAMS`` of :mod:`visway.kinematics.ik_a465`; the DH
# constants come in as data, not globals, so the on-disk cache never holds a stale table.
A465_IK_NO_CANDIDATE = 0
A465_IK_UNREACHABLE = -1
A465_IK_NOT_CLEAN = -2


@njit(cache=CACHE, inline="always")
def _a465_wrap(angle):
    """``angle`` wrapped to ``(-pi, pi]``: CPython's ``math.remainder(angle, 2 pi) + 0.0``."""
    two_pi = 2.0 * np.pi
    absx = abs(angle)
    m = np.fmod(absx, two_pi)
    c = two_pi - m
    if m < c:
        r = m
    elif m > c:
        r = -c
    else:  # half way: the even multiple
        r = m - 2.0 * np.fmod(0.5 * (absx - m), two_pi)
    wrapped = np.copysign(1.0, angle) * r + 0.0  # + 0.0 turns -0.0 into 0.0
    return wrapped + two_pi if wrapped <= -np.pi else wrapped


@njit(cache=CACHE, inline="always")
def _a465_is_clean(pose, ortho):
    """Finite, last row exactly ``[0, 0, 0, 1]``, rotation orthonormal to ``ortho``, det > 0."""
    if pose[3, 0] != 0.0 or pose[3, 1] != 0.0 or pose[3, 2] != 0.0 or pose[3, 3] != 1.0:
        return False
    a, b, c, x = pose[0, 0], pose[0, 1], pose[0, 2], pose[0, 3]
    d, e, f, y = pose[1, 0], pose[1, 1], pose[1, 2], pose[1, 3]
    g, h, i, z = pose[2, 0], pose[2, 1], pose[2, 2], pose[2, 3]
    # A non-finite entry makes the sum non-finite (inf - inf is nan).
    if not np.isfinite(a + b + c + d + e + f + g + h + i + x + y + z):
        return False
    if (
        abs(a * a + d * d + g * g - 1.0) > ortho
        or abs(b * b + e * e + h * h - 1.0) > ortho
        or abs(c * c + f * f + i * i - 1.0) > ortho
        or abs(a * b + d * e + g * h) > ortho
        or abs(a * c + d * f + g * i) > ortho
        or abs(b * c + e * f + h * i) > ortho
    ):
        return False
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    return det > 0.0


@njit(cache=CACHE, inline="always")
def _a465_arm(q1, q2, q3, d1, a2, d4):
    """``R_03`` rows 0-1, ``(sin, cos)(q2 + q3)`` and the wrist centre [m] (``_arm``)."""
    c1, s1 = np.cos(q1), np.sin(q1)
    c2, s2 = np.cos(q2), np.sin(q2)
    c23, s23 = np.cos(q2 + q3), np.sin(q2 + q3)
    reach = a2 * s2 + d4 * s23
    return (
        -c1 * c23,
        s1,
        c1 * s23,
        -s1 * c23,
        -c1,
        s1 * s23,
        s23,
        c23,
        c1 * reach,
        s1 * reach,
        d1 + a2 * c2 + d4 * c23,
    )


@njit(cache=CACHE, inline="always")
def _a465_reproduces(arm, q4, q5, q6, d6, pose, tol):
    """Whether the flange pose of ``arm`` and joints 4-6 matches ``pose`` to ``tol`` (FK check).

    ``_pose_from_arm`` and ``_close`` of the reference: max abs entry error of rows 0-2.
    """
    u0, u1, u2, v0, v1, v2, s23, c23, xw, yw, zw = arm
    c4, s4 = np.cos(q4), np.sin(q4)
    c5, s5 = np.cos(q5), np.sin(q5)
    cf, sf = -np.cos(q6), -np.sin(q6)  # cos, sin of q6 + pi
    b00, b01, b02 = c5 * cf, -c5 * sf, -s5
    b20, b21, b22 = s5 * cf, -s5 * sf, c5
    w00, w01, w02 = c4 * b00 - s4 * sf, c4 * b01 - s4 * cf, c4 * b02
    w10, w11, w12 = s4 * b00 + c4 * sf, s4 * b01 + c4 * cf, s4 * b02
    t02 = u0 * w02 + u1 * w12 + u2 * b22
    t12 = v0 * w02 + v1 * w12 + v2 * b22
    t22 = s23 * w02 + c23 * b22
    # max() of the 12 errors, with Python's max semantics (keep the first unless larger)
    worst = abs(u0 * w00 + u1 * w10 + u2 * b20 - pose[0, 0])
    for err in (
        abs(u0 * w01 + u1 * w11 + u2 * b21 - pose[0, 1]),
        abs(t02 - pose[0, 2]),
        abs(xw + d6 * t02 - pose[0, 3]),
        abs(v0 * w00 + v1 * w10 + v2 * b20 - pose[1, 0]),
        abs(v0 * w01 + v1 * w11 + v2 * b21 - pose[1, 1]),
        abs(t12 - pose[1, 2]),
        abs(yw + d6 * t12 - pose[1, 3]),
        abs(s23 * w00 + c23 * b20 - pose[2, 0]),
        abs(s23 * w01 + c23 * b21 - pose[2, 1]),
        abs(t22 - pose[2, 2]),
        abs(zw + d6 * t22 - pose[2, 3]),
    ):
        if err > worst:
            worst = err
    return worst <= tol


@njit(cache=CACHE)
def a465_ik_kernel(pose, out, params, check):
    """All verified, distinct A465 IK solutions of a flange pose (4, 4) into ``out`` (8, 6).

    ``params``: d1, a2, d4, d6 [m], elbow, axis and wrist tolerances, IK (FK check) tolerance,
    fast-path orthonormality tolerance. With ``check`` the pose must be clean (see
    ``_a465_is_clean``), else nothing is solved. Returns the number of rows written (1-8),
    ``A465_IK_NO_CANDIDATE`` (0), ``A465_IK_UNREACHABLE`` (wrist centre outside the reachable
    shell) or ``A465_IK_NOT_CLEAN``.
    """
    if check and not _a465_is_clean(pose, params[8]):
        return A465_IK_NOT_CLEAN
    arms = np.empty((8, 11))
    n = _a465_candidates(pose, params, out, arms)
    if n < 0:
        return n
    count = 0
    for s in range(n):
        if _a465_verified(pose, params, out, arms, s):
            for i in range(6):
                out[count, i] = out[s, i]
            count += 1
    return count


@njit(cache=CACHE, inline="always")
def _a465_verified(pose, params, cand, arms, s):
    """Whether candidate ``s`` of ``_a465_candidates`` reproduces ``pose`` (the FK check)."""
    a = arms[s]
    arm = (a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8], a[9], a[10])
    return _a465_reproduces(arm, cand[s, 3], cand[s, 4], cand[s, 5], params[3], pose, params[7])


@njit(cache=CACHE, inline="always")
def _a465_position(pose, params):
    """Wrist centre part of the A465 IK: ``(n_elbows, xw, yw, height, cos3, sin3, q1)``.

    ``n_elbows`` is 1 (elbow stretched or folded), 2, or 0 when the wrist centre is out of
    reach.
    """
    d1, a2, d4, d6 = params[0], params[1], params[2], params[3]
    elbow_tol, axis_tol = params[4], params[5]
    xw = pose[0, 3] - d6 * pose[0, 2]
    yw = pose[1, 3] - d6 * pose[1, 2]
    zw = pose[2, 3] - d6 * pose[2, 2]
    rho = np.hypot(xw, yw)
    height = zw - d1
    cos3 = (rho * rho + height * height - a2 * a2 - d4 * d4) / (2.0 * a2 * d4)
    if abs(cos3) > 1.0 - elbow_tol:
        if abs(cos3) > 1.0 + elbow_tol:
            return 0, xw, yw, height, cos3, 0.0, 0.0
        cos3 = np.copysign(1.0, cos3)
    sin3 = np.sqrt(1.0 - cos3 * cos3)
    n_elbows = 1 if sin3 == 0.0 else 2
    q1 = _a465_wrap(np.arctan2(yw, xw)) if rho > axis_tol else 0.0
    return n_elbows, xw, yw, height, cos3, sin3, q1


@njit(cache=CACHE, inline="always")
def _a465_elbow(q1b, branch_sign, elbow, xw, yw, height, cos3, sin3, a2, d4):
    """Joints 2 and 3 of one branch (``q1b``) and elbow (0 up, 1 down): ``(q2, q3)``."""
    to_wrist = np.arctan2(-height, np.cos(q1b) * xw + np.sin(q1b) * yw)
    s3 = branch_sign * (1.0 if elbow == 0 else -1.0) * sin3
    q3 = _a465_wrap(np.arctan2(s3, cos3))
    q2 = _a465_wrap(to_wrist - np.arctan2(d4 * s3, a2 + d4 * cos3) + 0.5 * np.pi)
    return q2, q3


@njit(cache=CACHE, inline="always")
def _a465_wrist(arm, q1b, pose, wrist_tol):
    """Joints 4-6, not flipped, from ``R_36 = R_03^T R_06 = Rz(q4) Ry(-q5) Rz(q6 + pi)``."""
    c1 = np.cos(q1b)
    s1 = np.sin(q1b)
    u0, v0, s23, c23 = arm[0], arm[3], arm[6], arm[7]
    u2, v2 = arm[2], arm[5]
    r00, r02 = pose[0, 0], pose[0, 2]
    r10, r12 = pose[1, 0], pose[1, 2]
    r20, r22 = pose[2, 0], pose[2, 2]
    w00 = u0 * r00 + v0 * r10 + s23 * r20
    w10 = s1 * r00 - c1 * r10
    w20 = u2 * r00 + v2 * r10 + c23 * r20
    w02 = u0 * r02 + v0 * r12 + s23 * r22
    w12 = s1 * r02 - c1 * r12
    w22 = u2 * r02 + v2 * r12 + c23 * r22
    sin5 = np.hypot(w02, w12)
    q5 = np.arctan2(sin5, w22)
    q4 = _a465_wrap(np.arctan2(-w12, -w02)) if sin5 > wrist_tol else 0.0
    c4 = np.cos(q4)
    s4 = np.sin(q4)
    m00 = np.cos(q5) * (c4 * w00 + s4 * w10) + np.sin(q5) * w20
    m10 = c4 * w10 - s4 * w00
    q6 = _a465_wrap(np.arctan2(m10, m00) - np.pi)
    return q4, q5, q6


@njit(cache=CACHE, inline="always")
def _a465_flip(q4, q5, q6, flip):
    """The wrist as solved (``flip`` 0) or flipped, ``(q4 + pi, -q5, q6 + pi)``."""
    if flip == 0:
        return q4, q5, q6
    return _a465_wrap(q4 + np.pi), _a465_wrap(-q5), _a465_wrap(q6 + np.pi)


@njit(cache=CACHE)
def _a465_candidates(pose, params, cand, arms):
    """The A465 IK candidates of a flange pose (4, 4), not yet checked by FK.

    Into ``cand`` (8, 6) [rad] in the order of ``a465_ik`` (branch, elbow, wrist flip) and
    their ``_a465_arm`` tuples into ``arms`` (8, 11). Returns their number (4 or 8) or
    ``A465_IK_UNREACHABLE``.
    """
    d1, a2, d4 = params[0], params[1], params[2]
    n_elbows, xw, yw, height, cos3, sin3, q1 = _a465_position(pose, params)
    if n_elbows == 0:
        return A465_IK_UNREACHABLE
    count = 0
    for branch in range(2):
        q1b = q1 if branch == 0 else _a465_wrap(q1 + np.pi)
        sign = 1.0 if branch == 0 else -1.0
        for elbow in range(n_elbows):
            q2, q3 = _a465_elbow(q1b, sign, elbow, xw, yw, height, cos3, sin3, a2, d4)
            arm = _a465_arm(q1b, q2, q3, d1, a2, d4)
            q4, q5, q6 = _a465_wrist(arm, q1b, pose, params[6])
            for flip in range(2):
                q4w, q5w, q6w = _a465_flip(q4, q5, q6, flip)
                cand[count, 0] = q1b
                cand[count, 1] = q2
                cand[count, 2] = q3
                cand[count, 3] = q4w
                cand[count, 4] = q5w
                cand[count, 5] = q6w
                for i in range(11):
                    arms[count, i] = arm[i]
                count += 1
    return count


@njit(cache=CACHE, inline="always")
def _a465_step(value, reference, wrap):
    """``value`` moved by whole turns next to ``reference`` (when ``wrap``) and its distance."""
    if wrap:
        two_pi = 2.0 * np.pi
        value = value + two_pi * np.rint((reference - value) / two_pi)
    return value, abs(value - reference)


@njit(cache=CACHE)
def a465_ik_nearest(pose, params, prev, wrap, out):
    """The verified A465 IK solution of ``pose`` (4, 4) closest to ``prev`` (6,) into ``out``.

    Closest by the largest joint difference, each joint moved by whole turns next to
    ``prev`` when ``wrap``, the first of equals in ``a465_ik``'s order: what choosing among
    all of ``a465_ik_kernel``'s solutions gives, by branch and bound (the branch, then the
    elbow, with the smaller difference of its first joints is completed first; a candidate
    whose first joints already differ by more than the best distance is not completed; only
    an improving one is FK-checked). Returns that distance [rad], or -1 when there is none.
    """
    d1, a2, d4, d6, ik_tol = params[0], params[1], params[2], params[3], params[7]
    n_elbows, xw, yw, height, cos3, sin3, q1 = _a465_position(pose, params)
    if n_elbows == 0:
        return -1.0
    best = np.inf
    best_index = 8
    q1_other = _a465_wrap(q1 + np.pi)
    d_first = _a465_step(q1, prev[0], wrap)[1]
    d_other = _a465_step(q1_other, prev[0], wrap)[1]
    for turn in range(2):
        branch = turn if d_first <= d_other else 1 - turn
        q1b = q1 if branch == 0 else q1_other
        v1, d_1 = _a465_step(q1b, prev[0], wrap)
        if d_1 > best:
            continue
        sign = 1.0 if branch == 0 else -1.0
        e0 = _a465_elbow(q1b, sign, 0, xw, yw, height, cos3, sin3, a2, d4)
        e1 = _a465_elbow(q1b, sign, 1, xw, yw, height, cos3, sin3, a2, d4) if n_elbows > 1 else e0
        s0 = max(_a465_step(e0[0], prev[1], wrap)[1], _a465_step(e0[1], prev[2], wrap)[1])
        s1 = max(_a465_step(e1[0], prev[1], wrap)[1], _a465_step(e1[1], prev[2], wrap)[1])
        for pass_ in range(n_elbows):
            elbow = pass_ if (n_elbows == 1 or s0 <= s1) else 1 - pass_
            q2, q3 = e0 if elbow == 0 else e1
            v2 = _a465_step(q2, prev[1], wrap)[0]
            v3 = _a465_step(q3, prev[2], wrap)[0]
            d_arm = max(d_1, s0 if elbow == 0 else s1)
            if d_arm > best:
                continue
            arm = _a465_arm(q1b, q2, q3, d1, a2, d4)
            q4, q5, q6 = _a465_wrist(arm, q1b, pose, params[6])
            for flip in range(2):
                index = (branch * 2 + elbow) * 2 + flip  # a465_ik's order
                q4w, q5w, q6w = _a465_flip(q4, q5, q6, flip)
                v4, d_4 = _a465_step(q4w, prev[3], wrap)
                v5, d_5 = _a465_step(q5w, prev[4], wrap)
                v6, d_6 = _a465_step(q6w, prev[5], wrap)
                d = max(d_arm, max(d_4, max(d_5, d_6)))
                if d > best or (d == best and index > best_index):
                    continue
                if not _a465_reproduces(arm, q4w, q5w, q6w, d6, pose, ik_tol):
                    continue
                best = d
                best_index = index
                out[0], out[1], out[2], out[3], out[4], out[5] = v1, v2, v3, v4, v5, v6
    return best if best < np.inf else -1.0


@njit(cache=CACHE)
def transform_is_clean(pose, ortho):
    """Whether a (4, 4) pose needs no validation or repair (see ``_a465_is_clean``).

    Finite, last row exactly ``[0, 0, 0, 1]``, rotation orthonormal to ``ortho``, det > 0.
    """
    return _a465_is_clean(pose, ortho)


# --------------------------------------------------------------------------- sight lines
# The broad phase of the occlusion test (visway.vision.scene): which sight lines come near
# which occluders; its twin is visway.vision.scene.sight_hits (NumPy).


@njit(cache=CACHE)
def scene_points(chain, q, joint, local):
    """The camera's position and points fixed to joints, in the base frame (1 + L, 3) [m].

    Row 0 is the camera frame's origin (the chain's tip) at joints ``q`` (n,); row ``1 + l``
    is ``local[l]`` (L, 3), given in the frame of chain joint ``joint[l]`` (0-based, after its
    motion), or in the base frame when ``joint[l] < 0``.
    """
    n = chain[0].shape[0]
    R = np.empty((3, 3))
    p = np.empty(3)
    tmp = np.empty((3, 3))
    frames_R = np.empty((n, 3, 3))
    frames_p = np.empty((n, 3))
    _camera_pose(chain, q, R, p, tmp, frames_R, frames_p)
    L = local.shape[0]
    out = np.empty((1 + L, 3))
    for r in range(3):
        out[0, r] = p[r]
    for k in range(L):
        j = joint[k]
        for r in range(3):
            if j < 0:
                out[1 + k, r] = local[k, r]
            else:
                out[1 + k, r] = frames_p[j, r] + (
                    frames_R[j, r, 0] * local[k, 0]
                    + frames_R[j, r, 1] * local[k, 1]
                    + frames_R[j, r, 2] * local[k, 2]
                )
    return out


@njit(cache=CACHE)
def sight_candidates(camera, points, point_box, centres, radii, occluder_box):
    """Pairs ``(vertex, occluder)`` (M, 2) whose sight line may meet the occluder.

    The segment from ``camera`` (3,) to ``points[p]`` (P, 3) comes within ``radii[k]`` (plus
    1e-9 m) of ``centres[k]`` (K, 3); pairs with ``occluder_box[k] == point_box[p] >= 0`` (a
    target box and its own vertices) are left out. Row-major order (by vertex, then occluder).
    """
    P = points.shape[0]
    K = centres.shape[0]
    out = np.empty((P * K, 2), np.int64)
    m = 0
    for p in range(P):
        dx = points[p, 0] - camera[0]
        dy = points[p, 1] - camera[1]
        dz = points[p, 2] - camera[2]
        l2 = max(dx * dx + dy * dy + dz * dz, 1e-300)
        for k in range(K):
            if occluder_box[k] >= 0 and occluder_box[k] == point_box[p]:
                continue
            rx = centres[k, 0] - camera[0]
            ry = centres[k, 1] - camera[1]
            rz = centres[k, 2] - camera[2]
            t = min(max((dx * rx + dy * ry + dz * rz) / l2, 0.0), 1.0)
            ex = t * dx - rx
            ey = t * dy - ry
            ez = t * dz - rz
            if np.sqrt(ex * ex + ey * ey + ez * ez) <= radii[k] + 1e-9:
                out[m, 0] = p
                out[m, 1] = k
                m += 1
    return out[:m]


@njit(cache=CACHE)
def occlusion_candidates(
    chain, q, joint, local, points, point_box, static_centres, radii, occluder_box, floor_z
):
    """One sample's broad phase: ``scene_points`` then ``sight_candidates`` in one call.

    ``radii`` and ``occluder_box`` cover the static occluders (``static_centres`` (S, 3))
    followed by the L joint-fixed ones (``local``). ``floor_z`` is the floor height, NaN for
    none.

    Returns:
        ``(camera (3,), pairs (M, 2), floor)``: ``floor`` is True when the camera or a vertex
        is below the floor (every such line is blocked).
    """
    places = scene_points(chain, q, joint, local)
    S = static_centres.shape[0]
    L = local.shape[0]
    centres = np.empty((S + L, 3))
    for k in range(S):
        for r in range(3):
            centres[k, r] = static_centres[k, r]
    for k in range(L):
        for r in range(3):
            centres[S + k, r] = places[1 + k, r]
    camera = places[0].copy()
    floor = False
    if not np.isnan(floor_z):
        if camera[2] < floor_z:
            floor = True
        for p in range(points.shape[0]):
            if points[p, 2] < floor_z:
                floor = True
    pairs = sight_candidates(camera, points, point_box, centres, radii, occluder_box)
    return camera, pairs, floor


# --------------------------------------------------------------------------- numeric IK
# Multi-start damped least squares on the flange chain, for visway.kinematics.ik_numeric (its module
# text describes the method); checked against the A465 closed form in the tests.


@njit(cache=CACHE)
def _ik_pose_error(R, p, target, e):
    """Flange pose error in the flange frame into ``e`` (6,): ``[R^T dp; log(R^T R*)]``."""
    for r in range(3):
        e[r] = (
            R[0, r] * (target[0, 3] - p[0])
            + R[1, r] * (target[1, 3] - p[1])
            + R[2, r] * (target[2, 3] - p[2])
        )
    m = np.empty((3, 3))  # M = R^T R*
    for r in range(3):
        for c in range(3):
            m[r, c] = R[0, r] * target[0, c] + R[1, r] * target[1, c] + R[2, r] * target[2, c]
    _ik_log3(m, e)


@njit(cache=CACHE)
def _ik_log3(m, e):
    """Rotation vector of the rotation ``m`` (3, 3) into ``e[3:6]`` [rad]."""
    cos = min(1.0, max(-1.0, 0.5 * (m[0, 0] + m[1, 1] + m[2, 2] - 1.0)))
    vx = m[2, 1] - m[1, 2]
    vy = m[0, 2] - m[2, 0]
    vz = m[1, 0] - m[0, 1]
    # atan2, not acos: acos loses half the digits near pi (2e-9 rad at pi - 5e-4)
    angle = math.atan2(0.5 * math.sqrt(vx * vx + vy * vy + vz * vz), cos)
    if angle < 1e-6:
        e[3], e[4], e[5] = 0.5 * vx, 0.5 * vy, 0.5 * vz
        return
    if angle < math.pi - 1e-4:
        f = angle / (2.0 * math.sin(angle))
        e[3], e[4], e[5] = f * vx, f * vy, f * vz
        return
    # near pi: axis from the symmetric part, its sign from the skew part
    k = 0
    if m[1, 1] > m[k, k]:
        k = 1
    if m[2, 2] > m[k, k]:
        k = 2
    ak = math.sqrt(max(0.0, (m[k, k] - cos) / (1.0 - cos)))
    axis = np.empty(3)
    for j in range(3):
        axis[j] = ak if j == k else (m[j, k] + m[k, j]) / (2.0 * (1.0 - cos) * ak)
    sign = 1.0 if vx * axis[0] + vy * axis[1] + vz * axis[2] >= 0.0 else -1.0
    e[3], e[4], e[5] = sign * angle * axis[0], sign * angle * axis[1], sign * angle * axis[2]


@njit(cache=CACHE)
def ik_dls_runs(chain, params, target, seeds, held):
    """One DLS run per seed row: final joints (S, n), pose errors (S,), iterations (S,).

    ``target`` (4, 4) is the flange pose, ``seeds`` (S, n) [rad] the start joints; joint
    ``held[s]`` (if >= 0) keeps its seed value during run ``s``.
    """
    types = chain[2]
    lower, upper, window, tolerance, max_iterations, damping, max_step = params
    S, n = seeds.shape
    out = np.empty((S, n))
    errors = np.empty(S)
    iterations = np.empty(S, dtype=np.int64)
    R, p, tmp, frames_R, frames_p, J = _jacobian_buffers(n)
    e = np.empty(6)
    A = np.empty((n, n))
    g = np.empty(n)
    for s in range(S):
        q = seeds[s].copy()
        best = np.inf
        best_k = 0
        err = np.inf
        for k in range(max_iterations + 1):
            _camera_jacobian_into(chain, q, R, p, tmp, frames_R, frames_p, J)
            _ik_pose_error(R, p, target, e)
            ep = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
            er = math.sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5])
            err = max(ep, er)
            if err < tolerance or k == max_iterations:
                break
            if err < 0.999 * best:
                best = err
                best_k = k
            elif k - best_k > 12:
                break  # stalled (a limit or a local minimum)
            if held[s] >= 0:
                for r in range(6):
                    J[r, held[s]] = 0.0
            lam = damping * (ep * ep + er * er) + 1e-12
            for i in range(n):
                acc = 0.0
                for r in range(6):
                    acc += J[r, i] * e[r]
                g[i] = acc
                for j in range(i + 1):
                    acc = 0.0
                    for r in range(6):
                        acc += J[r, i] * J[r, j]
                    A[i, j] = acc
                    A[j, i] = acc
                A[i, i] += lam
            dq = np.linalg.solve(A, g)
            longest = 0.0
            for i in range(n):
                longest = max(longest, abs(dq[i]))
            scale = max_step / longest if longest > max_step else 1.0
            for i in range(n):
                qi = q[i] + scale * dq[i]
                if types[i] == 0:
                    qi = window[i] + (qi - window[i]) % (2.0 * math.pi)
                q[i] = min(upper[i], max(lower[i], qi))
        out[s] = q
        errors[s] = err
        iterations[s] = k
    return out, errors, iterations


@njit(cache=CACHE)
def ik_distinct_rows(q, revolute, tol):
    """Indices of the rows of ``q`` (S, n) that differ from every earlier kept row."""
    S, n = q.shape
    kept = np.empty(S, dtype=np.int64)
    count = 0
    for s in range(S):
        new = True
        for t in range(count):
            same = True
            for i in range(n):
                d = abs(q[s, i] - q[kept[t], i])
                if revolute[i]:
                    d = d % (2.0 * math.pi)
                    d = min(d, 2.0 * math.pi - d)
                if d >= tol:
                    same = False
                    break
            if same:
                new = False
                break
        if new:
            kept[count] = s
            count += 1
    return kept[:count].copy()


# ----------------------------------------------------------------------------- margin bounds
# A lower bound on the margin between two joint samples (see visway.vision.margin_bound): first
# the geometry of each sample (margin, and per vertex its depth, border distances, pixel scales
# and distances to the joint origins and axes), computed once per sample, then the bound over
# each interval from each of its two ends.
@njit(cache=CACHE)
def _geometry_buffers(n):
    """Scratch arrays of ``_geometry_row`` for an n-joint chain: R, p, tmp, frames, axes."""
    R, p, tmp, frames_R, frames_p, _ = _jacobian_buffers(n)
    return R, p, tmp, frames_R, frames_p, np.empty((n, 3))


@njit(cache=CACHE, inline="always")
def _joint_axes(frames_R, axes, z_axis):
    """Each joint's axis direction in the base (n, 3) into ``z_axis``, from its frame."""
    for j in range(z_axis.shape[0]):
        for r in range(3):
            z_axis[j, r] = (
                frames_R[j, r, 0] * axes[j, 0]
                + frames_R[j, r, 1] * axes[j, 1]
                + frames_R[j, r, 2] * axes[j, 2]
            )


@njit(cache=CACHE, inline="always")
def _store_frames(work, out):
    """The frames of the last :func:`_geometry_row` into ``out`` (12 + 6n,).

    The camera's rotation (row-major, 9) and position (3) in the base, then each joint's
    axis direction (3n) and origin (3n) in the base.
    """
    R, p, _, _, frames_p, z_axis = work
    n = z_axis.shape[0]
    for r in range(3):
        for c in range(3):
            out[3 * r + c] = R[r, c]
        out[9 + r] = p[r]
    for j in range(n):
        for r in range(3):
            out[12 + 3 * j + r] = z_axis[j, r]
            out[12 + 3 * n + 3 * j + r] = frames_p[j, r]


@njit(cache=CACHE)
def joint_frames(chain, q):
    """Per sample (K, 12 + 6n): camera rotation and position, joint axes and origins (base).

    The layout of :func:`_store_frames`: what the Taylor bound of
    :func:`advance_margin` starts from.
    """
    K = q.shape[0]
    n = chain[0].shape[0]
    out = np.empty((K, 12 + 6 * n))
    work = _geometry_buffers(n)
    R, p, tmp, frames_R, frames_p, z_axis = work
    for k in range(K):
        _camera_pose(chain, q[k], R, p, tmp, frames_R, frames_p)
        _joint_axes(frames_R, chain[1], z_axis)
        _store_frames(work, out[k])
    return out


@njit(cache=CACHE, inline="always")
def _geometry_row(chain, q, points, cam, work, row):
    """One row of :func:`margin_geometry` for the joints ``q`` (n,) into ``row``.

    ``work`` is :func:`_geometry_buffers`.
    """
    R, p, tmp, frames_R, frames_p, z_axis = work
    axes = chain[1]
    fx, fy, cx, cy, width, height, margin = cam[0], cam[1], cam[2], cam[3], cam[4], cam[5], cam[6]
    n = axes.shape[0]
    P = points.shape[0]
    _camera_pose(chain, q, R, p, tmp, frames_R, frames_p)
    row[0] = _sample_margin(R, p, points, cam)
    _joint_axes(frames_R, axes, z_axis)
    for a in range(P):
        X, Y, Z = _in_camera(R, p, points, a)
        u = fx * X / Z + cx
        v = fy * Y / Z + cy
        row[1 + a] = Z
        row[1 + P + a] = min(u - margin, width - margin - u)
        row[1 + 2 * P + a] = min(v - margin, height - margin - v)
        row[1 + 3 * P + a] = fx * math.sqrt(X * X + Z * Z)
        row[1 + 4 * P + a] = fy * math.sqrt(Y * Y + Z * Z)
        base = 1 + 5 * P + a * n
        for j in range(n):
            ex = points[a, 0] - frames_p[j, 0]
            ey = points[a, 1] - frames_p[j, 1]
            ez = points[a, 2] - frames_p[j, 2]
            row[base + j] = math.sqrt(ex * ex + ey * ey + ez * ez)
            cx_ = ey * z_axis[j, 2] - ez * z_axis[j, 1]
            cy_ = ez * z_axis[j, 0] - ex * z_axis[j, 2]
            cz_ = ex * z_axis[j, 1] - ey * z_axis[j, 0]
            row[base + P * n + j] = math.sqrt(cx_ * cx_ + cy_ * cy_ + cz_ * cz_)


@njit(cache=CACHE)
def margin_geometry(chain, q, points, cam):
    """Per sample (K, 1 + 5P + 2Pn) the geometry of the margin bound.

    Column 0: the margin [px]. Then per vertex (P,) each: depth Z [m]; distance to the nearer
    vertical border ``min(u - m, W - m - u)`` [px]; to the nearer horizontal one [px]; pixel
    scales ``fx sqrt(X^2 + Z^2)`` and ``fy sqrt(Y^2 + Z^2)`` [px m]. Then (P, n): distance of
    each vertex to each joint origin [m]; to each joint axis [m].
    """
    K = q.shape[0]
    n = chain[0].shape[0]
    P = points.shape[0]
    out = np.empty((K, 1 + 5 * P + 2 * P * n))
    work = _geometry_buffers(n)
    for k in range(K):
        _geometry_row(chain, q[k], points, cam, work, out[k])
    return out


@njit(cache=CACHE, inline="always")
def _moved_margin(g, P, a, d, near):
    """Lower bound [px] on vertex ``a``'s margin once it moved at most ``d`` [m] (camera frame).

    ``g`` is one row of :func:`margin_geometry` (``P`` vertices): from ``u = fx X / Z + cx``
    the border distances fall by at most ``scale * d / (Z (Z - d))``; ``-inf`` when
    ``Z - d <= near`` (the vertex may reach the near plane).
    """
    Z = g[1 + a]
    if Z - d <= near:
        return -np.inf
    w = d / (Z * (Z - d))
    return min(g[1 + P + a] - g[1 + 3 * P + a] * w, g[1 + 2 * P + a] - g[1 + 4 * P + a] * w)


@njit(cache=CACHE, inline="always")
def _travel(qa, qb, coupling, delta, shift, turn):
    """Per joint (n,) into the work arrays: ``|dq_j|``, ``s_j`` and ``A_j`` of :func:`margin_lower`."""
    n = qa.shape[0]
    for j in range(n):
        delta[j] = abs(qb[j] - qa[j])
    for j in range(n):
        s = 0.0
        t = 0.0
        for i in range(j):
            s += delta[i] * coupling[i, j]
            t += delta[i]
        shift[j] = s
        turn[j] = t


@njit(cache=CACHE, inline="always")
def _side_lower(g, types, near, delta, shift, turn, stop):
    """Lower bound [px] from the sample of geometry row ``g`` over the travel of :func:`_travel`.

    Stops early (with a value below ``stop``) once a vertex falls below ``stop``.
    """
    n = delta.shape[0]
    P = (g.shape[0] - 1) // (5 + 2 * n)
    low = np.inf
    for a in range(P):
        base = 1 + 5 * P + a * n
        d = 0.0
        for j in range(n):
            if types[j] == 1:
                d += delta[j]
            else:
                d += delta[j] * (
                    g[base + P * n + j] + shift[j] + (g[base + j] + shift[j]) * turn[j]
                )
        m = _moved_margin(g, P, a, d, near)
        if m < low:
            low = m
        if low == -np.inf or low < stop:
            break
    return low


@njit(cache=CACHE, inline="always")
def _interval_lower(ga, gb, qa, qb, types, coupling, near, delta, shift, turn):
    """Lower bounds [px] on the margin between the samples ``qa`` and ``qb`` (n,), from each.

    ``ga`` and ``gb`` are their rows of :func:`margin_geometry`; ``delta``, ``shift`` and
    ``turn`` (n,) are work space. See :func:`margin_lower`.
    """
    _travel(qa, qb, coupling, delta, shift, turn)
    low_a = _side_lower(ga, types, near, delta, shift, turn, -np.inf)
    low_b = _side_lower(gb, types, near, delta, shift, turn, -np.inf)
    return low_a, low_b


@njit(cache=CACHE)
def margin_lower(geometry, q, order, types, coupling, near):
    """Lower bound [px] on the margin over each interval (K - 1, 2), from each end.

    The samples are the rows ``order`` of ``geometry`` and ``q``, in time order.
    ``out[k, 0]`` from sample k, ``out[k, 1]`` from sample k + 1. Valid when every joint
    moves monotonically between the samples: a vertex moves in the camera frame by at most
    ``d = sum_j |dq_j| rho_j``, ``rho_j = r_j + s_j + (|P - o_j| + s_j) A_j`` (revolute; 1 for
    prismatic) with ``s_j = sum_{i<j} |dq_i| coupling[i, j]`` and ``A_j = sum_{i<j} |dq_i|``;
    its u by at most ``scale_u d / (Z (Z - d))`` (likewise v); ``-inf`` when ``Z - d <= near``.
    """
    K = order.shape[0]
    n = q.shape[1]
    out = np.empty((max(K - 1, 0), 2))
    delta = np.empty(n)
    shift = np.empty(n)
    turn = np.empty(n)
    for k in range(K - 1):
        a0 = order[k]
        a1 = order[k + 1]
        low_a, low_b = _interval_lower(
            geometry[a0], geometry[a1], q[a0], q[a1], types, coupling, near, delta, shift, turn
        )
        out[k, 0] = low_a
        out[k, 1] = low_b
    return out


@njit(cache=CACHE)
def edge_min_margin(chain, qa, qb, count, points, cam):
    """Smallest margin [px] at ``count + 1`` evenly spaced joints on the segment ``qa -> qb``.

    The cheap edge test of the joint-space search: one call, no Python object per edge,
    through the blocked margin kernel (about 5x faster per sample than the per-sample chain
    product here).
    """
    n = qa.shape[0]
    q = np.empty((count + 1, n))
    for k in range(count + 1):
        s = k / count
        for i in range(n):
            q[k, i] = qa[i] + s * (qb[i] - qa[i])
    return margins_along(chain, q, points, cam).min()


@njit(cache=CACHE)
def sequential_edge_min_margin(chain, qa, qb, order, step, lower, upper, floor, points, cam):
    """Smallest margin [px] on the joint-by-joint polyline ``qa -> qb`` (n,), ``-inf`` off limits.

    The joints move one at a time in ``order`` (0-based); each move that changes its joint
    is sampled at ``count + 1`` evenly spaced values, ``count = ceil(|dq| / step)``, the
    parameter as ``numpy.linspace`` makes it (``k * (1 / count)``, the last exactly 1), so
    the samples are bit-identical to ``EdgeChecker.path_samples``. A sample outside
    ``lower``/``upper`` (n,) gives ``-inf``. Stops after the first move whose smallest
    margin is below ``floor`` [px] and returns it; else the smallest over every sample.
    """
    n = qa.shape[0]
    inside = True
    for i in range(n):
        if not (qa[i] >= lower[i] and qa[i] <= upper[i]):
            inside = False
    if not inside:
        return -np.inf
    one = np.empty((1, n))
    one[0] = qa
    low = margins_along(chain, one, points, cam)[0]
    if not (low >= floor):
        return low
    q = qa.copy()
    for j in order:
        a = q[j]
        b = qb[j]
        if a == b:
            continue
        count = max(1, math.ceil(abs(b - a) / step))
        ds = 1.0 / count
        piece = np.empty((count, n))
        for k in range(count):
            s = 1.0 if k + 1 == count else (k + 1) * ds
            for i in range(n):
                v = q[i] + s * (qb[i] - q[i]) if i == j else q[i]
                if not (v >= lower[i] and v <= upper[i]):
                    return -np.inf
                piece[k, i] = v
        m = margins_along(chain, piece, points, cam).min()
        if not (m >= low):
            low = m
        if not (low >= floor):
            return low
        q[j] = b
    return low


@njit(cache=CACHE)
def joint_window(chain, q, joint, step, lower, upper, floor, points, cam):
    """The window [rad] of ``joint`` moved alone from ``q`` (n,): ``(low, high)``.

    The grid ``q[joint] +- k * step`` (k = 1, 2, ...) up to the first value below ``lower``,
    above ``upper`` or whose margin is not ``>= floor`` [px] (the per-sample chain product,
    bit-identical to :func:`margins_along`); the window ends at the last grid value before
    it. The product of the joints before ``joint`` is formed once. Plain twin:
    ``visway.planning.rounds.window_reference`` (the same grid through
    :meth:`VisibilityChecker.margins`).
    """
    placements, axes, types, tip = chain
    n = placements.shape[0]
    value = q[joint]
    qq = q.copy()
    R = np.empty((3, 3))
    p = np.empty(3)
    tmp = np.empty((3, 3))
    # the joints before ``joint`` do not move: their product, once (the same operations in
    # the same order as _camera_pose, so every pose below is bit-identical to it)
    R0 = np.eye(3)
    p0 = np.zeros(3)
    for i in range(joint):
        _apply_joint(R0, p0, placements[i], axes[i], types[i], q[i], tmp)
    reach = np.zeros(2)
    for side in range(2):
        sign = -1.0 if side == 0 else 1.0
        room = max(np.floor((value - lower) / step if side == 0 else (upper - value) / step), 0.0)
        k = 0
        while k < room:
            qq[joint] = value + (k + 1) * (sign * step)
            R[:] = R0
            p[:] = p0
            for i in range(joint, n):
                _apply_joint(R, p, placements[i], axes[i], types[i], qq[i], tmp)
            _apply_tip(R, p, tip, tmp)
            if not (_sample_margin(R, p, points, cam) >= floor):
                break
            k += 1
        reach[side] = k
    return value - reach[0] * step, value + reach[1] * step


@njit(cache=CACHE)
def cartesian_lower(geometry, order, trans, rot, mount, n, cam):
    """Lower bound [px] on the margin over each interval (K - 1, 2) of a Cartesian path.

    The rows ``order`` of ``geometry`` (:func:`margin_geometry`, ``n`` joints) are the
    instants in time order; over interval k the flange moves at most ``trans[k]`` [m] and
    turns at most ``rot[k]`` [rad] (a straight line with slerp at constant speed). The
    camera then moves at most ``trans + rot * mount`` (``mount`` = the camera's offset from
    the flange [m]) and turns ``rot``, so a vertex at distance ``D`` from the camera at
    either end moves in the camera frame by at most ``d = rot (D + mount) + trans``; its u by
    at most ``scale_u d / (Z (Z - d))`` (likewise v); ``-inf`` when ``Z - d <= near``.
    """
    fx, fy, near = cam[0], cam[1], cam[7]
    K = order.shape[0]
    P = (geometry.shape[1] - 1) // (5 + 2 * n)
    out = np.empty((max(K - 1, 0), 2))
    for k in range(K - 1):
        for side in range(2):
            g = geometry[order[k + 1] if side == 1 else order[k]]
            low = np.inf
            for a in range(P):
                Z = g[1 + a]
                xz = g[1 + 3 * P + a] / fx
                yz = g[1 + 4 * P + a] / fy
                dist = math.sqrt(max(xz * xz + yz * yz - Z * Z, 0.0))
                d = rot[k] * (dist + mount) + trans[k]
                m = _moved_margin(g, P, a, d, near)
                if m < low:
                    low = m
                if low == -np.inf:
                    break
            out[k, side] = low
    return out


# ----------------------------------------------------------------------------- path advancement
# The every-instant proof of a joint-space motion in one call: conservative advancement on the
# path parameter. On a straight joint-space segment (joint_linear, lspb, quintic) or a staircase
# (joint_sequential) every joint moves monotonically between any two points, whatever the time
# law, so the bound of margin_lower holds between two path points and the proof needs positions
# on the path only, not instants of the frame rate (visway.planning.path_margin).
@njit(cache=CACHE, inline="always")
def _path_joints(waypoints, move_start, move_end, j, x, out):
    """Joints (n,) at the path parameter ``x`` of segment ``j`` into ``out``.

    Joint ``i`` moves linearly from ``waypoints[j, i]`` to ``waypoints[j + 1, i]`` while ``x``
    runs from ``move_start[j, i]`` to ``move_end[j, i]`` (exactly at the ends outside); with
    no rows in ``move_start``, from 0 to 1 (a straight line).
    """
    line = move_start.shape[0] == 0
    for i in range(out.shape[0]):
        q0 = waypoints[j, i]
        q1 = waypoints[j + 1, i]
        s0 = 0.0 if line else move_start[j, i]
        s1 = 1.0 if line else move_end[j, i]
        if x >= s1:
            out[i] = q1
        elif x <= s0:
            out[i] = q0
        else:
            out[i] = q0 + (x - s0) / (s1 - s0) * (q1 - q0)


@njit(cache=CACHE, inline="always")
def _reserve(rows, count, extra):
    """``rows`` with room for ``count + extra`` rows (the first ``count`` kept)."""
    if count + extra <= rows.shape[0]:
        return rows
    out = np.empty((max(2 * rows.shape[0], count + extra), rows.shape[1]))
    out[:count] = rows[:count]
    return out


@njit(cache=CACHE, _nrt=False)
def _interval_terms(pts, a, b, n, types, coupling, near, delta, shift, turn, proven):
    """``(lower, fall)`` [px] of the interval between path points ``a`` and ``b``.

    ``lower = min(max(from a, from b, proven), m_a, m_b)`` is the proven bound inside the
    interval (``proven``: the floor the walk's step proved, ``-inf`` if none); ``fall`` how
    far the bound lies below the ends' margins (``inf`` when not finite).
    """
    ga = pts[a, 2 + n : pts.shape[1] - 12 - 6 * n]
    gb = pts[b, 2 + n : pts.shape[1] - 12 - 6 * n]
    la, lb = _interval_lower(
        ga, gb, pts[a, 2 : 2 + n], pts[b, 2 : 2 + n], types, coupling, near, delta, shift, turn
    )
    ma = ga[0]
    mb = gb[0]
    lower = min(max(max(la, lb), proven), min(ma, mb))
    fa = ma - la
    fb = mb - lb
    fall = max(fa, fb) if math.isfinite(fa) and math.isfinite(fb) else np.inf
    return lower, fall


#: Path-parameter intervals shorter than this are not refined.
PATH_SHORTEST = 1e-12
#: Bisections of one advancement step between a step that holds and one that does not.
PATH_BISECTIONS = 4


@njit(cache=CACHE, inline="always")
def _line_coefficients(g, waypoints, j, coupling, types, work):
    """Per vertex (P, 3) into ``work[4]``: ``d(h) = c1 h + c2 h^2 + c3 h^3`` on a line.

    On segment ``j`` of a straight line each joint travels ``h |dq_j|`` over a step ``h`` of
    the fraction, so :func:`margin_lower`'s displacement bound from the point of geometry
    ``g`` is that cubic: ``c1 = sum |dq_j| r_j``, ``c2 = sum |dq_j| (S_j + |P - o_j| A_j)``,
    ``c3 = sum |dq_j| S_j A_j`` (``S_j``, ``A_j`` per unit of ``h``; prismatic: ``c1 +=
    |dq_j|``). The step search evaluates it in O(P); the intervals' bounds stay
    :func:`margin_lower`'s.
    """
    delta, shift, turn, coef = work[0], work[1], work[2], work[4]
    n = delta.shape[0]
    P = coef.shape[0]
    _travel(waypoints[j], waypoints[j + 1], coupling, delta, shift, turn)
    for a in range(P):
        base = 1 + 5 * P + a * n
        c1 = 0.0
        c2 = 0.0
        c3 = 0.0
        for i in range(n):
            if types[i] == 1:
                c1 += delta[i]
            else:
                c1 += delta[i] * g[base + P * n + i]
                c2 += delta[i] * (shift[i] + g[base + i] * turn[i])
                c3 += delta[i] * shift[i] * turn[i]
        coef[a, 0] = c1
        coef[a, 1] = c2
        coef[a, 2] = c3


@njit(cache=CACHE, inline="always")
def _taylor_coefficients(frames, points, waypoints, j, work, raw, joints):
    """The Taylor bound's floor-free terms: per vertex (P, 9) into ``raw``, per joint (n, 9).

    The Taylor bound from a point on segment ``j`` of a straight line (all joints
    revolute): a base-fixed vertex ``P`` is, in the camera frame, ``p(h) = R(h)^T (P -
    c(h))`` at the fraction ``h`` from the point (``frames``: :func:`_store_frames`, ``g``:
    its :func:`margin_geometry` row). With ``Δ = q1 - q0`` and ``e_b = Δ_b z_b x (P - o_b)``,
    ``p'(0) = -R^T sum_b e_b`` and ``p''(0) = R^T sum_b V_b x e_b`` exactly, ``V_b = Δ_b z_b
    + 2 sum_{a>b} Δ_a z_a``; so ``|p''| <= sum_b |Δ_b| |V_b| r_b`` (:func:`_curvature`:
    ``|V_b|`` is at most its value here plus ``h U_b``, ``U_b = |Δ_b| A_b + 2 sum_{a>b}
    |Δ_a| A_a``, and at most ``W_b = |Δ_b| + 2 sum_{a>b} |Δ_a|``; ``r_b`` the distance to
    axis ``b`` grows as in :func:`margin_lower`; ``s``, ``A`` of :func:`_travel`, per unit
    of ``h``, ``work[0..2]`` hold them for this segment) and :func:`_jerk` bounds ``|p'''|``.
    ``joints`` rows: ``(|Δ_b|, W_b, |V_b|, U_b, s_b, A_b, |V_b'|, Y_b, |w|)`` (``V_b' =
    Δ_b z_b' + 2 sum_{a>b} Δ_a z_a'``, ``z_a' = w_{<a} x z_a``, ``|z_a''| <= sum_{c<a}
    |Δ_c| A_c + A_a^2``, ``Y_b = |Δ_b| |z_b''| + 2 sum_{a>b} |Δ_a| |z_a''|``, ``w = sum_b
    Δ_b z_b`` the camera's turn rate). Every border condition "margin
    ``>= floor``" is ``l . p >= 0`` for a fixed ``l`` (while ``Z > 0``): ``l = (f_x, 0, c_x -
    m - floor)`` for ``u - m >= floor``, likewise the other three, and ``Z - near > 0`` for
    the near plane. Hence over ``[0, h]`` each is at least ``alpha + beta h - gamma h^2
    B(h)`` (concave in the step) and at least ``alpha + beta h + kappa h^2 - gamma h^3
    C(h) / 3`` (``B``, ``C`` the bounds on ``|p''|`` and ``|p'''|``), stored per vertex as
    ``(alpha, beta, gamma, kappa)`` for the four borders and the near plane (``gamma = |l| /
    2``, ``kappa = l . p''(0) / 2``) by :func:`_taylor_floor` from ``raw`` (``p``, ``p'(0)``,
    ``p''(0) / 2``); :func:`_taylor_step` solves them for the step.
    """
    delta, shift, turn = work[0], work[1], work[2]
    n = delta.shape[0]
    P = raw.shape[0]
    vel = work[9]  # V_b (n, 3), then z_b' (n, 3)
    wx = 0.0  # w_{<b} = sum_{a<b} Δ_a z_a, the turn rate of the link before joint b
    wy = 0.0
    wz = 0.0
    bend = 0.0  # sum_{a<b} |Δ_a| A_a: |w_{<b}'| at most
    for b in range(n):
        db = waypoints[j + 1, b] - waypoints[j, b]
        zx = frames[12 + 3 * b]
        zy = frames[13 + 3 * b]
        zz = frames[14 + 3 * b]
        vel[b, 3] = wy * zz - wz * zy  # z_b' = w_{<b} x z_b
        vel[b, 4] = wz * zx - wx * zz
        vel[b, 5] = wx * zy - wy * zx
        joints[b, 7] = bend + turn[b] * turn[b]  # |z_b''| at most, for now
        wx += db * zx
        wy += db * zy
        wz += db * zz
        bend += delta[b] * turn[b]
    acc = 0.0  # sum_{a>b} |Δ_a|
    grow = 0.0  # sum_{a>b} |Δ_a| A_a
    curl = 0.0  # sum_{a>b} |Δ_a| |z_a''|
    sx = 0.0  # sum_{a>b} Δ_a z_a
    sy = 0.0
    sz = 0.0
    tx = 0.0  # sum_{a>b} Δ_a z_a'
    ty = 0.0
    tz = 0.0
    for b in range(n - 1, -1, -1):
        db = waypoints[j + 1, b] - waypoints[j, b]
        zx = frames[12 + 3 * b]
        zy = frames[13 + 3 * b]
        zz = frames[14 + 3 * b]
        vx = db * zx + 2.0 * sx
        vy = db * zy + 2.0 * sy
        vz = db * zz + 2.0 * sz
        vel[b, 0] = vx
        vel[b, 1] = vy
        vel[b, 2] = vz
        joints[b, 0] = delta[b]
        joints[b, 1] = delta[b] + 2.0 * acc  # |V_b| <= this anywhere
        joints[b, 2] = math.sqrt(vx * vx + vy * vy + vz * vz)  # |V_b| here
        joints[b, 3] = delta[b] * turn[b] + 2.0 * grow  # ... grows at most this fast
        joints[b, 4] = shift[b]
        joints[b, 5] = turn[b]
        ux = db * vel[b, 3] + 2.0 * tx  # V_b' here
        uy = db * vel[b, 4] + 2.0 * ty
        uz = db * vel[b, 5] + 2.0 * tz
        joints[b, 6] = math.sqrt(ux * ux + uy * uy + uz * uz)
        zdd = joints[b, 7]
        joints[b, 7] = delta[b] * zdd + 2.0 * curl  # |V_b''| at most
        acc += delta[b]
        grow += delta[b] * turn[b]
        curl += delta[b] * zdd
        sx += db * zx
        sy += db * zy
        sz += db * zz
        tx += db * vel[b, 3]
        ty += db * vel[b, 4]
        tz += db * vel[b, 5]
    spin = math.sqrt(sx * sx + sy * sy + sz * sz)  # |w|, the camera's turn rate here
    for b in range(n):
        joints[b, 8] = spin
    for v in range(P):
        dx = points[v, 0] - frames[9]
        dy = points[v, 1] - frames[10]
        dz = points[v, 2] - frames[11]
        X = frames[0] * dx + frames[3] * dy + frames[6] * dz
        Y = frames[1] * dx + frames[4] * dy + frames[7] * dz
        Z = frames[2] * dx + frames[5] * dy + frames[8] * dz
        wx = 0.0
        wy = 0.0
        wz = 0.0
        ax = 0.0  # sum_b V_b x e_b
        ay = 0.0
        az = 0.0
        for i in range(n):
            di = waypoints[j + 1, i] - waypoints[j, i]
            zx = frames[12 + 3 * i]
            zy = frames[13 + 3 * i]
            zz = frames[14 + 3 * i]
            ex = points[v, 0] - frames[12 + 3 * n + 3 * i]
            ey = points[v, 1] - frames[13 + 3 * n + 3 * i]
            ez = points[v, 2] - frames[14 + 3 * n + 3 * i]
            qx = di * (zy * ez - zz * ey)
            qy = di * (zz * ex - zx * ez)
            qz = di * (zx * ey - zy * ex)
            wx += qx
            wy += qy
            wz += qz
            ax += vel[i, 1] * qz - vel[i, 2] * qy
            ay += vel[i, 2] * qx - vel[i, 0] * qz
            az += vel[i, 0] * qy - vel[i, 1] * qx
        raw[v, 0] = X
        raw[v, 1] = Y
        raw[v, 2] = Z
        raw[v, 3] = -(frames[0] * wx + frames[3] * wy + frames[6] * wz)
        raw[v, 4] = -(frames[1] * wx + frames[4] * wy + frames[7] * wz)
        raw[v, 5] = -(frames[2] * wx + frames[5] * wy + frames[8] * wz)
        raw[v, 6] = 0.5 * (frames[0] * ax + frames[3] * ay + frames[6] * az)
        raw[v, 7] = 0.5 * (frames[1] * ax + frames[4] * ay + frames[7] * az)
        raw[v, 8] = 0.5 * (frames[2] * ax + frames[5] * ay + frames[8] * az)


@njit(cache=CACHE, inline="always")
def _taylor_floor(raw, cam, floor, tay):
    """The terms (P, 20) of :func:`_taylor_coefficients` at ``floor`` into ``tay``, from ``raw``.

    ``raw`` (P, 9) holds each vertex's ``p``, ``p'(0)`` and ``p''(0) / 2`` in the camera frame
    (``X, Y, Z``, then the same for each derivative); only the border planes' normals ``l``
    depend on the floor, so a point's terms at another floor cost this alone.
    """
    fx, fy, cx, cy, width, height, margin, near = cam
    kl = cx - margin - floor
    kr = width - margin - floor - cx
    kt = cy - margin - floor
    kb = height - margin - floor - cy
    gl = 0.5 * math.sqrt(fx * fx + kl * kl)
    gr = 0.5 * math.sqrt(fx * fx + kr * kr)
    gt = 0.5 * math.sqrt(fy * fy + kt * kt)
    gb = 0.5 * math.sqrt(fy * fy + kb * kb)
    for v in range(raw.shape[0]):
        X = raw[v, 0]
        Y = raw[v, 1]
        Z = raw[v, 2]
        X1 = raw[v, 3]
        Y1 = raw[v, 4]
        Z1 = raw[v, 5]
        X2 = raw[v, 6]
        Y2 = raw[v, 7]
        Z2 = raw[v, 8]
        tay[v, 0] = fx * X + kl * Z
        tay[v, 1] = fx * X1 + kl * Z1
        tay[v, 2] = gl
        tay[v, 3] = fx * X2 + kl * Z2
        tay[v, 4] = kr * Z - fx * X
        tay[v, 5] = kr * Z1 - fx * X1
        tay[v, 6] = gr
        tay[v, 7] = kr * Z2 - fx * X2
        tay[v, 8] = fy * Y + kt * Z
        tay[v, 9] = fy * Y1 + kt * Z1
        tay[v, 10] = gt
        tay[v, 11] = fy * Y2 + kt * Z2
        tay[v, 12] = kb * Z - fy * Y
        tay[v, 13] = kb * Z1 - fy * Y1
        tay[v, 14] = gb
        tay[v, 15] = kb * Z2 - fy * Y2
        tay[v, 16] = Z - near
        tay[v, 17] = Z1
        tay[v, 18] = 0.5
        tay[v, 19] = Z2


#: The Taylor step is taken this much short of the bound's root (rounding).
TAYLOR_SAFETY = 0.999
#: Rounds of the Taylor step: each bounds the curvature and jerk over twice the last step.
TAYLOR_ROUNDS = 1
#: The series bound's order ``K``: Taylor coefficients below it exact, the remainder bounded.
SERIES_ORDER = 10


@njit(cache=CACHE, inline="always")
def _taylor_root(alpha, beta, c):
    """The positive root of ``alpha + beta h - c h^2`` (``alpha >= 0``, ``c >= 0``); inf if none."""
    if not (alpha > 0.0):
        return 0.0
    disc = math.sqrt(beta * beta + 4.0 * c * alpha)
    if beta >= 0.0:
        return np.inf if c <= 0.0 else (beta + disc) / (2.0 * c)
    return 2.0 * alpha / (disc - beta)


@njit(cache=CACHE, inline="always")
def _curvature(g, joints, v, H):
    """Vertex ``v``'s bound on ``|p''|`` [m] over a step ``[0, H]`` from the point of ``g``.

    ``sum_b |Δ_b| min(W_b, |V_b| + H U_b) r_b(H)``: ``joints`` (n, 9) of
    :func:`_taylor_coefficients`, ``r_b(H) = r_b + H (s_b + |P - o_b| A_b) + H^2 s_b A_b / 2``
    from the point's :func:`margin_geometry` row ``g``.
    """
    n = joints.shape[0]
    P = (g.shape[0] - 1) // (5 + 2 * n)
    base = 1 + 5 * P + v * n
    out = 0.0
    for b in range(n):
        s = joints[b, 4]
        A = joints[b, 5]
        r = g[base + P * n + b] + H * (s + g[base + b] * A + H * (0.5 * s * A))
        out += joints[b, 0] * min(joints[b, 1], joints[b, 2] + H * joints[b, 3]) * r
    return out


@njit(cache=CACHE, inline="always")
def _taylor_bounded_step(tay, g, joints, H):
    """The longest step ``<= H`` with every bound of :func:`_taylor_coefficients` ``>= 0``.

    The curvature is bounded over ``[0, H]`` (``B(H)``), so each second-order bound is a
    concave quadratic in the step and its positive root is where it ends; where that root
    falls short of the step so far, the third-order bound (the cubic of :func:`_cubic_reach`
    with ``C(H)`` of :func:`_jerk`) may prove further, and each condition keeps the longer
    of the two stretches (both are proofs).
    """
    P = tay.shape[0]
    h = H
    for v in range(P):
        B = _curvature(g, joints, v, H)
        C = -1.0  # the jerk bound, when first needed
        for k in range(5):
            alpha = tay[v, 4 * k]
            beta = tay[v, 4 * k + 1]
            gamma = tay[v, 4 * k + 2]
            c = gamma * B
            x = h / TAYLOR_SAFETY
            if alpha + x * (beta - c * x) >= 0.0:
                continue  # the root lies beyond the step so far: no square root needed
            r = _taylor_root(alpha, beta, c)
            if C < 0.0:
                C = _jerk(g, joints, v, H, B)
            r = max(r, _cubic_reach(alpha, beta, tay[v, 4 * k + 3], gamma * C / 3.0, x))
            r *= TAYLOR_SAFETY
            if r < h:
                h = r
    return h


#: Newton steps for the third-order bound's first root (bisections where Newton would leave
#: the bracket); a root not reached keeps the bracket's lower end, a shorter step that holds.
CUBIC_NEWTON = 8


@njit(cache=CACHE, inline="always")
def _jerk(g, joints, v, H, B):
    """Vertex ``v``'s bound on ``|p'''|`` [m] over a step ``[0, H]`` from the point of ``g``.

    ``p''' = R^T (X' - w x X)`` with ``X = sum_b V_b x e_b`` (``|X| <= B``, the
    :func:`_curvature` bound over the step) and ``w = sum_b Δ_b z_b``, so ``|p'''| <=
    sum_b |Δ_b| (|V_b'| r_b(H) + |V_b| (A_b |P - o_b|(H) + s_b)) + |w| B``, each factor at
    most its value here plus its growth over the step: ``|V_b'| <= min(U_b, |V_b'(0)| + H
    Y_b)`` (``Y_b`` bounds ``|V_b''|``), ``|V_b| <= min(W_b, |V_b(0)| + H U_b)``, ``|w| <=
    min(sum_b |Δ_b|, |w(0)| + H sum_b |Δ_b| A_b)``, ``|e_b'| <= |Δ_b| (A_b |P - o_b| +
    s_b)``, ``|P - o_b|(H) = |P - o_b| + H s_b``; ``joints`` of :func:`_taylor_coefficients`.
    """
    n = joints.shape[0]
    P = (g.shape[0] - 1) // (5 + 2 * n)
    base = 1 + 5 * P + v * n
    out = 0.0
    omega = 0.0
    growth = 0.0
    for b in range(n):
        s = joints[b, 4]
        A = joints[b, 5]
        d = g[base + b]
        r = g[base + P * n + b] + H * (s + d * A + H * (0.5 * s * A))
        V = min(joints[b, 1], joints[b, 2] + H * joints[b, 3])
        U = min(joints[b, 3], joints[b, 6] + H * joints[b, 7])
        out += joints[b, 0] * (U * r + V * (A * (d + H * s) + s))
        omega += joints[b, 0]
        growth += joints[b, 0] * A
    return out + min(omega, joints[0, 8] + H * growth) * B


@njit(cache=CACHE, inline="always")
def _cubic_reach(alpha, beta, kappa, c, H):
    """The longest ``s <= H`` with ``f(h) = alpha + beta h + kappa h^2 - c h^3 >= 0`` on ``[0, s]``.

    0 when ``alpha <= 0`` or ``c <= 0`` (no third-order bound). ``f'`` is a downward
    parabola: ``f`` falls to its local minimum at ``h_-``, rises to its local maximum at
    ``h_+`` and falls after, so the first root (if any before ``H``) lies in a bracket on
    which ``f`` falls monotonically and ``f >= 0`` before it; split at the inflection
    ``kappa / 3c`` when it lies inside, ``f`` is convex or concave on it. :data:`CUBIC_NEWTON`
    Newton steps from the bracket's left end (convex) or from a point above the root within
    a factor 3 of it (concave) converge monotonically (a bisection wherever one would leave the bracket) and shrink it; its lower
    end always has ``f >= 0``, and the last iterate, moved ``1e-10`` of itself towards zero,
    replaces it if ``f >= 0`` there too.
    """
    if not (alpha > 0.0) or not (c > 0.0):
        return 0.0
    fH = alpha + H * (beta + H * (kappa - c * H))
    disc = kappa * kappa + 3.0 * c * beta
    lo = 0.0
    hi = H
    if disc <= 0.0:  # f' <= 0 everywhere: f falls
        if fH >= 0.0:
            return H
    else:
        sq = math.sqrt(disc)
        low = (kappa - sq) / (3.0 * c)
        top = (kappa + sq) / (3.0 * c)
        if low > 0.0:
            m = min(low, H)
            if alpha + m * (beta + m * (kappa - c * m)) < 0.0:
                hi = m  # the root before the local minimum
            elif fH >= 0.0:
                return H
            else:
                lo = top  # past the local maximum, on the falling branch
        else:
            if fH >= 0.0:
                return H
            lo = max(top, 0.0)
    bend = kappa / (3.0 * c)  # f is convex before, concave after
    if lo < bend < hi:
        if alpha + bend * (beta + bend * (kappa - c * bend)) >= 0.0:
            lo = bend
        else:
            hi = bend
    # Newton from where it converges monotonically without leaving the bracket: its left
    # end (convex), or (concave) above the root: with f' and f'' <= 0 at the left end, each
    # of f'(lo) d, f''(lo) d^2 / 2 and -c d^3 alone would bring f to zero by ``d``
    x = lo
    if hi > bend:
        f0 = alpha + lo * (beta + lo * (kappa - c * lo))
        d = (f0 / c) ** (1.0 / 3.0)
        s1 = beta + lo * (2.0 * kappa - 3.0 * c * lo)
        s2 = 2.0 * kappa - 6.0 * c * lo
        if s1 < 0.0:
            d = min(d, f0 / -s1)
        if s2 < 0.0:
            d = min(d, math.sqrt(2.0 * f0 / -s2))
        x = min(hi, lo + d)
    for _ in range(CUBIC_NEWTON):
        fx = alpha + x * (beta + x * (kappa - c * x))
        if fx >= 0.0:
            lo = x
        else:
            hi = x
        slope = beta + x * (2.0 * kappa - 3.0 * c * x)
        nx = 0.5 * (lo + hi)
        if slope < 0.0:
            nx = x - fx / slope
            if abs(nx - x) <= 1e-13 * x:
                break  # x is the root to rounding
        if not (lo < nx < hi):
            nx = 0.5 * (lo + hi)
        x = nx
    x *= 1.0 - 1e-10
    if x > lo and alpha + x * (beta + x * (kappa - c * x)) >= 0.0:
        lo = x
    return lo


@njit(cache=CACHE, inline="always")
def _taylor_step(tay, g, joints, rest):
    """The Taylor step from a point on a line, at most ``rest`` (fraction of the line).

    First with the curvature bounded over ``rest``, then :data:`TAYLOR_ROUNDS` times over
    twice the step so far (a step found with the bound over ``H >= step`` holds: the
    curvature bound only grows with ``H``); the longest is kept.
    """
    h = _taylor_bounded_step(tay, g, joints, rest)
    for _ in range(TAYLOR_ROUNDS):
        top = min(2.0 * h, rest)
        if top <= h:
            break
        longer = _taylor_bounded_step(tay, g, joints, top)
        if longer <= h:
            break
        h = longer
    return h


@njit(cache=CACHE)
def taylor_step(chain, points, cam, coupling, waypoints, x, floor, rest):
    """The Taylor step (:func:`_taylor_step`) from the fraction ``x`` of the line.

    The line is ``waypoints`` (2, n); the step is at most ``rest`` and keeps every margin
    ``>= floor`` [px]. What :func:`advance_margin` takes from a checked point there (its
    test hook: ``visway.vision.taylor_bound.TaylorBound.step`` is the twin).
    """
    n = waypoints.shape[1]
    P = points.shape[0]
    G = 1 + 5 * P + 2 * P * n
    q = np.empty(n)
    for i in range(n):
        q[i] = waypoints[0, i] + x * (waypoints[1, i] - waypoints[0, i])
    geo_work = _geometry_buffers(n)
    row = np.empty(G + 12 + 6 * n)
    _geometry_row(chain, q, points, cam, geo_work, row[:G])
    _store_frames(geo_work, row[G:])
    tay = np.empty((P, 20))
    joints = np.empty((n, 9))
    work = (
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty((P, 3)),
        tay,
        joints,
        np.empty((P, 20)),
        np.empty((n, 9)),
        np.empty((n, 6)),
    )
    _travel(waypoints[0], waypoints[1], coupling, work[0], work[1], work[2])
    raw = np.empty((P, 9))
    _taylor_coefficients(row[G:], points, waypoints, 0, work, raw, joints)
    _taylor_floor(raw, cam, floor, tay)
    return _taylor_step(tay, row[:G], joints, rest)


@njit(cache=CACHE, inline="always")
def _series_chain(frames, waypoints, j, ser, rot, vw):
    """The exact Taylor coefficients (K, 12) of the inverse motion's base map, into ``ser``.

    From a point on line ``j`` (``frames``: :func:`_store_frames`), the joints at the fraction
    ``h`` on are ``q + h Δ``; by the product of exponentials at ``q`` a base point ``P`` is
    taken to ``y(h) = G_n(-Δ_n h) ... G_1(-Δ_1 h) P`` (``G_b``: the rotation about joint
    ``b``'s axis there), so the camera-frame vertex is ``R^T (y(h) - c)``. ``ser[k, 3c:3c+3]``
    is the coefficient of ``h^k`` of the image of the base axis ``c`` (a vector, ``c < 3``)
    and of the origin (``c = 3``, a point), so ``y_k = sum_c P_c ser[k, 3c:3c+3] + ser[k,
    9:12]``. Each rotation ``u -> o + u' + (cos φ - 1) (u' - z (z . u')) + sin φ z x u'``
    (``u' = u - o``, ``φ = -Δ_b h``) multiplies the truncated series, the four columns at
    once; ``rot`` (2, K) and ``vw`` (2, K, 12) are scratch.
    """
    K = ser.shape[0]
    n = waypoints.shape[1]
    for k in range(K):
        for e in range(12):
            ser[k, e] = 0.0
    ser[0, 0] = 1.0
    ser[0, 4] = 1.0
    ser[0, 8] = 1.0
    top = 1  # orders with a nonzero coefficient so far
    cm = rot[0]
    sn = rot[1]
    v = vw[0]
    w = vw[1]
    for b in range(n):
        d = waypoints[j + 1, b] - waypoints[j, b]
        if d == 0.0:
            continue
        term = 1.0
        for k in range(1, K):
            term = term * d / k  # Δ^k / k!
            if k % 2 == 0:
                cm[k] = term if k % 4 == 0 else -term
                sn[k] = 0.0
            else:
                sn[k] = -term if k % 4 == 1 else term
                cm[k] = 0.0
        zx = frames[12 + 3 * b]
        zy = frames[13 + 3 * b]
        zz = frames[14 + 3 * b]
        ox = frames[12 + 3 * n + 3 * b]
        oy = frames[13 + 3 * n + 3 * b]
        oz = frames[14 + 3 * n + 3 * b]
        for k in range(top):
            for c in range(4):
                ux = ser[k, 3 * c]
                uy = ser[k, 3 * c + 1]
                uz = ser[k, 3 * c + 2]
                if c == 3 and k == 0:
                    ux -= ox
                    uy -= oy
                    uz -= oz
                dd = zx * ux + zy * uy + zz * uz
                v[k, 3 * c] = ux - zx * dd
                v[k, 3 * c + 1] = uy - zy * dd
                v[k, 3 * c + 2] = uz - zz * dd
                w[k, 3 * c] = zy * uz - zz * uy
                w[k, 3 * c + 1] = zz * ux - zx * uz
                w[k, 3 * c + 2] = zx * uy - zy * ux
        for k in range(1, K):  # ser[k] gains the products with the lower orders of v and w
            first = max(1, k - top + 1)
            for i in range(first + (first % 2), k + 1, 2):  # even orders: the cosine
                f = cm[i]
                m = k - i
                for e in range(12):
                    ser[k, e] += f * v[m, e]
            for i in range(first + 1 - (first % 2), k + 1, 2):  # odd: the sine
                f = sn[i]
                m = k - i
                for e in range(12):
                    ser[k, e] += f * w[m, e]
        top = K


@njit(cache=CACHE, inline="always")
def _series_vertices(frames, points, ser, pser):
    """Per vertex (P, K, 3) into ``pser``: the camera-frame Taylor coefficients ``p_k`` [m]."""
    K = ser.shape[0]
    for v in range(points.shape[0]):
        px = points[v, 0]
        py = points[v, 1]
        pz = points[v, 2]
        for k in range(K):
            yx = ser[k, 0] * px + ser[k, 3] * py + ser[k, 6] * pz + ser[k, 9]
            yy = ser[k, 1] * px + ser[k, 4] * py + ser[k, 7] * pz + ser[k, 10]
            yz = ser[k, 2] * px + ser[k, 5] * py + ser[k, 8] * pz + ser[k, 11]
            if k == 0:
                yx -= frames[9]
                yy -= frames[10]
                yz -= frames[11]
            pser[v, k, 0] = frames[0] * yx + frames[3] * yy + frames[6] * yz
            pser[v, k, 1] = frames[1] * yx + frames[4] * yy + frames[7] * yz
            pser[v, k, 2] = frames[2] * yx + frames[5] * yy + frames[8] * yz


@njit(cache=CACHE, inline="always")
def _series_weights(waypoints, j, weight):
    """Per joint (n,) into ``weight``: ``(S_b^K - S_{b+1}^K) / K!``, ``S_b = sum_{a>=b} |Δ_a|``."""
    n = waypoints.shape[1]
    K = SERIES_ORDER
    fact = 1.0
    for k in range(2, K + 1):
        fact *= k
    after = 0.0
    for b in range(n - 1, -1, -1):
        s = after + abs(waypoints[j + 1, b] - waypoints[j, b])
        weight[b] = (s**K - after**K) / fact
        after = s


@njit(cache=CACHE, inline="always")
def _series_plane(cam, floor, k):
    """Condition ``k``'s plane ``l = a0 e_axis + a1 e_z``: ``(a0, a1, axis, |l|, offset)``.

    The four borders at ``floor`` [px] (left, right, top, bottom) and the near plane
    (``k = 4``, offset ``near``): the condition is ``l . p - offset >= 0``.
    """
    fx, fy, cx, cy, width, height, margin, near = cam
    if k == 0:
        a1 = cx - margin - floor
        return fx, a1, 0, math.sqrt(fx * fx + a1 * a1), 0.0
    if k == 1:
        a1 = width - margin - floor - cx
        return -fx, a1, 0, math.sqrt(fx * fx + a1 * a1), 0.0
    if k == 2:
        a1 = cy - margin - floor
        return fy, a1, 1, math.sqrt(fy * fy + a1 * a1), 0.0
    if k == 3:
        a1 = height - margin - floor - cy
        return -fy, a1, 1, math.sqrt(fy * fy + a1 * a1), 0.0
    return 0.0, 1.0, 0, 1.0, near


@njit(cache=CACHE, inline="always")
def _series_remainder(g, v, P, weight, shift, turn, top):
    """Vertex ``v``'s remainder bound ``E top^(K-3)`` [m] over ``[0, top]`` (``g``: its row).

    ``E = sum_b r_b(top) weight_b``, ``r_b(top)`` the smaller of :func:`_curvature`'s
    distance to axis ``b`` over the step and ``|P - o_b| + top s_b``.
    """
    n = weight.shape[0]
    base = 1 + 5 * P + v * n
    rem = 0.0
    for b in range(n):
        s = shift[b]
        A = turn[b]
        d = g[base + b]
        r = g[base + P * n + b] + top * (s + d * A + top * (0.5 * s * A))
        rem += min(r, d + top * s) * weight[b]
    return rem * top ** (SERIES_ORDER - 3)


@njit(cache=CACHE, inline="always")
def _series_cubic(pser, v, plane, sign, rem, top):
    """The cubic ``(alpha, beta, kappa, c)`` bounding condition ``plane`` on ``[0, top]``.

    ``c_k = l . p_k`` (times ``sign^k``: -1 walks the series backward) and ``c = -c_3 +
    sum_{3<k<K} max(0, -c_k) top^(k-3) + |l| rem`` (``rem``: :func:`_series_remainder`),
    at least ``1e-9 |l|``.
    """
    a0, a1, axis, nl, offset = plane
    K = pser.shape[1]
    alpha = a0 * pser[v, 0, axis] + a1 * pser[v, 0, 2] - offset
    beta = sign * (a0 * pser[v, 1, axis] + a1 * pser[v, 1, 2])
    kappa = a0 * pser[v, 2, axis] + a1 * pser[v, 2, 2]
    c = -sign * (a0 * pser[v, 3, axis] + a1 * pser[v, 3, 2])
    power = top
    odd = False  # order 4 first
    for i in range(4, K):
        ci = a0 * pser[v, i, axis] + a1 * pser[v, i, 2]
        if odd and sign < 0.0:
            ci = -ci
        odd = not odd
        if ci < 0.0:
            c -= ci * power
        power *= top
    c += nl * rem
    return alpha, beta, kappa, max(c, 1e-9 * nl)


@njit(cache=CACHE, inline="always")
def _series_bounded(pser, g, weight, shift, turn, cam, floor, top):
    """The longest step ``<= top`` over which the series bound keeps every condition ``>= floor``.

    Per vertex and condition (:func:`_series_plane`) the cubic of :func:`_series_cubic`, a
    lower bound on ``[0, top]``, and its first root (:func:`_cubic_reach`); a condition
    whose terms at their worst up to the shortest root so far stay ``>= 0`` is skipped.
    """
    P = pser.shape[0]
    cap = top / TAYLOR_SAFETY
    low = cap
    for v in range(P):
        rem = _series_remainder(g, v, P, weight, shift, turn, top)
        for k in range(5):
            alpha, beta, kappa, c = _series_cubic(
                pser, v, _series_plane(cam, floor, k), 1.0, rem, top
            )
            if alpha + low * (min(beta, 0.0) + low * (min(kappa, 0.0) - c * low)) >= 0.0:
                continue  # every term at its worst up to the shortest reach so far holds
            r = _cubic_reach(alpha, beta, kappa, c, cap)
            if r < low:
                low = r
                if not (low > 0.0):
                    return 0.0
    if low >= cap:
        return top
    return min(top, TAYLOR_SAFETY * low)


@njit(cache=CACHE, inline="always")
def _series_step(pser, g, cam, waypoints, j, coupling, floor, rest, sw, work):
    """The series step from a point on line ``j`` (:mod:`visway.vision.series_bound`).

    ``pser`` (P, K, 3) is the point's series (:func:`_series_of`). The bound over ``rest``,
    then :data:`TAYLOR_ROUNDS` times over twice the step so far (the structure of
    :func:`_taylor_step`); ``sw`` as :func:`_series_of`, ``work[0..2]`` take
    :func:`_travel`'s terms.
    """
    weight = sw[3]
    _travel(waypoints[j], waypoints[j + 1], coupling, work[0], work[1], work[2])
    _series_weights(waypoints, j, weight)
    h = _series_bounded(pser, g, weight, work[1], work[2], cam, floor, rest)
    for _ in range(TAYLOR_ROUNDS):
        top = min(2.0 * h, rest)
        if top <= h:
            break
        longer = _series_bounded(pser, g, weight, work[1], work[2], cam, floor, top)
        if longer <= h:
            break
        h = longer
    return h


#: Slots of the path kernel's cache of the points' series (:func:`_series_of`).
SERIES_SLOTS = 8


@njit(cache=CACHE, inline="always")
def _series_of(pts, a, j, points, waypoints, sw, keep):
    """The cache slot holding point ``a``'s series on segment ``j``; computed if missing.

    ``sw`` is ``(ser, rot, vw, weight, cache, keys, next)``: scratch of
    :func:`_series_chain`, the weights, the cache (:data:`SERIES_SLOTS`, P, K, 3), each
    slot's ``(a, j)`` (-1: empty) and the next slot to fill (round robin, passing over slot
    ``keep``: the other end of an interval in use). A point's series depends only on its
    frames and the segment's line, so a slot holds exactly what a computation would.
    """
    keys = sw[5]
    slots = keys.shape[0]
    for s in range(slots):
        if keys[s, 0] == a and keys[s, 1] == j:
            return s
    s = sw[6][0]
    if s == keep:
        s = (s + 1) % slots
    sw[6][0] = (s + 1) % slots
    n = waypoints.shape[1]
    frames = pts[a, pts.shape[1] - 12 - 6 * n :]
    _series_chain(frames, waypoints, j, sw[0], sw[1], sw[2])
    _series_vertices(frames, points, sw[0], sw[4][s])
    keys[s, 0] = a
    keys[s, 1] = j
    return s


@njit(cache=CACHE, _nrt=False)
def _series_interval(pts, a, b, j, h, floor, points, cam, waypoints, coupling, sw, work):
    """Both ends' series prove the margin ``>= floor`` on ``[a, b]`` (points ``h`` apart).

    For every vertex and condition, the stretch proven forward from ``a`` and the one
    proven backward from ``b`` (its series in ``-h``) overlap: ``reach_a + reach_b >= h``
    (:data:`TAYLOR_SAFETY` short); a side whose terms at their worst over the whole
    interval stay ``>= 0`` covers it alone. The first end's series is tried alone first
    (:func:`_series_bounded` over the whole interval): where it covers it, so does the pair
    (the same verdict), and the second end's series is not computed.
    """
    n = waypoints.shape[1]
    frames_at = pts.shape[1] - 12 - 6 * n
    sa = _series_of(pts, a, j, points, waypoints, sw, -1)
    _travel(waypoints[j], waypoints[j + 1], coupling, work[0], work[1], work[2])
    weight = sw[3]
    _series_weights(waypoints, j, weight)
    pa = sw[4][sa]
    ga = pts[a, 2 + n : frames_at]
    P = pa.shape[0]
    cap = h / TAYLOR_SAFETY
    if _series_bounded(pa, ga, weight, work[1], work[2], cam, floor, h) >= h:
        return True  # the first end's series alone covers the interval: so do both ends'
    sb = _series_of(pts, b, j, points, waypoints, sw, sa)
    pb = sw[4][sb]
    gb = pts[b, 2 + n : frames_at]
    for v in range(P):
        rem_a = _series_remainder(ga, v, P, weight, work[1], work[2], h)
        rem_b = _series_remainder(gb, v, P, weight, work[1], work[2], h)
        for k in range(5):
            plane = _series_plane(cam, floor, k)
            alpha, beta, kappa, c = _series_cubic(pa, v, plane, 1.0, rem_a, h)
            if alpha + h * (min(beta, 0.0) + h * (min(kappa, 0.0) - c * h)) >= 0.0:
                continue
            alpha_b, beta_b, kappa_b, c_b = _series_cubic(pb, v, plane, -1.0, rem_b, h)
            if alpha_b + h * (min(beta_b, 0.0) + h * (min(kappa_b, 0.0) - c_b * h)) >= 0.0:
                continue
            ra = _cubic_reach(alpha, beta, kappa, c, cap)
            rb = _cubic_reach(alpha_b, beta_b, kappa_b, c_b, cap)
            if not (TAYLOR_SAFETY * (ra + rb) >= h):
                return False
    return True


#: Grid intervals of the series' valley search (:func:`_series_valley`).
SERIES_GRID = 8


@njit(cache=CACHE, inline="always")
def _series_valley(pser, cam, top):
    """Where the series' margin is smallest inside ``(0, top)``: ``(h, margin)`` [-, px].

    An estimate, not a proof (a probe for a point to check): the margin of the Taylor
    polynomials ``sum_k p_k h^k`` (``pser`` (P, K, 3)) at :data:`SERIES_GRID` + 1 even
    steps, refined by the parabola through the smallest and its neighbours (its vertex and
    value); ``(-1, inf)`` when the smallest lies at an end.
    """
    P = pser.shape[0]
    K = pser.shape[1]
    best = np.inf
    at = 0
    lo = np.inf  # margins at the grid's neighbours of the best
    hi = np.inf
    last = np.inf
    for i in range(SERIES_GRID + 1):
        h = top * i / SERIES_GRID
        worst = np.inf
        for v in range(P):
            X = pser[v, K - 1, 0]
            Y = pser[v, K - 1, 1]
            Z = pser[v, K - 1, 2]
            for k in range(K - 2, -1, -1):
                X = X * h + pser[v, k, 0]
                Y = Y * h + pser[v, k, 1]
                Z = Z * h + pser[v, k, 2]
            if cam[7] >= Z:
                worst = -np.inf
                break
            m = _pixel_margin(cam, X, Y, Z)[2]
            if m < worst:
                worst = m
        if worst < best:
            best = worst
            at = i
            lo = last
            hi = np.inf
        elif i == at + 1:
            hi = worst
        last = worst
    if at == 0 or at == SERIES_GRID or not math.isfinite(best):
        return -1.0, np.inf
    shift = 0.0
    curve = lo - 2.0 * best + hi
    if math.isfinite(curve) and curve > 0.0:
        shift = min(max(0.5 * (lo - hi) / curve, -0.5), 0.5)
        best += shift * (0.5 * (hi - lo) + 0.5 * shift * curve)
    return top * (at + shift) / SERIES_GRID, best


@njit(cache=CACHE)
def series_step(chain, points, cam, coupling, waypoints, x, floor, rest):
    """The series step (:func:`_series_step`) from the fraction ``x`` of the line (2, n).

    What :func:`advance_margin` takes from a checked point there; the test's entry to the
    kernel against :class:`visway.vision.series_bound.SeriesBound`.
    """
    n = waypoints.shape[1]
    P = points.shape[0]
    G = 1 + 5 * P + 2 * P * n
    pts = np.empty((1, 2 + n + G + 12 + 6 * n))
    for i in range(n):
        pts[0, 2 + i] = waypoints[0, i] + x * (waypoints[1, i] - waypoints[0, i])
    geo_work = _geometry_buffers(n)
    _point_geometry(pts, 0, chain, points, cam, geo_work)
    work = (np.empty(n), np.empty(n), np.empty(n))
    sw = _series_buffers(n, P, SERIES_SLOTS)
    slot = _series_of(pts, 0, 0, points, waypoints, sw, -1)
    g = pts[0, 2 + n : 2 + n + G]
    return _series_step(sw[4][slot], g, cam, waypoints, 0, coupling, floor, rest, sw, work)


@njit(cache=CACHE)
def _series_buffers(n, P, slots):
    """The series' scratch and cache (:func:`_series_of`), ``slots`` slots of ``P`` vertices."""
    K = SERIES_ORDER
    return (
        np.empty((K, 12)),
        np.zeros((2, K)),
        np.empty((2, K, 12)),
        np.empty(n),
        np.empty((slots, P, K, 3)),
        np.full((slots, 2), -1, dtype=np.int64),
        np.zeros(1, dtype=np.int64),
    )


@njit(cache=CACHE)
def series_coefficients(chain, points, cam, waypoints, x):
    """The camera-frame Taylor coefficients (P, K, 3) [m] from the fraction ``x`` of the line.

    :func:`_series_vertices` after :func:`_series_chain` at the point: the test's entry to
    the kernel against :meth:`visway.vision.series_bound.SeriesBound.coefficients`.
    """
    n = waypoints.shape[1]
    P = points.shape[0]
    q = np.empty(n)
    for i in range(n):
        q[i] = waypoints[0, i] + x * (waypoints[1, i] - waypoints[0, i])
    geo_work = _geometry_buffers(n)
    G = 1 + 5 * P + 2 * P * n
    row = np.empty(G + 12 + 6 * n)
    _geometry_row(chain, q, points, cam, geo_work, row[:G])
    _store_frames(geo_work, row[G:])
    K = SERIES_ORDER
    ser = np.empty((K, 12))
    pser = np.empty((P, K, 3))
    _series_chain(row[G:], waypoints, 0, ser, np.zeros((2, K)), np.empty((2, K, 12)))
    _series_vertices(row[G:], points, ser, pser)
    return pser


@njit(cache=CACHE, inline="always")
def _reaches(pts, a, j, xa, x, floor, n, path, work):
    """The bound from point ``a`` (at ``xa``) up to parameter ``x`` of segment ``j`` is ``>= floor``.

    On a line from the cubic of :func:`_line_coefficients` (computed for ``a``), else from
    the joints at ``x`` (:func:`_travel`, :func:`_side_lower`). ``path`` is ``(waypoints, move_start, move_end,
    types, coupling, near)``.
    """
    waypoints, move_start, move_end, types, coupling, near = path
    delta, shift, turn, qt, coef = work[0], work[1], work[2], work[3], work[4]
    g = pts[a, 2 + n : pts.shape[1] - 12 - 6 * n]
    if move_start.shape[0] == 0:
        h = x - xa
        P = coef.shape[0]
        for v in range(P):
            d = h * (coef[v, 0] + h * (coef[v, 1] + h * coef[v, 2]))
            if _moved_margin(g, P, v, d, near) < floor:
                return False
        return True
    _path_joints(waypoints, move_start, move_end, j, x, qt)
    _travel(pts[a, 2 : 2 + n], qt, coupling, delta, shift, turn)
    return _side_lower(g, types, near, delta, shift, turn, floor) >= floor


@njit(cache=CACHE, _nrt=False)
def _advance(pts, a, j, xa, xe, guess, floor, n, path, work, frames_at, points, cam, sw):
    """How far the path can advance from point ``a`` (at ``xa``) with the bound ``>= floor``.

    On a straight line of a revolute chain, the series step of :func:`_series_step`
    (closed form; ``sw`` the series' scratch; never shorter than :func:`_taylor_step` in the
    tests). Otherwise the first-order bound is searched: the first trial step is
    ``guess`` (the walk's previous step; the whole rest at first),
    doubled while the bound holds and halved until it holds; then
    :data:`PATH_BISECTIONS` bisections between the last step that holds and the first that
    does not. Returns ``(x, proven, series)``: ``x = xe`` when the bound holds up to it, and
    also, with ``proven`` False, when no step longer than :data:`PATH_SHORTEST` holds (that
    interval is not refined); ``series`` the cache slot of point ``a``'s series for a
    series step (for :func:`_series_valley`), else -1. ``path`` as :func:`_reaches`; the point's frames start at
    column ``frames_at`` of ``pts``.
    """
    waypoints = path[0]
    rest = xe - xa
    if path[1].shape[0] == 0:
        g = pts[a, 2 + n : frames_at]
        if sw[4].shape[1] > 0:  # a revolute chain: the series step
            slot = _series_of(pts, a, j, points, waypoints, sw, -1)
            h = _series_step(sw[4][slot], g, cam, waypoints, j, path[4], floor, rest, sw, work)
            if h >= rest:
                return xe, True, slot
            if not (h > PATH_SHORTEST):
                return xe, False, -1
            return xa + h, True, slot
        _line_coefficients(g, waypoints, j, path[4], path[3], work)
    h = min(guess, rest)
    if _reaches(pts, a, j, xa, xe if h >= rest else xa + h, floor, n, path, work):
        if h >= rest:
            return xe, True, -1
        lo = h
        hi = rest
        while True:
            h = min(2.0 * lo, rest)
            if not _reaches(pts, a, j, xa, xe if h >= rest else xa + h, floor, n, path, work):
                hi = h
                break
            if h >= rest:
                return xe, True, -1
            lo = h
    else:
        hi = h
        ok = False
        while not ok and h > PATH_SHORTEST:
            h = 0.5 * h
            ok = _reaches(pts, a, j, xa, xa + h, floor, n, path, work)
        if not ok:
            return xe, False, -1
        lo = h
    for _ in range(PATH_BISECTIONS):
        mid = 0.5 * (lo + hi)
        if _reaches(pts, a, j, xa, xa + mid, floor, n, path, work):
            lo = mid
        else:
            hi = mid
    return xa + lo, True, -1


@njit(cache=CACHE, _nrt=False)
def _point_geometry(pts, k, chain, points, cam, geo_work):
    """Point ``k``'s geometry row and frames from its joints (columns ``2 : 2 + n``); its margin.

    No reference counting (``_nrt=False``; nothing is allocated here): the path kernel's hot
    helpers are compiled so, which makes a call several times cheaper.
    """
    n = chain[0].shape[0]
    frames_at = pts.shape[1] - 12 - 6 * n
    _geometry_row(chain, pts[k, 2 : 2 + n], points, cam, geo_work, pts[k, 2 + n : frames_at])
    _store_frames(geo_work, pts[k, frames_at:])
    return pts[k, 2 + n]


@njit(cache=CACHE, _nrt=False)
def _add_point(pts, count, j, x, chain, points, cam, waypoints, move_start, move_end, geo_work):
    """Point ``count`` of the path: parameter ``x`` of segment ``j``, its joints and geometry.

    And its frames (:func:`_store_frames`) in the last ``12 + 6n`` columns. ``pts`` must have
    the row (:func:`_reserve`).
    """
    n = waypoints.shape[1]
    pts[count, 0] = x
    pts[count, 1] = j
    _path_joints(waypoints, move_start, move_end, j, x, pts[count, 2 : 2 + n])
    return _point_geometry(pts, count, chain, points, cam, geo_work)


#: A valley probe splits its step's interval when it lies at least this share of the step
#: from either end (a valley near an end is proven with the whole step; one inside is not).
PROBE_SPLIT = 0.25


@njit(cache=CACHE, inline="always")
def _splits(xa, xp, xb):
    """The probe at ``xp`` splits the step ``[xa, xb]`` (:data:`PROBE_SPLIT`)."""
    edge = PROBE_SPLIT * (xb - xa)
    return xp - xa >= edge and xb - xp >= edge


@njit(cache=CACHE, inline="always")
def _add_interval(iv, ni, pts, a, b, j, xa, xb, n, types, coupling, near, work, proven):
    """Interval row ``ni`` of ``iv`` (grown as needed): ends, segment, parameters, bound, fall."""
    iv = _reserve(iv, ni, 1)
    delta, shift, turn = work[0], work[1], work[2]
    iv[ni, 0] = a
    iv[ni, 1] = b
    iv[ni, 2] = j
    iv[ni, 3] = xa
    iv[ni, 4] = xb
    iv[ni, 5], iv[ni, 6] = _interval_terms(
        pts, a, b, n, types, coupling, near, delta, shift, turn, proven
    )
    return iv


@njit(cache=CACHE, error_model="numpy")
def advance_margin(
    chain,
    points,
    cam,
    coupling,
    waypoints,
    move_start,
    move_end,
    spans,
    tolerance,
    resolve_minimum,
    max_instants,
):
    """The margin of a joint-space motion at every instant, by conservative advancement.

    Segment ``j`` runs its path parameter ``x`` over ``[0, spans[j]]`` (:func:`_path_joints`:
    one joint after the other on the segment's own clock, or, with no rows in ``move_start``,
    ``move_end`` and ``spans``, a straight line over ``[0, 1]``, or no span for identical
    waypoints); every joint moves monotonically along it, so the bound
    of :func:`margin_lower` holds between any two of its points. The checked points start at
    the waypoints. Each segment is walked from its start: from a point, the path advances
    as far as the bound from that point stays at or above the floor (:func:`_advance`), and
    a point is checked there. The floor is ``min(checked - tolerance, 0)`` (``checked`` the
    smallest checked margin so far). With ``resolve_minimum``, every interval whose bound
    (``min(max(from either end), end margins)``) then lies below ``checked - tolerance`` is
    walked again with that floor (keeping the first bound if the walk's is lower: both hold),
    so the result is within ``tolerance`` of the minimum; a first-pass valley probe well
    inside its step (:func:`_splits`) splits that step's interval there. A
    checked margin below zero stops the walks (the rest of each segment is one interval);
    so does ``max_instants`` (the segments left are incomplete).

    Returns:
        ``(segment_min (S,), segment_steps (S,), segment_complete (S,), checked_min,
        established, worst_segment, worst_x, points, complete)``: per segment the smallest
        proven bound [px] (``inf`` with no interval, ``checked_min`` or ``-inf`` for a segment
        with a checked point below zero), its final intervals, whether its refinement ran to
        the end; the smallest checked margin [px]; the proven margin of the motion [px]
        (``checked_min`` when a checked point is below zero); where the smallest checked
        margin lies (segment, path parameter); the number of checked points; False when a limit stopped the refinement.
    """
    types = chain[2]
    near = cam[7]
    M = waypoints.shape[0]
    n = waypoints.shape[1]
    S = M - 1
    P = points.shape[0]
    G = 1 + 5 * P + 2 * P * n
    if spans.shape[0] == 0:  # straight lines
        spans = np.zeros(S)
        for j in range(S):
            for i in range(n):
                if waypoints[j + 1, i] != waypoints[j, i]:
                    spans[j] = 1.0
    frames_at = 2 + n + G
    pts = np.empty((M + 30, frames_at + 12 + 6 * n))  # x, segment, joints, geometry, frames
    geo_work = _geometry_buffers(n)
    revolute = True
    for i in range(n):
        if types[i] == 1:
            revolute = False
    work = (
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty((P, 3)),
    )
    second = revolute and move_start.shape[0] == 0
    sw = _series_buffers(n, P if second else 0, SERIES_SLOTS)  # the series' scratch, cache
    path = (waypoints, move_start, move_end, types, coupling, near)
    checked = np.inf
    worst_point = 0
    for k in range(M):
        j = min(k, S - 1)
        pts[k, 0] = 0.0 if k < S else spans[S - 1]
        pts[k, 1] = j
        for i in range(n):
            pts[k, 2 + i] = waypoints[k, i]
        if _point_geometry(pts, k, chain, points, cam, geo_work) < checked:
            checked = pts[k, 2 + n]
            worst_point = k
    count = M
    segment_done = np.ones(S, dtype=np.bool_)
    complete = True
    # the intervals, one row each: first point, last point, segment, their path parameters,
    # the proven bound inside and how far it falls below the ends' margins
    iv = np.empty((S + 64, 7))
    ni = 0
    jobs = np.empty((S, 5))  # walks of the first pass: whole segments
    nj = 0
    for j in range(S):
        if spans[j] > 0.0:
            jobs[nj, 0] = j
            jobs[nj, 1] = j + 1
            jobs[nj, 2] = j
            jobs[nj, 3] = 0.0
            jobs[nj, 4] = spans[j]
            nj += 1
    for phase in range(2):
        out = np.empty((nj + 64, 7))
        no = 0
        for w in range(nj):
            if phase == 1 and not (
                jobs[w, 5] < checked - tolerance and jobs[w, 4] - jobs[w, 3] > PATH_SHORTEST
            ):
                out = _reserve(out, no, 1)
                out[no] = jobs[w]
                no += 1
                continue
            if (
                phase == 1
                and second
                and _series_interval(
                    pts,
                    int(jobs[w, 0]),
                    int(jobs[w, 1]),
                    int(jobs[w, 2]),
                    jobs[w, 4] - jobs[w, 3],
                    checked - tolerance,
                    points,
                    cam,
                    waypoints,
                    coupling,
                    sw,
                    work,
                )
            ):  # proven from both ends without a new point
                out = _reserve(out, no, 1)
                out[no] = jobs[w]
                out[no, 5] = checked - tolerance
                no += 1
                continue
            a = int(jobs[w, 0])
            end = int(jobs[w, 1])
            j = int(jobs[w, 2])
            xa = jobs[w, 3]
            xe = jobs[w, 4]
            step = xe - xa
            first = no
            while True:
                b = end
                xb = xe
                probe = -1
                xp = 0.0
                proven = -np.inf
                floor = checked - tolerance if phase == 1 else min(checked - tolerance, 0.0)
                if not (checked >= 0.0):
                    pass  # a checked point already loses the target: the rest is one interval
                elif count >= max_instants:
                    complete = False
                    segment_done[j] = False
                else:
                    xb, ok, slot = _advance(
                        pts, a, j, xa, xe, step, floor, n, path, work, frames_at, points, cam, sw
                    )
                    if ok:
                        proven = floor
                    step = xb - xa
                    if slot >= 0 and resolve_minimum and count < max_instants:
                        # a probe: check the point where the series puts the smallest margin
                        # (within twice the step), so the floor follows the minimum down
                        hv, mv = _series_valley(sw[4][slot], cam, min(2.0 * step, xe - xa))
                        if hv > 0.0 and mv < checked - tolerance:
                            probe = count
                            xp = xa + hv
                            pts = _reserve(pts, count, 1)
                            m = _add_point(
                                pts,
                                count,
                                j,
                                xa + hv,
                                chain,
                                points,
                                cam,
                                waypoints,
                                move_start,
                                move_end,
                                geo_work,
                            )
                            count += 1
                            if m < checked:
                                checked = m
                                worst_point = count - 1
                    if b == end and xb < xe:
                        pts = _reserve(pts, count, 1)
                        m = _add_point(
                            pts,
                            count,
                            j,
                            xb,
                            chain,
                            points,
                            cam,
                            waypoints,
                            move_start,
                            move_end,
                            geo_work,
                        )
                        b = count
                        count += 1
                        if m < checked:
                            checked = m
                            worst_point = b
                    elif b == end:
                        xb = xe
                if phase == 0 and probe >= 0 and _splits(xa, xp, xb):
                    # the probe inside the step splits its interval (both halves carry the
                    # step's floor), so the second pass can prove each side of the valley
                    out = _add_interval(
                        out, no, pts, a, probe, j, xa, xp, n, types, coupling, near, work, proven
                    )
                    no += 1
                    a = probe
                    xa = xp
                out = _add_interval(
                    out, no, pts, a, b, j, xa, xb, n, types, coupling, near, work, proven
                )
                no += 1
                if b == end:
                    break
                a = b
                xa = xb
            if phase == 1 and not (out[first:no, 5].min() >= jobs[w, 5]):
                out[first] = jobs[w]  # both bound the interval: a second walk never lowers it
                no = first + 1
        if phase == 0:
            jobs = np.empty((no, 7))
            jobs[:] = out[:no]
        iv = out
        ni = no
        nj = no
        if not resolve_minimum or not (checked >= 0.0):
            break
    segment_min = np.full(S, np.inf)
    segment_steps = np.zeros(S, dtype=np.int64)
    best = 0
    for i in range(ni):
        j = int(iv[i, 2])
        segment_min[j] = min(segment_min[j], iv[i, 5])
        segment_steps[j] += 1
        if iv[i, 5] < iv[best, 5]:
            best = i
    if not (checked >= 0.0):
        value = -np.inf if checked == -np.inf else checked
        for k in range(count):
            if not (pts[k, 2 + n] >= 0.0):
                j = int(pts[k, 1])
                segment_min[j] = min(segment_min[j], value)
        established = checked
    elif ni > 0:
        established = iv[best, 5]
    else:
        established = checked
    # where: the point with the smallest checked margin (resolved, the established
    # minimum lies within the tolerance of its margin)
    where_seg = int(pts[worst_point, 1])
    where_x = pts[worst_point, 0]
    return (
        segment_min,
        segment_steps,
        segment_done,
        checked,
        established,
        where_seg,
        where_x,
        count,
        complete,
    )


@njit(cache=CACHE)
def servo_measure(chain, q, points, target, cam, L, e, m, J, pose):
    """One measurement of the constrained virtual IBVS at joints ``q`` (n,), into buffers.

    Fills the interaction matrix ``L`` (2P, 6) of the normalised points, the error ``e``
    (2P,) (measured minus ``target`` (P, 2), interleaved x, y), the border distances ``m``
    (P, 4) [px] (depth clamped at ``near``), the camera-frame Jacobian ``J`` (6, n) and the
    camera pose ``pose`` (4, 4). The twin is ``constrained_ibvs._Servo.measure_reference``.

    Returns:
        ``(rms_px, min_border_distance_px, behind)``: the RMS pixel error, the smallest of
        ``m``, and whether any vertex is at depth <= ``near``.
    """
    fx, fy, cx, cy, width, height, margin, near = cam
    n = q.shape[0]
    R, p, tmp, frames_R, frames_p, _ = _jacobian_buffers(n)
    _camera_jacobian_into(chain, q, R, p, tmp, frames_R, frames_p, J)
    for r in range(3):
        for c in range(3):
            pose[r, c] = R[r, c]
        pose[r, 3] = p[r]
        pose[3, r] = 0.0
    pose[3, 3] = 1.0
    behind = False
    total = 0.0
    low = np.inf
    P = points.shape[0]
    for j in range(P):
        xc, yc, zc = _in_camera(R, p, points, j)
        if zc <= near:
            behind = True
        z = max(zc, near)
        x = xc / z
        y = yc / z
        u = fx * x + cx
        v = fy * y + cy
        m[j, 0] = u - margin
        m[j, 1] = width - margin - u
        m[j, 2] = v - margin
        m[j, 3] = height - margin - v
        for s in range(4):
            low = min(low, m[j, s])
        ex = x - target[j, 0]
        ey = y - target[j, 1]
        e[2 * j] = ex
        e[2 * j + 1] = ey
        total += (ex * fx) ** 2 + (ey * fy) ** 2
        iz = 1.0 / z
        L[2 * j, 0] = -iz
        L[2 * j, 1] = 0.0
        L[2 * j, 2] = x * iz
        L[2 * j, 3] = x * y
        L[2 * j, 4] = -(1.0 + x * x)
        L[2 * j, 5] = y
        L[2 * j + 1, 0] = 0.0
        L[2 * j + 1, 1] = -iz
        L[2 * j + 1, 2] = y * iz
        L[2 * j + 1, 3] = 1.0 + y * y
        L[2 * j + 1, 4] = -x * y
        L[2 * j + 1, 5] = -x
    return np.sqrt(total / P), low, behind


@njit(cache=CACHE, inline="always")
def _hinge(x, tau):
    """Smooth hinge (C1): 0 below 0, ``x^2 / (2 tau)`` up to ``tau``, then ``x - tau / 2``."""
    if x <= 0.0:
        return 0.0, 0.0
    if x < tau:
        return x * x / (2.0 * tau), x / tau
    return x - 0.5 * tau, 1.0


@njit(cache=CACHE)
def path_penalty(chain, waypoints, order, per_leg, points, cam, want, tau, depth_safe):
    """A smooth penalty of the geometric path through ``waypoints`` (M, n) and its gradient.

    The path is sampled with ``per_leg`` points on every leg (a straight joint-space line
    between waypoints when ``order`` is empty, else one leg per joint in ``order``, as
    ``joint_sequential`` moves), the first waypoint excluded. Every border distance ``d``
    [px] of every vertex adds ``hinge(want - d)`` and every depth ``z`` adds ``fx *
    hinge(depth_safe - z)`` (projection with the depth clamped at ``depth_safe``), averaged
    over the samples. Zero exactly when every vertex is at least ``want`` inside the
    border and ``depth_safe`` in front of the camera at every sample.

    Returns:
        ``(penalty, gradient)``: the penalty and its gradient (M, n) with respect to every
        waypoint's joints (camera-frame Jacobian of each sample, chain rule through the
        linear sample parametrisation).
    """
    fx, fy, cx, cy, width, height, margin, _ = cam
    m_count, n = waypoints.shape
    sequential = order.shape[0] > 0
    legs = n if sequential else 1
    rank = np.zeros(n, dtype=np.int64)
    for r in range(order.shape[0]):
        rank[order[r]] = r
    grad = np.zeros((m_count, n))
    R, p, tmp, frames_R, frames_p, J = _jacobian_buffers(n)
    q = np.empty(n)
    gq = np.empty(n)
    total = 0.0
    samples = 0
    for h in range(m_count - 1):
        a = waypoints[h]
        b = waypoints[h + 1]
        for leg in range(legs):
            for k in range(1, per_leg + 1):
                s = k / per_leg
                for i in range(n):
                    if not sequential or rank[i] == leg:
                        q[i] = a[i] + s * (b[i] - a[i])
                    elif rank[i] < leg:
                        q[i] = b[i]
                    else:
                        q[i] = a[i]
                _camera_jacobian_into(chain, q, R, p, tmp, frames_R, frames_p, J)
                for i in range(n):
                    gq[i] = 0.0
                for j in range(points.shape[0]):
                    xc, yc, zc = _in_camera(R, p, points, j)
                    hz, dz_h = _hinge(depth_safe - zc, tau / fx)
                    total += fx * hz
                    z = max(zc, depth_safe)
                    x = xc / z
                    y = yc / z
                    u = fx * x + cx
                    v = fy * y + cy
                    h0, g0 = _hinge(want - (u - margin), tau)
                    h1, g1 = _hinge(want - (width - margin - u), tau)
                    h2, g2 = _hinge(want - (v - margin), tau)
                    h3, g3 = _hinge(want - (height - margin - v), tau)
                    total += h0 + h1 + h2 + h3
                    du = -g0 + g1  # d(penalty)/du
                    dv = -g2 + g3
                    if du == 0.0 and dv == 0.0 and dz_h == 0.0:
                        continue
                    for i in range(n):
                        # camera-frame velocity of the fixed point: -(v + w x Pc)
                        wx, wy, wz = J[3, i], J[4, i], J[5, i]
                        dX = -(J[0, i] + wy * zc - wz * yc)
                        dY = -(J[1, i] + wz * xc - wx * zc)
                        dZ = -(J[2, i] + wx * yc - wy * xc)
                        if zc > depth_safe:
                            dx = (dX * zc - xc * dZ) / (zc * zc)
                            dy = (dY * zc - yc * dZ) / (zc * zc)
                        else:
                            dx = dX / depth_safe
                            dy = dY / depth_safe
                        gq[i] += du * fx * dx + dv * fy * dy - fx * dz_h * dZ
                samples += 1
                # chain rule through the sample's linear dependence on the two waypoints
                for i in range(n):
                    if not sequential or rank[i] == leg:
                        grad[h, i] += (1.0 - s) * gq[i]
                        grad[h + 1, i] += s * gq[i]
                    elif rank[i] < leg:
                        grad[h + 1, i] += gq[i]
                    else:
                        grad[h, i] += gq[i]
    if samples == 0:
        return 0.0, grad
    for h in range(m_count):
        for i in range(n):
            grad[h, i] /= samples
    return total / samples, grad


@njit(cache=CACHE)
def servo_qp_terms(L, J, e, m, q, lower, upper, safety, sign_f, settings):
    """The QP of one constrained-IBVS step without its pose term (after ``servo_measure``).

    Args:
        L: (2P, 6) interaction matrix (from ``servo_measure``).
        J: (6, n) camera-frame Jacobian (from ``servo_measure``).
        e: (2P,) normalised image error (from ``servo_measure``).
        m: (P, 4) border distances [px] (from ``servo_measure``).
        q: (n,) joints [rad].
        lower: (n,) lower joint limits [rad].
        upper: (n,) upper joint limits [rad].
        safety: (P, 4) image safety distance of each border distance [px].
        sign_f: (4,) d(border distance)/d(x or y) of the four border lines [px].
        settings: ``(gain * dt / P, regularisation, joint_safety, joint_influence,
            joint_damper, max_joint_step, image_influence)``.

    Returns:
        ``(LJ, H, f, lo, hi, grad, slack, near_m)``: the pixel-space Jacobian (2P, n), the
        Hessian (n, n) and linear term (n,) of the image objective, the joint step bounds
        with the dampers (n,), and for every border distance inside the influence distance
        its gradient row (k, n), slack to its safety distance and value [px] (k,).
    """
    scale, reg, j_safety, j_influence, j_damper, max_step, i_influence = settings
    P2, n = L.shape[0], J.shape[1]
    P = P2 // 2
    LJ = L @ J
    H = LJ.T @ LJ / P
    for i in range(n):
        H[i, i] += reg
    f = scale * (LJ.T @ e)
    lo = np.empty(n)
    hi = np.empty(n)
    span = j_influence - j_safety
    for i in range(n):
        slack_lo = q[i] - lower[i] - j_safety
        slack_hi = upper[i] - q[i] - j_safety
        d_lo = -j_damper * slack_lo if slack_lo < span else -1e30
        d_hi = j_damper * slack_hi if slack_hi < span else 1e30
        lo[i] = min(max(-max_step, d_lo), max_step)
        hi[i] = max(min(max_step, d_hi), -max_step)
    count = 0
    for j in range(P):
        for side in range(4):
            if m[j, side] < i_influence:
                count += 1
    grad = np.empty((count, n))
    slack = np.empty(count)
    near_m = np.empty(count)
    row = 0
    for j in range(P):
        for side in range(4):
            if m[j, side] < i_influence:
                for i in range(n):
                    grad[row, i] = LJ[2 * j + side // 2, i] * sign_f[side]
                slack[row] = m[j, side] - safety[j, side]
                near_m[row] = m[j, side]
                row += 1
    return LJ, H, f, lo, hi, grad, slack, near_m


# --------------------------------------------------------------------------- joint-linear timing
@njit(cache=CACHE, error_model="numpy")
def joint_linear_durations(waypoints, velocity):
    """Each segment's duration [s] (M - 1,) at the slowest joint's full speed.

    ``max_i |q[j + 1, i] - q[j, i]| / v_i`` for waypoints (M, n) [rad] and velocity limits
    (n,) [rad/s], NaN wherever NumPy's ``max`` gives NaN (a NaN anywhere in the row). Twin of
    :func:`visway.trajectory.joint_linear.joint_linear_durations_reference`: the interpolator
    and every certificate of a joint-linear motion time it, and NumPy's five array operations
    cost about 2 us on a short plan.
    """
    M, n = waypoints.shape
    out = np.empty(max(M - 1, 0))
    for j in range(M - 1):
        m = abs(waypoints[j + 1, 0] - waypoints[j, 0]) / velocity[0]
        for i in range(1, n):
            d = abs(waypoints[j + 1, i] - waypoints[j, i]) / velocity[i]
            if (d > m or d != d) and m == m:  # a NaN is kept
                m = d
        out[j] = m
    return out


# --------------------------------------------------------------------------- Cartesian lines
# IK tracking of a flange line (visway.trajectory.cartesian_kernel) for the A465's closed form:
# position on the line, rotation by slerp, every IK solution, the one closest to the tracked
# point kept. The plain twin is CartesianLinearInterpolator's Python tracking (``_track``).

CARTESIAN_TRACKED = -1
CARTESIAN_UNREACHABLE = 0
CARTESIAN_BRANCH_CHANGE = 1
CARTESIAN_JOINT_LIMITS = 2
CARTESIAN_NOT_CLEAN = 3


@njit(cache=CACHE, inline="always")
def _so3_exp(vx, vy, vz, E):
    """``pinocchio.exp3`` of the rotation vector ``(vx, vy, vz)`` [rad] into ``E`` (3, 3)."""
    t2 = vx * vx + vy * vy + vz * vz
    t = np.sqrt(t2)
    st = np.sin(t)
    ct = np.cos(t)
    if t < 6.0554544523933395e-06:  # Pinocchio's TaylorSeriesExpansion precision<3>: eps^(1/3)
        a_vxvx = 0.5 - t2 / 24.0
        a_vx = 1.0 - t2 / 6.0
        ct = 1.0 - t2 / 2.0
    else:
        a_vxvx = (1.0 - ct) / t2
        a_vx = st / t
    E[0, 0] = a_vxvx * vx * vx + ct
    E[0, 1] = a_vxvx * vx * vy - a_vx * vz
    E[0, 2] = a_vxvx * vx * vz + a_vx * vy
    E[1, 0] = a_vxvx * vy * vx + a_vx * vz
    E[1, 1] = a_vxvx * vy * vy + ct
    E[1, 2] = a_vxvx * vy * vz - a_vx * vx
    E[2, 0] = a_vxvx * vz * vx - a_vx * vy
    E[2, 1] = a_vxvx * vz * vy + a_vx * vx
    E[2, 2] = a_vxvx * vz * vz + ct


@njit(cache=CACHE)
def cartesian_track(
    line, fractions, start, start_f, fine_f, fine_q, lower, upper, ik_params, settings, out
):
    """Track the flange line at ``fractions`` (K,) with the A465 IK, into ``out`` (K, 6) [rad].

    ``line``: ``(p0 (3,), dp (3,), r0 (3, 3), delta (3,))``, the pose at ``f`` being
    ``[r0 exp3(f delta), p0 + f dp]`` (``delta = log3(r0^T r1)``). At each fraction every IK
    solution (``a465_ik_kernel``, wrapped by whole turns to continue the reference point when
    ``settings[1]``) is compared with the reference point by its largest joint difference and
    the closest kept (the first of equals). The reference point is the previous result
    (``start`` (6,), at fraction ``start_f``, for the first); with a fine grid (``fine_f``
    (S + 1,), ``fine_q`` (S + 1, 6), else empty) the latest fine point before the fraction
    when it is later.
    ``settings``: jump threshold [rad], wrap (0 / 1), check the position limits (0 / 1), their
    tolerance [rad]. Returns ``(k, status)``: the rows tracked (``k == K``, status
    ``CARTESIAN_TRACKED``) or the first fraction that fails and why (``CARTESIAN_*``).
    """
    p0, dp, r0, delta = line
    jump, wrap, check, tol = settings[0], settings[1] > 0.5, settings[2] > 0.5, settings[3]
    n = start.shape[0]
    pose = np.zeros((4, 4))
    pose[3, 3] = 1.0
    E = np.empty((3, 3))
    q = np.empty(6)
    prev = start.copy()
    prev_f = start_f
    n_fine = fine_f.shape[0]
    for k in range(fractions.shape[0]):
        f = fractions[k]
        if n_fine > 0:
            fine_k = np.searchsorted(fine_f, f, side="right") - 1
            if fine_f[fine_k] > prev_f:
                prev_f = fine_f[fine_k]
                prev[:] = fine_q[fine_k]
        _so3_exp(f * delta[0], f * delta[1], f * delta[2], E)
        for i in range(3):
            for j in range(3):
                pose[i, j] = r0[i, 0] * E[0, j] + r0[i, 1] * E[1, j] + r0[i, 2] * E[2, j]
            pose[i, 3] = p0[i] + f * dp[i]
        if not _a465_is_clean(pose, ik_params[8]):
            return k, CARTESIAN_NOT_CLEAN
        best_d = a465_ik_nearest(pose, ik_params, prev, wrap, q)
        if best_d < 0.0:
            return k, CARTESIAN_UNREACHABLE
        if best_d > jump:
            return k, CARTESIAN_BRANCH_CHANGE
        if check:
            for i in range(n):
                if q[i] < lower[i] - tol or q[i] > upper[i] + tol:
                    return k, CARTESIAN_JOINT_LIMITS
        for i in range(n):
            out[k, i] = q[i]
            prev[i] = q[i]
        prev_f = f
    return fractions.shape[0], CARTESIAN_TRACKED


CARTESIAN_EDGE_FAILS = 1
CARTESIAN_EDGE_PYTHON = 2


@njit(cache=CACHE, inline="always")
def _edge_failure(status):
    """``cartesian_edge_margin``'s answer when tracking stops with ``status``."""
    if status == CARTESIAN_NOT_CLEAN:
        return CARTESIAN_EDGE_PYTHON, 0.0
    return CARTESIAN_EDGE_FAILS, -np.inf


@njit(cache=CACHE, inline="always")
def _edge_worst(q, lower, upper, chain, points, cam):
    """Smallest margin [px] of the samples ``q`` (K, n), ``-inf`` outside the limits or NaN."""
    margins = margins_along(chain, q, points, cam)
    worst = np.inf
    for k in range(q.shape[0]):
        m = margins[k] if margins[k] == margins[k] else -np.inf  # NaN fails, as in NumPy
        for i in range(q.shape[1]):
            if q[k, i] < lower[i] or q[k, i] > upper[i]:
                m = -np.inf
        worst = min(worst, m)
    return worst


@njit(cache=CACHE)
def _cartesian_edge_pass(
    line,
    qa,
    qb,
    grid,
    track,
    duration,
    rate,
    lower,
    upper,
    ik,
    st,
    chain,
    points,
    cam,
    check,
    floor,
):
    """The motion ``qa -> qb`` sampled at ``rate`` (the shared sampling rule).

    Returns ``(q, status, worst)``: the samples (K, n), ``CARTESIAN_TRACKED`` or the
    tracking's status when a sample fails (``CARTESIAN_UNREACHABLE`` also for more than
    ``st[6]`` samples), and with ``check`` the smallest margin [px]: samples are then tracked and checked 32 at a time, and the pass
    stops at the first group with a margin below ``floor`` [px] (``q`` then ends there).
    """
    n_grid = math.ceil(duration * rate) + 1
    if n_grid > st[6]:
        return np.empty((0, qa.shape[0])), CARTESIAN_UNREACHABLE, -np.inf
    times = np.empty(n_grid)
    count = 0
    for k in range(n_grid):
        t = k / rate
        if k == 0 or t < duration - 1e-13:
            times[count] = min(max(t / duration, 0.0), 1.0)
            count += 1
    q = np.empty((count + 1, qa.shape[0]))
    q[0] = qa
    q[count] = qb
    worst = np.inf
    if check:
        worst = min(
            _edge_worst(q[:1], lower, upper, chain, points, cam),
            _edge_worst(q[count:], lower, upper, chain, points, cam),
        )
        if worst < floor:
            return q[:1], CARTESIAN_TRACKED, worst
    size = 32 if check else count
    k = 1
    while k < count:
        end = min(k + size, count)
        _, status = cartesian_track(
            line, times[k:end], q[k - 1], times[k - 1], grid, track, lower, upper, ik, st, q[k:end]
        )
        if status != CARTESIAN_TRACKED:
            return q[:k], status, worst
        if check:
            worst = min(worst, _edge_worst(q[k:end], lower, upper, chain, points, cam))
            if worst < floor:
                return q[:end], CARTESIAN_TRACKED, worst
        k = end
    return q, CARTESIAN_TRACKED, worst


@njit(cache=CACHE)
def cartesian_edge_margin(line, qa, qb, grid, limits, fps, ik, st, chain, points, cam, floor):
    """Smallest margin [px] of the Cartesian motion ``qa -> qb`` (6,) sampled as the edge check.

    The whole of ``EdgeChecker.path_samples`` + ``states_ok`` for ``cartesian_linear``: the
    line tracked on the fine ``grid`` (S + 1,) from ``qa`` (``cartesian_track``), its end
    matched with ``qb`` to ``st[4]`` [rad] (modulo 2 pi and plainly), the duration from the
    fine slopes and ``limits[2]`` (velocity, (6,)), the samples at ``fps``, then at ``fps``
    times ``ceil(span / st[5])`` (at most 200) when two samples are more than ``st[5]``
    [rad] apart, and their margins (``margins_along``); a sample outside ``limits[0]`` /
    ``limits[1]`` counts ``-inf``. ``st``: the tracking settings, branch tolerance [rad],
    joint step [rad], most samples. Returns ``(status, margin)``: status 0 with the
    smallest margin, or, once a group of samples is below ``floor`` [px], that group's
    smallest (the check stops there: the edge fails either way); ``CARTESIAN_EDGE_FAILS`` (the interpolation fails: no motion) or
    ``CARTESIAN_EDGE_PYTHON`` (a pose the kernel does not take, or a zero duration: ask
    the Python path).
    """
    lower, upper, velocity = limits
    n = qa.shape[0]
    S = grid.shape[0] - 1
    two_pi = 2.0 * np.pi
    track = np.empty((S + 1, n))
    track[0] = qa
    _, status = cartesian_track(
        line, grid[1:], qa, 0.0, grid[:0], track[:0], lower, upper, ik, st, track[1:]
    )
    if status != CARTESIAN_TRACKED:
        return _edge_failure(status)
    for i in range(n):  # the next waypoint on the branch of the line's end, no full turn
        d = track[S, i] - qb[i]
        if st[1] > 0.5 and abs((d + np.pi) % two_pi - np.pi) > st[4]:
            return CARTESIAN_EDGE_FAILS, -np.inf
        if abs(d) > st[4]:
            return CARTESIAN_EDGE_FAILS, -np.inf
    duration = 0.0
    for i in range(n):
        peak = 0.0
        change = 0.0
        for k in range(S):
            slope = (track[k + 1, i] - track[k, i]) / (grid[k + 1] - grid[k])
            peak = max(peak, abs(slope))
            if k > 0:
                before = (track[k, i] - track[k - 1, i]) / (grid[k] - grid[k - 1])
                change = max(change, abs(slope - before))
        duration = max(duration, (peak + change) / velocity[i])
    if not np.isfinite(duration):
        return CARTESIAN_EDGE_FAILS, -np.inf
    if duration == 0.0:
        return CARTESIAN_EDGE_PYTHON, 0.0
    q, status, _ = _cartesian_edge_pass(
        line,
        qa,
        qb,
        grid,
        track,
        duration,
        fps,
        lower,
        upper,
        ik,
        st,
        chain,
        points,
        cam,
        False,
        floor,
    )
    if status != CARTESIAN_TRACKED:
        return _edge_failure(status)
    span = 0.0
    for k in range(q.shape[0] - 1):
        for i in range(n):
            span = max(span, abs(q[k + 1, i] - q[k, i]))
    if span <= st[5]:
        return 0, _edge_worst(q, lower, upper, chain, points, cam)
    rate = fps * min(math.ceil(span / st[5]), 200)
    q, status, worst = _cartesian_edge_pass(
        line,
        qa,
        qb,
        grid,
        track,
        duration,
        rate,
        lower,
        upper,
        ik,
        st,
        chain,
        points,
        cam,
        True,
        floor,
    )
    if status != CARTESIAN_TRACKED:
        return _edge_failure(status)
    return 0, worst
