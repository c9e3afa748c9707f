"""Where Meshcat commands go: recorded for a static HTML page, or sent to a live server.

Both classes stand in for ``meshcat.visualizer.ViewerWindow``: a
``meshcat.Visualizer(window=...)`` only ever calls ``window.send(command)``.
"""

from __future__ import annotations

import base64
import html
import warnings
from pathlib import Path
from typing import Any

__all__ = ["RecordingWindow", "ZmqWindow", "import_meshcat", "static_page"]


def import_meshcat() -> Any:
    """``import meshcat``, silencing the deprecation warning its server module raises."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "zmq.eventloop.ioloop", DeprecationWarning)
        import meshcat
        import meshcat.animation
        import meshcat.geometry
    return meshcat


def _pack(command: Any) -> bytes:
    import umsgpack

    data: bytes = umsgpack.packb(command.lower())
    return data


class RecordingWindow:
    """Keeps every command, packed as the server would forward it to a browser."""

    def __init__(self) -> None:
        self.commands: list[bytes] = []

    def send(self, command: Any) -> None:
        """Record one Meshcat command."""
        self.commands.append(_pack(command))


class ZmqWindow:
    """Sends commands to a running Meshcat server over its ZeroMQ socket.

    Args:
        zmq_url: The server's ``tcp://host:port``.
        timeout_s: Give up when the server does not answer within this time.
    """

    def __init__(self, zmq_url: str, timeout_s: float = 10.0) -> None:
        import zmq

        self.zmq_url = zmq_url
        self._socket: Any = zmq.Context.instance().socket(zmq.REQ)
        self._socket.setsockopt(zmq.RCVTIMEO, int(timeout_s * 1000))
        self._socket.setsockopt(zmq.SNDTIMEO, int(timeout_s * 1000))
        self._socket.setsockopt(zmq.LINGER, 0)
        self._socket.connect(zmq_url)

    def send(self, command: Any) -> None:
        """Send one command and wait for the server's acknowledgement."""
        import umsgpack

        lowered = command.lower()
        frames = [lowered["type"].encode(), lowered["path"].encode(), umsgpack.packb(lowered)]
        self._socket.send_multipart(frames)
        self._socket.recv()

    def close(self) -> None:
        """Close the socket."""
        self._socket.close(linger=0)


def _viewer_js() -> str:
    meshcat = import_meshcat()
    # The bundle meshcat's own server serves (meshcat.servers.zmqserver.VIEWER_ROOT).
    bundle = Path(meshcat.__file__).resolve().parent / "viewer" / "dist" / "main.min.js"
    return bundle.read_text(encoding="utf-8")


def static_page(commands: list[bytes], title: str, overlay_html: str = "") -> str:
    """A self-contained HTML page: the Meshcat viewer (three.js inline) replaying ``commands``.

    Args:
        commands: Packed Meshcat commands, in order.
        title: Page title.
        overlay_html: HTML placed over the scene (legend, hints); already escaped.

    Returns:
        The page.
    """
    replay = "\n".join(
        f'viewer.handle_command_bytearray(b64("{base64.b64encode(c).decode("ascii")}"));'
        for c in commands
    )
    # The viewer bundle is inlined verbatim; "</script" cannot occur inside it.
    return f"""<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{html.escape(title)}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#visway-overlay {{ position: absolute; left: 8px; top: 8px; padding: 6px 10px;
  font: 12px/1.45 sans-serif; color: #222; background: rgba(255, 255, 255, 0.82);
  border-radius: 4px; pointer-events: none; max-width: 380px; }}
#visway-overlay b {{ font-size: 13px; }}
#visway-overlay .sw {{ display: inline-block; width: 10px; height: 10px;
  margin-right: 4px; vertical-align: -1px; border: 1px solid #555; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
{overlay_html}
<script>
{_viewer_js()}
</script>
<script>
function b64(s) {{
  var raw = atob(s); var out = new Uint8Array(raw.length);
  for (var i = 0; i < raw.length; i++) {{ out[i] = raw.charCodeAt(i); }}
  return out;
}}
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
{replay}
// Arm the animation so that the time scrubber works before "play" is pressed, and
// honour "#t=<seconds>" in the address: show that instant, paused.
(function () {{
  var animator = viewer.animator;
  var m = /(?:^#|&)t=([0-9.]+)/.exec(window.location.hash);
  if (m) {{ animator.pause(); }}
  if (!animator.playing) {{
    var t = m ? parseFloat(m[1]) : 0;
    animator.actions.forEach(function (a) {{ a.play(); }});
    animator.seek(t);
    animator.display_progress(t);
  }}
}})();
</script>
</body>
</html>
"""
