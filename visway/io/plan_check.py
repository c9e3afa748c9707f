"""Independent re-verification of a plan file (what ``visway check`` runs)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from visway.io.plan_file import PlanDocument
from visway.planning.results import Verification
from visway.planning.verify import verify_motion
from visway.trajectory import make_interpolator

__all__ = ["CheckResult", "check_plan"]


@dataclass(frozen=True)
class CheckResult:
    """Outcome of ``visway check``.

    Attributes:
        verification: The re-check at the requested factor.
        samples_match: The file's samples equal the re-created trajectory at 1x.
        claimed_visible: What the file says.
        passed: The re-check passed, the samples match and the claim holds.
    """

    verification: Verification
    samples_match: bool
    claimed_visible: bool
    passed: bool


def check_plan(doc: PlanDocument, factor: float = 10.0) -> CheckResult:
    """Re-create the motion from the waypoints and re-check it with the reference path."""
    interpolator = make_interpolator(doc.interpolation, doc.robot)
    points = doc.target.vertices_in(doc.object_in_base)
    verification = verify_motion(doc.robot, doc.camera, points, interpolator, doc.waypoints, factor)
    traj = interpolator.sample(doc.waypoints, doc.robot.limits, doc.camera.fps)
    match = traj.q.shape == doc.q.shape and bool(np.allclose(traj.q, doc.q, atol=1e-9))
    passed = verification.passed and match and doc.visible
    return CheckResult(verification, match, doc.visible, passed)
