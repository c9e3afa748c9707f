"""``visway preview``: write the static page, or serve the live scene until Ctrl-C."""

from __future__ import annotations

import signal
import threading
import webbrowser
from pathlib import Path
from types import FrameType

from visway.cli.places import check_output_dir, check_output_file
from visway.io.plan_file import PlanDocument, load_plan_file
from visway.preview import (
    DEFAULT_HOST,
    DEFAULT_PORT,
    LivePreview,
    save_figures,
    write_static_preview,
)

__all__ = ["run_preview"]


def run_preview(
    plan_path: str | Path,
    *,
    static: str | Path | None = None,
    port: int = DEFAULT_PORT,
    open_browser: bool = True,
    duration_s: float | None = None,
    candidates: bool = False,
    figures: str | Path | None = None,
    urdf: str | Path | None = None,
) -> int:
    """The ``visway preview`` command: write the HTML file, or serve live until Ctrl-C.

    Args:
        plan_path: The plan file.
        static: Write this HTML file instead of serving.
        port: First web port to try (live).
        open_browser: Open the viewer in the browser (live).
        duration_s: Stop serving after this many seconds (default: until Ctrl-C).
        candidates: Show the IK candidates as ghost arms.
        figures: Also write the figures into this folder.
        urdf: The plan's URDF where it is now (``--urdf``), for a plan of a URDF robot.

    Returns:
        The exit code (0).

    Raises:
        OutputPlaceError: ``static`` or ``figures`` cannot be written (checked first).
        PlanFileError: The plan file is invalid, or its URDF is missing or not the one
            the plan was made with.
        PreviewServerError: The server did not start.
    """
    if figures is not None:
        check_output_dir(figures, "--figures")
    if static is not None:
        check_output_file(static, "--static")
    doc = load_plan_file(plan_path, urdf=urdf)
    if figures is not None:
        for path in save_figures(doc, figures).values():
            print(f"wrote {path}")
    if static is not None:
        path = write_static_preview(doc, static, candidates=candidates)
        print(f"wrote {path}")
        return 0
    if threading.current_thread() is not threading.main_thread():
        return _serve(doc, port, open_browser, duration_s, candidates)
    # A polite kill (SIGTERM) stops the server as Ctrl-C does.
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        return _serve(doc, port, open_browser, duration_s, candidates)
    finally:
        signal.signal(signal.SIGTERM, previous)


def _raise_interrupt(signum: int, frame: FrameType | None) -> None:
    raise KeyboardInterrupt


def _serve(
    doc: PlanDocument,
    port: int,
    open_browser: bool,
    duration_s: float | None,
    candidates: bool,
) -> int:
    with LivePreview(doc, port=port, host=DEFAULT_HOST, candidates=candidates) as live:
        if live.port != port:
            print(f"port {port} is in use; took {live.port}")
        print(f"visway preview: {live.url}", flush=True)
        if open_browser:
            webbrowser.open(live.url, new=2)
        if duration_s is None:
            print("press Ctrl-C to stop", flush=True)
        try:
            live.wait(duration_s)
        except KeyboardInterrupt:
            print()
    return 0
