"""The choice of Numba's cache folder (visway._numba_cache), with the writability probe injected.

The subprocess runs from a read-only copy of the package are in
tests/test_readonly_install.py.
"""

from __future__ import annotations

import ast
import io
import os
import stat
from collections.abc import Callable
from pathlib import Path

import pytest

from visway import _numba_cache
from visway._numba_cache import (
    CacheChoice,
    choose_cache_dir,
    configure,
    user_cache_dir,
    writable,
)


def probe_except(*unwritable: Path) -> Callable[[Path], bool]:
    """A probe that says no for the given folders (and below them), else really tries."""

    def probe(folder: Path) -> bool:
        if any(folder == u or u in folder.parents for u in unwritable):
            return False
        return writable(folder)

    return probe


@pytest.fixture()
def package(tmp_path: Path) -> Path:
    folder = tmp_path / "site" / "visway"
    folder.mkdir(parents=True)
    return folder


def test_the_import_made_a_choice_the_kernels_use() -> None:
    assert isinstance(_numba_cache.CHOICE, CacheChoice)
    assert (_numba_cache.CHOICE.source != "none") == _numba_cache.CACHE
    assert Path(_numba_cache.__file__).parent == _numba_cache.PACKAGE_DIR


def test_numba_cache_dir_is_honoured_without_probing(package: Path) -> None:
    def no_probe(folder: Path) -> bool:
        raise AssertionError(f"probed {folder}")

    env = {"NUMBA_CACHE_DIR": "/somewhere/else", "HOME": "/home/x"}
    choice = choose_cache_dir(env, package_dir=package, probe=no_probe)
    assert choice == CacheChoice("env", Path("/somewhere/else"))


def test_a_writable_package_folder_keeps_numbas_default(package: Path, tmp_path: Path) -> None:
    env = {"HOME": str(tmp_path / "home")}
    choice = choose_cache_dir(env, package_dir=package, temp_root=tmp_path)
    assert choice == CacheChoice("package", package / "__pycache__")
    assert (package / "__pycache__").is_dir()  # the probe wrote there, as Numba would
    assert not (tmp_path / "home").exists()


def test_a_read_only_package_uses_the_xdg_cache_then_home(package: Path, tmp_path: Path) -> None:
    probe = probe_except(package)
    xdg = tmp_path / "xdg"
    home = tmp_path / "home"
    env = {"XDG_CACHE_HOME": str(xdg), "HOME": str(home)}
    choice = choose_cache_dir(env, package_dir=package, temp_root=tmp_path, probe=probe)
    assert choice == CacheChoice("user", xdg / "visway" / "numba")
    assert choice.directory is not None and choice.directory.is_dir()
    # no XDG_CACHE_HOME (or a relative one, which the XDG spec says to ignore): ~/.cache
    for env in ({"HOME": str(home)}, {"HOME": str(home), "XDG_CACHE_HOME": "rel/cache"}):
        choice = choose_cache_dir(env, package_dir=package, temp_root=tmp_path, probe=probe)
        assert choice == CacheChoice("user", home / ".cache" / "visway" / "numba")


def test_no_writable_home_uses_a_private_temporary_folder(package: Path, tmp_path: Path) -> None:
    home = tmp_path / "home"
    probe = probe_except(package, home)
    env = {"HOME": str(home)}
    choice = choose_cache_dir(env, package_dir=package, temp_root=tmp_path, probe=probe)
    folder = tmp_path / f"visway-numba-{os.getuid()}"
    assert choice == CacheChoice("temp", folder)
    assert stat.S_IMODE(folder.stat().st_mode) & 0o077 == 0
    # a relative or missing HOME has no per-user folder at all
    assert user_cache_dir({"HOME": "nowhere"}) is None and user_cache_dir({}) is None
    assert choose_cache_dir({}, package_dir=package, temp_root=tmp_path, probe=probe) == choice


def test_a_temporary_folder_others_can_write_is_refused(package: Path, tmp_path: Path) -> None:
    probe = probe_except(package)
    folder = tmp_path / f"visway-numba-{os.getuid()}"
    folder.mkdir()
    folder.chmod(0o777)  # made by someone else's umask or planted: Numba would load from it
    choice = choose_cache_dir({}, package_dir=package, temp_root=tmp_path, probe=probe)
    assert choice == CacheChoice("none", None)
    folder.rmdir()
    folder.symlink_to(tmp_path / "elsewhere")
    (tmp_path / "elsewhere").mkdir(mode=0o700)
    choice = choose_cache_dir({}, package_dir=package, temp_root=tmp_path, probe=probe)
    assert choice.source == "none"


@pytest.mark.skipif(os.geteuid() != 0, reason="needs root to give the folder to another user")
def test_a_temporary_folder_of_another_user_is_refused(package: Path, tmp_path: Path) -> None:
    folder = tmp_path / f"visway-numba-{os.getuid()}"
    folder.mkdir(mode=0o700)
    os.chown(folder, 65534, 65534)
    probe = probe_except(package)  # really tries the temporary folder (root could write it)
    choice = choose_cache_dir({}, package_dir=package, temp_root=tmp_path, probe=probe)
    assert choice == CacheChoice("none", None)


def test_nothing_writable_disables_the_cache_with_one_line(package: Path, tmp_path: Path) -> None:
    env: dict[str, str] = {"HOME": str(tmp_path / "home")}
    err = io.StringIO()
    probe = probe_except(tmp_path)
    choice = configure(env, stderr=err, package_dir=package, temp_root=tmp_path, probe=probe)
    assert choice == CacheChoice("none", None)
    assert "NUMBA_CACHE_DIR" not in env
    lines = err.getvalue().splitlines()
    assert len(lines) == 1 and "Numba's cache" in lines[0] and "NUMBA_CACHE_DIR" in lines[0]


def test_configure_sets_the_variable_only_where_it_chose_a_folder(
    package: Path, tmp_path: Path
) -> None:
    err = io.StringIO()
    env = {"HOME": str(tmp_path / "home")}
    choice = configure(env, stderr=err, package_dir=package, probe=probe_except(package))
    assert choice.source == "user" and env["NUMBA_CACHE_DIR"] == str(choice.directory)
    env = {"HOME": str(tmp_path / "home")}
    assert configure(env, stderr=err, package_dir=package).source == "package"
    assert "NUMBA_CACHE_DIR" not in env
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "mine")}
    assert configure(env, stderr=err, package_dir=package).source == "env"
    assert env == {"NUMBA_CACHE_DIR": str(tmp_path / "mine")}
    assert err.getvalue() == ""


def test_numba_imported_first_reads_the_chosen_folder(
    package: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from numba.core import config

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    try:
        choice = configure(package_dir=package, probe=probe_except(package))
        assert choice.source == "user"
        assert str(choice.directory) == config.CACHE_DIR
    finally:
        monkeypatch.undo()
        config.reload_config()
    assert os.environ.get("NUMBA_CACHE_DIR", "") == config.CACHE_DIR


def test_the_probe_writes_for_real(tmp_path: Path) -> None:
    assert writable(tmp_path / "a" / "b") and (tmp_path / "a" / "b").is_dir()
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert not writable(blocker)  # a file, not a folder
    assert not writable(blocker / "below")  # a folder cannot be made under a file


def test_every_kernel_caches_only_where_a_folder_was_chosen() -> None:
    """``cache=True`` in ``_kernels.py`` would bring the RuntimeError back without a folder."""
    source = Path(_numba_cache.__file__).with_name("_kernels.py").read_text(encoding="utf-8")
    decorators = [
        d
        for node in ast.walk(ast.parse(source))
        if isinstance(node, ast.FunctionDef)
        for d in node.decorator_list
        if isinstance(d, ast.Call) and getattr(d.func, "id", "") == "njit"
    ]
    assert len(decorators) >= 30
    bad = [
        d.lineno
        for d in decorators
        if not any(
            k.arg == "cache" and isinstance(k.value, ast.Name) and k.value.id == "CACHE"
            for k in d.keywords
        )
    ]
    assert not bad, f"_kernels.py lines {bad}: use @njit(cache=CACHE, ...)"
