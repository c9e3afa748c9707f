"""Output places checked before any work: a command learns in a second that it cannot write.

A folder place (``--out``, ``--figures``) must be an existing folder, or creatable: its
nearest existing ancestor is a folder. A file place (``--static``) must not be a folder,
and its folder must be such a place. Writability is probed by creating and deleting a
temporary file in the folder (or in the nearest existing ancestor): permission bits say
nothing to root, a read-only file system or a full quota. Nothing is created here; the
writers create the folders when they write.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from visway.errors import OutputPlaceError

__all__ = ["check_output_dir", "check_output_file"]


def _probe(folder: Path) -> str | None:
    """Why no file can be created in the existing ``folder``, or None (probed, not guessed)."""
    try:
        fd, name = tempfile.mkstemp(prefix=".visway-probe-", dir=folder)
    except OSError as exc:
        return exc.strerror or str(exc)
    os.close(fd)
    os.unlink(name)
    return None


def _folder_problem(folder: Path) -> str | None:
    """Why files cannot be written in ``folder`` (to be created if missing), or None."""
    if folder.exists():
        if not folder.is_dir():
            return "is an existing file, not a folder"
        reason = _probe(folder)
        return None if reason is None else f"is not writable ({reason})"
    if folder.is_symlink():
        return "is a broken symbolic link"
    ancestor = folder.parent
    while not os.path.lexists(ancestor) and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        return f"cannot be created: {ancestor} is not a folder"
    reason = _probe(ancestor)
    return None if reason is None else f"cannot be created: {ancestor} is not writable ({reason})"


def check_output_dir(path: str | Path, option: str) -> Path:
    """A folder the command will write into: existing and writable, or creatable.

    Args:
        path: The folder.
        option: The option that named it (``"--out"``), for the message.

    Returns:
        The path.

    Raises:
        OutputPlaceError: It is a file (or a broken link), sits under a file, or it (or
            its nearest existing ancestor) cannot be written.
    """
    place = Path(path)
    _refuse(option, place, _folder_problem(place), "a writable folder, or one that can be created")
    return place


def _refuse(option: str, place: Path, problem: str | None, expected: str) -> None:
    if problem is not None:
        raise OutputPlaceError(
            f"{option} {place}: {problem}", path=str(place), received=str(place), expected=expected
        )


def check_output_file(path: str | Path, option: str) -> Path:
    """A file the command will write (or overwrite): not a folder, in a writable place.

    Args:
        path: The file.
        option: The option that named it (``"--static"``), for the message.

    Returns:
        The path.

    Raises:
        OutputPlaceError: It is a folder, or its folder cannot be created or written.
    """
    place = Path(path)
    problem = "is a folder, not a file" if place.is_dir() else None
    if problem is None:
        folder_problem = _folder_problem(place.parent)
        if folder_problem is not None:
            problem = f"its folder {place.parent} {folder_problem}"
    _refuse(option, place, problem, "a file in a writable folder")
    return place
