"""Input files as text, one way for every reader (private).

Every file visway reads (scenario TOML, plan JSON, image-point CSV, URDF) comes through
:func:`read_text_file`:

* its size is taken with ``stat`` before a byte is read and refused above the limit of its
  kind (:data:`MAX_FILE_BYTES`, :data:`MAX_TOML_BYTES`), so a sparse 20 GB file costs
  nothing; at most ``limit + 1`` bytes are ever read (a file that grows, a device);
* it must be UTF-8, with or without a byte-order mark: a UTF-16/32 mark, bytes that are
  not UTF-8 (Latin-1 ...) or NUL bytes (binary: "not a text file") raise a typed error
  naming the file, the byte offset and the line.

:func:`parse_toml` and :func:`parse_json` bound the nesting of a document at
:data:`MAX_NESTING` levels. Brackets (and, in TOML, the parts of a dotted key) are counted
by a scan over the text before it is parsed (strings and comments blanked out), so neither
parser recurses without bound nor builds a 100,000-part dotted key (quadratic in
``tomllib``); the parsed TOML document is then measured once more without recursion (dotted
keys under a ``[table.header]`` add up).
"""

from __future__ import annotations

import json
import re
import stat
import tomllib
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from visway.errors import (
    FileEncodingError,
    FileTooLargeError,
    NestingTooDeepError,
    NotTextFileError,
    UnreadableFileError,
)

__all__ = [
    "MAX_FILE_BYTES",
    "MAX_MESH_BYTES",
    "MAX_NESTING",
    "MAX_TOML_BYTES",
    "decode_text",
    "document_depth",
    "parse_json",
    "parse_toml",
    "read_bytes_file",
    "read_text_file",
    "scan_nesting",
]

#: Largest input file read [bytes]: 64 MiB (a plan file of 100,000 samples is about 13 MB).
MAX_FILE_BYTES = 64 * 1024 * 1024
#: Largest TOML file read [bytes]: 8 MiB; ``tomllib`` parses about 2 MB/s, and a scenario
#: file is a few kB.
MAX_TOML_BYTES = 8 * 1024 * 1024
#: Size limit of a mesh file (STL, OBJ, Collada) [bytes].
MAX_MESH_BYTES = 256 * 1024 * 1024
#: Deepest nesting of a TOML or JSON document (arrays, tables, dotted-key parts).
MAX_NESTING = 64

_UTF8_BOM = b"\xef\xbb\xbf"
#: Byte-order marks of the encodings refused by name (UTF-32 first: its LE mark starts
#: with UTF-16's).
_BOMS = (
    (b"\xff\xfe\x00\x00", "UTF-32"),
    (b"\x00\x00\xfe\xff", "UTF-32"),
    (b"\xff\xfe", "UTF-16"),
    (b"\xfe\xff", "UTF-16"),
)


def _size(count: int) -> str:
    for unit, scale in (("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if count >= scale:
            return f"{count / scale:.1f} {unit}"
    return f"{count} bytes"


def read_bytes_file(path: str | Path, what: str, *, max_bytes: int = MAX_FILE_BYTES) -> bytes:
    """The bytes of an input file (text or binary, e.g. a mesh), checked for size first.

    Args:
        path: The file.
        what: What it is, for messages (``"mesh file"``).
        max_bytes: Size limit [bytes]; the file's size is taken with ``stat`` first.

    Returns:
        The file's bytes.

    Raises:
        UnreadableFileError: The file cannot be opened or read (missing, a directory,
            permission, I/O error).
        FileTooLargeError: Larger than ``max_bytes``.
    """
    file = Path(path)
    source = str(path)
    try:
        info = file.stat()
        if stat.S_ISDIR(info.st_mode):
            raise IsADirectoryError(21, "Is a directory")
        if info.st_size > max_bytes:
            raise FileTooLargeError(
                f"the {what} is {_size(info.st_size)}, more than the {_size(max_bytes)} limit",
                path=source,
                received=info.st_size,
                expected=f"at most {max_bytes} bytes",
            )
        with file.open("rb") as handle:
            data = handle.read(max_bytes + 1)
    except OSError as exc:
        raise UnreadableFileError(
            f"cannot read the {what}: {exc.strerror or exc}",
            path=source,
            received=type(exc).__name__,
            expected=f"a readable {what}",
        ) from exc
    if len(data) > max_bytes:
        raise FileTooLargeError(
            f"the {what} holds more than the {_size(max_bytes)} limit",
            path=source,
            received=f"> {max_bytes} bytes",
            expected=f"at most {max_bytes} bytes",
        )
    return data


def read_text_file(path: str | Path, what: str, *, max_bytes: int = MAX_FILE_BYTES) -> str:
    """The text of an input file, checked for size and encoding before it is parsed.

    Args:
        path: The file.
        what: What it is, for messages (``"scenario file"``).
        max_bytes: Size limit [bytes]; the file's size is taken with ``stat`` first.

    Returns:
        The decoded text (a UTF-8 byte-order mark dropped).

    Raises:
        UnreadableFileError: The file cannot be opened or read (missing, a directory,
            permission, I/O error).
        FileTooLargeError: Larger than ``max_bytes``.
        FileEncodingError: A UTF-16/32 byte-order mark, or bytes that are not UTF-8.
        NotTextFileError: NUL bytes: a binary file.
    """
    return decode_text(read_bytes_file(path, what, max_bytes=max_bytes), str(path), what)


def _line(data: bytes, offset: int) -> int:
    return data.count(b"\n", 0, offset) + 1


#: Bytes of text in a single-byte encoding: tab, newlines, printable ASCII and Latin-1.
_TEXT_BYTES = bytes([9, 10, 13, *range(32, 127), *range(160, 256)])


def _looks_utf16(data: bytes) -> bool:
    """NULs in every other byte, text in the others: UTF-16 without a byte-order mark."""
    for zeros, chars in ((data[1::2], data[0::2]), (data[0::2], data[1::2])):
        if chars and zeros.count(0) > 0.5 * len(zeros):
            text = len(chars) - len(chars.translate(None, _TEXT_BYTES))
            if text > 0.8 * len(chars):
                return True
    return False


def decode_text(data: bytes, source: str, what: str = "file") -> str:
    """``data`` as UTF-8 text (byte-order mark optional), or a typed error naming the byte.

    Args:
        data: The file's bytes.
        source: The file, for messages.
        what: What it is, for messages.

    Raises:
        FileEncodingError: Another encoding's byte-order mark, or bytes that are not UTF-8.
        NotTextFileError: NUL bytes.
    """
    advice = f"save the {what} as UTF-8"
    for bom, name in _BOMS:
        if data.startswith(bom):
            raise FileEncodingError(
                f"the {what} is {name} text (byte-order mark at byte 0); {advice}",
                path=source,
                offset=0,
                received=name,
                expected="UTF-8 text",
            )
    nul = data.find(b"\0")
    if nul >= 0:
        if _looks_utf16(data):
            raise FileEncodingError(
                f"the {what} looks like UTF-16 text (NUL bytes between the characters, "
                f"the first at byte {nul}); {advice}",
                path=source,
                offset=nul,
                received="UTF-16",
                expected="UTF-8 text",
            )
        raise NotTextFileError(
            f"not a text file: NUL byte at byte {nul} (line {_line(data, nul)}); "
            f"a {what} is UTF-8 text",
            path=source,
            offset=nul,
            received="binary data",
            expected="UTF-8 text",
        )
    skip = len(_UTF8_BOM) if data.startswith(_UTF8_BOM) else 0
    try:
        return data[skip:].decode("utf-8")
    except UnicodeDecodeError as exc:
        offset = exc.start + skip
        byte = data[offset]
        latin = bytes([byte]).decode("cp1252", errors="replace")
        hint = f", '{latin}' in Latin-1/Windows-1252" if latin.isprintable() else ""
        raise FileEncodingError(
            f"not UTF-8: byte 0x{byte:02x} at byte {offset} (line {_line(data, offset)}"
            f"{hint}); {advice}",
            path=source,
            offset=offset,
            received=f"0x{byte:02x}",
            expected="UTF-8 text",
        ) from None


#: What the nesting scan blanks out first: strings (and, in TOML, comments).
_JSON_SKIP = re.compile(r'"[^"\\]*(?:\\.[^"\\]*)*"')
_TOML_SKIP = re.compile(
    r'"""[\s\S]*?(?<!\\)"""|\'\'\'[\s\S]*?\'\'\'|"[^"\\\n]*(?:\\.[^"\\\n]*)*"'
    r"|'[^'\n]*'|#[^\n]*"
)


def _blank(match: re.Match[str]) -> str:
    """A skipped string or comment as ``""`` (a key still), keeping its line breaks."""
    text = match.group()
    return "" if text.startswith("#") else '""' + "\n" * text.count("\n")


def _any_of(codes: NDArray[np.uint8], chars: str) -> NDArray[np.bool_]:
    mask = np.zeros(codes.shape, dtype=bool)
    for char in chars:
        mask |= codes == ord(char)
    return mask


def _first_beyond(codes: NDArray[np.uint8], syntax: str, max_depth: int) -> int | None:
    """Byte index in ``codes`` (strings blanked) where the nesting first exceeds the limit.

    The depth is the running sum of open minus close brackets; in TOML, the dots of the
    current key (since the last ``= , newline`` or bracket) add to it: ``a.b.c = 1`` is two
    levels (the tables ``a`` and ``a.b``), as parsed; a float's dot adds one (harmless).
    """
    opens, closes = _any_of(codes, "[{"), _any_of(codes, "]}")
    depth = np.cumsum(opens.astype(np.int64) - closes)
    if syntax == "toml":
        dots = np.cumsum(codes == ord("."))
        breaks = np.flatnonzero(opens | closes | _any_of(codes, "=,\n"))
        # dots since the last break, at every byte: subtract the count at that break
        last = np.zeros(codes.shape, dtype=np.int64)
        last[breaks] = dots[breaks]
        depth = depth + dots - np.maximum.accumulate(last)
    beyond = np.flatnonzero(depth > max_depth)
    return int(beyond[0]) if beyond.size else None


def scan_nesting(
    text: str, source: str, syntax: Literal["toml", "json"], max_depth: int = MAX_NESTING
) -> None:
    """Refuse a document nested deeper than ``max_depth``, from its text (no parser).

    Strings and comments are blanked out, then open brackets (and in TOML the parts of
    each dotted key) are counted with running sums over the bytes.

    Raises:
        NestingTooDeepError: Deeper than ``max_depth`` (the message gives the line).
    """
    skip = _TOML_SKIP if syntax == "toml" else _JSON_SKIP
    bare = skip.sub(_blank, text).encode("utf-8")
    where = _first_beyond(np.frombuffer(bare, dtype=np.uint8), syntax, max_depth)
    if where is not None:
        kinds = "arrays, tables or dotted keys" if syntax == "toml" else "arrays or objects"
        line = bare.count(b"\n", 0, where) + 1
        raise NestingTooDeepError(
            f"nested more than {max_depth} levels deep (line {line}): {kinds} inside each other",
            path=source,
            received=f"> {max_depth} levels",
            expected=f"at most {max_depth} levels",
        )


def document_depth(document: Any) -> int:
    """How deep lists and dicts nest in a parsed document (iterative: any depth)."""
    deepest = 0
    stack: list[tuple[Any, int]] = [(document, 0)]
    while stack:
        node, depth = stack.pop()
        if isinstance(node, dict):
            children: Any = node.values()
        elif isinstance(node, list):
            children = node
        else:
            continue
        deepest = max(deepest, depth + 1)
        stack.extend((child, depth + 1) for child in children)
    return deepest


def _bounded(document: dict[str, Any], source: str, max_depth: int) -> dict[str, Any]:
    """The parsed TOML document if its tables and arrays nest at most ``max_depth`` levels.

    The root table is no level (as in the scan: ``x = [[1]]`` is two levels).
    """
    depth = document_depth(document) - 1
    if depth > max_depth:
        raise NestingTooDeepError(
            f"nested {depth} levels deep, more than the {max_depth} levels accepted "
            "(tables, dotted keys and arrays inside each other)",
            path=source,
            received=depth,
            expected=f"at most {max_depth} levels",
        )
    return document


def _too_deep(source: str, max_depth: int) -> NestingTooDeepError:
    return NestingTooDeepError(
        f"nested too deeply to parse (the limit is {max_depth} levels)",
        path=source,
        received="parser recursion limit",
        expected=f"at most {max_depth} levels",
    )


def parse_toml(text: str, source: str, max_depth: int = MAX_NESTING) -> dict[str, Any]:
    """Parse TOML text whose nesting is bounded (see :func:`scan_nesting`).

    Raises:
        NestingTooDeepError: Nested deeper than ``max_depth``.
        tomllib.TOMLDecodeError: Not TOML (the caller names the file and the kind).
    """
    scan_nesting(text, source, "toml", max_depth)
    try:
        document = tomllib.loads(text)
    except RecursionError:
        raise _too_deep(source, max_depth) from None
    return _bounded(document, source, max_depth)


def parse_json(text: str, source: str, max_depth: int = MAX_NESTING) -> Any:
    """Parse JSON text whose nesting is bounded (see :func:`scan_nesting`).

    In JSON the brackets outside strings are the whole nesting, so the scan is exact.

    Raises:
        NestingTooDeepError: Nested deeper than ``max_depth``.
        json.JSONDecodeError: Not JSON (the caller names the file and the kind).
    """
    scan_nesting(text, source, "json", max_depth)
    try:
        return json.loads(text)
    except RecursionError:
        raise _too_deep(source, max_depth) from None
