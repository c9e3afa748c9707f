"""Targets: oriented bounding boxes in the object frame, and unions of them.

The target is visible when every vertex of every box is in front of the camera and
inside the image minus the forbidden border.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from visway._limits import MAX_BOXES, check_count
from visway.errors import InvalidInputError
from visway.geometry import as_transform, as_vector
from visway.typing import FloatArray

__all__ = ["Box", "Target"]


_CORNERS = np.array(
    [[sx, sy, sz] for sx in (-0.5, 0.5) for sy in (-0.5, 0.5) for sz in (-0.5, 0.5)]
)


@dataclass(frozen=True, eq=False)
class Box:
    """An oriented box.

    Attributes:
        size: Edge lengths (3,) [m] along the box's own x, y, z axes, all > 0.
        center_in_object: (4, 4) pose of the box centre in the object frame.
    """

    size: FloatArray = field(repr=False)
    center_in_object: FloatArray = field(default_factory=lambda: np.eye(4), repr=False)

    def __post_init__(self) -> None:
        size = as_vector(self.size, 3, "box size")
        if np.any(size <= 0):
            raise InvalidInputError(
                f"box size must be > 0 along every axis, got {size.tolist()} m",
                received=size.tolist(),
                expected="three positive lengths [m]",
            )
        pose = as_transform(self.center_in_object, "box center_in_object")
        size.setflags(write=False)
        pose.setflags(write=False)
        object.__setattr__(self, "size", size)
        object.__setattr__(self, "center_in_object", pose)

    @classmethod
    def cube(cls, edge_m: float, center_in_object: Any = None) -> Box:
        """A cube of edge ``edge_m`` [m]."""
        pose = np.eye(4) if center_in_object is None else center_in_object
        return cls(np.full(3, float(edge_m)), pose)

    def vertices(self) -> FloatArray:
        """The 8 vertices (8, 3) [m] in the object frame."""
        local = _CORNERS * self.size
        out: FloatArray = local @ self.center_in_object[:3, :3].T + self.center_in_object[:3, 3]
        return out


@dataclass(frozen=True, eq=False)
class Target:
    """A union of boxes rigidly attached to the object frame.

    Attributes:
        boxes: One or more boxes, at most :data:`visway._limits.MAX_BOXES`.

    Raises:
        InvalidInputError: No box, or not boxes.
        WorkLimitError: More than :data:`visway._limits.MAX_BOXES` boxes.
    """

    boxes: tuple[Box, ...]

    def __post_init__(self) -> None:
        boxes = tuple(self.boxes)
        if not boxes or not all(isinstance(b, Box) for b in boxes):
            raise InvalidInputError(
                "a target needs at least one Box", received=self.boxes, expected="Box objects"
            )
        check_count(len(boxes), MAX_BOXES, "boxes", "target: ")
        object.__setattr__(self, "boxes", boxes)

    @classmethod
    def cube(cls, edge_m: float) -> Target:
        """A single cube centred on the object frame."""
        return cls((Box.cube(edge_m),))

    @property
    def vertex_count(self) -> int:
        """Number of vertex features (8 per box)."""
        return 8 * len(self.boxes)

    def vertices_in_object(self) -> FloatArray:
        """All vertices (8 * boxes, 3) [m] in the object frame."""
        return np.concatenate([b.vertices() for b in self.boxes], axis=0)

    def vertices_in(self, object_in_frame: FloatArray) -> FloatArray:
        """All vertices (8 * boxes, 3) [m] expressed in another frame, given the object pose."""
        pts = self.vertices_in_object()
        out: FloatArray = pts @ object_in_frame[:3, :3].T + object_in_frame[:3, 3]
        return out
