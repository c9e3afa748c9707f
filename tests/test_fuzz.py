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

import visway.cli.plan
import visway.cli.preview
from visway._files import MAX_NESTING
from visway.cli.main import main
from visway.errors import (
    InputFileError,
    NestingTooDeepError,
    NoVisiblePlanError,
    PlanFileError,
    VisWayError,
)
from visway.io.plan_file import load_plan_file, write_plan
from visway.io.scenario import load_scenario, parse_scenario
from visway.planning.planner import PlannerOptions, plan

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "side_view.toml"
SCENARIO = tomllib.loads(EXAMPLE.read_text())
COUNTS = {
    "scenario": 0,
    "plan": 0,
    "cli": 0,
    "truncated": 0,
    "encoding": 0,
    "nesting": 0,
    "places_options": 0,
}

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


#: Ways a text file reaches visway in the wrong encoding, or not as text at all.
CODECS = ("utf-8", "utf-8-sig", "utf-16", "utf-16-le", "utf-32", "latin-1", "cp1252")


@pytest.mark.slow
@settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(
    kind=st.sampled_from(["scenario", "plan"]),
    codec=st.sampled_from(CODECS),
    where=st.floats(0.0, 1.0),
    extra=st.text(min_size=0, max_size=3),
    junk=st.binary(max_size=4),
)
def test_encoding_fuzz(
    plan_text: str, tmp_path: Path, kind: str, codec: str, where: float, extra: str, junk: bytes
) -> None:
    """Any text in any encoding, with stray bytes: a VisWayError, InputFileError if not UTF-8."""
    text = EXAMPLE.read_text() if kind == "scenario" else plan_text
    cut = int(len(text) * where)
    text = text[:cut] + extra + text[cut:]
    data = text.encode(codec, errors="replace")
    cut = int(len(data) * where)
    data = data[:cut] + junk + data[cut:]
    path = tmp_path / ("fuzz.toml" if kind == "scenario" else "fuzz.json")
    path.write_bytes(data)
    COUNTS["encoding"] += 1
    loader = load_scenario if kind == "scenario" else load_plan_file
    try:
        data.removeprefix(b"\xef\xbb\xbf").decode("utf-8")
        text_ok = b"\0" not in data and not data.startswith((b"\xff\xfe", b"\xfe\xff"))
    except UnicodeDecodeError:
        text_ok = False
    try:
        loader(path)  # type: ignore[operator]
    except VisWayError as exc:
        assert text_ok or isinstance(exc, InputFileError), exc
        return
    assert text_ok


_OPENERS = {"toml": ("x = ", ["[", "{a = "], "1"), "json": ("", ["[", '{"k": '], "1")}


@pytest.mark.slow
@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    syntax=st.sampled_from(["toml", "json"]),
    depth=st.integers(1, 5000),
    pattern=st.lists(st.integers(0, 1), min_size=1, max_size=7),
    dotted=st.integers(0, 3000),
)
def test_nesting_fuzz(
    tmp_path_factory: pytest.TempPathFactory,
    syntax: str,
    depth: int,
    pattern: list[int],
    dotted: int,
) -> None:
    """Nesting of any depth and mixture: refused over the limit, never a RecursionError."""
    head, openers, leaf = _OPENERS[syntax]
    opens = [openers[pattern[i % len(pattern)]] for i in range(depth)]
    closes = "".join("]" if o == "[" else "}" for o in reversed(opens))
    body = head + "".join(opens) + leaf + closes
    if syntax == "toml":
        body = ".".join(["k"] * (dotted + 1)) + " = 1\n" + body + "\n" + EXAMPLE.read_text()
    path = tmp_path_factory.mktemp("nest") / f"deep.{syntax}"
    path.write_text(body)
    COUNTS["nesting"] += 1
    loader = load_scenario if syntax == "toml" else load_plan_file
    too_deep = max(depth, dotted if syntax == "toml" else 0) > MAX_NESTING
    try:
        loader(path)  # type: ignore[operator]
    except NestingTooDeepError:
        assert too_deep
    except VisWayError:
        assert not too_deep


def _no_work(*args: Any, **kwargs: Any) -> Any:
    raise NoVisiblePlanError("stub: no planning in this fuzz test", reason="stub")


@pytest.mark.slow
@settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(data=st.data())
def test_places_and_options_fuzz(
    plan_text: str,
    tmp_path_factory: pytest.TempPathFactory,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    data: st.DataObject,
) -> None:
    """Output places and numeric options in any combination: one line, nothing written.

    The work itself (planning, serving, writing the page) is stubbed out: what is fuzzed is
    everything before it.
    """
    tmp = tmp_path_factory.mktemp("places")
    plan_file = tmp / "plan.json"
    plan_file.write_text(plan_text)
    afile = tmp / "afile.txt"
    afile.write_text("x")
    monkeypatch.setattr(visway.cli.plan, "plan", _no_work)
    monkeypatch.setattr(visway.cli.preview, "_serve", lambda *a, **k: 0)
    monkeypatch.setattr(visway.cli.preview, "write_static_preview", lambda d, p, **k: Path(p))
    monkeypatch.setattr(visway.cli.preview, "save_figures", lambda d, p, **k: {})
    place = st.sampled_from(
        [str(afile), str(afile / "sub"), str(tmp), str(tmp / "new" / "x.html"), str(plan_file)]
    )
    number = st.sampled_from(["nan", "-1", "0", "inf", "1e309", "70000", "0.5", "2", "x"])
    command = data.draw(st.sampled_from(["plan", "demo", "check", "preview"]))
    positional = {
        "plan": [str(EXAMPLE)],
        "demo": [],
        "check": [str(plan_file)],
        "preview": [str(plan_file), "--no-browser"],
    }
    argv = [command, *positional[command]]
    options = {
        "plan": ["--out", "--force"],
        "demo": ["--out"],
        "check": ["--factor", "--tolerance"],
        "preview": ["--static", "--figures", "--port", "--duration"],
    }[command]
    for option in data.draw(st.lists(st.sampled_from(options), max_size=3, unique=True)):
        if option == "--force":
            argv.append(option)
        else:
            argv += [
                option,
                data.draw(place if option in ("--out", "--static", "--figures") else number),
            ]
    before = set(tmp.rglob("*"))
    monkeypatch.chdir(tmp)
    COUNTS["places_options"] += 1
    try:
        code = main(argv)
    except SystemExit as exc:
        code = int(exc.code or 0)
    err = capsys.readouterr().err
    assert code in (0, 1, 2), err
    assert "Traceback" not in err
    if code == 2:
        assert len(err.splitlines()) == 1, err
    assert set(tmp.rglob("*")) == before  # nothing written, whatever happened


def test_huge_and_nan_numbers_in_scenarios() -> None:
    for value in (math.nan, math.inf, 1e308, -1e308):
        doc = copy.deepcopy(SCENARIO)
        doc["target"]["object_in_camera_desired"]["translation_m"][2] = value
        with pytest.raises(VisWayError):
            parse_scenario(doc)


def teardown_module() -> None:
    print("\nfuzz cases run:", COUNTS)
