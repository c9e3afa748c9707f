"""Limits on work (private): beyond them a :class:`WorkLimitError` before any work starts.

The inventory, with what each costs, is ``docs/errors.md``. The file limits (size, nesting)
are in :mod:`visway._files`.
"""

from __future__ import annotations

from visway.errors import WorkLimitError

__all__ = [
    "MAX_BOXES",
    "MAX_POINTS",
    "MAX_SAMPLES",
    "MAX_SAMPLES_PER_MOTION",
    "MAX_VERTICES",
    "MAX_WAYPOINTS",
    "check_count",
]

#: Boxes of one target. Memory grows with the vertices times the checked instants: 1,000
#: boxes took 2 GB on the side-view example, 10,000 took 19 GB, 100,000 ran out of memory.
MAX_BOXES = 1_000
#: Vertices of one target (8 per box).
MAX_VERTICES = 8 * MAX_BOXES
#: Points of one image-point or model-point CSV file.
MAX_POINTS = 10_000
#: Waypoints of one motion (a plan file).
MAX_WAYPOINTS = 10_000
#: Samples of one motion at the camera frame rate (frame rate times duration).
MAX_SAMPLES_PER_MOTION = 1_000_000
#: Samples of any one sampled trajectory, re-checks at a multiple of the frame rate included.
MAX_SAMPLES = 10_000_000


def check_count(count: int, limit: int, what: str, where: str = "") -> int:
    """``count`` if it is within ``limit``; else a :class:`WorkLimitError`.

    Args:
        count: How many there are (or would be).
        limit: The most accepted.
        what: What is counted, plural (``"boxes"``).
        where: Prefix naming the place (a key or a file), e.g. ``"target.boxes: "``.

    Raises:
        WorkLimitError: ``count > limit``.
    """
    if count > limit:
        raise WorkLimitError(
            f"{where}{count:,} {what}, more than the {limit:,} visway accepts "
            "(limits on work: docs/errors.md)",
            received=count,
            expected=f"at most {limit:,} {what}",
        )
    return count
