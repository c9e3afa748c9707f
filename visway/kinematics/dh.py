"""Standard Denavit-Hartenberg tables: the independent reference for URDF kinematics.

Link ``i`` transform: ``Rz(theta_i + offset_i) @ Tz(d_i) @ Tx(a_i) @ Rx(alpha_i)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from visway.typing import FloatArray

__all__ = ["A465_DH", "DHRow", "dh_forward", "dh_link_transform"]


@dataclass(frozen=True)
class DHRow:
    """One row of a standard DH table.

    Attributes:
        a: Link length [m].
        alpha: Link twist [rad].
        d: Link offset [m].
        offset: Joint angle offset [rad], added to the joint variable.
    """

    a: float
    alpha: float
    d: float
    offset: float


#: The CRS A465 table from ``crs-a465.md`` (exact inch values in metres).
A465_DH: tuple[DHRow, ...] = (
    DHRow(0.0, -np.pi / 2, 0.3302, 0.0),
    DHRow(0.3048, 0.0, 0.0, -np.pi / 2),
    DHRow(0.0, -np.pi / 2, 0.0, -np.pi / 2),
    DHRow(0.0, np.pi / 2, 0.3302, 0.0),
    DHRow(0.0, -np.pi / 2, 0.0, 0.0),
    DHRow(0.0, 0.0, 0.0762, np.pi),
)


def dh_link_transform(row: DHRow, q: float) -> FloatArray:
    """Transform from DH frame ``i-1`` to frame ``i`` for joint value ``q`` [rad], (4, 4)."""
    theta = q + row.offset
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(row.alpha), np.sin(row.alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, row.a * ct],
            [st, ct * ca, -ct * sa, row.a * st],
            [0.0, sa, ca, row.d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def dh_forward(table: tuple[DHRow, ...], q: FloatArray) -> FloatArray:
    """Pose of the last DH frame in frame 0 for joints ``q`` (n,) [rad], as (4, 4)."""
    out = np.eye(4)
    for row, qi in zip(table, q, strict=True):
        out = out @ dh_link_transform(row, float(qi))
    return out
