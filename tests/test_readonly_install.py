"""A read-only installation with no writable home (issue 19): ``import visway`` and the commands.

The package is copied to a folder made read-only, and Python runs it from there
(``PYTHONPATH``) with ``HOME`` pointing at a missing folder inside a read-only one, so
neither ``visway/__pycache__`` nor ``~/.cache`` can be written. Root ignores permission
bits, so under root the subprocess runs without the capabilities that let it
(``setpriv --bounding-set -dac_override,...``), or as ``nobody``; each way is first shown
to be refused a write into the read-only copy, and the tests skip only when none is.
"""

from __future__ import annotations

import os
import shutil
import stat
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

_PROBE = """
import sys
import numba  # the interpreter and its packages are usable from this account
try:
    open(sys.argv[1] + "/probe", "w").close()
except PermissionError:
    print("denied")
else:
    print("wrote")
"""


@dataclass(frozen=True)
class Sandbox:
    """The read-only copy and the folders around it."""

    site: Path  # holds the read-only ``visway`` package (PYTHONPATH)
    home: Path  # HOME: missing, inside a read-only folder
    tmp: Path  # TMPDIR: writable by anyone (sticky), as /tmp
    work: Path  # the current folder of the commands: writable
    prefix: tuple[str, ...]  # runs a command without the right to ignore permission bits

    def env(self, **extra: str) -> dict[str, str]:
        env = {
            k: v
            for k, v in os.environ.items()
            if not k.startswith(("NUMBA_", "XDG_", "MPL")) and k != "PYTHONPATH"
        }
        env.update(
            HOME=str(self.home), TMPDIR=str(self.tmp), PYTHONPATH=str(self.site), BROWSER="true"
        )
        env.update(extra)
        return env

    def run(
        self, *args: str, timeout: float = 120, **extra: str
    ) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [*self.prefix, sys.executable, *args],
            capture_output=True,
            text=True,
            env=self.env(**extra),
            cwd=self.work,
            timeout=timeout,
        )


def _read_only(top: Path) -> None:
    for path in [top, *top.rglob("*")]:
        mode = stat.S_IMODE(path.lstat().st_mode)
        path.chmod(mode & ~0o222)


def _writable_again(top: Path) -> None:
    for path in [top, *top.rglob("*")]:
        if not path.is_symlink():
            path.chmod(stat.S_IMODE(path.stat().st_mode) | 0o200)


def _prefixes() -> list[tuple[str, ...]]:
    if os.geteuid() != 0:
        return [()]  # an ordinary user obeys permission bits
    setpriv = shutil.which("setpriv")
    if setpriv is None:
        return []
    return [
        (setpriv, "--bounding-set=-dac_override,-dac_read_search,-fowner", "--"),
        (setpriv, "--reuid=65534", "--regid=65534", "--clear-groups", "--"),  # nobody
    ]


def _unprivileged(read_only: Path) -> tuple[str, ...] | None:
    """The first prefix under which Python runs but cannot write into ``read_only``."""
    for prefix in _prefixes():
        done = subprocess.run(
            [*prefix, sys.executable, "-c", _PROBE, str(read_only)],
            capture_output=True,
            text=True,
            timeout=60,
        )
        (read_only / "probe").unlink(missing_ok=True)
        if done.returncode == 0 and done.stdout.strip() == "denied":
            return prefix
    return None


@pytest.fixture(scope="module")
def sandbox() -> Iterator[Sandbox]:
    base = Path(tempfile.mkdtemp(prefix="visway-readonly-"))
    try:
        base.chmod(0o755)  # traversable by nobody
        site = base / "site"
        # the installed package: symlinks followed (as in a wheel), no compiled files
        shutil.copytree(
            ROOT / "visway", site / "visway", ignore=shutil.ignore_patterns("__pycache__")
        )
        (base / "home").mkdir()
        tmp, work = base / "tmp", base / "work"
        for folder, mode in ((tmp, 0o1777), (work, 0o777)):
            folder.mkdir()
            folder.chmod(mode)
        _read_only(site)
        _read_only(base / "home")
        prefix = _unprivileged(site / "visway")
        if prefix is None:
            pytest.skip("no way to run Python here without the right to write a read-only folder")
        yield Sandbox(site, base / "home" / "nowhere", tmp, work, prefix)
    finally:
        _writable_again(base)
        shutil.rmtree(base)


def _uid(box: Sandbox) -> str:
    done = box.run("-c", "import os; print(os.getuid())")
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


CHOICE = (
    "import visway, visway._numba_cache as c; from numba.core import config; "
    "print(visway.__file__); print(c.CHOICE.source, c.CHOICE.directory, config.CACHE_DIR)"
)


def test_the_sandbox_really_is_read_only(sandbox: Sandbox) -> None:
    done = sandbox.run("-c", _PROBE, str(sandbox.site / "visway"))
    assert done.stdout.strip() == "denied", done.stderr
    done = sandbox.run("-c", _PROBE, str(sandbox.home.parent))
    assert done.stdout.strip() == "denied", done.stderr


def test_import_from_a_read_only_package_caches_in_a_private_temporary_folder(
    sandbox: Sandbox,
) -> None:
    done = sandbox.run("-c", CHOICE)
    assert done.returncode == 0, done.stderr
    path, choice = done.stdout.splitlines()
    assert Path(path) == sandbox.site / "visway" / "__init__.py"  # the copy, not the checkout
    folder = sandbox.tmp / f"visway-numba-{_uid(sandbox)}"
    assert choice == f"temp {folder} {folder}"
    assert stat.S_IMODE(folder.stat().st_mode) & 0o077 == 0
    assert done.stderr == ""
    # numba imported before visway reads the chosen folder as well
    done = sandbox.run("-c", "import numba; " + CHOICE)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[1] == f"temp {folder} {folder}"


def test_a_writable_xdg_cache_or_numba_cache_dir_is_used(sandbox: Sandbox) -> None:
    xdg = sandbox.work / "xdg"
    done = sandbox.run("-c", CHOICE, XDG_CACHE_HOME=str(xdg))
    assert done.returncode == 0, done.stderr
    folder = xdg / "visway" / "numba"
    assert done.stdout.splitlines()[1] == f"user {folder} {folder}"
    mine = sandbox.work / "mine"
    done = sandbox.run("-c", CHOICE, NUMBA_CACHE_DIR=str(mine), XDG_CACHE_HOME=str(xdg))
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[1] == f"env {mine} {mine}"


def test_nowhere_to_write_compiles_without_a_cache_and_says_so_once(sandbox: Sandbox) -> None:
    code = (
        "import sys, tempfile; tempfile.tempdir = sys.argv[1]; "  # no temporary folder either
        "import numpy as np; import visway, visway._numba_cache as c; "
        "from visway._kernels import transform_is_clean; "
        "print(c.CHOICE.source, c.CACHE, transform_is_clean(np.eye(4), 1e-9))"
    )
    done = sandbox.run("-c", code, str(sandbox.home.parent))
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "none False True"
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("visway: no writable folder for Numba's cache")


@pytest.mark.slow
def test_every_command_runs_from_a_read_only_installation(sandbox: Sandbox) -> None:
    out = sandbox.work / "out"
    plan = out / "paper_experiment_1" / "plan.json"
    commands = [
        ("-m", "visway", "demo", "--out", str(out)),
        ("-m", "visway", "check", str(plan)),
        ("-m", "visway", "preview", str(plan), "--static", str(sandbox.work / "p.html")),
        ("-m", "visway", "plan", "paper_experiment_2", "--out", str(sandbox.work / "e2")),
    ]
    outputs = []
    for argv in commands:
        done = sandbox.run(*argv, timeout=600)
        assert done.returncode == 0, f"{argv}\n{done.stdout}\n{done.stderr}"
        assert "Traceback" not in done.stderr and "RuntimeError" not in done.stderr
        outputs.append(done.stdout)
    assert outputs[1].rstrip().endswith("PASS")
    assert (sandbox.work / "p.html").stat().st_size > 100_000
    assert (sandbox.work / "e2" / "plan.json").is_file()
    cache = sandbox.tmp / f"visway-numba-{_uid(sandbox)}"
    assert list(cache.rglob("*.nbi")), "the kernels were not cached in the temporary folder"
    assert not list(sandbox.site.rglob("__pycache__"))
