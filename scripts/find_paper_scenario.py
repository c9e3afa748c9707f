"""Directed search for the two built-in paper scenarios (Sections IV.D and V.E).

The paper (Chan, Croft, Little) does not give its poses. This script searches for a task
that reproduces what it reports:

* Experiment 1: of the 8 IK solutions of the desired flange pose, exactly 4 violate the
  joint limits, and of the other 4 exactly 2 keep the 20 cm cube in view along
  joint-space linear interpolation (``joint_linear``).
* Experiment 2: the same task with a 1.5x longer lens (field of view about 33 % smaller):
  every in-limit IK solution loses the target, while the target stays well inside the
  smaller image in the initial and the desired view.

A scenario is a vector of 21 continuous parameters (:data:`PARAMS`): the initial joints
(q1 = 0), the camera mount, where the cube sits under the overhead camera, where the
desired camera sits around the cube, and the lens. :class:`Evaluator` turns it into terms
(:data:`REQ`), each normalised so that 0 is the hard requirement and 1 is "comfortably
robust". The score is
``3 * sum(min(g_i, 0)) - sum(log(1 - min(v_j, 0))) + 0.5 * min_k min(t_k, 1)
+ 0.1 * mean_k min(t_k, 1)`` with ``g`` the geometry terms (:data:`GEOMETRY`), ``v`` the
limit/visibility terms and ``t`` all of them, plus a small bonus when the nearest in-limit
solution is a losing one (never achieved so far). It is positive iff every requirement
holds; 0.6 means every term is comfortable. Margins along the paths are the library's
pixel margins where the target is visible and a smooth angular stand-in where it is not
(:func:`path_margins`), so the search has a slope to follow even when vertices go
behind the camera.

The search: uniform random samples, then restarts of a plain CMA-ES (half from the best
samples, half from fresh random points), then a CMA-ES polish with the lens rounded to
0.5 mm. One fixed seed, evaluation counts (not wall time) as budget: a run with the same
flags is reproducible. ``--write`` rounds the result to the TOML precision (4 decimals
for metres, 2 for degrees) and re-verifies the written files with the real planner.

Run (from the repository root)::

    .venv/bin/python scripts/find_paper_scenario.py                # search and report
    .venv/bin/python scripts/find_paper_scenario.py --write        # ... and write TOMLs
    .venv/bin/python scripts/find_paper_scenario.py --found --write  # TOMLs, no search
    .venv/bin/python scripts/find_paper_scenario.py --verify-only  # check shipped TOMLs
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from visway.cli.report import candidate_table
from visway.errors import NoVisiblePlanError, VisWayError
from visway.geometry import inverse, rpy_deg, transform_from
from visway.io.scenario import load_scenario
from visway.kinematics.robot import Robot
from visway.planning.planner import PlannerOptions, plan
from visway.planning.posechain import desired_flange_pose
from visway.planning.task import view_margin as task_view_margin
from visway.vision.camera import Camera, xc_hr70
from visway.vision.reference import border_margins
from visway.vision.target import Target
from visway.vision.visibility import VisibilityChecker

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "visway" / "data"

#: Lens factor of experiment 2 (tan of the half FOV shrinks by 1/1.5: about 33 %).
FOCAL_FACTOR = 1.5
EDGE_M = 0.2
MARGIN_PX = 10.0
FPS = 30.0
#: Samples of the fine (continuous-time) check of each straight joint path.
FINE_SAMPLES = 241

# name, lower, upper, periodic
PARAMS: tuple[tuple[str, float, float, bool], ...] = (
    ("q2_deg", -60.0, 80.0, False),
    ("q3_deg", -40.0, 110.0, False),
    ("q4_deg", -120.0, 120.0, False),
    ("q5_deg", -105.0, 105.0, False),
    ("q6_deg", -180.0, 180.0, True),
    ("mount_x_m", -0.05, 0.05, False),
    ("mount_y_m", -0.08, 0.08, False),
    ("mount_z_m", 0.0, 0.10, False),
    ("mount_tilt_x_deg", -25.0, 25.0, False),
    ("mount_tilt_y_deg", -25.0, 25.0, False),
    ("obj_dist_m", 0.35, 1.0, False),
    ("obj_off_x_m", -0.05, 0.05, False),
    ("obj_off_y_m", -0.05, 0.05, False),
    ("obj_yaw_deg", -180.0, 180.0, True),
    ("des_dist_m", 0.35, 1.0, False),
    ("des_azimuth_deg", -180.0, 180.0, True),
    ("des_elevation_deg", 15.0, 85.0, False),
    ("des_roll_deg", -180.0, 180.0, True),
    ("des_off_x_m", -0.05, 0.05, False),
    ("des_off_y_m", -0.05, 0.05, False),
    ("focal_mm", 4.0, 10.0, False),
)
NAMES = tuple(p[0] for p in PARAMS)
LO = np.array([p[1] for p in PARAMS])
HI = np.array([p[2] for p in PARAMS])
PERIODIC = np.array([p[3] for p in PARAMS])
INDEX = {n: i for i, n in enumerate(NAMES)}

# Requirement thresholds: (hard, good). A term is (value - hard) / (good - hard).
REQ = {
    "limit_in_deg": (3.0, 8.0),  # 4 in-limit solutions: at least this far inside
    "limit_out_deg": (3.0, 8.0),  # 4 out-of-limit solutions: at least this far outside
    "q0_limit_deg": (5.0, 10.0),  # initial joints inside the limits
    "visible_px": (3.0, 12.0),  # exp. 1: worst visible candidate, fine sampling
    "lose_px": (15.0, 40.0),  # exp. 1: best losing candidate fails by this [px], frames
    "lose2_px": (15.0, 40.0),  # exp. 2: every candidate fails by this [px], frames
    "view2_px": (20.0, 40.0),  # exp. 2: margin of the initial and desired views
    "out_of_plane_deg": (30.0, 40.0),
    "in_plane_deg": (30.0, 40.0),
    "overhead_deg": (20.0, 10.0),  # initial optical axis from straight down (smaller better)
    "object_z_m": (0.10, 0.15),  # cube centre height: 0.1 = resting on the base plane
    "camera_z_m": (0.15, 0.25),  # desired camera height above the base plane
}
#: The result of the default search (seed 20240607, 100017 evaluations, about 10 min on
#: two cores): the source of the shipped TOML files. ``--found`` writes from these.
FOUND_PARAMS: dict[str, float] = {
    "q2_deg": 19.642142323588715,
    "q3_deg": 29.46600719657738,
    "q4_deg": -13.549182038504739,
    "q5_deg": 92.4074765567218,
    "q6_deg": 157.28262535113515,
    "mount_x_m": 0.05,
    "mount_y_m": 0.025180949729871727,
    "mount_z_m": 0.0,
    "mount_tilt_x_deg": 24.863232372528834,
    "mount_tilt_y_deg": -23.904089614952515,
    "obj_dist_m": 0.5969705904778472,
    "obj_off_x_m": 0.04828302215324132,
    "obj_off_y_m": 0.01504256697436393,
    "obj_yaw_deg": 95.3838926202531,
    "des_dist_m": 0.7850020188618463,
    "des_azimuth_deg": -158.20993673335818,
    "des_elevation_deg": 40.91428804762229,
    "des_roll_deg": -146.59821597045368,
    "des_off_x_m": -0.0006962101264794823,
    "des_off_y_m": -0.01805096216382651,
    "focal_mm": 4.0,
}

SEVERE = -1000.0  # clip for -inf margins (vertex behind the camera)
#: Term value for every visibility term of an unreachable goal; below any reachable one
#: (a reachable term is at worst about -1000 / 9, i.e. -4.7 after the log compression).
UNREACHABLE = -200.0
#: Terms that describe the task family rather than the outcome; weighted linearly.
GEOMETRY = frozenset(
    {
        "out_of_plane_deg",
        "in_plane_deg",
        "overhead_deg",
        "object_z_m",
        "camera_z_m",
        "q0_limit_deg",
        "view2_px",
    }
)
GEOMETRY_WEIGHT = 3.0


@dataclass
class Built:
    """A scenario built from a parameter vector."""

    q0: np.ndarray
    mount: np.ndarray
    focal_mm: float
    object_in_camera_initial: np.ndarray
    object_in_camera_desired: np.ndarray


def clip_params(x: np.ndarray) -> np.ndarray:
    """Wrap periodic parameters, clip the others to their box."""
    y = np.array(x, dtype=float)
    span = HI - LO
    y[PERIODIC] = LO[PERIODIC] + np.mod(y[PERIODIC] - LO[PERIODIC], span[PERIODIC])
    y[~PERIODIC] = np.clip(y[~PERIODIC], LO[~PERIODIC], HI[~PERIODIC])
    return y


def look_at_rotation(direction: np.ndarray, roll_deg: float) -> np.ndarray:
    """Camera rotation (OpenCV axes) with z along ``direction``, image x level, then roll."""
    z = direction / np.linalg.norm(direction)
    x = np.cross(z, [0.0, 0.0, 1.0])
    if np.linalg.norm(x) < 1e-9:
        x = np.cross(z, [1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=1) @ rpy_deg(0.0, 0.0, roll_deg)


def build(x: np.ndarray, robot: Robot) -> Built:
    """The scenario of parameter vector ``x`` (robot: any A465; its mount is ignored)."""
    p = dict(zip(NAMES, x, strict=True))
    q0 = np.radians([0.0, p["q2_deg"], p["q3_deg"], p["q4_deg"], p["q5_deg"], p["q6_deg"]])
    mount = transform_from(
        rpy_deg(p["mount_tilt_x_deg"], p["mount_tilt_y_deg"], 0.0),
        [p["mount_x_m"], p["mount_y_m"], p["mount_z_m"]],
    )
    camera0 = robot.flange_pose(q0) @ mount
    position = camera0 @ np.array([p["obj_off_x_m"], p["obj_off_y_m"], p["obj_dist_m"], 1.0])
    object_in_base = transform_from(rpy_deg(0.0, 0.0, p["obj_yaw_deg"]), position[:3])
    az, el = math.radians(p["des_azimuth_deg"]), math.radians(p["des_elevation_deg"])
    toward = -np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    cam_rot = look_at_rotation(toward, p["des_roll_deg"])
    object_in_camera_desired = transform_from(
        cam_rot.T @ object_in_base[:3, :3],
        [p["des_off_x_m"], p["des_off_y_m"], p["des_dist_m"]],
    )
    return Built(
        q0, mount, float(p["focal_mm"]), inverse(camera0) @ object_in_base, object_in_camera_desired
    )


def view_rotation_angles(r_rel: np.ndarray) -> tuple[float, float]:
    """Out-of-plane (optical axis) and in-plane (twist about the axis) angles [deg].

    Swing-twist split ``R = R_swing Rz(twist)`` of the rotation between the two views.
    """
    out_of_plane = math.degrees(math.acos(float(np.clip(r_rel[2, 2], -1.0, 1.0))))
    quat = pin.Quaternion(r_rel)
    twist = math.degrees(2.0 * math.atan2(quat.z, quat.w))
    twist = (twist + 180.0) % 360.0 - 180.0
    return out_of_plane, twist


def view_margin(camera: Camera, object_in_camera: np.ndarray) -> float:
    """Margin [px] of the cube seen at ``object_in_camera``."""
    return task_view_margin(camera, Target.cube(EDGE_M), object_in_camera)


@dataclass
class Evaluation:
    """Objective value, its terms and the outcome of one scenario."""

    score: float
    terms: dict[str, float]
    outcome: tuple[int, int, int] | None  # (#out of limits, #visible exp.1, #visible exp.2)
    info: dict[str, object]


def _frame_params(dq: np.ndarray, velocity: np.ndarray, fps: float) -> np.ndarray:
    """Path parameters s in [0, 1] of the camera frames of each straight path (K, F)."""
    durations = np.max(np.abs(dq) / velocity, axis=1)
    frames = math.ceil(float(durations.max()) * fps) + 1
    t = np.arange(frames) / fps
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(durations[:, None] > 0, t[None, :] / durations[:, None], 1.0)
    return np.clip(s, 0.0, 1.0)


def path_margins(points_in_camera: np.ndarray, camera: Camera) -> np.ndarray:
    """Per-sample margins (...,) [px] with a smooth stand-in where the target is lost.

    ``points_in_camera`` is (..., P, 3). Where every vertex is inside the image minus the
    border this is the exact pixel margin of :mod:`visway.vision.visibility`; elsewhere it is the
    larger of the pixel margin and an angular margin ``f * (theta_max - |theta|)`` (which is
    finite, and never more negative than the pixel margin, also for vertices behind the
    camera). Both have the same sign, so ``>= 0`` is exactly the library's visibility test
    (up to the ``near_m`` depth, which never matters at these distances).
    """
    x, y, z = points_in_camera[..., 0], points_in_camera[..., 1], points_in_camera[..., 2]
    m = camera.margin_px
    with np.errstate(divide="ignore", invalid="ignore"):
        u = camera.fx * x / z + camera.cx
        v = camera.fy * y / z + camera.cy
        pix = border_margins(camera, np.stack([u, v], axis=-1), z)
    # Angular stand-in (principal point centred, as for the XC-HR70 preset).
    tu = math.atan((camera.width / 2 - m) / camera.fx)
    tv = math.atan((camera.height / 2 - m) / camera.fy)
    ang = np.minimum(
        camera.fx * (tu - np.abs(np.arctan2(x, z))), camera.fy * (tv - np.abs(np.arctan2(y, z)))
    ).min(axis=-1)
    return np.maximum(pix, ang)


class Evaluator:
    """Scores parameter vectors; counts the outcomes it sees."""

    def __init__(self, prefer_nearest_loses: bool = True) -> None:
        self.robot = Robot.a465()
        self.target = Target.cube(EDGE_M)
        self.lower = self.robot.limits.lower
        self.upper = self.robot.limits.upper
        self.velocity = self.robot.limits.velocity
        self.prefer_nearest_loses = prefer_nearest_loses
        #: Outcome counts over every evaluation, and over the ones meeting every geometry
        #: requirement (the task family of the paper).
        self.outcomes: Counter[tuple[int, int, int] | None] = Counter()
        self.feasible_outcomes: Counter[tuple[int, int, int] | None] = Counter()
        self.evaluations = 0
        self.fine_s = np.linspace(0.0, 1.0, FINE_SAMPLES)

    def limit_slack_deg(self, q: np.ndarray) -> np.ndarray:
        """Smallest distance to a joint limit per row [deg] (< 0 outside)."""
        return np.degrees(np.min(np.minimum(q - self.lower, self.upper - q), axis=-1))

    def __call__(self, x: np.ndarray, record: bool = True) -> Evaluation:
        self.evaluations += 1
        ev = self._evaluate(x)
        if record:
            self.outcomes[ev.outcome] += 1
            if all(ev.terms[k] >= 0.0 for k in GEOMETRY):
                self.feasible_outcomes[ev.outcome] += 1
        return ev

    def _evaluate(self, x: np.ndarray) -> Evaluation:
        b = build(x, self.robot)
        robot = self.robot.with_camera(b.mount)
        cam1 = xc_hr70(b.focal_mm, fps=FPS, margin_px=MARGIN_PX)
        cam2 = cam1.scaled_focal(FOCAL_FACTOR)
        t: dict[str, float] = {}

        def term(name: str, value: float) -> None:
            hard, good = REQ[name]
            t[name] = (value - hard) / (good - hard)

        camera0 = robot.camera_pose(b.q0)
        object_in_base = camera0 @ b.object_in_camera_initial
        camera_des = object_in_base @ inverse(b.object_in_camera_desired)
        oop, twist = view_rotation_angles(camera0[:3, :3].T @ camera_des[:3, :3])
        term("out_of_plane_deg", oop)
        term("in_plane_deg", abs(twist))
        term("overhead_deg", math.degrees(math.acos(float(np.clip(-camera0[2, 2], -1, 1)))))
        term("object_z_m", float(object_in_base[2, 3]))
        term("camera_z_m", float(camera_des[2, 3]))
        term("q0_limit_deg", float(self.limit_slack_deg(b.q0)))
        views2 = min(
            view_margin(cam2, b.object_in_camera_initial),
            view_margin(cam2, b.object_in_camera_desired),
        )
        term("view2_px", max(views2, SEVERE))
        info: dict[str, object] = {"out_of_plane_deg": oop, "in_plane_deg": twist}
        flange = desired_flange_pose(object_in_base, b.mount, b.object_in_camera_desired)
        try:
            sols = robot.ik_solutions(flange)
        except VisWayError:
            sols = np.zeros((0, 6))
        if sols.shape[0] != 8:
            # Unreachable (or degenerate): push towards reach with a distance proxy.
            wrist = flange[:3, 3] - 0.0762 * flange[:3, 2]
            reach = np.linalg.norm(wrist - [0.0, 0.0, 0.3302]) - 0.6350
            for name in ("limit_in_deg", "limit_out_deg", "visible_px", "lose_px", "lose2_px"):
                t[name] = UNREACHABLE - 10.0 * max(reach, 0.0)
            return Evaluation(self._score(t), t, None, info)
        slack = self.limit_slack_deg(sols)
        order = np.argsort(-slack)
        term("limit_in_deg", float(slack[order[3]]))
        term("limit_out_deg", float(-slack[order[4]]))
        inside = slack >= 0.0
        dq = sols - b.q0
        s_frames = _frame_params(dq, self.velocity, FPS)
        s_all = np.concatenate([np.broadcast_to(self.fine_s, (8, FINE_SAMPLES)), s_frames], 1)
        q_all = b.q0 + s_all[:, :, None] * dq[:, None, :]
        checker = VisibilityChecker(robot, cam1, self.target, object_in_base)
        poses = checker.camera_poses(q_all.reshape(-1, 6)).reshape(8, -1, 4, 4)
        rel = checker.points_in_base[None, None, :, :] - poses[:, :, None, :3, 3]
        pts = np.einsum("kspj,ksji->kspi", rel, poses[:, :, :3, :3])  # R^T (p - c)
        m1 = path_margins(pts, cam1)
        m2 = path_margins(pts, cam2)
        m1_fine = m1[:, :FINE_SAMPLES].min(axis=1)
        m1_frames = m1[:, FINE_SAMPLES:].min(axis=1)
        m2_frames = m2[:, FINE_SAMPLES:].min(axis=1)
        top = order[:4]  # the four solutions most inside the limits
        vis_rank = top[np.argsort(-m1_fine[top])]
        term("visible_px", float(m1_fine[vis_rank[1]]))
        term("lose_px", float(-m1_frames[vis_rank[2]]))
        term("lose2_px", float(-np.max(m2_frames[top])))
        n_out = int(np.sum(~inside))
        vis1 = inside & (m1_frames >= 0.0)
        vis2 = inside & (m2_frames >= 0.0)
        outcome = (n_out, int(np.sum(vis1)), int(np.sum(vis2)))
        dist = np.linalg.norm(dq, axis=1)
        bonus = 0.0
        if self.prefer_nearest_loses:
            # Prefer tasks where the nearest in-limit solution loses the target, so that the
            # visibility check (not just eq. 7's distance) decides the choice.
            nearest = top[np.argmin(dist[top])]
            best_vis = vis_rank[np.argmin(dist[vis_rank[:2]])]
            bonus = 0.1 * float(np.clip((dist[best_vis] - dist[nearest]) / 0.3, 0.0, 1.0))
        info.update(
            slack_deg=slack,
            m1_fine=m1_fine,
            m1_frames=m1_frames,
            m2_frames=m2_frames,
            distance=dist,
            views2_px=views2,
        )
        return Evaluation(self._score(t) + bonus, t, outcome, info)

    @staticmethod
    def _score(t: dict[str, float]) -> float:
        v = np.array(list(t.values()))
        capped = np.minimum(v, 1.0)
        geo = np.array([k in GEOMETRY for k in t])
        # Geometry violations count linearly and heavily (they define the task family);
        # the visibility/limit terms logarithmically, so one hopeless term does not hide
        # the others.
        neg = np.minimum(v, 0.0)
        penalty = GEOMETRY_WEIGHT * np.sum(neg[geo]) - np.sum(np.log1p(-neg[~geo]))
        return float(penalty + 0.5 * capped.min() + 0.1 * capped.mean())


def cma_es(
    f: Evaluator,
    x0: np.ndarray,
    generations: int,
    rng: np.random.Generator,
    sigma0: float = 0.15,
    fixed: np.ndarray | None = None,
    popsize: int = 16,
) -> tuple[np.ndarray, Evaluation]:
    """Maximise ``f`` with a plain (mu/mu_w, lambda)-CMA-ES in unit-box coordinates.

    Parameters outside their box are clipped (periodic ones wrapped) before evaluation and
    the clipped distance is penalised. ``fixed`` masks parameters left at ``x0``.
    Returns the best point seen.
    """
    span = HI - LO
    free = np.ones(len(x0), dtype=bool) if fixed is None else ~fixed
    n = int(free.sum())
    lam = popsize
    mu = lam // 2
    w = np.log(mu + 0.5) - np.log(np.arange(1, mu + 1))
    w /= w.sum()
    mueff = 1.0 / np.sum(w**2)
    cc = (4 + mueff / n) / (n + 4 + 2 * mueff / n)
    cs = (mueff + 2) / (n + mueff + 5)
    c1 = 2 / ((n + 1.3) ** 2 + mueff)
    cmu = min(1 - c1, 2 * (mueff - 2 + 1 / mueff) / ((n + 2) ** 2 + mueff))
    damps = 1 + 2 * max(0.0, math.sqrt((mueff - 1) / (n + 1)) - 1) + cs
    chi_n = math.sqrt(n) * (1 - 1 / (4 * n) + 1 / (21 * n * n))
    mean = ((x0 - LO) / span)[free]
    sigma = sigma0
    cov = np.eye(n)
    pc, ps = np.zeros(n), np.zeros(n)
    best_x, best_ev = x0.copy(), f(x0)
    for gen in range(generations):
        vals, vecs = np.linalg.eigh(cov)
        d = np.sqrt(np.maximum(vals, 1e-20))
        z = rng.standard_normal((lam, n))
        y = z @ (vecs * d).T
        cand = mean + sigma * y
        scores = np.empty(lam)
        for k in range(lam):
            unit = ((x0 - LO) / span).copy()
            unit[free] = cand[k]
            x = clip_params(LO + unit * span)
            ev = f(x)
            out = (unit - (x - LO) / span)[~PERIODIC & free]
            scores[k] = ev.score - 10.0 * float(np.sum(out**2))
            if ev.score > best_ev.score:
                best_x, best_ev = x, ev
        idx = np.argsort(-scores)[:mu]
        y_w = w @ y[idx]
        mean = mean + sigma * y_w
        c_inv_sqrt = (vecs / d) @ vecs.T
        ps = (1 - cs) * ps + math.sqrt(cs * (2 - cs) * mueff) * (c_inv_sqrt @ y_w)
        hsig = (
            np.linalg.norm(ps) / math.sqrt(1 - (1 - cs) ** (2 * (gen + 1)))
            < (1.4 + 2 / (n + 1)) * chi_n
        )
        pc = (1 - cc) * pc + hsig * math.sqrt(cc * (2 - cc) * mueff) * y_w
        cov = (
            (1 - c1 - cmu) * cov
            + c1 * (np.outer(pc, pc) + (1 - hsig) * cc * (2 - cc) * cov)
            + cmu * (y[idx].T * w) @ y[idx]
        )
        cov = (cov + cov.T) / 2
        sigma *= math.exp((cs / damps) * (np.linalg.norm(ps) / chi_n - 1))
        if sigma * math.sqrt(float(vals.max())) < 1e-5:
            break
    return best_x, best_ev


def search(args: argparse.Namespace) -> tuple[np.ndarray, Evaluation, Evaluator, dict[str, object]]:
    """Random sampling, then CMA-ES restarts from the best samples, then a polish."""
    rng = np.random.default_rng(args.seed)
    f = Evaluator(prefer_nearest_loses=not args.no_nearest_preference)
    t0 = time.perf_counter()
    samples = LO + rng.random((args.samples, len(PARAMS))) * (HI - LO)
    scores = np.array([f(x).score for x in samples])
    random_outcomes = Counter(f.outcomes)
    random_feasible = Counter(f.feasible_outcomes)
    ranked = np.argsort(-scores)
    print(f"random phase: {args.samples} samples in {time.perf_counter() - t0:.1f} s", flush=True)
    best_x, best_ev = None, None
    restarts: list[tuple[float, tuple[int, int, int] | None]] = []
    for r in range(args.restarts):
        # Half the restarts from the best random samples, half from fresh random points.
        start = samples[ranked[r // 2]] if r % 2 == 0 else LO + rng.random(len(PARAMS)) * (HI - LO)
        x, ev = cma_es(f, start, args.generations, rng, sigma0=0.2)
        restarts.append((ev.score, ev.outcome))
        print(
            f"restart {r:2d}: score {ev.score:+.3f} outcome {ev.outcome} "
            f"({time.perf_counter() - t0:.0f} s, {f.evaluations} evaluations)",
            flush=True,
        )
        if best_ev is None or ev.score > best_ev.score:
            best_x, best_ev = x, ev
    assert best_x is not None and best_ev is not None
    # Polish: lens rounded to 0.5 mm (then frozen), everything else free, small steps.
    x = best_x.copy()
    x[INDEX["focal_mm"]] = round(x[INDEX["focal_mm"]] * 2.0) / 2.0
    fixed = np.zeros(len(PARAMS), dtype=bool)
    fixed[INDEX["focal_mm"]] = True
    x, ev = cma_es(f, x, args.polish, rng, sigma0=0.02, fixed=fixed)
    print(f"polish: score {ev.score:+.3f} outcome {ev.outcome}")
    stats = {
        "seed": args.seed,
        "samples": args.samples,
        "restarts": args.restarts,
        "generations": args.generations,
        "polish_generations": args.polish,
        "evaluations": f.evaluations,
        "seconds": time.perf_counter() - t0,
        "random_outcomes": random_outcomes,
        "random_feasible_outcomes": random_feasible,
        "all_outcomes": Counter(f.outcomes),
        "feasible_outcomes": Counter(f.feasible_outcomes),
        "restarts_result": restarts,
    }
    return x, ev, f, stats


def fmt_outcomes(counter: Counter[tuple[int, int, int] | None], top: int = 15) -> str:
    total = max(sum(counter.values()), 1)
    lines = [f"  {'(#out, #vis exp1, #vis exp2)':32s} {'count':>9s} {'share':>7s}"]
    for key, n in counter.most_common(top):
        label = "unreachable / <8 IK" if key is None else str(key)
        lines.append(f"  {label:32s} {n:9d} {100.0 * n / total:6.2f}%")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- TOML output
def _pose_toml(pose: np.ndarray) -> str:
    trans = ", ".join(f"{v:.4f}" for v in pose[:3, 3])
    rpy = ", ".join(f"{v:.2f}" for v in np.degrees(pin.rpy.matrixToRpy(pose[:3, :3])))
    return f"{{ translation_m = [{trans}], rpy_deg = [{rpy}] }}"


def scenario_toml(b: Built, experiment: int, focal_mm: float, description: str) -> str:
    joints = ", ".join(f"{v:.2f}" for v in np.degrees(b.q0))
    return f'''# Generated by scripts/find_paper_scenario.py (see docs/scenario-search.md).
name = "paper-experiment-{experiment}"
description = """{description}"""

[robot]
builtin = "crs_a465"
initial_joints_deg = [{joints}]
camera_in_flange = {_pose_toml(b.mount)}

[camera]
preset = "xc_hr70"
focal_length_mm = {focal_mm:.2f}
margin_px = {MARGIN_PX:g}
fps = {FPS:g}

[target]
object_in_camera_initial = {_pose_toml(b.object_in_camera_initial)}
object_in_camera_desired = {_pose_toml(b.object_in_camera_desired)}

[[target.boxes]]
size_m = [{EDGE_M}, {EDGE_M}, {EDGE_M}]
center_in_object = {{ translation_m = [0, 0, 0] }}

[planner]
interpolation = "joint_linear"
'''


DESC_1 = (
    "Section IV.D of Chan, Croft and Little: a 20 cm cube seen from an overhead view; the "
    "desired view is rotated {oop:.0f} deg out of plane and {inp:.0f} deg in plane. Of the 8 "
    "IK solutions 4 violate the joint limits and 2 of the other 4 keep the cube in view with "
    "joint-space linear interpolation; the planner picks the nearer of those two. "
    "XC-HR70 with a {f:g} mm lens."
)
DESC_2 = (
    "Section V.E of Chan, Croft and Little: experiment 1 with a {f:g} mm lens ({k:g}x: the "
    "field of view shrinks by {fov:.0f} % in angle, {ext:.0f} % in image-plane extent). With "
    "joint-space linear interpolation every in-limit IK solution loses the cube, although it "
    "is fully visible in the initial and desired views, so waypoints are needed."
)


def write_tomls(x: np.ndarray, ev: Evaluation, out_dir: Path) -> tuple[Path, Path]:
    robot = Robot.a465()
    b = build(x, robot)
    f1 = round(b.focal_mm, 2)
    f2 = round(f1 * FOCAL_FACTOR, 2)
    cam1, cam2 = xc_hr70(f1), xc_hr70(f2)
    fov = 100.0 * (1.0 - cam2.horizontal_fov_rad / cam1.horizontal_fov_rad)
    oop, inp = float(ev.info["out_of_plane_deg"]), abs(float(ev.info["in_plane_deg"]))  # type: ignore[arg-type]
    out_dir.mkdir(parents=True, exist_ok=True)
    p1 = out_dir / "paper_experiment_1.toml"
    p2 = out_dir / "paper_experiment_2.toml"
    p1.write_text(scenario_toml(b, 1, f1, DESC_1.format(oop=oop, inp=inp, f=f1)))
    ext = 100.0 * (1.0 - f1 / f2)
    p2.write_text(scenario_toml(b, 2, f2, DESC_2.format(f=f2, k=FOCAL_FACTOR, fov=fov, ext=ext)))
    return p1, p2


# ----------------------------------------------------------------------------- verification
def verify(path1: str, path2: str) -> bool:
    """Re-check the written (rounded) scenarios with the real planner; print the tables."""
    ok = True
    s1, s2 = load_scenario(path1), load_scenario(path2)
    print(f"\n== {path1}\n{s1.description}")
    try:
        p1 = plan(s1.task, PlannerOptions(use_waypoints=False))
        print(candidate_table(p1.candidates, p1.chosen_index))
        cands = p1.candidates
        vis = [c for c in cands if c.visible]
        n_out = sum(not c.within_limits for c in cands)
        chosen = min(vis, key=lambda c: c.joint_distance) if vis else None
        good = (
            len(cands) == 8
            and n_out == 4
            and len(vis) == 2
            and chosen is not None
            and p1.chosen_index == chosen.index
            and min(c.min_margin_px for c in vis) >= 3.0  # type: ignore[type-var]
        )
        print(f"experiment 1 properties: {'OK' if good else 'FAILED'}")
        ok &= good
    except NoVisiblePlanError as exc:
        print(candidate_table(exc.partial or ()))
        print("experiment 1: FAILED (no visible candidate)")
        ok = False
    print(f"\n== {path2}\n{s2.description}")
    fov = s2.task.camera.horizontal_fov_rad / s1.task.camera.horizontal_fov_rad
    print(f"focal ratio {s2.task.camera.fx / s1.task.camera.fx:.3f}, FOV ratio {fov:.3f}")
    try:
        p2 = plan(s2.task, PlannerOptions(use_waypoints=False))
        print(candidate_table(p2.candidates, p2.chosen_index))
        print("experiment 2: FAILED (a candidate keeps the target in view)")
        ok = False
    except NoVisiblePlanError as exc:
        cands = exc.partial or ()
        print(candidate_table(cands))
        good = exc.reason == "all_candidates_lose_target" and all(not c.visible for c in cands)
        ok &= good
        print(f"experiment 2 properties: {'OK' if good else 'FAILED'}")
    from visway.planning.task import view_margin as task_view_margin

    for s in (s1, s2):
        t = s.task
        print(
            f"{t.name}: view margins initial "
            f"{task_view_margin(t.camera, t.target, t.object_in_camera_initial):.1f} px, desired "
            f"{task_view_margin(t.camera, t.target, t.object_in_camera_desired):.1f} px"
        )
    return ok


def robustness(x: np.ndarray, trials: int, seed: int) -> float:
    """Share of small random perturbations that keep the outcome (4, 2, 0)."""
    rng = np.random.default_rng(seed + 1)
    f = Evaluator()
    scale = np.array(
        [0.05 if n.endswith("_deg") else 0.0005 if n.endswith("_m") else 0.0 for n in NAMES]
    )
    keep = 0
    for _ in range(trials):
        ev = f(clip_params(x + rng.normal(0.0, 1.0, len(x)) * scale), record=False)
        keep += ev.outcome == (4, 2, 0)
    return keep / trials


def describe(x: np.ndarray, ev: Evaluation) -> None:
    print("\nbest parameters:")
    for name, value in zip(NAMES, x, strict=True):
        print(f"  {name:20s} {value:10.4f}")
    print("terms (0 = requirement, 1 = comfortable):")
    for name, value in ev.terms.items():
        print(f"  {name:20s} {value:+8.3f}")
    print(f"score {ev.score:+.4f}, outcome {ev.outcome}")
    info = ev.info
    if "slack_deg" in info:
        print(" sol  slack[deg]  m1_fine  m1_frames  m2_frames  dist[rad]")
        for k in range(8):
            print(
                f"  {k}  {info['slack_deg'][k]:9.1f} {info['m1_fine'][k]:8.1f} "  # type: ignore[index]
                f"{info['m1_frames'][k]:9.1f} {info['m2_frames'][k]:9.1f} "  # type: ignore[index]
                f"{info['distance'][k]:9.3f}"  # type: ignore[index]
            )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=20240607)
    ap.add_argument("--samples", type=int, default=20000, help="random samples")
    ap.add_argument("--restarts", type=int, default=16, help="CMA-ES restarts")
    ap.add_argument("--generations", type=int, default=300, help="CMA-ES generations/restart")
    ap.add_argument("--polish", type=int, default=200, help="polish generations")
    ap.add_argument("--robustness", type=int, default=500, help="perturbation trials")
    ap.add_argument("--no-nearest-preference", action="store_true")
    ap.add_argument("--params", type=Path, help="skip the search: JSON of parameters")
    ap.add_argument("--found", action="store_true", help="skip the search: FOUND_PARAMS")
    ap.add_argument("--save-params", type=Path, help="write the best parameters as JSON")
    ap.add_argument("--write", action="store_true", help="write the two TOML files")
    ap.add_argument("--out-dir", type=Path, default=DATA)
    ap.add_argument("--verify-only", action="store_true", help="only verify the TOML files")
    args = ap.parse_args(argv)
    p1 = args.out_dir / "paper_experiment_1.toml"
    p2 = args.out_dir / "paper_experiment_2.toml"
    if args.verify_only:
        return 0 if verify(str(p1), str(p2)) else 1
    if args.params or args.found:
        given = json.loads(args.params.read_text()) if args.params else FOUND_PARAMS
        x = np.array([given[n] for n in NAMES])
        ev = Evaluator()(x)
    else:
        x, ev, _, stats = search(args)
        print(
            f"\nsearch: {stats['evaluations']} evaluations in {stats['seconds']:.0f} s "
            f"(seed {stats['seed']})"
        )
        print("outcome distribution, random samples:")
        print(fmt_outcomes(stats["random_outcomes"]))  # type: ignore[arg-type]
        print("... random samples meeting every geometry requirement:")
        print(fmt_outcomes(stats["random_feasible_outcomes"]))  # type: ignore[arg-type]
        print("outcome distribution, all evaluations:")
        print(fmt_outcomes(stats["all_outcomes"]))  # type: ignore[arg-type]
        print("... evaluations meeting every geometry requirement:")
        print(fmt_outcomes(stats["feasible_outcomes"]))  # type: ignore[arg-type]
    describe(x, ev)
    if args.save_params:
        args.save_params.write_text(json.dumps(dict(zip(NAMES, x.tolist(), strict=True)), indent=1))
    if args.robustness:
        share = robustness(x, args.robustness, args.seed)
        print(f"robustness: {100 * share:.1f} % of {args.robustness} perturbations keep (4, 2, 0)")
    if args.write:
        write_tomls(x, ev, args.out_dir)
        return 0 if verify(str(p1), str(p2)) else 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
