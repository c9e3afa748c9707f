"""Image-point CSV files: the target's model points and their pixels in one image.

Two kinds of file, matched by point name (format described in ``docs/image-points.md``)::

    # model.csv: the target's points in the object frame [m]
    name,x_m,y_m,z_m
    c000,-0.1,-0.1,-0.1
    ...

    # initial.csv (or reference.csv): the same points' pixels in one image [px]
    name,u_px,v_px
    c000,432.18,301.77
    ...

Blank lines and lines starting with ``#`` are ignored; the header is the first other
line and names exactly the columns above, in any order. Names are unique, non-empty and
case-sensitive; every model point must appear in every image file, and an image file may
name no point the model lacks.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from visway._files import read_text_file
from visway._limits import MAX_POINTS, check_count
from visway.errors import InvalidInputError, PointFileError
from visway.io.atomic import write_atomic
from visway.typing import FloatArray
from visway.vision.camera import Camera
from visway.vision.pose_estimation import (
    DEFAULT_MAX_REPROJECTION_PX,
    ViewEstimates,
    task_views_from_images,
)

__all__ = [
    "IMAGE_COLUMNS",
    "MODEL_COLUMNS",
    "ImagePoints",
    "ModelPoints",
    "format_image_points",
    "format_model_points",
    "load_task_views",
    "match_pixels",
    "parse_image_points",
    "parse_model_points",
    "read_image_points",
    "read_model_points",
    "write_point_file",
]


#: Columns of a model-point file: name and object-frame coordinates [m].
MODEL_COLUMNS = ("name", "x_m", "y_m", "z_m")
#: Columns of an image-point file: name and pixel coordinates [px].
IMAGE_COLUMNS = ("name", "u_px", "v_px")


@dataclass(frozen=True)
class ModelPoints:
    """Named target points in the object frame.

    Attributes:
        names: (P,) unique point names, in file order.
        points: (P, 3) coordinates [m] in the object frame.
        source: Where they were read from.
    """

    names: tuple[str, ...]
    points: FloatArray = field(repr=False)
    source: str = "<memory>"


@dataclass(frozen=True)
class ImagePoints:
    """Named pixels of target points in one image.

    Attributes:
        names: (P,) unique point names, in file order.
        pixels: (P, 2) pixel coordinates ``(u, v)`` [px].
        source: Where they were read from.
    """

    names: tuple[str, ...]
    pixels: FloatArray = field(repr=False)
    source: str = "<memory>"


def _parse(text: str, columns: tuple[str, ...], source: str) -> tuple[tuple[str, ...], FloatArray]:
    """Names and the (P, len(columns) - 1) numbers of a point CSV document."""
    rows = [
        (number, row)
        for number, row in enumerate(csv.reader(io.StringIO(text)), start=1)
        if row and any(c.strip() for c in row) and not row[0].lstrip().startswith("#")
    ]
    if not rows:
        raise PointFileError(
            "empty file: expected a header line", source=source, expected=",".join(columns)
        )
    header_line, header_row = rows[0]
    header = [c.strip() for c in header_row]
    if sorted(header) != sorted(columns) or len(header) != len(columns):
        raise PointFileError(
            f"header must name the columns {','.join(columns)} (any order), got {','.join(header)}",
            source=source,
            line=header_line,
            received=header,
            expected=list(columns),
        )
    check_count(len(rows) - 1, MAX_POINTS, "points", f"{source}: ")
    order = [header.index(c) for c in columns]
    names: list[str] = []
    seen: dict[str, int] = {}
    values: list[list[float]] = []
    for number, row in rows[1:]:
        cells = [c.strip() for c in row]
        if len(cells) != len(columns):
            raise PointFileError(
                f"expected {len(columns)} fields ({','.join(header)}), got {len(cells)}",
                source=source,
                line=number,
                received=row,
                expected=list(header),
            )
        name = cells[order[0]]
        if not name:
            raise PointFileError(
                "empty point name", source=source, line=number, received=row, expected="a name"
            )
        if name in seen:
            raise PointFileError(
                f"duplicate point name {name!r} (first on line {seen[name]})",
                source=source,
                line=number,
                received=name,
                expected="unique names",
            )
        seen[name] = number
        numbers: list[float] = []
        for column, index in zip(columns[1:], order[1:], strict=True):
            try:
                value = float(cells[index])
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise PointFileError(
                    f"{column} of {name!r} must be a finite number, got {cells[index]!r}",
                    source=source,
                    line=number,
                    received=cells[index],
                    expected="finite number",
                )
            numbers.append(value)
        names.append(name)
        values.append(numbers)
    if not names:
        raise PointFileError(
            "no points after the header", source=source, expected="one row per point"
        )
    arr = np.array(values, dtype=np.float64)
    arr.setflags(write=False)
    return tuple(names), arr


def parse_model_points(text: str, source: str = "<memory>") -> ModelPoints:
    """Parse a model-point CSV document (``name,x_m,y_m,z_m``).

    Args:
        text: The CSV text.
        source: Label for messages.

    Returns:
        The named (P, 3) points [m].

    Raises:
        PointFileError: Bad header, row, name or number.
        WorkLimitError: More than :data:`visway._limits.MAX_POINTS` points.
    """
    names, points = _parse(text, MODEL_COLUMNS, source)
    return ModelPoints(names, points, source)


def parse_image_points(text: str, source: str = "<memory>") -> ImagePoints:
    """Parse an image-point CSV document (``name,u_px,v_px``).

    Args:
        text: The CSV text.
        source: Label for messages.

    Returns:
        The named (P, 2) pixels [px].

    Raises:
        PointFileError: Bad header, row, name or number.
        WorkLimitError: More than :data:`visway._limits.MAX_POINTS` points.
    """
    names, pixels = _parse(text, IMAGE_COLUMNS, source)
    return ImagePoints(names, pixels, source)


def _read(path: str | Path) -> str:
    file = Path(path)
    if not file.is_file():
        raise PointFileError(
            "point file not found", source=str(path), received=str(path), expected="a CSV file"
        )
    return read_text_file(file, "point file")


def read_model_points(path: str | Path) -> ModelPoints:
    """Read a model-point CSV file (see :func:`parse_model_points`).

    Raises:
        PointFileError: Missing or malformed file.
        InputFileError: Too large, not UTF-8, binary or unreadable.
        WorkLimitError: More than :data:`visway._limits.MAX_POINTS` points.
    """
    return parse_model_points(_read(path), str(path))


def read_image_points(path: str | Path) -> ImagePoints:
    """Read an image-point CSV file (see :func:`parse_image_points`).

    Raises:
        PointFileError: Missing or malformed file.
        InputFileError: Too large, not UTF-8, binary or unreadable.
        WorkLimitError: More than :data:`visway._limits.MAX_POINTS` points.
    """
    return parse_image_points(_read(path), str(path))


def match_pixels(model: ModelPoints, image: ImagePoints) -> FloatArray:
    """The image's pixels in the order of the model's points.

    Args:
        model: The named model points.
        image: The named pixels of one image.

    Returns:
        (P, 2) pixels [px], row ``i`` for ``model.names[i]``.

    Raises:
        PointFileError: The image names a point the model lacks, or lacks a model point.
    """
    index = {name: i for i, name in enumerate(image.names)}
    known = set(model.names)
    unknown = [n for n in image.names if n not in known]
    if unknown:
        raise PointFileError(
            f"points {', '.join(unknown)} are not in the model {model.source}",
            source=image.source,
            received=unknown,
            expected=list(model.names),
        )
    missing = [n for n in model.names if n not in index]
    if missing:
        raise PointFileError(
            f"model points {', '.join(missing)} of {model.source} are missing",
            source=image.source,
            received=list(image.names),
            expected=list(model.names),
        )
    return np.array(image.pixels[[index[n] for n in model.names]], dtype=np.float64)


def _format(columns: tuple[str, ...], names: Sequence[str], values: Any, digits: int) -> str:
    arr = np.asarray(values, dtype=np.float64)
    if arr.shape != (len(names), len(columns) - 1):
        raise InvalidInputError(
            f"need {len(names)} rows of {len(columns) - 1} numbers, got shape {arr.shape}",
            received=arr.shape,
            expected=(len(names), len(columns) - 1),
        )
    lines = [",".join(columns)]
    for name, row in zip(names, arr, strict=True):
        if not name or "," in name or name.lstrip().startswith("#"):
            raise InvalidInputError(
                f"point name {name!r} cannot be written to CSV",
                received=name,
                expected="a non-empty name without commas, not starting with #",
            )
        lines.append(",".join([name, *(f"{v:.{digits}f}" for v in row)]))
    return "\n".join(lines) + "\n"


def format_model_points(names: Sequence[str], points: Any, digits: int = 6) -> str:
    """A model-point CSV document for (P,) names and (P, 3) points [m]."""
    return _format(MODEL_COLUMNS, names, points, digits)


def format_image_points(names: Sequence[str], pixels: Any, digits: int = 3) -> str:
    """An image-point CSV document for (P,) names and (P, 2) pixels [px]."""
    return _format(IMAGE_COLUMNS, names, pixels, digits)


def write_point_file(path: str | Path, text: str, header_comment: str = "") -> Path:
    """Write a point CSV document atomically, optionally preceded by ``#`` comment lines."""
    comment = "".join(f"# {line}\n" for line in header_comment.splitlines())
    return write_atomic(path, comment + text)


def load_task_views(
    camera: Camera,
    model_path: str | Path,
    initial_path: str | Path,
    desired_path: str | Path,
    max_reprojection_px: float = DEFAULT_MAX_REPROJECTION_PX,
) -> tuple[FloatArray, FloatArray, ViewEstimates]:
    """Read the three point files and estimate both object views.

    Args:
        camera: The calibrated camera.
        model_path: Model-point CSV (``name,x_m,y_m,z_m``).
        initial_path: Image-point CSV of the initial image (``name,u_px,v_px``).
        desired_path: Image-point CSV of the reference image taken at the desired pose.
        max_reprojection_px: RMS reprojection threshold [px] for each image.

    Returns:
        ``(object_in_camera_initial, object_in_camera_desired, report)`` as from
        :func:`visway.vision.pose_estimation.task_views_from_images`.

    Raises:
        PointFileError: A file is missing, malformed or does not match the model.
        PoseEstimationError: Degenerate, ambiguous or badly fitting points.
    """
    model = read_model_points(model_path)
    initial = match_pixels(model, read_image_points(initial_path))
    desired = match_pixels(model, read_image_points(desired_path))
    return task_views_from_images(
        camera,
        model.points,
        initial,
        desired,
        max_reprojection_px,
        names=model.names,
        initial_source=str(initial_path),
        desired_source=str(desired_path),
    )
