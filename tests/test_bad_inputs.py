"""Every class of bad input a user can hit: exit 2, one line naming the file or option.

One test per class (encodings, sizes, nesting, limits on work, output places,
plausibility, option values), each over several generated cases. Every case asserts the
exit code, exactly one line on stderr naming the file or the option, no traceback, and
that nothing was written.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from visway._files import MAX_FILE_BYTES, MAX_NESTING, MAX_TOML_BYTES
from visway._limits import MAX_BOXES, MAX_POINTS, MAX_WAYPOINTS
from visway.cli.main import main
from visway.testing import make_plan_file

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "side_view.toml"
IMAGES = ROOT / "examples" / "images"
A465_URDF = ROOT / "visway" / "data" / "crs_a465.urdf"
SCENARIO = EXAMPLE.read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def plan_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_plan_file(tmp_path_factory.mktemp("plan") / "plan.json")


def _files(folder: Path) -> set[Path]:
    return set(folder.rglob("*"))


def refused(
    argv: list[str],
    capsys: pytest.CaptureFixture[str],
    names: str,
    *,
    watch: Path | None = None,
    code: int = 2,
) -> str:
    """Run the CLI; assert exit ``code``, one stderr line naming ``names``, nothing written."""
    before = _files(watch) if watch is not None else set()
    try:
        got = main(argv)
    except SystemExit as exc:  # argparse usage errors
        got = int(exc.code or 0)
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert got == code, err
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert names in lines[0], lines[0]
    if watch is not None:
        assert _files(watch) == before, sorted(_files(watch) - before)
    return lines[0]


def _scenario(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# -------------------------------------------------------------------------- encodings
ENCODINGS: dict[str, Callable[[str], bytes]] = {
    "utf-16": lambda t: t.encode("utf-16"),
    "utf-16-le-no-bom": lambda t: t.encode("utf-16-le"),
    "utf-16-be-no-bom": lambda t: t.encode("utf-16-be"),
    "utf-32": lambda t: t.encode("utf-32"),
    "latin-1-degree": lambda t: ("# 40\xb0 roll\n" + t).encode("latin-1"),
    "cp1252-quotes": lambda t: t.replace("\n", "\n# \u201cquoted\u201d\n", 1).encode("cp1252"),
    "binary": lambda t: bytes(range(256)) * 4,
    "nul-inside": lambda t: t[:40].encode() + b"\0" + t[40:].encode(),
}


def _encoded_inputs(tmp_path: Path, plan_path: Path, encoding: str) -> list[tuple[list[str], str]]:
    """(argv, the bad file) for each reader: scenario, plan, image-point CSV, URDF."""
    encode = ENCODINGS[encoding]
    out = []
    scenario = tmp_path / f"{encoding}.toml"
    scenario.write_bytes(encode(SCENARIO))
    out.append((["plan", str(scenario)], str(scenario)))
    plan = tmp_path / f"{encoding}.json"
    plan.write_bytes(encode(plan_path.read_text(encoding="utf-8")))
    out.append((["check", str(plan)], str(plan)))
    points = tmp_path / f"{encoding}.csv"
    points.write_bytes(encode((IMAGES / "initial.csv").read_text(encoding="utf-8")))
    images = str(IMAGES / "side_view_images.toml")
    out.append((["plan", images, "--initial-image", str(points)], str(points)))
    urdf = tmp_path / f"{encoding}.urdf"
    urdf.write_bytes(encode(A465_URDF.read_text(encoding="utf-8")))
    text = SCENARIO.replace('builtin = "crs_a465"', f'urdf = "{urdf}"')
    out.append((["plan", str(_scenario(tmp_path, text, f"{encoding}_urdf.toml"))], str(urdf)))
    return out


@pytest.mark.parametrize("encoding", sorted(ENCODINGS))
def test_encodings(
    encoding: str, tmp_path: Path, plan_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for argv, bad in _encoded_inputs(tmp_path, plan_path, encoding):
        line = refused(argv, capsys, bad, watch=tmp_path)
        expected = "not a text file" if encoding in ("binary", "nul-inside") else "UTF-8"
        assert expected in line
        assert "byte" in line  # the byte offset


def test_utf8_with_a_byte_order_mark_is_read(tmp_path: Path, plan_path: Path) -> None:
    from visway.io.image_points import read_image_points
    from visway.io.plan_file import load_plan_file
    from visway.io.scenario import load_scenario
    from visway.kinematics.robot import Robot

    bom = b"\xef\xbb\xbf"
    files = {}
    for name, source in (
        ("s.toml", EXAMPLE),
        ("p.json", plan_path),
        ("i.csv", IMAGES / "initial.csv"),
        ("r.urdf", A465_URDF),
    ):
        files[name] = tmp_path / name
        files[name].write_bytes(bom + source.read_bytes())
    assert load_scenario(files["s.toml"]).task.name == "side-view"
    assert load_plan_file(files["p.json"]).waypoints.shape[1] == 6
    assert len(read_image_points(files["i.csv"]).names) > 4
    assert Robot.from_urdf(files["r.urdf"]).dof == 6


# ------------------------------------------------------------------------------ sizes
@pytest.mark.parametrize("size", [MAX_TOML_BYTES + 1, MAX_FILE_BYTES + 1, 20 * 1024**3])
def test_sizes(
    size: int, tmp_path: Path, plan_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Sparse files: refused from stat, before a byte is read (instantly, any size)."""
    cases = []
    for ext in ("toml", "json", "csv", "urdf"):
        path = tmp_path / f"big.{ext}"
        with path.open("wb") as handle:
            handle.truncate(size)
        cases.append((ext, path))
    argv = {
        "toml": lambda p: ["plan", str(p)],
        "json": lambda p: ["check", str(p)],
        "csv": lambda p: ["plan", str(IMAGES / "side_view_images.toml"), "--initial-image", str(p)],
        "urdf": lambda p: [
            "plan",
            str(_scenario(tmp_path, SCENARIO.replace('builtin = "crs_a465"', f'urdf = "{p}"'))),
        ],
    }
    for ext, path in cases:
        if ext != "toml" and size <= MAX_FILE_BYTES:
            continue  # only TOML has the smaller limit
        start = time.monotonic()
        line = refused(argv[ext](path), capsys, str(path), watch=tmp_path)
        assert "limit" in line
        assert time.monotonic() - start < 5.0


# ---------------------------------------------------------------------------- nesting
def _deep_toml(kind: str, depth: int) -> str:
    if kind == "arrays":
        return "x = " + "[" * depth + "]" * depth + "\n"
    if kind == "inline-tables":
        return "x = " + "{a = " * depth + "1" + "}" * depth + "\n"
    if kind == "dotted-key":
        return "x." + ".".join(["a"] * depth) + " = 1\n"
    return "[" + ".".join(["t"] * (depth // 2)) + "]\n" + ".".join(["k"] * (depth // 2)) + " = 1\n"


@pytest.mark.parametrize("depth", [MAX_NESTING + 2, 1000, 100_000])
@pytest.mark.parametrize("kind", ["arrays", "inline-tables", "dotted-key", "header+key"])
def test_nesting(kind: str, depth: int, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    start = time.monotonic()
    scenario = _scenario(tmp_path, _deep_toml(kind, depth) + SCENARIO)
    assert "nested" in refused(["plan", str(scenario)], capsys, str(scenario), watch=tmp_path)
    if kind in ("arrays", "inline-tables"):
        opens, closes = ("[", "]") if kind == "arrays" else ('{"a": ', "}")
        plan = tmp_path / "deep.json"
        plan.write_text(opens * depth + ("1" if kind != "arrays" else "") + closes * depth)
        assert "nested" in refused(["check", str(plan)], capsys, str(plan), watch=tmp_path)
    assert time.monotonic() - start < 10.0


# ---------------------------------------------------------------------- limits on work
def test_limits_on_work(
    tmp_path: Path, plan_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    head, _, _ = SCENARIO.partition("[[target.boxes]]")
    box = "{size_m = [0.01, 0.01, 0.01]}"
    for count in (MAX_BOXES + 1, 5 * MAX_BOXES):
        boxes = "boxes = [" + ", ".join([box] * count) + "]\n"
        path = _scenario(tmp_path, head.replace("[target]", "[target]\n" + boxes))
        start = time.monotonic()
        assert "boxes" in refused(["plan", str(path)], capsys, "target.boxes")
        assert time.monotonic() - start < 10.0
    million = tmp_path / "million.toml"
    million.write_text(head + "[[target.boxes]]\nsize_m = [0.01, 0.01, 0.01]\n" * 1_000_000)
    start = time.monotonic()
    refused(["plan", str(million)], capsys, str(million))  # by its size: instantly
    assert time.monotonic() - start < 2.0
    slow = SCENARIO.replace(
        "[camera]",
        "[robot.limits]\nvelocity_deg_s = [1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3]\n[camera]",
    )
    assert "samples" in refused(["plan", str(_scenario(tmp_path, slow))], capsys, "camera.fps")
    doc = json.loads(plan_path.read_text(encoding="utf-8"))
    for key, value in (
        ("waypoints", doc["waypoints"][:1] * (MAX_WAYPOINTS + 1)),
        ("boxes", doc["target"]["boxes"] * (MAX_BOXES + 1)),
    ):
        bad = json.loads(json.dumps(doc))
        if key == "boxes":
            bad["target"]["boxes"] = value
        else:
            bad[key] = value
        path = tmp_path / f"{key}.json"
        path.write_text(json.dumps(bad))
        assert key in refused(["check", str(path)], capsys, str(path))
    long = json.loads(json.dumps(doc))
    long["samples"]["t"] = [100.0 * t for t in long["samples"]["t"]]
    path = tmp_path / "long.json"
    path.write_text(json.dumps(long))
    assert "samples" in refused(["check", str(path), "--factor", "10000"], capsys, "--factor")
    points = tmp_path / "points.csv"
    rows = "".join(f"p{i},{i % 1000},{i % 700}\n" for i in range(MAX_POINTS + 1))
    points.write_text("name,u_px,v_px\n" + rows)
    images = str(IMAGES / "side_view_images.toml")
    refused(["plan", images, "--initial-image", str(points)], capsys, str(points))


# ---------------------------------------------------------------------- output places
def _places(tmp_path: Path, plan_path: Path) -> list[tuple[list[str], str]]:
    afile = tmp_path / "afile.txt"
    afile.write_text("x")
    taken = tmp_path / "taken"
    (taken / "plan.json").mkdir(parents=True)
    fresh = tmp_path / "fresh"
    fresh.mkdir()
    (fresh / "plan.json").write_text("{}")
    sc, plan = str(EXAMPLE), str(plan_path)
    return [
        (["plan", sc, "--out", str(afile)], "--out"),
        (["plan", sc, "--out", str(afile / "sub")], "--out"),
        (["plan", sc, "--out", str(afile / "a" / "b")], "--out"),
        (["plan", sc, "--out", str(taken), "--force"], "--out"),
        (["plan", sc, "--out", str(fresh)], "--force"),  # exists: refused before planning
        (["demo", "--out", str(afile)], "--out"),
        (["demo", "--out", str(afile / "d")], "--out"),
        (["preview", plan, "--static", str(tmp_path)], "--static"),
        (["preview", plan, "--static", str(afile / "p.html")], "--static"),
        (["preview", plan, "--figures", str(afile), "--static", str(tmp_path / "x.html")], "--fig"),
        (["preview", plan, "--figures", str(afile / "f"), "--no-browser"], "--figures"),
    ]


def test_output_places(tmp_path: Path, plan_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for argv, option in _places(tmp_path, plan_path):
        start = time.monotonic()
        refused(argv, capsys, option, watch=tmp_path)
        assert time.monotonic() - start < 3.0, argv  # before any planning


@pytest.mark.skipif(
    os.geteuid() == 0 and shutil.which("setpriv") is None,
    reason="running as root without setpriv: root writes into read-only folders",
)
def test_read_only_places(plan_path: Path) -> None:
    """A read-only folder, probed for real; as root the CLI runs as ``nobody`` (setpriv)."""
    base = Path(tempfile.mkdtemp(prefix="visway-read-only-"))
    try:
        base.chmod(0o777)
        ro = base / "ro"
        ro.mkdir()
        ro.chmod(0o555)
        copy = base / "plan.json"
        shutil.copy(plan_path, copy)
        copy.chmod(0o644)
        env = dict(os.environ, NUMBA_CACHE_DIR=str(base / "numba"), MPLCONFIGDIR=str(base))
        drop = ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"]
        for argv, option in (
            (["plan", str(EXAMPLE), "--out", str(ro)], "--out"),
            (["plan", str(EXAMPLE), "--out", str(ro / "new" / "deeper")], "--out"),
            (["demo", "--out", str(ro)], "--out"),
            (["preview", str(copy), "--static", str(ro / "p.html")], "--static"),
            (["preview", str(copy), "--figures", str(ro / "f"), "--no-browser"], "--figures"),
        ):
            cmd = [sys.executable, "-c", "import sys, visway.cli as c; sys.exit(c.main())", *argv]
            if os.geteuid() == 0:
                cmd = [*drop, *cmd]
            proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120)
            lines = proc.stderr.splitlines()
            assert proc.returncode == 2, proc.stderr
            assert len(lines) == 1, lines
            assert option in lines[0] and "not writable" in lines[0], lines
            assert list(ro.iterdir()) == []
    finally:
        shutil.rmtree(base)


# ----------------------------------------------------------------------- plausibility
PLAUSIBILITY = [
    ("focal_length_mm = 6.0", "focal_length_mm = 0.008", "camera.focal_length_mm", "metres"),
    ("focal_length_mm = 6.0", "focal_length_mm = 0.0001", "camera.focal_length_mm", "metres"),
    ("focal_length_mm = 6.0", "focal_length_mm = 8000", "camera.focal_length_mm", "mm"),
    ("size_m = [0.2, 0.2, 0.2]", "size_m = [50, 50, 50]", "target.boxes[0].size_m", "mm?"),
    ("size_m = [0.2, 0.2, 0.2]", "size_m = [200, 0.2, 0.2]", "target.boxes[0].size_m", "mm?"),
    ("size_m = [0.2, 0.2, 0.2]", "size_m = [0.00001, 0.2, 0.2]", "target.boxes[0].size_m", "mm"),
]
EXPLICIT = SCENARIO.replace(
    'preset = "xc_hr70"\nfocal_length_mm = 6.0',
    "width = 1024\nheight = 768\nfx = 1290\nfy = 1290\ncx = 512\ncy = 384",
)
PLAUSIBILITY_EXPLICIT = [
    ("fx = 1290\nfy = 1290", "fx = 1.7\nfy = 1.7", "camera.fx", "field of view"),
    ("fx = 1290\nfy = 1290", "fx = 1290\nfy = 0.5", "camera.fy", "field of view"),
    ("fx = 1290\nfy = 1290", "fx = 1e9\nfy = 1e9", "camera.fx", "field of view"),
    ("fx = 1290\nfy = 1290", "fx = 30000\nfy = 1290", "camera.fy", "fx / fy"),
    ("width = 1024\n", "width = 200000\n", "camera.width", "px"),
]


def test_plausibility(tmp_path: Path, plan_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for base, (old, new, key, hint) in [(SCENARIO, c) for c in PLAUSIBILITY] + [
        (EXPLICIT, c) for c in PLAUSIBILITY_EXPLICIT
    ]:
        assert old in base
        path = _scenario(tmp_path, base.replace(old, new))
        assert hint in refused(["plan", str(path)], capsys, key, watch=tmp_path)
    doc = json.loads(plan_path.read_text(encoding="utf-8"))
    for scale, key in ((180.0 / math.pi, "waypoints"), (1000.0, "waypoints")):
        bad = json.loads(json.dumps(doc))
        bad["waypoints"] = [[v * scale for v in row] for row in bad["waypoints"]]
        bad["samples"]["q"] = [[v * scale for v in row] for row in bad["samples"]["q"]]
        path = tmp_path / "degrees.json"
        path.write_text(json.dumps(bad))
        html = str(tmp_path / "x.html")
        for argv in (["check", str(path)], ["preview", str(path), "--static", html]):
            assert "degrees" in refused(argv, capsys, f"{path}: {key}", watch=tmp_path)


def test_unusual_values_warn_in_one_line(
    tmp_path: Path, plan_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    doc = json.loads(plan_path.read_text(encoding="utf-8"))
    doc["camera"]["fps"] = 5000.0
    doc["target"]["boxes"][0]["size"] = [4.0, 0.2, 0.2]
    path = tmp_path / "unusual.json"
    path.write_text(json.dumps(doc))
    assert main(["preview", str(path), "--static", str(tmp_path / "u.html")]) == 0
    warned = [ln for ln in capsys.readouterr().err.splitlines() if ln]
    assert len(warned) == 2, warned
    assert all(ln.startswith("visway: warning: ") and str(path) in ln for ln in warned)
    assert "camera.fps" in warned[0] and "target.boxes[0].size" in warned[1]


# ---------------------------------------------------------------------- option values
OPTIONS = (
    [
        (["preview", "{plan}", "--duration", value, "--no-browser"], "--duration")
        for value in ("-1", "nan", "inf", "0", "-inf", "1e300", "soon")
    ]
    + [
        (["preview", "{plan}", "--port", value, "--no-browser", "--duration", "1"], "--port")
        for value in ("0", "-5", "70000", "abc", "1.5")
    ]
    + [
        (["check", "{plan}", "--factor", value], "--factor")
        for value in ("nan", "0", "0.5", "1e5", "inf", "ten")
    ]
    + [
        (["check", "{plan}", "--tolerance", value], "--tolerance")
        for value in ("-1", "0", "inf", "nan", "100")
    ]
)


@pytest.mark.parametrize(("argv", "option"), OPTIONS, ids=[" ".join(a[2:4]) for a, _ in OPTIONS])
def test_option_values(
    argv: list[str], option: str, plan_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = [str(plan_path) if a == "{plan}" else a for a in argv]
    start = time.monotonic()
    refused(args, capsys, option, watch=plan_path.parent)
    assert time.monotonic() - start < 2.0  # refused before any work
