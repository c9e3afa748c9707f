"""The live preview: a Meshcat server on loopback in a child process, and the scene sent to it."""

from __future__ import annotations

import html
import os
import select
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import TracebackType
from typing import IO

from visway.errors import InvalidInputError, PreviewServerError, VisWayError
from visway.io.plan_file import PlanDocument
from visway.preview._scene import build_scene
from visway.preview._windows import ZmqWindow, import_meshcat

__all__ = ["LivePreview"]

_SERVER_SCRIPT = Path(__file__).resolve().parent / "_server.py"
_START_TIMEOUT_S = 30.0


def _read_line(proc: subprocess.Popen[bytes], deadline: float, log: IO[bytes]) -> str:
    assert proc.stdout is not None
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            raise PreviewServerError("the Meshcat server did not start in time")
        ready, _, _ = select.select([proc.stdout], [], [], left)
        if ready:
            line = proc.stdout.readline()
            if not line:
                proc.wait(timeout=5)
                log.seek(0)
                tail = log.read().decode(errors="replace").strip().splitlines()[-5:]
                raise PreviewServerError(
                    f"the Meshcat server exited early (code {proc.returncode}): "
                    + " | ".join(tail),
                    received=proc.returncode,
                    expected="a running server",
                )
            return line.decode().strip()


class LivePreview:
    """A running live preview: a loopback Meshcat server and the scene sent to it.

    Use :func:`preview` to create one. Close it (or use it as a context manager) to stop
    the server process.

    Attributes:
        url: The viewer's address (``http://127.0.0.1:<port>/static/``).
        zmq_url: The server's ZeroMQ address.
        port: The web port actually taken.
        requested_port: The port asked for (``port`` differs when it was in use).
        pid: Process id of the server.
        scene: What was drawn.
    """

    def __init__(self, doc: PlanDocument, *, port: int, host: str, candidates: bool) -> None:
        meshcat = import_meshcat()
        if not (isinstance(port, int) and 1 <= port <= 65535):
            raise InvalidInputError(
                f"port must be an integer in [1, 65535], got {port!r}",
                received=port,
                expected="1..65535",
            )
        self.requested_port = port
        # The server's stderr, kept for the error message when it fails to start.
        self._log = tempfile.TemporaryFile()  # noqa: SIM115 - closed in close()
        cmd = [sys.executable, "-u", str(_SERVER_SCRIPT), "--host", host, "--port", str(port)]
        cmd += ["--parent-pid", str(os.getpid())]
        self._proc = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=self._log, stdin=subprocess.DEVNULL
        )
        self._window: ZmqWindow | None = None
        try:
            deadline = time.monotonic() + _START_TIMEOUT_S
            fields: dict[str, str] = {}
            while len(fields) < 3:
                key, _, value = _read_line(self._proc, deadline, self._log).partition("=")
                fields[key] = value
            self.zmq_url = fields["zmq_url"]
            self.url = fields["web_url"]
            self.pid = int(fields["pid"])
            self.port = int(self.url.rstrip("/").rsplit(":", 1)[1].split("/")[0])
            self._window = ZmqWindow(self.zmq_url)
            self.scene = build_scene(
                meshcat.Visualizer(window=self._window), doc, candidates=candidates, autoplay=True
            )
        except BaseException as exc:
            self.close()
            if isinstance(exc, VisWayError | KeyboardInterrupt):
                raise
            raise PreviewServerError(f"live preview failed: {exc}") from exc

    @property
    def running(self) -> bool:
        """Whether the server process is alive."""
        return self._proc.poll() is None

    def wait(self, duration_s: float | None = None) -> None:
        """Block until ``duration_s`` has passed (forever when None) or the server exits."""
        end = None if duration_s is None else time.monotonic() + duration_s
        while self.running and (end is None or time.monotonic() < end):
            time.sleep(0.1 if end is None else max(0.0, min(0.1, end - time.monotonic())))

    def close(self) -> None:
        """Stop the server and wait for it to exit."""
        if self._window is not None:
            self._window.close()
            self._window = None
        if self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()
        if self._proc.stdout is not None:
            self._proc.stdout.close()
        self._log.close()

    def __enter__(self) -> LivePreview:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __del__(self) -> None:
        proc = getattr(self, "_proc", None)
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait()

    def _repr_html_(self) -> str:
        return (
            '<div style="height: 480px; width: 100%; resize: both; overflow: hidden">'
            f'<iframe src="{html.escape(self.url)}" style="width: 100%; height: 100%; '
            'border: none"></iframe></div>'
        )

    def __repr__(self) -> str:
        state = "running" if self.running else "stopped"
        return f"<LivePreview {self.url} ({state})>"
