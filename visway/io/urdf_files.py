"""The URDF of a plan's robot on disk: where the plan records it, and hashes that bind it.

A plan of a URDF robot (``robot.source = "urdf"``) records

* ``urdf``: the URDF's path relative to the plan file's folder when the URDF is in that
  folder or below it (so the two move together, to another folder or machine), else its
  absolute path;
* ``urdf_sha256``: the SHA-256 of the URDF file's bytes;
* ``mesh_sha256``: ``{filename: SHA-256}`` of the meshes of its ``<visual>`` elements that the
  preview draws, keyed by the ``filename`` the URDF gives (``package://`` paths resolve
  against the URDF's ancestor folders, as :attr:`visway.kinematics.robot.Robot.package_dirs`,
  others against the URDF's folder); meshes that do not resolve are left out (the preview
  then draws no robot, with a warning).

Reading such a plan (:func:`locate_urdf`) finds the URDF (relative paths against the plan's
folder, or the file the user names with ``--urdf``) and refuses one whose hash differs, and
a mesh that is there but differs, naming both hashes; a missing mesh is not an error (the
re-check does not need it). Files without the hashes (written before them) load as before.
"""

from __future__ import annotations

import hashlib
import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

from visway._files import MAX_MESH_BYTES, read_bytes_file
from visway.errors import PlanFileError

__all__ = ["locate_urdf", "resolve_mesh", "sha256_file", "urdf_record", "visual_meshes"]

_SHA256 = re.compile(r"[0-9a-f]{64}")


def sha256_file(path: Path, what: str = "file") -> str:
    """The SHA-256 of a file's bytes, as 64 lowercase hex digits.

    Read through the one input reader (:func:`visway._files.read_bytes_file`): a mesh larger
    than :data:`visway._files.MAX_MESH_BYTES` or unreadable is a typed error.
    """
    return hashlib.sha256(read_bytes_file(path, what, max_bytes=MAX_MESH_BYTES)).hexdigest()


def resolve_mesh(filename: str, urdf: Path) -> Path | None:
    """The file a URDF ``<mesh filename=...>`` names, or None if it does not exist.

    Args:
        filename: The attribute as written (``package://pkg/m.stl``, ``file:///m.stl``,
            ``meshes/m.stl`` or an absolute path).
        urdf: The URDF file.
    """
    urdf = urdf.resolve()
    if filename.startswith("package://"):
        rest = filename[len("package://") :]
        candidates = [folder / rest for folder in urdf.parents]
    else:
        path = Path(filename.removeprefix("file://"))
        candidates = [path if path.is_absolute() else urdf.parent / path]
    return next((c for c in candidates if c.is_file()), None)


def visual_meshes(urdf: Path) -> dict[str, Path]:
    """``{filename: file}`` of the meshes of the URDF's ``<visual>`` elements that exist."""
    try:
        root = ET.parse(urdf).getroot()
    except (ET.ParseError, OSError):
        return {}
    found: dict[str, Path] = {}
    for mesh in root.iterfind(".//visual//mesh"):
        name = mesh.get("filename")
        if name and name not in found and (path := resolve_mesh(name, urdf)) is not None:
            found[name] = path
    return dict(sorted(found.items()))


def urdf_record(urdf: Path, plan_dir: Path | None) -> dict[str, Any]:
    """The ``robot`` keys of a URDF robot's plan: ``urdf``, ``urdf_sha256``, ``mesh_sha256``.

    Args:
        urdf: The robot's URDF file.
        plan_dir: The plan file's folder; None records the absolute path.

    Returns:
        The keys (no hashes when the URDF is no longer there to read).
    """
    urdf = urdf.resolve()
    where = str(urdf)
    if plan_dir is not None and urdf.is_relative_to(base := plan_dir.resolve()):
        where = urdf.relative_to(base).as_posix()
    try:
        digest = sha256_file(urdf, "URDF file")
    except OSError:
        return {"urdf": where}
    meshes = {name: sha256_file(p, "mesh file") for name, p in visual_meshes(urdf).items()}
    return {"urdf": where, "urdf_sha256": digest, "mesh_sha256": meshes}


def _recorded_hash(value: Any, key: str) -> str:
    if not isinstance(value, str) or not _SHA256.fullmatch(value):
        raise PlanFileError(
            f"{key}: must be a SHA-256 (64 lowercase hex digits), got {value!r}",
            received=value,
            expected="64 lowercase hex digits",
        )
    return value


def _check(path: Path, recorded: str, key: str, what: str) -> None:
    actual = sha256_file(path, what.removeprefix("the ") + " file")
    if actual != recorded:
        raise PlanFileError(
            f"{key}: {what} {path} has SHA-256 {actual}, but the plan was made with one of "
            f"SHA-256 {recorded}: not the file the plan was made with",
            received=actual,
            expected=recorded,
        )


def locate_urdf(robot_raw: dict[str, Any], plan_dir: Path, urdf: str | Path | None) -> Path:
    """The URDF a plan's robot loads from, checked against the recorded hashes.

    Args:
        robot_raw: The plan's ``robot`` table.
        plan_dir: The plan file's folder (relative ``urdf`` paths start there).
        urdf: The file to use instead of the recorded path (``--urdf``), or None.

    Returns:
        The URDF file.

    Raises:
        PlanFileError: The URDF is missing, a recorded hash is malformed, or the URDF (or a
            mesh that exists) has another SHA-256 than the recorded one.
    """
    recorded = robot_raw.get("urdf")
    if urdf is not None:
        path: Path | None = Path(urdf)
    elif isinstance(recorded, str) and recorded:
        path = Path(recorded) if Path(recorded).is_absolute() else plan_dir / recorded
    else:
        path = None
    if path is None or not path.is_file():
        named = f"--urdf {urdf}" if urdf is not None else f"the URDF {recorded!r} named by the plan"
        raise PlanFileError(
            f"robot.urdf: {named} is missing"
            + ("" if urdf is not None else " (pass --urdf PATH if it has moved)"),
            received=str(path) if path is not None else recorded,
            expected="an existing URDF file",
        )
    digest = robot_raw.get("urdf_sha256")
    if digest is not None:
        _check(path, _recorded_hash(digest, "robot.urdf_sha256"), "robot.urdf", "the URDF")
    meshes = robot_raw.get("mesh_sha256")
    if meshes is None:
        return path
    if not isinstance(meshes, dict):
        raise PlanFileError(
            "robot.mesh_sha256: must be an object {filename: SHA-256}",
            received=meshes,
            expected="object",
        )
    for name, value in meshes.items():
        key = f"robot.mesh_sha256[{name!r}]"
        expected = _recorded_hash(value, key)
        mesh = resolve_mesh(str(name), path)
        if mesh is not None:  # a missing one: the re-check runs, the preview warns
            _check(mesh, expected, key, "the mesh")
    return path
