"""Object-in-camera poses from 2D-3D point correspondences (the paper's Section III, ref. [8]).

The paper measures ``(cHo)_initial`` in the image taken at the start and ``(cHo)_desired``
in a reference image taken at the desired camera pose, from a calibrated camera and a 3D
model of the target. This module does the same with OpenCV: the global SQPnP solver
(``cv2.SOLVEPNP_SQPNP``) followed by Levenberg-Marquardt refinement of the reprojection
error (``cv2.solvePnPRefineLM``), which is the maximum-likelihood pose under isotropic
Gaussian pixel noise. Measured accuracy and the reasons for the choice are in
``docs/image-points.md``.

Pixels ``(u, v)`` use the camera's own convention (:class:`visway.camera.Camera`: u right,
v down, the image spanning ``[0, width] x [0, height]``) and must be undistorted: the camera
model has no lens distortion. The camera axes are OpenCV's, so the solver's rotation and
translation are ``object_in_camera`` directly.

Refused, with a :class:`PoseEstimationError` naming the image and the points:

* fewer than :data:`MIN_POINTS` points, a count mismatch, non-finite values, repeated
  model points;
* collinear model points (the rotation about the line is unobservable);
* pixels outside the image;
* no solution with every model point in front of the camera;
* an RMS reprojection error above the threshold;
* a pose the points do not determine (the pixel Jacobian is numerically rank deficient,
  e.g. a planar target seen edge-on);
* an ambiguous pose: a second, distinct solution also reprojects within the threshold
  (the classic two-fold ambiguity of planar and near-planar targets).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from visway.camera import Camera
from visway.errors import InvalidInputError, ShapeError
from visway.geometry import as_transform, rotation_angle

__all__ = [
    "COLLINEAR_TOLERANCE",
    "CONDITION_LIMIT",
    "DEFAULT_MAX_REPROJECTION_PX",
    "METHOD",
    "MIN_POINTS",
    "PoseEstimate",
    "PoseEstimationError",
    "ViewEstimates",
    "estimate_pose",
    "reprojection_residuals",
    "task_views_from_images",
]

FloatArray = NDArray[np.float64]

#: Name of the estimation method recorded in reports and ``plan.json``.
METHOD = "sqpnp+lm"
#: Fewest correspondences accepted.
MIN_POINTS = 4
#: Default RMS reprojection threshold [px] over which an estimate is refused.
DEFAULT_MAX_REPROJECTION_PX = 2.0
#: Model points are collinear when the second singular value of the centred points is
#: below this fraction of the first.
COLLINEAR_TOLERANCE = 1e-3
#: Largest accepted condition number of the pixel Jacobian with respect to the pose
#: (rotation [rad] and translation divided by the object distance): above it the worst
#: determined pose direction is 1000 times less certain than the best, e.g. a 20 cm cube
#: 150 m away (about 2 px wide) or a 20 cm square seen frontally from 5 m. The predicted
#: errors per pixel are reported (:class:`PoseEstimate`), not thresholded.
CONDITION_LIMIT = 1e3
#: Two solutions are the same when their rotations differ by less than this [rad] and
#: their translations by less than this fraction of the object distance.
DISTINCT_TOLERANCE = 1e-3

_LM_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)


class PoseEstimationError(InvalidInputError):
    """Image points from which no trustworthy object pose can be computed.

    Attributes:
        received: What was wrong (counts, the offending points, errors in px).
        expected: What would have been accepted.
    """


@dataclass(frozen=True)
class PoseEstimate:
    """One object-in-camera pose estimated from one image.

    Attributes:
        object_in_camera: (4, 4) object pose in the camera frame, ``cHo``.
        reprojection_rms_px: RMS over the points of the reprojection distance [px].
        reprojection_max_px: Largest reprojection distance of a point [px].
        points: Number of correspondences used.
        method: Estimation method (:data:`METHOD`).
        names: (points,) point names, in the order of ``residuals_px``.
        residuals_px: (points,) reprojection distance of each point [px].
        translation_mm_per_px: Predicted RMS translation error [mm] per 1 px of isotropic
            pixel noise (first-order, from the pixel Jacobian at the solution).
        rotation_deg_per_px: Predicted RMS rotation error [deg] per 1 px of pixel noise.
        condition_number: Condition number of the pixel Jacobian (rotation and translation
            divided by the distance); at most :data:`CONDITION_LIMIT`.
        alternative_rms_px: RMS reprojection error [px] of the best other, distinct local
            solution found, or None when every start converged to the same pose.
        source: Where the pixels came from (a file name or a label).
    """

    object_in_camera: FloatArray = field(repr=False)
    reprojection_rms_px: float
    reprojection_max_px: float
    points: int
    method: str = METHOD
    names: tuple[str, ...] = field(default=(), repr=False)
    residuals_px: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    translation_mm_per_px: float = math.nan
    rotation_deg_per_px: float = math.nan
    condition_number: float = math.nan
    alternative_rms_px: float | None = None
    source: str = ""

    @property
    def worst_point(self) -> str:
        """Name of the point with the largest reprojection error ('' when unnamed)."""
        if not self.names or self.residuals_px.size == 0:
            return ""
        return self.names[int(np.argmax(self.residuals_px))]

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready summary (lengths in m, errors in px, matrices as nested lists)."""
        return {
            "source": self.source,
            "method": self.method,
            "points": self.points,
            "reprojection_rms_px": self.reprojection_rms_px,
            "reprojection_max_px": self.reprojection_max_px,
            "worst_point": self.worst_point,
            "residuals_px": dict(zip(self.names, self.residuals_px.tolist(), strict=True)),
            "translation_mm_per_px": _finite_or_none(self.translation_mm_per_px),
            "rotation_deg_per_px": _finite_or_none(self.rotation_deg_per_px),
            "condition_number": _finite_or_none(self.condition_number),
            "alternative_rms_px": self.alternative_rms_px,
            "object_in_camera": self.object_in_camera.tolist(),
        }

    def summary(self) -> str:
        """One human-readable line: points, RMS and max error, worst point."""
        worst = f" ({self.worst_point})" if self.worst_point else ""
        return (
            f"{self.source or 'image'}: {self.points} points, reprojection RMS "
            f"{self.reprojection_rms_px:.3f} px, max {self.reprojection_max_px:.3f} px{worst}; "
            f"predicted error {self.translation_mm_per_px:.2f} mm, "
            f"{self.rotation_deg_per_px:.3f} deg per px of noise ({self.method})"
        )


@dataclass(frozen=True)
class ViewEstimates:
    """The two estimated views of a task and the threshold they passed.

    Attributes:
        initial: Estimate from the initial image, ``(cHo)_initial``.
        desired: Estimate from the reference image, ``(cHo)_desired``.
        max_reprojection_px: RMS reprojection threshold [px] both passed.
    """

    initial: PoseEstimate
    desired: PoseEstimate
    max_reprojection_px: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict for ``plan.json`` (key ``pose_estimation``)."""
        return {
            "method": self.initial.method,
            "max_reprojection_px": self.max_reprojection_px,
            "initial": self.initial.to_dict(),
            "desired": self.desired.to_dict(),
        }

    def summary(self) -> str:
        """Two human-readable lines, initial then desired."""
        return f"{self.initial.summary()}\n{self.desired.summary()}"


def _finite_or_none(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def _array(value: Any, columns: int, name: str, label: str) -> FloatArray:
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise PoseEstimationError(
            f"{label}: {name} must be numeric", received=value, expected="numbers"
        ) from exc
    if arr.ndim != 2 or arr.shape[1] != columns:
        raise ShapeError(
            f"{label}: {name} must have shape (P, {columns}), got {arr.shape}",
            received=arr.shape,
            expected=f"(P, {columns})",
        )
    bad = ~np.all(np.isfinite(arr), axis=1)
    if np.any(bad):
        rows = np.flatnonzero(bad).tolist()
        raise PoseEstimationError(
            f"{label}: {name} has non-finite (NaN or infinite) values in rows {rows}",
            received=rows,
            expected="finite numbers",
        )
    return arr


def _point_label(names: tuple[str, ...], index: int) -> str:
    return names[index] if names else f"#{index}"


def reprojection_residuals(
    camera: Camera, object_in_camera: Any, model_points: Any, pixels: Any
) -> FloatArray:
    """Reprojection distance of each point [px].

    Args:
        camera: The calibrated camera.
        object_in_camera: (4, 4) object pose in the camera frame.
        model_points: (P, 3) points in the object frame [m].
        pixels: (P, 2) measured pixels ``(u, v)`` [px].

    Returns:
        (P,) Euclidean distances [px]; ``inf`` for a point not in front of the camera.
    """
    pose = np.asarray(object_in_camera, dtype=np.float64)
    pts = np.asarray(model_points, dtype=np.float64) @ pose[:3, :3].T + pose[:3, 3]
    out = np.full(pts.shape[0], np.inf)
    front = pts[:, 2] > 0
    if np.any(front):
        proj = camera.project(pts[front])
        out[front] = np.linalg.norm(proj - np.asarray(pixels, dtype=np.float64)[front], axis=1)
    return out


def _pose_from(rvec: Any, tvec: Any) -> FloatArray | None:
    """(4, 4) pose from an OpenCV rotation vector and translation; None if not finite."""
    r = np.asarray(rvec, dtype=np.float64).reshape(3, 1)
    t = np.asarray(tvec, dtype=np.float64).reshape(3)
    if not (np.all(np.isfinite(r)) and np.all(np.isfinite(t))):
        return None
    rot, _ = cv2.Rodrigues(r)
    pose = np.eye(4)
    pose[:3, :3] = np.asarray(rot, dtype=np.float64)
    pose[:3, 3] = t
    return as_transform(pose, "object_in_camera")


def _refine(
    model: FloatArray, pixels: FloatArray, matrix: FloatArray, start: FloatArray | None
) -> FloatArray | None:
    """Levenberg-Marquardt refinement of the reprojection error from ``start``."""
    if start is None:
        return None
    r, _ = cv2.Rodrigues(start[:3, :3])
    r = np.array(r, dtype=np.float64).reshape(3, 1)
    t = np.array(start[:3, 3], dtype=np.float64).reshape(3, 1)
    r_out, t_out = cv2.solvePnPRefineLM(model, pixels, matrix, None, r, t, _LM_CRITERIA)
    return _pose_from(r_out, t_out)


def _plane_frame(model: FloatArray) -> FloatArray:
    """(4, 4) object_in_plane: the best-fit plane of the points is its z = 0 plane."""
    centre = model.mean(axis=0)
    _, _, vt = np.linalg.svd(model - centre)
    rot = vt.copy()
    if np.linalg.det(rot) < 0:
        rot[2] *= -1.0
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = -rot @ centre
    return out


def _candidates(model: FloatArray, pixels: FloatArray, matrix: FloatArray) -> list[FloatArray]:
    """LM-refined poses from SQPnP and from IPPE on the points flattened to their plane.

    SQPnP gives the global solution for any configuration; the two IPPE starts expose the
    second local minimum of planar and near-planar targets (the ambiguity test needs it).
    """
    starts: list[FloatArray | None] = []
    try:
        _, rvecs, tvecs, _ = cv2.solvePnPGeneric(
            model, pixels, matrix, None, flags=cv2.SOLVEPNP_SQPNP
        )
    except cv2.error:  # e.g. SQPnP's check that the image points are not too concentrated
        rvecs, tvecs = (), ()
    starts.extend(_pose_from(r, t) for r, t in zip(rvecs, tvecs, strict=True))
    object_in_plane = _plane_frame(model)
    flat = model @ object_in_plane[:3, :3].T + object_in_plane[:3, 3]
    flat[:, 2] = 0.0
    try:
        _, rvecs, tvecs, _ = cv2.solvePnPGeneric(
            flat, pixels, matrix, None, flags=cv2.SOLVEPNP_IPPE
        )
    except cv2.error:  # flattened points degenerate for IPPE: SQPnP alone decides
        rvecs, tvecs = (), ()
    for r, t in zip(rvecs, tvecs, strict=True):
        plane_in_camera = _pose_from(r, t)
        starts.append(None if plane_in_camera is None else plane_in_camera @ object_in_plane)
    refined = (_refine(model, pixels, matrix, start) for start in starts)
    return [pose for pose in refined if pose is not None]


def _distinct(a: FloatArray, b: FloatArray, distance: float) -> bool:
    angle = rotation_angle(a[:3, :3].T @ b[:3, :3])
    shift = float(np.linalg.norm(a[:3, 3] - b[:3, 3]))
    return angle > DISTINCT_TOLERANCE or shift > DISTINCT_TOLERANCE * distance


def _sensitivity(camera: Camera, pose: FloatArray, model: FloatArray) -> tuple[float, float, float]:
    """Condition number and predicted RMS errors (mm, deg) per px of the pose.

    The pose is perturbed as ``R <- exp([w]) R``, ``t <- t + dt`` (both in the camera
    frame), so ``|w|`` is the rotation error angle and ``|dt|`` the translation error.
    """
    pts = model @ pose[:3, :3].T + pose[:3, 3]
    x, y, z = pts[:, 0], pts[:, 1], pts[:, 2]
    p = pts.shape[0]
    dproj = np.zeros((p, 2, 3))
    dproj[:, 0, 0] = camera.fx / z
    dproj[:, 0, 2] = -camera.fx * x / z**2
    dproj[:, 1, 1] = camera.fy / z
    dproj[:, 1, 2] = -camera.fy * y / z**2
    rotated = pts - pose[:3, 3]
    skew = np.zeros((p, 3, 3))  # d(point)/dw = -[R X]_x
    skew[:, 0, 1], skew[:, 0, 2] = rotated[:, 2], -rotated[:, 1]
    skew[:, 1, 0], skew[:, 1, 2] = -rotated[:, 2], rotated[:, 0]
    skew[:, 2, 0], skew[:, 2, 1] = rotated[:, 1], -rotated[:, 0]
    jac = np.concatenate([dproj @ skew, dproj], axis=2).reshape(2 * p, 6)
    distance = max(float(np.linalg.norm(pose[:3, 3])), 1e-9)
    scaled = jac * np.array([1.0, 1.0, 1.0, distance, distance, distance])
    sv = np.linalg.svd(scaled, compute_uv=False)
    condition = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    if not math.isfinite(condition) or condition > CONDITION_LIMIT:
        return condition, math.inf, math.inf
    cov = np.linalg.inv(jac.T @ jac)
    rot_deg = math.degrees(math.sqrt(max(float(np.trace(cov[:3, :3])), 0.0)))
    trans_mm = 1e3 * math.sqrt(max(float(np.trace(cov[3:, 3:])), 0.0))
    return condition, trans_mm, rot_deg


def estimate_pose(
    camera: Camera,
    model_points: Any,
    pixels: Any,
    *,
    max_reprojection_px: float = DEFAULT_MAX_REPROJECTION_PX,
    names: Any = None,
    source: str = "image",
) -> PoseEstimate:
    """Estimate the object pose in one image from 2D-3D correspondences.

    Args:
        camera: The calibrated camera (intrinsics; the image size bounds the pixels).
        model_points: (P, 3) points of the target in the object frame [m], P >= 4.
        pixels: (P, 2) their undistorted pixels ``(u, v)`` [px], same order.
        max_reprojection_px: RMS reprojection threshold [px], finite and > 0; also the
            fit under which a second, distinct solution makes the pose ambiguous.
        names: Optional P point names for messages and reports (default ``#0``, ``#1``...).
        source: Label of the image in messages and reports.

    Returns:
        The estimate with the pose, errors and predicted sensitivity.

    Raises:
        ShapeError: Arrays not (P, 3) / (P, 2), or a different number of names.
        PoseEstimationError: Degenerate, inconsistent or ambiguous input, or an RMS
            reprojection error above ``max_reprojection_px`` (see the module docstring).
    """
    label = source or "image"
    try:
        threshold = float(max_reprojection_px)
    except (TypeError, ValueError):
        threshold = math.nan
    if not (math.isfinite(threshold) and threshold > 0):
        raise InvalidInputError(
            f"max_reprojection_px must be finite and > 0, got {max_reprojection_px!r}",
            received=max_reprojection_px,
            expected="finite number > 0 [px]",
        )
    model = _array(model_points, 3, "model points", label)
    pix = _array(pixels, 2, "pixels", label)
    if model.shape[0] != pix.shape[0]:
        raise ShapeError(
            f"{label}: {model.shape[0]} model points but {pix.shape[0]} pixels",
            received={"model_points": model.shape[0], "pixels": pix.shape[0]},
            expected="one pixel per model point",
        )
    count = model.shape[0]
    point_names: tuple[str, ...] = () if names is None else tuple(str(n) for n in names)
    if names is not None and len(point_names) != count:
        raise ShapeError(
            f"{label}: {len(point_names)} names for {count} points",
            received=len(point_names),
            expected=count,
        )
    if count < MIN_POINTS:
        raise PoseEstimationError(
            f"{label}: {count} points given; a pose needs at least {MIN_POINTS}",
            received=count,
            expected=f">= {MIN_POINTS} points",
        )
    centred = model - model.mean(axis=0)
    sv = np.linalg.svd(centred, compute_uv=False)
    scale = float(sv[0])
    gaps = np.linalg.norm(model[:, None, :] - model[None, :, :], axis=2)
    same = np.argwhere(np.triu(gaps <= 1e-9 * max(scale, 1e-12), k=1))
    if same.size:
        i, j = (int(k) for k in same[0])
        raise PoseEstimationError(
            f"{label}: model points {_point_label(point_names, i)} and "
            f"{_point_label(point_names, j)} coincide",
            received=model[i].tolist(),
            expected="distinct model points",
        )
    if sv[1] < COLLINEAR_TOLERANCE * scale:
        raise PoseEstimationError(
            f"{label}: the {count} model points are collinear (singular values "
            f"{', '.join(f'{s:.3g}' for s in sv)}); the rotation about their line is "
            "undetermined",
            received=sv.tolist(),
            expected=f"second singular value >= {COLLINEAR_TOLERANCE:g} x the first",
        )
    outside = np.flatnonzero(
        (pix[:, 0] < 0) | (pix[:, 0] > camera.width) | (pix[:, 1] < 0) | (pix[:, 1] > camera.height)
    )
    if outside.size:
        which = [_point_label(point_names, int(i)) for i in outside]
        raise PoseEstimationError(
            f"{label}: points {', '.join(which)} lie outside the {camera.width}x"
            f"{camera.height} image (e.g. {pix[outside[0]].tolist()} px)",
            received={n: pix[i].tolist() for n, i in zip(which, outside, strict=True)},
            expected=f"0 <= u <= {camera.width}, 0 <= v <= {camera.height}",
        )
    matrix = camera.matrix
    try:
        poses = _candidates(np.ascontiguousarray(model), np.ascontiguousarray(pix), matrix)
    except cv2.error as exc:
        raise PoseEstimationError(
            f"{label}: OpenCV could not solve the pose: {exc}",
            received=count,
            expected="non-degenerate correspondences",
        ) from exc
    if not poses:
        raise PoseEstimationError(
            f"{label}: OpenCV found no pose for these {count} points (the image points may "
            "be too concentrated, e.g. a target a few pixels wide)",
            received=count,
            expected="non-degenerate correspondences",
        )
    scored: list[tuple[float, FloatArray, FloatArray]] = []
    for pose in poses:
        residuals = reprojection_residuals(camera, pose, model, pix)
        if np.all(np.isfinite(residuals)):
            scored.append((float(np.sqrt(np.mean(residuals**2))), pose, residuals))
    if not scored:
        raise PoseEstimationError(
            f"{label}: no pose puts every model point in front of the camera",
            received=count,
            expected="a solution with all points at positive depth",
        )
    scored.sort(key=lambda s: s[0])
    rms, best, residuals = scored[0]
    distance = float(np.linalg.norm(best[:3, 3]))
    others = [s for s in scored[1:] if _distinct(best, s[1], distance)]
    alternative = others[0][0] if others else None
    worst = int(np.argmax(residuals))
    if rms > threshold:
        raise PoseEstimationError(
            f"{label}: RMS reprojection error {rms:.3f} px exceeds the {threshold:g} px "
            f"threshold (worst point {_point_label(point_names, worst)}: "
            f"{residuals[worst]:.3f} px); check the point names, the camera intrinsics "
            "and that the pixels are undistorted",
            received={
                "reprojection_rms_px": rms,
                "reprojection_max_px": float(residuals[worst]),
                "worst_point": _point_label(point_names, worst),
            },
            expected=f"RMS <= {threshold:g} px",
        )
    condition, trans_mm, rot_deg = _sensitivity(camera, best, model)
    if not math.isfinite(trans_mm):
        raise PoseEstimationError(
            f"{label}: the points do not determine the pose (pixel Jacobian condition "
            f"number {condition:.3g} > {CONDITION_LIMIT:g}): the target is too small in the "
            "image, or planar and seen frontally from too far",
            received=condition,
            expected=f"condition number <= {CONDITION_LIMIT:g}",
        )
    if alternative is not None and alternative <= threshold:
        other = others[0][1]
        angle = math.degrees(rotation_angle(best[:3, :3].T @ other[:3, :3]))
        raise PoseEstimationError(
            f"{label}: ambiguous pose: two solutions {angle:.1f} deg apart both reproject "
            f"within the {threshold:g} px threshold (RMS {rms:.3f} and {alternative:.3f} px); "
            "add points (points off the target's plane remove the planar two-fold "
            "ambiguity) or view a planar target more obliquely",
            received={"reprojection_rms_px": [rms, alternative], "rotation_apart_deg": angle},
            expected=f"a single solution with RMS <= {threshold:g} px",
        )
    best.setflags(write=False)
    residuals.setflags(write=False)
    return PoseEstimate(
        object_in_camera=best,
        reprojection_rms_px=rms,
        reprojection_max_px=float(residuals[worst]),
        points=count,
        method=METHOD,
        names=point_names or tuple(f"#{i}" for i in range(count)),
        residuals_px=residuals,
        translation_mm_per_px=trans_mm,
        rotation_deg_per_px=rot_deg,
        condition_number=condition,
        alternative_rms_px=alternative,
        source=label,
    )


def task_views_from_images(
    camera: Camera,
    model_points: Any,
    initial_pixels: Any,
    desired_pixels: Any,
    max_reprojection_px: float = DEFAULT_MAX_REPROJECTION_PX,
    *,
    names: Any = None,
    initial_source: str = "initial image",
    desired_source: str = "reference image",
) -> tuple[FloatArray, FloatArray, ViewEstimates]:
    """Both object views of a task from the initial and the reference image.

    Args:
        camera: The calibrated camera.
        model_points: (P, 3) target points in the object frame [m], P >= 4.
        initial_pixels: (P, 2) their pixels [px] in the image taken at the start.
        desired_pixels: (P, 2) their pixels [px] in the reference image taken at the
            desired camera pose.
        max_reprojection_px: RMS reprojection threshold [px] for each image.
        names: Optional P point names (same order as ``model_points``).
        initial_source: Label (e.g. file name) of the initial image for messages.
        desired_source: Label of the reference image.

    Returns:
        ``(object_in_camera_initial, object_in_camera_desired, report)``: two (4, 4)
        poses ready for :class:`visway.planning.task.Task`, and the :class:`ViewEstimates`.

    Raises:
        ShapeError: Bad array shapes or mismatched counts.
        PoseEstimationError: Either image is degenerate, ambiguous or over the threshold.
    """
    initial = estimate_pose(
        camera,
        model_points,
        initial_pixels,
        max_reprojection_px=max_reprojection_px,
        names=names,
        source=initial_source,
    )
    desired = estimate_pose(
        camera,
        model_points,
        desired_pixels,
        max_reprojection_px=max_reprojection_px,
        names=names,
        source=desired_source,
    )
    report = ViewEstimates(initial, desired, float(max_reprojection_px))  # validated above
    return (
        np.array(initial.object_in_camera),
        np.array(desired.object_in_camera),
        report,
    )
