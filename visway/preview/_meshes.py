"""Triangle meshes for the preview: loaded URDF meshes as compact Meshcat geometry.

Pinocchio loads every mesh of a URDF (STL, OBJ, Collada ``.dae`` ...) through assimp
into a triangle model, already scaled by the URDF's ``scale``. :func:`mesh_arrays` reads
its vertices and triangles; :class:`IndexedMesh` sends them to Meshcat as one indexed
buffer with vertex normals (float32 positions and normals, uint32 indices: far smaller
than the ``.dae`` text, and three.js needs no loader for it); :func:`simplify` thins a
mesh by vertex clustering, for the translucent ghost arms that repeat the robot once per
IK candidate.
"""

from __future__ import annotations

import uuid
from typing import Any

import numpy as np

from visway.typing import FloatArray, IntArray

__all__ = ["GHOST_FACES", "IndexedMesh", "mesh_arrays", "simplify", "vertex_normals"]


#: Most triangles kept per ghost link by :func:`simplify`.
GHOST_FACES = 1500


def mesh_arrays(shape: Any) -> tuple[FloatArray, IntArray] | None:
    """Vertices (N, 3) [m] and triangles (M, 3) of a loaded mesh, or None if it has none.

    Args:
        shape: The ``geometry`` of a Pinocchio geometry object: a triangle model
            (``num_tris``, ``tri_indices(k)``, ``vertices()``) as the URDF parser builds
            for ``<mesh>`` elements; anything else gives None.
    """
    if not all(hasattr(shape, a) for a in ("num_tris", "tri_indices", "vertices")):
        return None
    count = int(shape.num_tris)
    if count == 0:
        return None
    vertices = np.array(shape.vertices(), dtype=np.float64).reshape(-1, 3)
    faces = np.empty((count, 3), dtype=np.int64)
    for k in range(count):
        tri = shape.tri_indices(k)
        faces[k] = (tri[0], tri[1], tri[2])
    return vertices, faces


def vertex_normals(vertices: FloatArray, faces: IntArray) -> FloatArray:
    """Unit vertex normals (N, 3): the area-weighted mean of the adjacent face normals."""
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    face_normals = np.cross(b - a, c - a)  # length = twice the area
    out = np.zeros_like(vertices)
    for i in range(3):
        np.add.at(out, faces[:, i], face_normals)
    length = np.linalg.norm(out, axis=1, keepdims=True)
    out = np.divide(out, length, out=np.zeros_like(out), where=length > 0.0)
    result: FloatArray = out
    return result


def simplify(
    vertices: FloatArray, faces: IntArray, max_faces: int = GHOST_FACES
) -> tuple[FloatArray, IntArray]:
    """At most ``max_faces`` triangles of the same shape, by vertex clustering.

    Vertices are merged per cubic cell (their mean kept) and the triangles that collapse
    are dropped; the cell starts at 1/64 of the bounding box diagonal and doubles until
    the mesh is small enough.
    """
    if faces.shape[0] <= max_faces:
        return vertices, faces
    lo = vertices.min(axis=0)
    cell = max(float(np.linalg.norm(vertices.max(axis=0) - lo)), 1e-9) / 64.0
    while True:
        keys = np.floor((vertices - lo) / cell).astype(np.int64)
        _, cluster = np.unique(keys, axis=0, return_inverse=True)
        cluster = cluster.reshape(-1)
        count = int(cluster.max()) + 1
        merged = np.zeros((count, 3))
        np.add.at(merged, cluster, vertices)
        merged /= np.bincount(cluster, minlength=count)[:, None]
        tri = cluster[faces]
        tri = tri[(tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 0] != tri[:, 2])]
        _, first = np.unique(np.sort(tri, axis=1), axis=0, return_index=True)
        tri = tri[np.sort(first)]
        if tri.shape[0] <= max_faces or count <= 4:
            return merged, tri
        cell *= 2.0


class IndexedMesh:
    """A Meshcat geometry: an indexed triangle buffer with vertex normals.

    Stands in for a ``meshcat.geometry.Geometry`` in ``Visualizer.set_object``.

    Args:
        vertices: (N, 3) vertex positions [m].
        faces: (M, 3) vertex indices of the triangles (counter-clockwise seen from outside).
    """

    field = "geometries"

    def __init__(self, vertices: Any, faces: Any) -> None:
        self.uuid = str(uuid.uuid1())
        self.vertices = np.ascontiguousarray(vertices, dtype=np.float32)
        self.faces = np.ascontiguousarray(faces, dtype=np.uint32)
        normals = vertex_normals(np.asarray(vertices, dtype=np.float64), np.asarray(faces))
        self.normals = np.ascontiguousarray(normals, dtype=np.float32)

    @property
    def triangle_count(self) -> int:
        """Number of triangles."""
        return int(self.faces.shape[0])

    def intrinsic_transform(self) -> FloatArray:
        """No transform of its own (Meshcat's geometry interface)."""
        return np.eye(4)

    def lower(self, object_data: Any) -> dict[str, Any]:
        """The three.js ``BufferGeometry`` JSON (Meshcat's geometry interface)."""
        from meshcat.geometry import pack_numpy_array

        return {
            "uuid": self.uuid,
            "type": "BufferGeometry",
            "data": {
                "attributes": {
                    "position": pack_numpy_array(self.vertices.T),
                    "normal": pack_numpy_array(self.normals.T),
                },
                "index": pack_numpy_array(self.faces.T),
            },
        }

    def lower_in_object(self, object_data: dict[str, Any]) -> str:
        """Add the geometry to a Meshcat object message; its uuid."""
        object_data.setdefault(self.field, []).append(self.lower(object_data))
        return self.uuid
