"""Matplotlib figures in the paper's style (headless, deterministic)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from visway.camera import Camera

__all__ = ["image_trajectory_axes", "save_image_trajectories"]

FloatArray = NDArray[np.float64]


def _pyplot():  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams["svg.hashsalt"] = "visway"
    return plt


def image_trajectory_axes(
    ax,
    camera: Camera,
    pixels: FloatArray,
    depth: FloatArray,  # type: ignore[no-untyped-def]
    title: str,
    margins: FloatArray | None = None,
) -> None:
    """Draw one image trajectory: border, forbidden border, a track per vertex.

    Args:
        ax: A matplotlib Axes.
        camera: The camera (image size and border).
        pixels: (N, P, 2) vertex pixels along the motion.
        depth: (N, P) vertex depths [m]; samples behind the camera are not drawn.
        title: Axes title.
        margins: (N,) per-sample margins [px]; samples with a negative margin are marked red.
    """
    w, h, m = camera.width, camera.height, camera.margin_px
    ax.add_patch(_rect(0, 0, w, h, "black", 1.2))
    ax.add_patch(_rect(m, m, w - 2 * m, h - 2 * m, "0.6", 0.8, "--"))
    px = np.where(depth[..., None] > camera.near_m, pixels, np.nan)
    colors = _colors(px.shape[1])
    for j in range(px.shape[1]):
        ax.plot(px[:, j, 0], px[:, j, 1], "-", lw=0.9, color=colors[j])
        ax.plot(px[0, j, 0], px[0, j, 1], "o", ms=3.5, color="tab:green")
        ax.plot(px[-1, j, 0], px[-1, j, 1], "s", ms=3.5, color="tab:blue")
    if margins is not None:
        bad = ~(np.asarray(margins) >= 0)
        if np.any(bad):
            pts = px[bad].reshape(-1, 2)
            ax.plot(pts[:, 0], pts[:, 1], ".", ms=1.5, color="red")
    ax.set_xlim(-0.15 * w, 1.15 * w)
    ax.set_ylim(1.15 * h, -0.15 * h)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("u [px]", fontsize=8)
    ax.set_ylabel("v [px]", fontsize=8)
    ax.tick_params(labelsize=7)


def _rect(x: float, y: float, w: float, h: float, color: str, lw: float, ls: str = "-"):  # type: ignore[no-untyped-def]
    from matplotlib.patches import Rectangle

    return Rectangle((x, y), w, h, fill=False, edgecolor=color, lw=lw, ls=ls)


def _colors(n: int) -> list[tuple[float, float, float, float]]:
    plt = _pyplot()
    cmap = plt.get_cmap("tab10")
    return [cmap(i % 10) for i in range(n)]


def save_image_trajectories(
    path: str | Path,
    camera: Camera,
    panels: Sequence[tuple[str, FloatArray, FloatArray, FloatArray | None]],
    suptitle: str = "",
    columns: int = 2,
) -> Path:
    """Save a grid of image-trajectory panels as a PNG.

    Args:
        path: Output file (PNG).
        camera: The camera.
        panels: ``(title, pixels (N, P, 2), depth (N, P), margins (N,) or None)`` each.
        suptitle: Figure title.
        columns: Panels per row.

    Returns:
        The path written.
    """
    plt = _pyplot()
    n = max(1, len(panels))
    cols = min(columns, n)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 3.8 * rows), squeeze=False)
    for ax, panel in zip(axes.ravel(), panels, strict=False):
        title, pixels, depth, margins = panel
        image_trajectory_axes(ax, camera, pixels, depth, title, margins)
    for ax in axes.ravel()[len(panels) :]:
        ax.axis("off")
    if suptitle:
        fig.suptitle(suptitle, fontsize=10)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110, metadata={"Software": None})
    plt.close(fig)
    return out
