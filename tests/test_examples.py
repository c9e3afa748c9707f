"""Every scenario in ``examples/`` plans headless through the command line."""

from __future__ import annotations

import importlib.util
import json
import tomllib
from pathlib import Path

import pytest

from visway.cli.main import main

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.toml"))


def test_the_robot_examples_are_there() -> None:
    names = {path.name for path in EXAMPLES}
    assert {"side_view.toml", "ur5_scenario.toml", "panda_scenario.toml"} <= names


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_plans(path: Path, tmp_path: Path) -> None:
    robot = tomllib.loads(path.read_text()).get("robot", {})
    if "name" in robot and importlib.util.find_spec("example_robot_data") is None:
        pytest.skip("needs example-robot-data (pip install 'visway[robots]')")
    out = tmp_path / "out"
    assert main(["plan", str(path), "--out", str(out)]) == 0
    plan = json.loads((out / "plan.json").read_text())
    assert plan["visible"] is True
    assert main(["check", str(out / "plan.json")]) == 0
