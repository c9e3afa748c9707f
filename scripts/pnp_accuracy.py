"""Pose-from-image accuracy against pixel noise, and the example point files.

Usage::

    .venv/bin/python scripts/pnp_accuracy.py                 # tables for docs/image-points.md
    .venv/bin/python scripts/pnp_accuracy.py --trials 50     # quicker
    .venv/bin/python scripts/pnp_accuracy.py --write-example examples/images

The geometry is ``examples/side_view.toml`` (the test suite's ``make_task()``): a 20 cm
cube 60 cm in front of a 6 mm lens on the XC-HR70 (1024 x 768 px), seen from the start
and from the reference pose. The model points are the cube's 8 vertices and 4 marks on
its faces (``examples/images/model.csv``). Each trial adds independent Gaussian noise of
standard deviation ``sigma`` [px] to u and to v of every point of both images.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import cv2
import numpy as np

from visway.errors import PoseEstimationError
from visway.geometry import rotation_angle
from visway.io.image_points import (
    format_image_points,
    format_model_points,
    read_model_points,
    write_point_file,
)
from visway.io.scenario import load_scenario
from visway.vision.pose_estimation import estimate_pose

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "examples" / "side_view.toml"
MODEL = ROOT / "examples" / "images" / "model.csv"
NOISE_PX = (0.0, 0.5, 1.0, 2.0)
EXAMPLE_NOISE_PX = 0.3
EXAMPLE_SEED = 8


def cube_model(edge_m: float = 0.2) -> tuple[list[str], np.ndarray]:
    """Names and (12, 3) points: the cube's vertices ``c_xyz`` (n/p per axis) and 4 marks."""
    h = edge_m / 2
    names, points = [], []
    for sx in (-1, 1):
        for sy in (-1, 1):
            for sz in (-1, 1):
                names.append("c_" + "".join("n" if s < 0 else "p" for s in (sx, sy, sz)))
                points.append((sx * h, sy * h, sz * h))
    marks = {
        "top_centre": (0.0, 0.0, h),
        "top_mark": (0.05, -0.03, h),
        "face_px_mark": (h, 0.03, -0.05),
        "face_py_mark": (0.04, h, 0.02),
    }
    names.extend(marks)
    points.extend(marks.values())
    return names, np.array(points, dtype=float)


def project(camera, pose, points):
    return camera.project(points @ pose[:3, :3].T + pose[:3, 3])


def errors(estimate, truth):
    """Translation error [mm] and rotation error [deg]."""
    trans = 1e3 * float(np.linalg.norm(estimate[:3, 3] - truth[:3, 3]))
    rot = np.degrees(rotation_angle(estimate[:3, :3].T @ truth[:3, :3]))
    return trans, rot


def write_example(folder: Path) -> None:
    task = load_scenario(SCENARIO).task
    names, points = cube_model()
    rng = np.random.default_rng(EXAMPLE_SEED)
    folder.mkdir(parents=True, exist_ok=True)
    note = (
        "Target model of examples/side_view.toml: the 20 cm cube's vertices c_xyz\n"
        "(n = -0.1 m, p = +0.1 m along x, y, z of the object frame) and 4 marks on its faces."
    )
    write_point_file(folder / "model.csv", format_model_points(names, points), note)
    for file, label, pose in (
        ("initial.csv", "initial image (camera at the start)", task.object_in_camera_initial),
        (
            "reference.csv",
            "reference image (camera at the desired pose)",
            task.object_in_camera_desired,
        ),
    ):
        pixels = project(task.camera, pose, points) + rng.normal(
            0, EXAMPLE_NOISE_PX, (len(names), 2)
        )
        header = (
            f"Pixels of model.csv's points in the {label}.\n"
            f"Synthetic: projected from examples/side_view.toml with {EXAMPLE_NOISE_PX} px noise\n"
            "(scripts/pnp_accuracy.py --write-example examples/images)."
        )
        write_point_file(folder / file, format_image_points(names, pixels), header)
        print(f"wrote {folder / file}")


def opencv_variant(flag, refine):
    def solve(camera, model, pixels):
        _, r, t = cv2.solvePnP(model, pixels, camera.matrix, None, flags=flag)
        if refine:
            r, t = cv2.solvePnPRefineLM(model, pixels, camera.matrix, None, r, t)
        pose = np.eye(4)
        pose[:3, :3] = cv2.Rodrigues(r)[0]
        pose[:3, 3] = t.ravel()
        return pose

    return solve


def visway_solver(camera, model, pixels):
    return estimate_pose(camera, model, pixels, max_reprojection_px=1e3).object_in_camera


def run(trials: int, seed: int) -> None:
    task = load_scenario(SCENARIO).task
    camera = task.camera
    model = read_model_points(MODEL).points if MODEL.is_file() else cube_model()[1]
    views = (task.object_in_camera_initial, task.object_in_camera_desired)
    clean = [project(camera, pose, model) for pose in views]
    predicted = [estimate_pose(camera, model, px) for px in clean]
    pred_mm = float(np.sqrt(np.mean([p.translation_mm_per_px**2 for p in predicted])))
    pred_deg = float(np.sqrt(np.mean([p.rotation_deg_per_px**2 for p in predicted])))

    print(f"{len(model)} points, {trials} trials per view and noise level, both views pooled")
    print(f"(N = {2 * trials} estimates per row), seed {seed}, method sqpnp+lm (visway)\n")
    print(
        "| noise sigma [px] | translation error mean / p95 / max [mm] | "
        "rotation error mean / p95 / max [deg] | RMS translation measured / predicted [mm] | "
        "RMS rotation measured / predicted [deg] | reprojection RMS mean [px] |"
    )
    print("| --- | --- | --- | --- | --- | --- |")
    for sigma in NOISE_PX:
        rng = np.random.default_rng(seed)
        trans, rot, reproj = [], [], []
        for pose, px in zip(views, clean, strict=True):
            for _ in range(trials):
                noisy = px + rng.normal(0.0, sigma, px.shape)
                est = estimate_pose(camera, model, noisy, max_reprojection_px=1e3)
                t_err, r_err = errors(est.object_in_camera, pose)
                trans.append(t_err)
                rot.append(r_err)
                reproj.append(est.reprojection_rms_px)
        trans_a, rot_a = np.array(trans), np.array(rot)
        print(
            f"| {sigma:g} | {trans_a.mean():.3f} / {np.percentile(trans_a, 95):.3f} / "
            f"{trans_a.max():.3f} | {rot_a.mean():.3f} / {np.percentile(rot_a, 95):.3f} / "
            f"{rot_a.max():.3f} | {np.sqrt(np.mean(trans_a**2)):.3f} / {sigma * pred_mm:.3f} | "
            f"{np.sqrt(np.mean(rot_a**2)):.4f} / {sigma * pred_deg:.4f} | "
            f"{np.mean(reproj):.3f} |"
        )

    sigma = 1.0
    print(f"\nMethods at sigma = {sigma:g} px (same noise draws for every method):\n")
    print("| method | translation error mean [mm] | rotation error mean [deg] | time [ms] |")
    print("| --- | --- | --- | --- |")
    methods = {
        "sqpnp + LM (visway: + IPPE starts, checks)": visway_solver,
        "sqpnp + LM (bare OpenCV)": opencv_variant(cv2.SOLVEPNP_SQPNP, True),
        "sqpnp alone": opencv_variant(cv2.SOLVEPNP_SQPNP, False),
        "iterative (DLT + LM)": opencv_variant(cv2.SOLVEPNP_ITERATIVE, False),
        "epnp alone": opencv_variant(cv2.SOLVEPNP_EPNP, False),
        "epnp + LM": opencv_variant(cv2.SOLVEPNP_EPNP, True),
    }
    for name, solve in methods.items():
        rng = np.random.default_rng(seed)
        trans, rot, elapsed = [], [], 0.0
        for pose, px in zip(views, clean, strict=True):
            for _ in range(trials):
                noisy = np.ascontiguousarray(px + rng.normal(0.0, sigma, px.shape))
                start = time.perf_counter()
                est = solve(camera, model, noisy)
                elapsed += time.perf_counter() - start
                t_err, r_err = errors(est, pose)
                trans.append(t_err)
                rot.append(r_err)
        print(
            f"| {name} | {np.mean(trans):.3f} | {np.mean(rot):.4f} | "
            f"{1e3 * elapsed / (2 * trials):.3f} |"
        )


def look_at_origin(position):
    """object_in_camera for a camera at ``position`` looking at the object origin."""
    z = -np.asarray(position, float) / np.linalg.norm(position)
    x = np.cross((0.0, 1.0, 0.0), z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    camera_in_object = np.eye(4)
    camera_in_object[:3, :3] = np.stack([x, y, z], axis=1)
    camera_in_object[:3, 3] = position
    return np.linalg.inv(camera_in_object)


def planar(trials: int, seed: int) -> None:
    task = load_scenario(SCENARIO).task
    camera = task.camera
    grid = np.array([[x, y, 0.0] for x in (-0.1, 0.0, 0.1) for y in (-0.1, 0.0, 0.1)])
    sigma = 1.0
    print(f"\nPlanar 3 x 3 grid (20 cm square), sigma = {sigma:g} px, {trials} trials per row,")
    print("threshold 2 px; 'flipped' = accepted with a rotation error over 20 deg:\n")
    print(
        "| distance [m] | view angle from the normal [deg] | accepted | refused: ambiguous | "
        "refused: other | rotation error of accepted: mean / max [deg] | flipped |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for distance in (0.6, 1.5, 3.0):
        for tilt in (0.0, 30.0, 60.0):
            angle = np.radians(tilt)
            truth = look_at_origin(distance * np.array([np.sin(angle), 0.0, np.cos(angle)]))
            clean = project(camera, truth, grid)
            rng = np.random.default_rng(seed)
            rot, ambiguous, other = [], 0, 0
            for _ in range(trials):
                try:
                    est = estimate_pose(camera, grid, clean + rng.normal(0.0, sigma, clean.shape))
                except PoseEstimationError as exc:
                    if "ambiguous" in str(exc):
                        ambiguous += 1
                    else:
                        other += 1
                    continue
                rot.append(errors(est.object_in_camera, truth)[1])
            rot_a = np.array(rot) if rot else np.array([np.nan])
            print(
                f"| {distance:g} | {tilt:g} | {len(rot)} | {ambiguous} | {other} | "
                f"{np.nanmean(rot_a):.2f} / {np.nanmax(rot_a):.2f} | {int(np.sum(rot_a > 20))} |"
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--write-example", type=Path, default=None, metavar="DIR")
    args = parser.parse_args()
    if args.write_example is not None:
        write_example(args.write_example)
        return
    run(args.trials, args.seed)
    planar(min(args.trials, 100), args.seed)


if __name__ == "__main__":
    main()
