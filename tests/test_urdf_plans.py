"""Plans of URDF robots travel with their URDF and refuse another one (issue 19).

The URDF is recorded relative to the plan when it lies beside it, with the SHA-256 of the
URDF and of its visual meshes; ``--urdf`` points ``check`` and ``preview`` at a moved file.
"""

from __future__ import annotations

import base64
import hashlib
import json
import re
import shutil
import warnings
from pathlib import Path

import pytest

from visway.cli.main import main
from visway.errors import PlanFileError
from visway.io.plan_file import load_plan_file, plan_to_dict, write_plan
from visway.io.urdf_files import resolve_mesh, visual_meshes
from visway.kinematics.ik_a465 import a465_ik
from visway.kinematics.robot import A465_URDF, Robot
from visway.planning.planner import plan
from visway.preview import static_preview
from visway.testing import make_task

TETRA = """solid tetra
facet normal 0 0 -1
 outer loop
  vertex 0 0 0
  vertex 0 1 0
  vertex 1 0 0
 endloop
endfacet
facet normal 0 -1 0
 outer loop
  vertex 0 0 0
  vertex 1 0 0
  vertex 0 0 1
 endloop
endfacet
facet normal -1 0 0
 outer loop
  vertex 0 0 0
  vertex 0 0 1
  vertex 0 1 0
 endloop
endfacet
facet normal 1 1 1
 outer loop
  vertex 1 0 0
  vertex 0 1 0
  vertex 0 0 1
 endloop
endfacet
endsolid tetra
"""

MESHES = """  <link name="base_link">
    <visual>
      <geometry><mesh filename="meshes/tetra.stl" scale="0.1 0.1 0.1"/></geometry>
    </visual>
    <visual>
      <geometry><mesh filename="package://robot/meshes/cover.stl" scale="0.2 0.2 0.2"/></geometry>
    </visual>"""


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def make_project(folder: Path) -> Path:
    """``folder/robot/arm.urdf`` (the A465 with two mesh visuals on its base) + meshes."""
    robot = folder / "robot"
    (robot / "meshes").mkdir(parents=True)
    (robot / "meshes" / "tetra.stl").write_text(TETRA)
    (robot / "meshes" / "cover.stl").write_text(TETRA.replace("tetra", "cover"))
    text = A465_URDF.read_text().replace('  <link name="base_link">', MESHES, 1)
    (robot / "arm.urdf").write_text(text)
    return robot / "arm.urdf"


@pytest.fixture(scope="module")
def planned(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    """A plan of the URDF robot, written beside it: ``project/plan.json``."""
    project = tmp_path_factory.mktemp("project")
    urdf = make_project(project)
    robot = Robot.from_urdf(urdf, "flange", ik_solver=a465_ik, name="arm")
    task = make_task(robot=robot)
    result = plan(task)
    return task, result, write_plan(project / "plan.json", result, task)


@pytest.fixture()
def project(planned, tmp_path: Path) -> Path:  # type: ignore[no-untyped-def]
    """A fresh copy of the project folder (plan + URDF + meshes) to move and change."""
    copy = tmp_path / "project"
    shutil.copytree(planned[2].parent, copy)
    return copy


def test_meshes_resolve_as_the_preview_resolves_them(project: Path) -> None:
    urdf = project / "robot" / "arm.urdf"
    meshes = project / "robot" / "meshes"
    assert visual_meshes(urdf) == {
        "meshes/tetra.stl": meshes / "tetra.stl",
        "package://robot/meshes/cover.stl": meshes / "cover.stl",
    }
    assert resolve_mesh(f"file://{meshes / 'tetra.stl'}", urdf) == meshes / "tetra.stl"
    assert resolve_mesh("package://nowhere/x.stl", urdf) is None
    assert resolve_mesh("meshes/not_there.stl", urdf) is None
    # the preview finds the same two files: it draws them
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # "the robot's visuals ... do not load"
        html, _ = static_preview(project / "plan.json")
    paths = {
        c["path"]
        for c in _commands(html)
        if c["type"] == "set_object" and c["path"].startswith("/meshcat/robot/")
    }
    assert sum("base_link" in p for p in paths) == 3  # the box and the two meshes


def _commands(html: str) -> list[dict]:  # type: ignore[type-arg]
    import umsgpack

    blobs = re.findall(r'handle_command_bytearray\(b64\("([A-Za-z0-9+/=]+)"\)\)', html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def test_the_plan_records_a_relative_path_and_the_hashes(planned) -> None:  # type: ignore[no-untyped-def]
    task, result, path = planned
    robot = json.loads(path.read_text())["robot"]
    urdf = path.parent / "robot" / "arm.urdf"
    assert robot["source"] == "urdf" and robot["builtin"] is None
    assert robot["urdf"] == "robot/arm.urdf"
    assert robot["urdf_sha256"] == sha(urdf)
    assert robot["mesh_sha256"] == {
        "meshes/tetra.stl": sha(urdf.parent / "meshes" / "tetra.stl"),
        "package://robot/meshes/cover.stl": sha(urdf.parent / "meshes" / "cover.stl"),
    }
    # a plan elsewhere (not beside the URDF), or a document without a folder: absolute
    for plan_dir in (path.parent / "robot" / "meshes", None):
        doc = plan_to_dict(result, task, plan_dir=plan_dir)["robot"]
        assert doc["urdf"] == str(urdf.resolve()) and doc["urdf_sha256"] == sha(urdf)


def test_a_built_in_robot_records_no_hashes(tmp_path: Path) -> None:
    task = make_task()
    robot = plan_to_dict(plan(task), task, plan_dir=tmp_path)["robot"]
    assert robot["source"] == "builtin"
    assert "urdf_sha256" not in robot and "mesh_sha256" not in robot


def test_the_project_folder_moves_as_a_whole(
    project: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    moved = tmp_path / "elsewhere" / "renamed"
    moved.parent.mkdir()
    project.rename(moved)
    doc = load_plan_file(moved / "plan.json")
    assert doc.robot.urdf_path == (moved / "robot" / "arm.urdf").resolve()
    assert main(["check", str(moved / "plan.json")]) == 0
    assert capsys.readouterr().out.rstrip().endswith("PASS")


def test_a_moved_plan_finds_its_urdf_with_the_urdf_option(
    project: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    alone = tmp_path / "alone" / "plan.json"
    alone.parent.mkdir()
    (project / "plan.json").rename(alone)
    with pytest.raises(PlanFileError, match=r"robot/arm\.urdf.*missing.*--urdf"):
        load_plan_file(alone)
    assert main(["check", str(alone)]) == 2
    err = capsys.readouterr().err
    assert "--urdf" in err and "Traceback" not in err
    urdf = project / "robot" / "arm.urdf"
    assert main(["check", str(alone), "--urdf", str(urdf)]) == 0
    assert capsys.readouterr().out.rstrip().endswith("PASS")
    page = tmp_path / "p.html"
    assert main(["preview", str(alone), "--urdf", str(urdf), "--static", str(page)]) == 0
    assert page.stat().st_size > 100_000
    assert main(["check", str(alone), "--urdf", str(tmp_path / "gone.urdf")]) == 2
    assert "--urdf" in capsys.readouterr().err


def test_a_changed_urdf_is_refused_naming_both_hashes(
    project: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    urdf = project / "robot" / "arm.urdf"
    recorded = sha(urdf)
    urdf.write_text(urdf.read_text().replace('velocity="3.1415926535897931"', 'velocity="1.0"', 1))
    changed = sha(urdf)
    with pytest.raises(PlanFileError) as info:
        load_plan_file(project / "plan.json")
    assert recorded in str(info.value) and changed in str(info.value)
    assert (info.value.received, info.value.expected) == (changed, recorded)
    for argv in (["check"], ["preview", "--static", str(project / "p.html")]):
        assert main([*argv, str(project / "plan.json")]) == 2
        err = capsys.readouterr().err
        assert recorded in err and changed in err and "Traceback" not in err
    assert not (project / "p.html").exists()
    # --urdf pointing at another file is refused the same way
    other = project / "other.urdf"
    shutil.copy(urdf, other)
    with pytest.raises(PlanFileError, match=changed):
        load_plan_file(project / "plan.json", urdf=other)


def test_a_changed_mesh_is_refused_and_a_missing_one_is_not(project: Path) -> None:
    mesh = project / "robot" / "meshes" / "cover.stl"
    recorded = sha(mesh)
    mesh.write_text(TETRA.replace("vertex 1 0 0", "vertex 2 0 0"))
    with pytest.raises(PlanFileError, match=re.escape("package://robot/meshes/cover.stl")) as info:
        load_plan_file(project / "plan.json")
    assert recorded in str(info.value) and sha(mesh) in str(info.value)
    mesh.unlink()  # a missing mesh is not checked: the preview warns and leaves the robot out
    assert load_plan_file(project / "plan.json").robot.name == "arm"
    with pytest.warns(UserWarning, match="do not load"):
        static_preview(project / "plan.json")


@pytest.mark.parametrize(
    ("key", "value", "text"),
    [
        ("urdf_sha256", "abc", r"robot\.urdf_sha256: must be a SHA-256"),
        ("urdf_sha256", 12, r"robot\.urdf_sha256: must be a SHA-256"),
        ("mesh_sha256", ["x"], r"robot\.mesh_sha256: must be an object"),
        ("mesh_sha256", {"meshes/tetra.stl": "F" * 64}, r"mesh_sha256\['meshes/tetra\.stl'\]"),
        ("urdf_sha25", "0" * 64, r"unknown key \(did you mean 'urdf_sha256'"),
    ],
)
def test_malformed_hashes_are_plan_file_errors(
    project: Path, key: str, value: object, text: str
) -> None:
    path = project / "plan.json"
    raw = json.loads(path.read_text())
    raw["robot"][key] = value
    path.write_text(json.dumps(raw))
    with pytest.raises(PlanFileError, match=text):
        load_plan_file(path)


def test_files_without_hashes_or_with_absolute_paths_still_load(project: Path) -> None:
    path = project / "plan.json"
    raw = json.loads(path.read_text())
    urdf = project / "robot" / "arm.urdf"
    urdf.write_text(urdf.read_text() + "<!-- edited -->\n")  # no hash recorded: not checked
    for robot in (
        {**raw["robot"], "urdf": str(urdf)},
        {k: v for k, v in raw["robot"].items() if k not in ("urdf_sha256", "mesh_sha256")},
    ):
        robot.pop("urdf_sha256", None)
        path.write_text(json.dumps({**raw, "robot": robot}))
        assert load_plan_file(path).robot.urdf_path == urdf.resolve()


def test_the_urdf_option_is_refused_for_robots_not_loaded_from_a_urdf(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    task = make_task()
    path = write_plan(tmp_path / "plan.json", plan(task), task)
    with pytest.raises(PlanFileError, match="built-in crs_a465, not loaded from a URDF"):
        load_plan_file(path, urdf=A465_URDF)
    assert main(["check", str(path), "--urdf", str(A465_URDF)]) == 2
    assert "not loaded from a URDF" in capsys.readouterr().err


def test_an_oversized_mesh_is_refused_before_it_is_read(project: Path) -> None:
    """Meshes go through the one input reader: a 300 MiB (sparse) mesh is a typed error."""
    from visway._files import MAX_MESH_BYTES
    from visway.errors import FileTooLargeError
    from visway.preview import write_static_preview

    mesh = project / "robot" / "meshes" / "tetra.stl"
    with mesh.open("r+b") as handle:
        handle.truncate(MAX_MESH_BYTES + 2**20)  # sparse: nothing is written to disk
    with pytest.raises(FileTooLargeError, match="mesh file"):
        write_static_preview(project / "plan.json", project / "preview.html")
    assert not (project / "preview.html").exists()
