"""Render the static preview in a real headless Chromium and check the screenshot's content.

Needs Debian's ``chromium`` (``.ci/run`` installs it); skipped where /usr/bin/chromium is
absent.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from visway.io.plan_file import load_plan_file
from visway.preview import static_preview
from visway.testing import make_plan_file

CHROMIUM = Path("/usr/bin/chromium")
WIDTH, HEIGHT = 1200, 900

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not CHROMIUM.exists(), reason="needs /usr/bin/chromium (see .ci/run)"),
]


def screenshot(html: Path, png: Path, profile: Path, fragment: str = "") -> np.ndarray:
    """Render ``html`` headless and return the screenshot as (H, W, 3) floats in [0, 1]."""
    import matplotlib.image as mpimg

    cmd = [
        str(CHROMIUM),
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--enable-unsafe-swiftshader",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={profile}",
        f"--window-size={WIDTH},{HEIGHT}",
        "--virtual-time-budget=4000",
        f"--screenshot={png}",
        html.resolve().as_uri() + fragment,
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and png.exists(), proc.stderr[-2000:]
    img = np.asarray(mpimg.imread(png), dtype=np.float64)[..., :3]
    assert img.shape == (HEIGHT, WIDTH, 3)
    return img


def orange(img: np.ndarray) -> np.ndarray:
    """Pixels of the arm's orange (URDF material 0.95 0.55 0.10), under any shading."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (r > 0.35) & (g > 0.3 * r) & (g < 0.8 * r) & (b < 0.3 * r)


def magenta(img: np.ndarray) -> np.ndarray:
    """Pixels of the target's magenta (#d1208f), under any shading."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (r > 0.3) & (g < 0.35 * r) & (b > 0.4 * r) & (b < 0.95 * r)


def window(mask: np.ndarray, uv: np.ndarray, half: int = 20) -> float:
    """Fraction of ``mask`` in a (2 half + 1)^2 window centred on pixel ``uv``."""
    u, v = (int(np.rint(x)) for x in np.asarray(uv).reshape(2))
    assert half <= u < WIDTH - half and half <= v < HEIGHT - half, (u, v)
    return float(mask[v - half : v + half + 1, u - half : u + half + 1].mean())


def centroid(mask: np.ndarray) -> np.ndarray:
    """Mean pixel (u, v) of a mask."""
    ys, xs = np.nonzero(mask)
    return np.array([xs.mean(), ys.mean()])


def joint_origin(doc, q: np.ndarray, joint: int) -> np.ndarray:
    """Base-frame origin of ``joint`` at ``q``."""
    model = doc.robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    return np.array(data.oMi[joint].translation)


def upper_arm(doc, q: np.ndarray) -> np.ndarray:
    """Base-frame midpoint of joints 2 and 3: on the orange upper arm."""
    return (joint_origin(doc, q, 2) + joint_origin(doc, q, 3)) / 2.0


@pytest.fixture(scope="module")
def rendered(tmp_path_factory: pytest.TempPathFactory):
    tmp = tmp_path_factory.mktemp("browser")
    plan_path = make_plan_file(tmp / "plan.json")
    doc = load_plan_file(plan_path)
    html, scene = static_preview(doc)
    page = tmp / "preview.html"
    page.write_text(html, encoding="utf-8")
    start = screenshot(page, tmp / "start.png", tmp / "profile-start")
    end = screenshot(page, tmp / "end.png", tmp / "profile-end", f"#t={scene.duration_s:.6f}")
    return doc, scene, start, end


def test_screenshot_is_not_blank(rendered) -> None:
    _, _, img, _ = rendered
    assert img.std() > 0.08
    colours = np.unique((img * 31).astype(int).reshape(-1, 3), axis=0)
    assert len(colours) > 200


def test_robot_colours_where_the_robot_stands(rendered) -> None:
    doc, scene, img, _ = rendered
    mask = orange(img)
    assert mask.mean() > 0.01  # a good part of the view is the orange arm
    arm = scene.project(upper_arm(doc, doc.q[0]), WIDTH, HEIGHT)[0]
    assert window(mask, arm) > 0.5
    target = scene.project(scene.target_center, WIDTH, HEIGHT)[0]
    assert window(mask, target) < 0.02  # and it is not everywhere


def test_target_box_is_visible(rendered) -> None:
    _, scene, img, _ = rendered
    mask = magenta(img)
    target = scene.project(scene.target_center, WIDTH, HEIGHT)[0]
    assert window(mask, target) > 0.6
    assert mask.mean() > 0.01
    assert np.linalg.norm(centroid(mask) - target) < 60  # the magenta blob is the target


def test_animation_moves_the_robot(rendered) -> None:
    doc, scene, start, end = rendered
    # Opened at "#t=<end>", the page shows the last sample: the orange arm is where the
    # plan's last configuration puts it, and the orange blob moved as predicted.
    arm = scene.project(upper_arm(doc, doc.q[-1]), WIDTH, HEIGHT)[0]
    assert window(orange(end), arm) > 0.5
    predicted = np.mean(
        [
            scene.project(point(doc, doc.q[-1]), WIDTH, HEIGHT)[0]
            - scene.project(point(doc, doc.q[0]), WIDTH, HEIGHT)[0]
            for point in (upper_arm, lambda d, q: joint_origin(d, q, 3))
        ],
        axis=0,
    )
    assert np.linalg.norm(predicted) > 30
    moved = centroid(orange(end)) - centroid(orange(start))
    assert np.linalg.norm(moved) > 0.4 * np.linalg.norm(predicted)
    cosine = moved @ predicted / (np.linalg.norm(moved) * np.linalg.norm(predicted))
    assert cosine > 0.8, (moved, predicted)
