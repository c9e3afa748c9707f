"""Pinhole camera: intrinsics, frame rate and the forbidden image border.

Camera axes follow OpenCV: z forward (optical axis), x right, y down. Pixel ``(u, v)``
has ``u`` to the right and ``v`` down; the image spans ``[0, width] x [0, height]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from visway._checks import integer_at_least, number_in_range, positive_number
from visway._kernels import Intrinsics
from visway.errors import ConfigurationError, InvalidInputError

__all__ = ["FPS_RANGE", "XC_HR70_PIXEL_PITCH_M", "Camera", "xc_hr70"]

#: Sony XC-HR70 pixel pitch [m] (square pixels; estimate from the 1/3 in sensor).
XC_HR70_PIXEL_PITCH_M = 4.65e-6


#: Accepted camera frame rates [1/s]: anything outside is a unit mistake or no camera.
FPS_RANGE = (0.1, 10_000.0)


@dataclass(frozen=True)
class Camera:
    """A calibrated pinhole camera with a forbidden border.

    Attributes:
        width: Image width [px].
        height: Image height [px].
        fx: Focal length along u [px].
        fy: Focal length along v [px].
        cx: Principal point u [px].
        cy: Principal point v [px].
        fps: Frame rate [1/s], 0.1 to 10,000 (:data:`FPS_RANGE`); the first checked
            instants of a motion are its frames.
        margin_px: Width of the forbidden border inside the image [px]; a vertex is
            visible when ``margin_px <= u <= width - margin_px`` (same for v).
        near_m: Minimum depth in front of the camera [m] for a point to count as visible.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    fps: float = 30.0
    margin_px: float = 10.0
    near_m: float = 0.01

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            object.__setattr__(
                self, name, integer_at_least(getattr(self, name), 1, f"camera {name} [px]")
            )
        for name in ("fx", "fy", "near_m"):
            object.__setattr__(self, name, positive_number(getattr(self, name), f"camera {name}"))
        object.__setattr__(
            self, "fps", number_in_range(self.fps, *FPS_RANGE, "camera fps", "frames/s")
        )
        for name in ("cx", "cy"):
            value = getattr(self, name)
            try:
                out = float(value)
            except (TypeError, ValueError) as exc:
                raise InvalidInputError(
                    f"camera {name} must be a number", received=value, expected="number"
                ) from exc
            if not math.isfinite(out):
                raise InvalidInputError(
                    f"camera {name} must be finite", received=value, expected="finite"
                )
            object.__setattr__(self, name, out)
        if not (0 <= self.cx <= self.width and 0 <= self.cy <= self.height):
            raise ConfigurationError(
                f"principal point ({self.cx}, {self.cy}) lies outside the {self.width}x"
                f"{self.height} image",
                received=(self.cx, self.cy),
                expected="inside the image",
            )
        margin = float(self.margin_px)
        if not math.isfinite(margin) or margin < 0 or margin >= min(self.width, self.height) / 2:
            raise ConfigurationError(
                f"margin_px must be in [0, {min(self.width, self.height) / 2}) for a "
                f"{self.width}x{self.height} image, got {self.margin_px!r}",
                received=self.margin_px,
                expected=f"0 <= margin_px < {min(self.width, self.height) / 2}",
            )
        object.__setattr__(self, "margin_px", margin)

    @property
    def matrix(self) -> NDArray[np.float64]:
        """The (3, 3) intrinsic matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def horizontal_fov_rad(self) -> float:
        """Full horizontal field of view [rad] (principal point centred)."""
        return 2.0 * math.atan(self.width / (2.0 * self.fx))

    @property
    def vertical_fov_rad(self) -> float:
        """Full vertical field of view [rad]."""
        return 2.0 * math.atan(self.height / (2.0 * self.fy))

    def kernel_intrinsics(self) -> Intrinsics:
        """The camera as the Numba kernels take it: intrinsics [px], image box [px], near [m]."""
        return Intrinsics(
            self.fx,
            self.fy,
            self.cx,
            self.cy,
            float(self.width),
            float(self.height),
            self.margin_px,
            self.near_m,
        )

    def scaled_focal(self, factor: float) -> Camera:
        """The same camera with both focal lengths multiplied by ``factor`` (> 0)."""
        factor = positive_number(factor, "focal factor")
        return replace(self, fx=self.fx * factor, fy=self.fy * factor)

    def project(self, points_in_camera: NDArray[np.float64]) -> NDArray[np.float64]:
        """Project (P, 3) points [m] in the camera frame to (P, 2) pixels (no visibility test)."""
        pts = np.asarray(points_in_camera, dtype=np.float64)
        u = self.fx * pts[:, 0] / pts[:, 2] + self.cx
        v = self.fy * pts[:, 1] / pts[:, 2] + self.cy
        return np.stack([u, v], axis=1)


def xc_hr70(focal_length_mm: float = 8.0, *, fps: float = 30.0, margin_px: float = 10.0) -> Camera:
    """Sony XC-HR70 (1024 x 768 px, 4.65 um square pixels) with a lens of given focal length.

    Args:
        focal_length_mm: Lens focal length [mm].
        fps: Frame rate [1/s] (the camera runs at about 30).
        margin_px: Forbidden border [px].

    Returns:
        The camera, principal point at the image centre.
    """
    focal_m = positive_number(focal_length_mm, "focal_length_mm") * 1e-3
    f_px = focal_m / XC_HR70_PIXEL_PITCH_M
    return Camera(1024, 768, f_px, f_px, 512.0, 384.0, fps=fps, margin_px=margin_px)
