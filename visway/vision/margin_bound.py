"""How far the margin can fall between two joint samples: the bound behind every guarantee.

For a path on which every joint moves monotonically from ``q_a`` to ``q_b`` (a straight
joint-space line, or one joint after the other), a target vertex ``P`` (fixed in the base)
moves in the camera frame at speed ``|sum_j dq_j/dt z_j x (P - o_j)|``: the speed of the
point ``P`` carried by the camera. Hence its camera-frame displacement anywhere on the path
is at most

    d = sum_j |Δq_j| ρ_j,   ρ_j = r_j + s_j + (|P - o_j| + s_j) A_j

(``ρ_j = 1`` for a prismatic joint): ``ρ_j`` bounds the distance of ``P`` from joint ``j``'s
axis anywhere on the path. ``r_j`` is that distance at ``q_a``; the axis point ``o_j`` moves
by at most ``s_j = sum_{i<j} |Δq_i| C_ij``, with ``C_ij`` bounding how fast joint ``i`` moves
``o_j`` (:func:`visway.kinematics.chain.axis_coupling`); and the axis direction turns by at
most ``A_j = sum_{i<j} |Δq_i|``, which moves the line by at most ``|P - o_j| A_j`` at ``P``.
A displacement ``d`` of a vertex at ``(X, Y, Z)`` moves its pixel ``u = f_x X / Z + c_x`` by
at most ``f_x sqrt(X^2 + Z^2) d / (Z (Z - d))`` (Cauchy-Schwarz on ``X/Z - X_a/Z_a``, and
``Z >= Z_a - d``), likewise ``v``; each border distance is ``u`` or ``v`` shifted, and the
margin is their minimum over vertices, so the margin falls by at most the largest of these
over the vertices; bounding each vertex's own border distances separately is tighter:
``margin(t) >= min over vertices of min(du_a - s_u w_a, dv_a - s_v w_a)`` with ``du_a``,
``dv_a`` the vertex's distances to the nearer vertical and horizontal border, ``s_u =
f_x sqrt(X^2 + Z^2)``, ``s_v = f_y sqrt(Y^2 + Z^2)`` and ``w_a = d / (Z (Z - d))``. While
``Z_a - d > near`` no vertex can reach the near plane.

:meth:`visway.vision.visibility.VisibilityChecker.margin_lower` runs this in the Numba kernel;
:class:`ReferenceBounds` here is its plain Pinocchio + NumPy twin.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from visway.kinematics.robot import Robot
from visway.typing import BoolArray, FloatArray, IntArray
from visway.vision.camera import Camera
from visway.vision.reference import border_margins

__all__ = ["ReferenceBounds", "joint_axis", "prismatic_joints", "reference_coupling"]


def prismatic_joints(robot: Robot) -> BoolArray:
    """Which arm joints (n,) of the Pinocchio model are prismatic (``JointModelP...``)."""
    model = robot.model
    return np.array([model.joints[i + 1].shortname()[10] == "P" for i in range(robot.dof)])


def reference_coupling(robot: Robot) -> FloatArray:
    """The twin of :func:`visway.kinematics.chain.axis_coupling`, from the Pinocchio model.

    Returns:
        (n, n) coupling; zero on and below the diagonal.
    """
    model = robot.model
    n = robot.dof
    prismatic = prismatic_joints(robot)
    offsets = np.array([np.linalg.norm(model.jointPlacements[i + 1].translation) for i in range(n)])
    lim = robot.limits
    travel = np.where(prismatic, np.maximum(np.abs(lim.lower), np.abs(lim.upper)), 0.0)
    out = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1, n):
            out[i, j] = (
                1.0 if prismatic[i] else offsets[i + 1 : j + 1].sum() + travel[i + 1 : j].sum()
            )
    return out


def joint_axis(joint: pin.JointModel) -> FloatArray:
    """Unit axis (3,) of a revolute or prismatic joint in its own frame."""
    name = joint.shortname()
    if name.endswith("Unaligned"):
        axis: FloatArray = np.asarray(joint.extract().axis, dtype=np.float64).reshape(3)
        return axis
    unit: FloatArray = np.eye(3)["XYZ".index(name[-1])]
    return unit


class ReferenceBounds:
    """Plain Pinocchio + NumPy twin of the kernel's margin geometry and interval bounds.

    The same interface as :class:`visway.vision.visibility.VisibilityChecker`'s
    ``margin_geometry`` / ``margin_lower``, so the continuous-motion check can run on
    either (``visway check`` runs it on this one).

    Args:
        robot: The robot with its camera mount.
        camera: The camera.
        points_in_base: (P, 3) target vertices in the base frame [m].
    """

    def __init__(self, robot: Robot, camera: Camera, points_in_base: FloatArray) -> None:
        self.robot = robot
        self.camera = camera
        self.points_in_base = np.asarray(points_in_base, dtype=np.float64)
        self._prismatic = prismatic_joints(robot)
        self._coupling = reference_coupling(robot)

    def margin_geometry(self, q: FloatArray) -> FloatArray:
        """(K, 1 + 5P + 2Pn): margin; per vertex Z, border distances, scales; distances."""
        robot, camera, pts = self.robot, self.camera, self.points_in_base
        model = robot.model
        data = model.createData()
        fid = model.getFrameId(robot.flange_frame)
        n = robot.dof
        q = np.atleast_2d(np.asarray(q, dtype=np.float64))
        K, P = q.shape[0], pts.shape[0]
        cam_pts = np.empty((K, P, 3))
        dist = np.empty((K, P, n))
        radius = np.empty((K, P, n))
        for k in range(K):
            pin.framesForwardKinematics(model, data, q[k])
            camera_in_base = data.oMf[fid].homogeneous @ robot.camera_in_flange
            rot, pos = camera_in_base[:3, :3], camera_in_base[:3, 3]
            cam_pts[k] = (pts - pos) @ rot
            origins = np.array([data.oMi[i + 1].translation for i in range(n)])
            axes = np.array(
                [data.oMi[i + 1].rotation @ joint_axis(model.joints[i + 1]) for i in range(n)]
            )
            rel = pts[:, None, :] - origins[None]  # (P, n, 3)
            dist[k] = np.linalg.norm(rel, axis=2)
            radius[k] = np.linalg.norm(np.cross(rel, axes[None]), axis=2)
        X, Y, Z = cam_pts[..., 0], cam_pts[..., 1], cam_pts[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = camera.fx * X / Z + camera.cx
            v = camera.fy * Y / Z + camera.cy
        b = camera.margin_px
        columns = [
            border_margins(camera, np.stack([u, v], -1), Z)[:, None],
            Z,
            np.minimum(u - b, camera.width - b - u),
            np.minimum(v - b, camera.height - b - v),
            camera.fx * np.hypot(X, Z),
            camera.fy * np.hypot(Y, Z),
            dist.reshape(K, -1),
            radius.reshape(K, -1),
        ]
        return np.concatenate(columns, axis=1)

    def margin_lower(
        self, geometry: FloatArray, q: FloatArray, order: IntArray | None = None
    ) -> FloatArray:
        """(K - 1, 2): lower bound [px] on the margin over each interval, from each end.

        ``order`` lists the rows of ``geometry`` and ``q`` in time order (default as given).
        """
        q = np.atleast_2d(np.asarray(q, dtype=np.float64))
        if order is not None:
            q, geometry = q[order], geometry[order]
        K, n = q.shape
        P = self.points_in_base.shape[0]
        col = [geometry[:, 1 + i * P : 1 + (i + 1) * P] for i in range(5)]
        Z, mu, mv, su, sv = col
        dist = geometry[:, 1 + 5 * P : 1 + 5 * P + P * n].reshape(K, P, n)
        radius = geometry[:, 1 + 5 * P + P * n :].reshape(K, P, n)
        step = np.abs(np.diff(q, axis=0))  # (K-1, n)
        s = (step @ self._coupling)[:, None, :]  # sum_{i<j} |dq_i| C_ij
        a = (step @ np.triu(np.ones((n, n)), 1))[:, None, :]  # sum_{i<j} |dq_i|
        out = np.empty((K - 1, 2))
        for side, here in ((0, slice(0, K - 1)), (1, slice(1, K))):
            rho = np.where(self._prismatic, 1.0, radius[here] + s + (dist[here] + s) * a)
            d = np.einsum("kn,kpn->kp", step, rho)
            z = Z[here]
            with np.errstate(divide="ignore", invalid="ignore"):
                w = d / (z * (z - d))
                low = np.minimum(mu[here] - su[here] * w, mv[here] - sv[here] * w)
            low = np.where(z - d > self.camera.near_m, low, -np.inf)
            out[:, side] = low.min(axis=1) if P else np.inf
        return out

    def cartesian_lower(
        self, geometry: FloatArray, order: IntArray, trans: FloatArray, rot: FloatArray
    ) -> FloatArray:
        """(K - 1, 2): lower bound [px] over each interval of a Cartesian path, from each end.

        The twin of :meth:`visway.vision.visibility.VisibilityChecker.cartesian_lower`: the
        flange moves at most ``trans`` [m] and turns at most ``rot`` [rad] over each
        interval, so a vertex at distance ``D`` from the camera moves in the camera frame
        by at most ``rot (D + |mount|) + trans``.
        """
        g = geometry[order]
        P = self.points_in_base.shape[0]
        cam = self.camera
        Z = g[:, 1 : 1 + P]
        mu, mv = g[:, 1 + P : 1 + 2 * P], g[:, 1 + 2 * P : 1 + 3 * P]
        su, sv = g[:, 1 + 3 * P : 1 + 4 * P], g[:, 1 + 4 * P : 1 + 5 * P]
        dist = np.sqrt(np.maximum((su / cam.fx) ** 2 + (sv / cam.fy) ** 2 - Z**2, 0.0))
        mount = float(np.linalg.norm(self.robot.camera_in_flange[:3, 3]))
        out = np.empty((g.shape[0] - 1, 2))
        for side, here in ((0, slice(0, -1)), (1, slice(1, None))):
            d = np.asarray(rot)[:, None] * (dist[here] + mount) + np.asarray(trans)[:, None]
            z = Z[here]
            with np.errstate(divide="ignore", invalid="ignore"):
                w = d / (z * (z - d))
                low = np.minimum(mu[here] - su[here] * w, mv[here] - sv[here] * w)
            low = np.where(z - d > cam.near_m, low, -np.inf)
            out[:, side] = low.min(axis=1) if P else np.inf
        return out
