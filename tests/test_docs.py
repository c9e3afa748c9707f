"""Code shown in the README and docs/ runs, and so do the example scripts.

* every fenced ``python`` block of README.md and docs/*.md runs in a fresh namespace
  (a block fenced as ``python output`` is shown output and is skipped);
* every command line of the README's "Use" section runs, in order, through the installed
  ``visway`` console script (the live preview is started, fetched and stopped);
* every script in ``examples/python/`` runs headless.

Each runs in a scratch folder that holds links to the repository's ``examples/``, ``tests/`` and
``urdf/``, so relative paths in the docs resolve as they do for a user at the repo root.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"^```(?P<info>[^\n]*)\n(?P<body>.*?)^```\s*$", re.M | re.S)
VISWAY = Path(sys.executable).with_name("visway")


def _blocks(path: Path, language: str) -> list[tuple[int, str, str]]:
    text = path.read_text(encoding="utf-8")
    out = []
    for m in FENCE.finditer(text):
        words = m.group("info").split()
        if words and words[0] == language:
            line = text.count("\n", 0, m.start()) + 1
            out.append((line, " ".join(words[1:]), m.group("body")))
    return out


PYTHON_BLOCKS = [
    pytest.param(body, id=f"{path.name}:{line}")
    for path in DOCS
    for line, info, body in _blocks(path, "python")
    if "output" not in info.split()
]


@pytest.fixture()
def workdir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    for name in ("examples", "urdf", "tests"):
        (tmp_path / name).symlink_to(ROOT / name, target_is_directory=True)
    (tmp_path / "out").mkdir()
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_the_docs_have_python_blocks() -> None:
    assert len(PYTHON_BLOCKS) >= 5


@pytest.mark.parametrize("code", PYTHON_BLOCKS)
def test_python_block_runs(code: str, workdir: Path) -> None:
    namespace: dict[str, object] = {"__name__": "__doc_block__"}
    exec(compile(code, "<doc block>", "exec"), namespace)
    live = namespace.get("live")
    close = getattr(live, "close", None)
    if callable(close):  # a block that starts a live preview has closed it; make sure
        close()


def _use_commands() -> list[str]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("\n## Use\n", 1)[1].split("\n## ", 1)[0]
    commands: list[str] = []
    shell_blocks = [
        m.group("body")
        for m in FENCE.finditer(section)
        if m.group("info").strip() in ("", "sh", "bash", "console")
    ]
    for body in shell_blocks:
        joined = body.replace("\\\n", " ")
        for raw in joined.splitlines():
            line = raw.split("#", 1)[0].strip()
            if line:
                commands.append(line)
    return commands


def test_every_command_of_the_use_section_runs(workdir: Path) -> None:
    commands = _use_commands()
    assert len(commands) >= 5
    env = {**os.environ, "BROWSER": "true"}  # never open a real browser
    for command in commands:
        argv = shlex.split(command)
        if argv[0] == "make":
            continue  # make targets are run by CI itself (make test) or on demand (make bench)
        assert argv[0] == "visway", command
        argv[0] = str(VISWAY)
        is_live = argv[1] == "preview" and "--static" not in argv
        if is_live:
            _run_live_preview(argv, env, command)
            continue
        done = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=300)
        assert done.returncode == 0, f"{command}\n{done.stdout}\n{done.stderr}"
    assert (workdir / "out" / "side_view" / "plan.json").is_file()
    assert (workdir / "preview.html").is_file()


def _run_live_preview(argv: list[str], env: dict[str, str], command: str) -> None:
    proc = subprocess.Popen(
        [*argv, "--no-browser"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
    )
    try:
        assert proc.stdout is not None
        url = None
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and url is None:
            line = proc.stdout.readline()
            if not line:
                break
            m = re.search(r"(http://127\.0\.0\.1:\d+/\S*)", line)
            url = m.group(1) if m else None
        assert url is not None, f"{command}: no URL printed"
        with urllib.request.urlopen(url, timeout=10) as response:
            assert response.status == 200
    finally:
        proc.terminate()
        proc.wait(timeout=30)


EXAMPLE_SCRIPTS = sorted((ROOT / "examples" / "python").glob("*.py"))


def test_there_are_api_examples() -> None:
    assert {p.name for p in EXAMPLE_SCRIPTS} >= {
        "plan_scenario.py",
        "plan_ur5.py",
        "plan_from_images.py",
    }


@pytest.mark.parametrize("script", EXAMPLE_SCRIPTS, ids=[p.stem for p in EXAMPLE_SCRIPTS])
def test_example_script_runs(script: Path, workdir: Path) -> None:
    done = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=300, cwd=workdir
    )
    assert done.returncode == 0, done.stderr
    assert "margin" in done.stdout


def test_python_blocks_are_found_by_the_fence_rule(tmp_path: Path) -> None:
    """The block finder is not vacuous: it finds python blocks and skips output blocks."""
    doc = tmp_path / "d.md"
    doc.write_text("x\n```python\nprint(1)\n```\n```python output\n1\n```\n```toml\na=1\n```\n")
    found = _blocks(doc, "python")
    assert [info for _, info, _ in found] == ["", "output"]
    assert shutil.which("true") is not None
