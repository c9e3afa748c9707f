"""Fuzzing the file loaders and the CLI: only VisWayError (or exit code 2) comes out."""

from __future__ import annotations

import contextlib
import copy
import json
import math
import tomllib
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from visway.cli.main import main
from visway.errors import PlanFileError, VisWayError
from visway.io.plan_file import load_plan_file, write_plan
from visway.io.scenario import load_scenario, parse_scenario
from visway.planning.planner import PlannerOptions, plan

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "side_view.toml"
SCENARIO = tomllib.loads(EXAMPLE.read_text())
COUNTS = {"scenario": 0, "plan": 0, "cli": 0, "truncated": 0}

garbage = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**30), 10**30)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=8),
    lambda children: (
        st.lists(children, max_size=5) | st.dictionaries(st.text(max_size=6), children, max_size=4)
    ),
    max_leaves=12,
)


def _paths(doc: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix]
    if isinstance(doc, dict):
        for key, value in doc.items():
            out.extend(_paths(value, (*prefix, key)))
    elif isinstance(doc, list):
        for i, value in enumerate(doc):
            out.extend(_paths(value, (*prefix, i)))
    return out


def _set(doc: Any, path: tuple[Any, ...], value: Any) -> Any:
    if not path:
        return value
    node = doc
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return doc


@pytest.mark.slow
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_scenario_fuzz(data: st.DataObject) -> None:
    doc = copy.deepcopy(SCENARIO)
    for _ in range(data.draw(st.integers(1, 3))):
        paths = _paths(doc)
        path = data.draw(st.sampled_from(paths))
        doc = _set(doc, path, data.draw(garbage))
    COUNTS["scenario"] += 1
    with contextlib.suppress(VisWayError):
        parse_scenario(doc)


@pytest.fixture(scope="module")
def plan_text(tmp_path_factory: pytest.TempPathFactory) -> str:
    task = load_scenario(EXAMPLE).task
    result = plan(task, PlannerOptions(verify_factor=None))
    path = write_plan(tmp_path_factory.mktemp("fuzz") / "plan.json", result, task)
    return path.read_text()


@pytest.mark.slow
@settings(
    max_examples=200,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(data=st.data())
def test_plan_file_fuzz(plan_text: str, tmp_path: Path, data: st.DataObject) -> None:
    doc = json.loads(plan_text)
    for _ in range(data.draw(st.integers(1, 3))):
        path = data.draw(st.sampled_from(_paths(doc)[:400]))
        doc = _set(doc, path, data.draw(garbage))
    file = tmp_path / "fuzz.json"
    file.write_text(json.dumps(doc, allow_nan=True, default=str))
    COUNTS["plan"] += 1
    with contextlib.suppress(PlanFileError):
        load_plan_file(file)


@pytest.mark.slow
@settings(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(cut=st.floats(0.0, 1.0))
def test_truncated_files(plan_text: str, tmp_path: Path, cut: float) -> None:
    text = EXAMPLE.read_text()
    scenario = tmp_path / "cut.toml"
    scenario.write_text(text[: int(len(text) * cut)])
    plan_file = tmp_path / "cut.json"
    plan_file.write_text(plan_text[: int(len(plan_text) * cut)])
    COUNTS["truncated"] += 1
    for loader, path in ((load_scenario, scenario), (load_plan_file, plan_file)):
        with contextlib.suppress(VisWayError):
            loader(path)  # type: ignore[operator]


@pytest.mark.slow
@settings(
    max_examples=80,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(
    args=st.lists(
        st.sampled_from(
            [
                "plan",
                "check",
                "demo",
                "--out",
                "--factor",
                "nan",
                "-1",
                "1e308",
                "--force",
                "x.toml",
                str(EXAMPLE),
                "--interpolation",
                "bogus",
                "--no-waypoints",
                "",
            ]
        ),
        max_size=5,
    )
)
def test_cli_fuzz(
    args: list[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    if "demo" in args or ("plan" in args and "--out" not in args):
        return  # those write or print a lot and are covered elsewhere
    monkeypatch.chdir(tmp_path)
    COUNTS["cli"] += 1
    try:
        code = main(args)
    except SystemExit as exc:  # argparse usage errors
        code = int(exc.code or 0)
    assert code in (0, 1, 2)
    err = capsys.readouterr().err
    assert "Traceback" not in err


def test_huge_and_nan_numbers_in_scenarios() -> None:
    for value in (math.nan, math.inf, 1e308, -1e308):
        doc = copy.deepcopy(SCENARIO)
        doc["target"]["object_in_camera_desired"]["translation_m"][2] = value
        with pytest.raises(VisWayError):
            parse_scenario(doc)


def teardown_module() -> None:
    print("\nfuzz cases run:", COUNTS)
