"""Vision: camera, target boxes, visibility, obstacles (occlusion, collision), object poses.

Visibility comes as the Numba kernel wrapper and its plain Pinocchio/NumPy reference.
"""

from visway.vision.camera import Camera, xc_hr70
from visway.vision.obstacles import (
    BoxObstacle,
    CylinderObstacle,
    MeshObstacle,
    Scene,
    SphereObstacle,
)
from visway.vision.pose_estimation import estimate_pose, task_views_from_images
from visway.vision.pose_results import PoseEstimate, ViewEstimates
from visway.vision.reference import border_margins, reference_margins, reference_projection
from visway.vision.scene import SceneChecker
from visway.vision.scene_reference import ReferenceScene
from visway.vision.target import Box, Target
from visway.vision.uncertainty_set import ModelUncertainty
from visway.vision.visibility import VisibilityChecker, VisibilityReport

__all__ = [
    "Box",
    "BoxObstacle",
    "Camera",
    "CylinderObstacle",
    "MeshObstacle",
    "ModelUncertainty",
    "PoseEstimate",
    "ReferenceScene",
    "Scene",
    "SceneChecker",
    "SphereObstacle",
    "Target",
    "ViewEstimates",
    "VisibilityChecker",
    "VisibilityReport",
    "border_margins",
    "estimate_pose",
    "reference_margins",
    "reference_projection",
    "task_views_from_images",
    "xc_hr70",
]
