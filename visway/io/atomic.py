"""Writing a file whole or not at all, with the permissions any other tool would give it.

Every file visway writes (``plan.json``, the figures, the static preview page, point CSVs)
goes through :func:`write_atomic`: the content goes to a temporary file beside the
destination, is flushed to disk, and the temporary file is renamed over the destination, so
a reader never sees half a file and an interrupted write leaves the old file as it was.

The temporary file is created with mode ``0o666`` and the process umask applied by the
operating system (as ``open(path, "w")`` does), not with :func:`tempfile.mkstemp`'s private
``0o600``: a plan written under the usual umask ``022`` can be read by another user, a
controller service or a web server.
"""

from __future__ import annotations

import os
import secrets
from pathlib import Path

__all__ = ["write_atomic"]

#: Mode a new file is created with before the umask is applied (as ``open(path, "w")``).
_FILE_MODE = 0o666
_FLAGS = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
_FLAGS |= getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_BINARY", 0)
_ATTEMPTS = 100


def _create_temporary(dest: Path) -> tuple[int, Path]:
    """Create a new empty file beside ``dest``; its descriptor and path."""
    for _ in range(_ATTEMPTS):
        tmp = dest.with_name(f".{dest.name}.{secrets.token_hex(6)}.tmp")
        try:
            return os.open(tmp, _FLAGS, _FILE_MODE), tmp
        except FileExistsError:
            continue
    raise FileExistsError(f"no free temporary name beside {dest} after {_ATTEMPTS} attempts")


def write_atomic(path: str | Path, data: str | bytes, *, encoding: str = "utf-8") -> Path:
    """Write ``data`` to ``path`` atomically (temporary file beside it, then a rename).

    Parent folders are created (mode ``0o777`` minus the umask). The file gets mode
    ``0o666`` minus the umask, whatever the mode of a file it replaces.

    Args:
        path: Destination file (replaced if it exists).
        data: The whole content; text is encoded with ``encoding``.
        encoding: Encoding of text ``data``.

    Returns:
        The path written.

    Raises:
        OSError: The folder cannot be created or written; the destination is then unchanged
            and no temporary file is left.
    """
    dest = Path(path)
    payload = data.encode(encoding) if isinstance(data, str) else bytes(data)
    dest.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = _create_temporary(dest)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(payload)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, dest)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return dest
