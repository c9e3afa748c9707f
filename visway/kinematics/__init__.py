"""Kinematics: the Pinocchio robot model, its chain and limits, DH tables, IK, loading.

Closed-form (A465) and numeric IK; arms loaded by example-robot-data name or from a URDF.
"""

from visway.kinematics.chain import JOINT_PRISMATIC, JOINT_REVOLUTE, KinematicChain
from visway.kinematics.dh import A465_DH, DHRow, dh_forward
from visway.kinematics.ik_a465 import a465_ik
from visway.kinematics.ik_numeric import NumericIk, NumericIkSolver
from visway.kinematics.limits import JointLimits
from visway.kinematics.models import ROBOT_NAMES, robot_urdf
from visway.kinematics.robot import A465_URDF, DEFAULT_CAMERA_IN_FLANGE, Robot, load_robot

__all__ = [
    "A465_DH",
    "A465_URDF",
    "DEFAULT_CAMERA_IN_FLANGE",
    "JOINT_PRISMATIC",
    "JOINT_REVOLUTE",
    "ROBOT_NAMES",
    "DHRow",
    "JointLimits",
    "KinematicChain",
    "NumericIk",
    "NumericIkSolver",
    "Robot",
    "a465_ik",
    "dh_forward",
    "load_robot",
    "robot_urdf",
]
