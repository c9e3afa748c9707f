"""The CLI's top level: OSError, unexpected exceptions, --debug, warnings, usage errors.

And the pieces behind the bad-input classes, tested on their own: the input-file helper
(decoding, nesting scan), the output-place probe and the plausibility thresholds.
"""

from __future__ import annotations

import errno
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest

import visway.cli.check
from visway._checks import integer_in_range
from visway._files import (
    MAX_NESTING,
    decode_text,
    document_depth,
    parse_json,
    parse_toml,
    scan_nesting,
)
from visway.cli.failures import EXIT_INTERNAL, os_error_message
from visway.cli.main import FACTOR_RANGE, TOLERANCE_RANGE_PX, main
from visway.cli.places import check_output_dir, check_output_file
from visway.errors import (
    FileEncodingError,
    InvalidInputError,
    NestingTooDeepError,
    NotTextFileError,
    OutputPlaceError,
    UnusualValueWarning,
)
from visway.io.plausibility import check_box_size, check_focal_length_mm
from visway.planning.motion_check import MotionCheckOptions
from visway.planning.verify import verify_motion


def _raise(exc: BaseException):  # type: ignore[no-untyped-def]
    def run(*args: object, **kwargs: object) -> int:
        raise exc

    return run


@pytest.mark.parametrize(
    ("exc", "text"),
    [
        (PermissionError(errno.EACCES, "Permission denied", "/data/plan.json"), "/data/plan.json"),
        (OSError(errno.ENOSPC, "No space left on device", "out/plan.json"), "No space left"),
        (OSError(errno.EXDEV, "Invalid cross-device link", "a.tmp", None, "b"), "a.tmp -> b"),
        (BrokenPipeError(errno.EPIPE, "Broken pipe"), "Broken pipe"),
        (MemoryError(), "out of memory"),
    ],
)
def test_os_errors_are_one_line_with_the_path(
    exc: BaseException,
    text: str,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.setattr(visway.cli.check, "run_check", _raise(exc))
    assert main(["check", "plan.json"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and text in err and "Traceback" not in err


def test_os_error_message_without_a_path() -> None:
    assert os_error_message(ConnectionResetError(errno.ECONNRESET, "reset")) == "reset"
    assert os_error_message(OSError("custom text")) == "custom text"


@pytest.mark.parametrize("debug", [False, True])
def test_unexpected_exceptions_go_to_a_file(
    debug: bool,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    monkeypatch.setattr(visway.cli.check, "run_check", _raise(ZeroDivisionError("oops\nmore")))
    argv = ["check", "plan.json", *(["--debug"] if debug else [])]
    assert main(argv) == EXIT_INTERNAL
    err = capsys.readouterr().err
    line = err.splitlines()[-1]
    assert "internal error: ZeroDivisionError: oops more" in line and "please report" in line
    (report,) = tmp_path.glob("visway-error-*.txt")
    assert str(report) in line
    assert "Traceback" in report.read_text() and "ZeroDivisionError" in report.read_text()
    assert ("Traceback" in err) is debug  # on the terminal only with --debug
    assert (len(err.splitlines()) == 1) is not debug


def test_debug_shows_the_traceback_of_bad_input(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    missing = str(tmp_path / "missing.json")
    assert main(["check", missing]) == 2
    assert "Traceback" not in capsys.readouterr().err
    assert main(["--debug", "check", missing]) == 2
    assert "Traceback" in capsys.readouterr().err
    monkeypatch.setenv("VISWAY_DEBUG", "1")
    assert main(["check", missing]) == 2
    err = capsys.readouterr().err
    assert "Traceback" in err and err.splitlines()[-1].startswith("visway: error: ")


def test_ctrl_c_is_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(visway.cli.check, "run_check", _raise(KeyboardInterrupt()))
    assert main(["check", "plan.json"]) == 130
    assert capsys.readouterr().err == "visway: interrupted\n"


def test_warnings_print_as_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def warn(*args: object, **kwargs: object) -> int:
        warnings.warn("camera.fps: unusual\nrate", UnusualValueWarning, stacklevel=1)
        warnings.warn("numpy said so", RuntimeWarning, stacklevel=1)
        return 0

    monkeypatch.setattr(visway.cli.check, "run_check", warn)
    assert main(["check", "plan.json"]) == 0
    assert capsys.readouterr().err.splitlines() == [
        "visway: warning: camera.fps: unusual rate",
        "visway: warning: RuntimeWarning: numpy said so",
    ]


@pytest.mark.parametrize(
    "argv", [[], ["bogus"], ["plan"], ["check", "p.json", "--factor"], ["plan", "x", "--nope"]]
)
def test_usage_errors_are_one_line(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("visway: error: ") and "--help" in err


def test_cli_ranges_are_the_library_ranges() -> None:
    """--factor and --tolerance refuse exactly what the library refuses."""
    low, high = TOLERANCE_RANGE_PX
    for ok in (low, high):
        MotionCheckOptions(tolerance_px=ok)
    for bad in (low * 0.99, high * 1.01):
        with pytest.raises(InvalidInputError):
            MotionCheckOptions(tolerance_px=bad)
    for bad in (FACTOR_RANGE[0] * 0.99, FACTOR_RANGE[1] * 1.01):
        with pytest.raises(InvalidInputError, match="verification factor"):
            verify_motion(None, None, None, None, None, bad)  # type: ignore[arg-type]


def test_integer_in_range() -> None:
    assert integer_in_range(np.int64(5), 1, 9, "n") == 5
    for bad in (0, 10, True, 5.0, "5"):
        with pytest.raises(InvalidInputError, match="n must be an integer from 1 to 9"):
            integer_in_range(bad, 1, 9, "n")


# ----------------------------------------------------------------- the file helper
def test_decoding_names_the_byte_and_the_line() -> None:
    data = "a = 1\nb = 'x'\n# 40\xb0\n".encode("latin-1")
    with pytest.raises(FileEncodingError) as info:
        decode_text(data, "f.toml", "scenario file")
    assert info.value.offset == data.index(b"\xb0") and info.value.path == "f.toml"
    assert "line 3" in str(info.value) and "'°' in Latin-1" in str(info.value)
    with pytest.raises(FileEncodingError) as info:
        decode_text(b"\xef\xbb\xbf" + data, "f.toml")
    assert info.value.offset == data.index(b"\xb0") + 3
    with pytest.raises(NotTextFileError) as nul:
        decode_text(b"ab\ncd\0", "f.bin")
    assert nul.value.offset == 5 and "line 2" in str(nul.value)
    assert decode_text(b"\xef\xbb\xbfname = 'x'", "f") == "name = 'x'"
    for codec in ("utf-16-le", "utf-16-be"):
        with pytest.raises(FileEncodingError, match="looks like UTF-16"):
            decode_text("name = 'caf\u00e9'\n".encode(codec), "f")
    with pytest.raises(NotTextFileError):  # alternating NULs, but no text between them
        decode_text(b"\x00\x01" * 100, "f")


@pytest.mark.parametrize(
    "text",
    [
        'x = "' + "[" * 200 + '"',
        "x = '''\n" + "{" * 200 + "\n'''",
        'x = """\n' + "[" * 200 + '\\"""\n"""',
        "# " + "[" * 200 + "\nz = 1.5",
        "x = [" + ", ".join(["1.5"] * 500) + "]",
        "[a.b.c]\nd.e = [[1, 2], [3, 4]]",
        '"quoted.key"."with.dots" = 1',
    ],
)
def test_what_is_not_nesting(text: str) -> None:
    parse_toml(text, "f.toml")


def test_the_nesting_limit_is_exact() -> None:
    for depth, ok in ((MAX_NESTING, True), (MAX_NESTING + 1, False)):
        for text, parse in (
            ("x = " + "[" * depth + "]" * depth, parse_toml),
            ("x = " + "{a = " * depth + "1" + "}" * depth, parse_toml),
            ("a" + ".a" * depth + " = 1", parse_toml),
            (
                "["
                + ".".join(["t"] * (depth // 2 + 1))
                + "]\nk"
                + ".k" * (depth - depth // 2 - 1)
                + " = 1",
                parse_toml,
            ),
            ("[" * depth + "]" * depth, parse_json),
        ):
            if ok:
                parse(text, "f")
            else:
                with pytest.raises(NestingTooDeepError):
                    parse(text, "f")
    assert document_depth({"a": [1, {"b": []}]}) == 4
    assert document_depth(5) == 0


def test_the_nesting_scan_names_the_line() -> None:
    with pytest.raises(NestingTooDeepError, match="line 3"):
        scan_nesting('a = 1\nb = "[[["\nc = ' + "[" * 100, "f.toml", "toml")


# ---------------------------------------------------------------- output places
def test_output_places_create_nothing(tmp_path: Path) -> None:
    before = set(tmp_path.rglob("*"))
    assert check_output_dir(tmp_path / "a" / "b", "--out") == tmp_path / "a" / "b"
    assert check_output_dir(tmp_path, "--out") == tmp_path
    assert check_output_file(tmp_path / "new" / "p.html", "--static").name == "p.html"
    assert set(tmp_path.rglob("*")) == before
    link = tmp_path / "dangling"
    link.symlink_to(tmp_path / "nowhere")
    with pytest.raises(OutputPlaceError, match="broken symbolic link"):
        check_output_dir(link, "--out")


# ---------------------------------------------------------------- plausibility
def test_plausible_but_unusual_values_warn() -> None:
    with pytest.warns(UnusualValueWarning, match="focal"):
        check_focal_length_mm(1.0, "camera.focal_length_mm")
    with pytest.warns(UnusualValueWarning, match="unusually large or small"):
        check_box_size([5.0, 0.2, 0.2], "size_m")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_focal_length_mm(8.0, "camera.focal_length_mm")
        check_box_size([0.2, 0.2, 0.2], "size_m")
