"""Where Numba keeps the compiled kernels: a writable folder, chosen before they are compiled.

The kernels in :mod:`visway._kernels` are compiled with ``cache=True``: Numba writes the
machine code next to the module, in ``visway/__pycache__``, and when that is not writable
it falls back to ``~/.cache/numba``; with neither (a read-only installation in a system or
container image, and no writable home) ``import visway`` raised Numba's ``RuntimeError``
("no locator available"). :mod:`visway._kernels` imports this module first; at import it
picks, in this order:

1. ``NUMBA_CACHE_DIR`` when it is set: the user's choice, left alone;
2. the package folder (``visway/__pycache__``) when files can be created there: Numba's own
   default, nothing is changed;
3. ``$XDG_CACHE_HOME/visway/numba``, else ``~/.cache/visway/numba``, when writable;
4. ``<temporary folder>/visway-numba-<uid>``, a private folder (mode ``0700``, owned by this
   user; a folder someone else made or can write is refused, as Numba loads what is in it);
5. no cache: the kernels compile on every run, and one line on stderr says so.

For 3 and 4 ``os.environ["NUMBA_CACHE_DIR"]`` is set (child processes inherit it), and
Numba's configuration is reloaded when numba was imported before visway. Writability is
probed by creating a file, as Numba does (root ignores permission bits, a read-only mount
it does not); :func:`choose_cache_dir` takes the probe, the environment and the folders as
arguments for the tests.
"""

from __future__ import annotations

import os
import stat
import sys
import tempfile
from collections.abc import Callable, Mapping, MutableMapping
from pathlib import Path
from typing import Final, Literal, NamedTuple, TextIO

__all__ = [
    "CACHE",
    "CHOICE",
    "ENV_VAR",
    "CacheChoice",
    "choose_cache_dir",
    "configure",
    "user_cache_dir",
    "writable",
]

#: Numba's environment variable for its cache folder.
ENV_VAR = "NUMBA_CACHE_DIR"

#: The folder of ``_kernels.py``: Numba's in-tree cache is its ``__pycache__``.
PACKAGE_DIR = Path(__file__).parent

Source = Literal["env", "package", "user", "temp", "none"]


class CacheChoice(NamedTuple):
    """Where the kernels' cache goes.

    Attributes:
        source: ``"env"`` (``NUMBA_CACHE_DIR`` as set by the user), ``"package"``
            (``visway/__pycache__``), ``"user"`` (the per-user cache folder), ``"temp"``
            (the private temporary folder) or ``"none"`` (no cache).
        directory: The folder, or None for ``"none"``.
    """

    source: Source
    directory: Path | None


def writable(folder: Path) -> bool:
    """Whether a file can be created in ``folder`` (made, with its parents, if missing)."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError:
        return False
    return True


def user_cache_dir(environ: Mapping[str, str]) -> Path | None:
    """``$XDG_CACHE_HOME/visway/numba``, else ``$HOME/.cache/visway/numba``; None without a home."""
    xdg = environ.get("XDG_CACHE_HOME", "")
    if os.path.isabs(xdg):  # a relative XDG_CACHE_HOME is invalid and ignored (XDG spec)
        return Path(xdg) / "visway" / "numba"
    home = environ.get("HOME", "")
    if not os.path.isabs(home):
        return None
    return Path(home) / ".cache" / "visway" / "numba"


def _user_id() -> str:
    getuid = getattr(os, "getuid", None)
    if getuid is not None:
        return str(getuid())
    import getpass

    return getpass.getuser()


def _private_temp(root: Path, probe: Callable[[Path], bool]) -> Path | None:
    """``root/visway-numba-<uid>`` if it is (or can be made) this user's private folder."""
    folder = root / f"visway-numba-{_user_id()}"
    try:
        folder.mkdir(mode=0o700, exist_ok=True)
        info = folder.lstat()
    except OSError:
        return None
    getuid = getattr(os, "getuid", None)
    if (
        not stat.S_ISDIR(info.st_mode)
        or info.st_mode & (stat.S_IWGRP | stat.S_IWOTH)
        or (getuid is not None and info.st_uid != getuid())
    ):
        return None  # a link, or a folder another user made or can write: never load from it
    return folder if probe(folder) else None


def choose_cache_dir(
    environ: Mapping[str, str],
    *,
    package_dir: Path = PACKAGE_DIR,
    temp_root: Path | None = None,
    probe: Callable[[Path], bool] = writable,
) -> CacheChoice:
    """The cache folder for the kernels (see the module text for the order).

    Args:
        environ: The environment (``NUMBA_CACHE_DIR``, ``XDG_CACHE_HOME``, ``HOME``).
        package_dir: The folder of ``_kernels.py``.
        temp_root: The temporary folder; default :func:`tempfile.gettempdir`.
        probe: Whether a folder is writable (creating it); default :func:`writable`.

    Returns:
        The choice; nothing is changed.
    """
    if environ.get(ENV_VAR):
        return CacheChoice("env", Path(environ[ENV_VAR]))
    in_tree = package_dir / "__pycache__"
    if probe(in_tree):
        return CacheChoice("package", in_tree)
    user = user_cache_dir(environ)
    if user is not None and probe(user):
        return CacheChoice("user", user)
    try:
        root = temp_root if temp_root is not None else Path(tempfile.gettempdir())
    except OSError:  # no usable temporary folder at all
        root = None
    temp = None if root is None else _private_temp(root, probe)
    if temp is not None:
        return CacheChoice("temp", temp)
    return CacheChoice("none", None)


def configure(
    environ: MutableMapping[str, str] | None = None,
    *,
    stderr: TextIO | None = None,
    package_dir: Path = PACKAGE_DIR,
    temp_root: Path | None = None,
    probe: Callable[[Path], bool] = writable,
) -> CacheChoice:
    """Choose the cache folder and tell Numba (sets ``NUMBA_CACHE_DIR`` for ``user``/``temp``).

    Args:
        environ: The environment to read and set; default ``os.environ``.
        stderr: Where the one-line notice goes when there is no cache; default ``sys.stderr``.
        package_dir: As for :func:`choose_cache_dir`.
        temp_root: As for :func:`choose_cache_dir`.
        probe: As for :func:`choose_cache_dir`.

    Returns:
        The choice.
    """
    env = os.environ if environ is None else environ
    choice = choose_cache_dir(env, package_dir=package_dir, temp_root=temp_root, probe=probe)
    if choice.source in ("user", "temp"):
        env[ENV_VAR] = str(choice.directory)
        config = sys.modules.get("numba.core.config")
        if config is not None and env is os.environ:
            config.reload_config()  # numba was imported first: it reads the variable again
    elif choice.source == "none":
        out = sys.stderr if stderr is None else stderr
        out.write(
            "visway: no writable folder for Numba's cache (package folder, "
            "$XDG_CACHE_HOME or ~/.cache, temporary folder); the kernels compile on every run "
            "(set NUMBA_CACHE_DIR to keep them)\n"
        )
    return choice


#: Where the kernels' cache goes in this process.
CHOICE: Final[CacheChoice] = configure()
#: Whether :mod:`visway._kernels` compiles with ``cache=True``.
CACHE: Final[bool] = CHOICE.source != "none"
