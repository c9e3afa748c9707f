"""Preview a plan: a live Meshcat scene in the browser, one shareable HTML file, and figures.

The scene shows the robot (from its URDF visuals) animated along the planned trajectory at
the camera frame rate, the target's boxes, the camera with its frustum cut at the target's
depth and the forbidden border inside it, an image plane in front of the camera with the
projected vertex tracks (what the camera sees), the camera path, the waypoints and,
optionally, every IK candidate as a ghost arm coloured by its verdict.

The live server binds 127.0.0.1 only (web and ZeroMQ); see :mod:`visway.preview._server`
and :mod:`visway.preview._live`.
"""

from visway.preview._live import LivePreview
from visway.preview._scene import TARGET_COLOR, PreviewScene
from visway.preview.api import (
    DEFAULT_HOST,
    DEFAULT_PORT,
    preview,
    save_figures,
    static_html,
    static_preview,
    write_static_preview,
)

__all__ = [
    "DEFAULT_HOST",
    "DEFAULT_PORT",
    "TARGET_COLOR",
    "LivePreview",
    "PreviewScene",
    "preview",
    "save_figures",
    "static_html",
    "static_preview",
    "write_static_preview",
]
