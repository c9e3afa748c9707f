"""The robot in the preview: its URDF visuals as Meshcat geometry, and their poses.

Meshes resolve against :attr:`visway.kinematics.robot.Robot.package_dirs` (``package://`` paths of
``example-robot-data`` robots included); see :mod:`visway.preview._meshes` for how meshes
other than STL and OBJ files are sent.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from visway._files import MAX_MESH_BYTES, read_bytes_file
from visway.io.urdf_files import visual_meshes
from visway.kinematics.robot import Robot
from visway.preview._meshes import IndexedMesh, mesh_arrays, simplify
from visway.typing import FloatArray

__all__ = ["Visual", "robot_visuals", "visual_poses"]


def _rgba_int(rgba: Any) -> tuple[int, float]:
    r, g, b, a = (float(x) for x in rgba)
    value = (round(r * 255) << 16) | (round(g * 255) << 8) | round(b * 255)
    return value, a


@dataclass
class Visual:
    """One visual of the URDF: on the robot, and (possibly lighter) on the ghost arms.

    Attributes:
        name: Geometry object name (its Meshcat node under ``robot``).
        joint: Parent joint index (0: the fixed base).
        placement: (4, 4) pose of ``geometry`` in the joint frame (mesh scale included).
        geometry: The Meshcat geometry drawn on the robot.
        color: URDF colour as ``0xRRGGBB``.
        opacity: URDF alpha.
        ghost: The geometry drawn on the ghost arms (simplified for meshes).
        ghost_placement: (4, 4) pose of ``ghost`` in the joint frame.
    """

    name: str
    joint: int
    placement: FloatArray
    geometry: Any
    color: int
    opacity: float
    ghost: Any
    ghost_placement: FloatArray


_Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])


def _geometry_model(robot: Robot) -> Any:
    """The URDF's visual geometry, meshes resolved against ``robot.package_dirs``; or None."""
    path = robot.urdf_path
    if path is None:
        return None
    for mesh in visual_meshes(Path(path)).values():  # size and readability, before Pinocchio
        read_bytes_file(mesh, "mesh file", max_bytes=MAX_MESH_BYTES)
    try:
        return pin.buildGeomFromUrdf(
            robot.model, str(path), pin.GeometryType.VISUAL, package_dirs=robot.package_dirs
        )
    except (RuntimeError, ValueError) as exc:
        warnings.warn(
            f"preview: the robot's visuals of {path} do not load ({exc}); the robot is not drawn",
            stacklevel=3,
        )
        return None


def _mesh_visual(obj: Any, placement: FloatArray) -> tuple[Any, FloatArray, Any] | None:
    """Robot geometry, its placement and the ghost geometry of a ``<mesh>`` visual.

    STL and OBJ files go to Meshcat as they are (scaled by the placement); other
    formats (Collada ``.dae`` ...) as the triangles the URDF parser loaded, which are
    already scaled. The ghost is those triangles simplified (placed without scale), or
    None when there are none.
    """
    import meshcat.geometry as mg

    arrays = mesh_arrays(obj.geometry)
    ghost = None if arrays is None else IndexedMesh(*simplify(*arrays))
    mesh = str(obj.meshPath)
    loader = {".stl": mg.StlMeshGeometry, ".obj": mg.ObjMeshGeometry}.get(mesh[-4:].lower())
    if loader is not None:
        scale = np.diag([*np.asarray(obj.meshScale, dtype=float), 1.0])
        return loader.from_file(mesh), placement @ scale, ghost
    if arrays is None:
        return None
    return IndexedMesh(*arrays), placement, ghost


def robot_visuals(robot: Robot) -> list[Visual]:
    """Every visual of the robot's URDF that Meshcat can draw (none without a URDF)."""
    import meshcat.geometry as mg

    gmodel = _geometry_model(robot)
    if gmodel is None:
        return []
    out = []
    for obj in gmodel.geometryObjects:
        shape = obj.geometry
        kind = type(shape).__name__
        placement = np.array(obj.placement.homogeneous)
        ghost: Any = None
        ghost_placement = placement
        if kind == "Box":
            geom: Any = mg.Box((2.0 * np.asarray(shape.halfSide)).tolist())
        elif kind == "Cylinder":
            geom = mg.Cylinder(2.0 * float(shape.halfLength), float(shape.radius))
            placement = placement @ _Y_TO_Z  # three.js cylinders run along y
        elif kind == "Sphere":
            geom = mg.Sphere(float(shape.radius))
        else:
            mesh = _mesh_visual(obj, placement)
            if mesh is None:
                continue
            geom, placement, ghost = mesh
        if ghost is None:
            ghost, ghost_placement = geom, placement
        color, opacity = _rgba_int(obj.meshColor)
        joint = int(obj.parentJoint)
        visual = Visual(obj.name, joint, placement, geom, color, opacity, ghost, ghost_placement)
        out.append(visual)
    return out


def visual_poses(
    robot: Robot, visuals: list[Visual], q: FloatArray, ghost: bool = False
) -> list[FloatArray]:
    """Base-frame pose (4, 4) of each visual at joints ``q``, of its ghost when ``ghost``."""
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    return [
        np.array(data.oMi[v.joint].homogeneous) @ (v.ghost_placement if ghost else v.placement)
        for v in visuals
    ]
