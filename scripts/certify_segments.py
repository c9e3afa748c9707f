"""Certificates of random segments against a dense check (issue 15's checks).

Over ``--count`` random segments (A465 and UR5, every certifiable interpolation, a box
0.3-0.9 m in front of the camera, 0.001-0.25 rad per joint or ``--spread``; :func:`visway.testing.
check_random_segment`): a certified segment must have no violation at 1,000 (``--dense``) evenly
spaced instants (and no dense margin below its certified margin), the measured fall of the margin
must never exceed the bound's (the largest ratio is printed), and the share of segments that
the dense check finds visible with at least 5 px that the certificate certifies is printed.
Run: ``python scripts/certify_segments.py --count 10000``.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from visway.errors import InterpolationError
from visway.kinematics.robot import Robot
from visway.planning.motion_check import CERTIFIABLE_INTERPOLATIONS
from visway.testing import check_random_segment


def main() -> None:
    """Run the segments and print the counts."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--count", type=int, default=10_000)
    parser.add_argument("--seed", type=int, default=15)
    parser.add_argument(
        "--cartesian-count",
        type=int,
        default=500,
        help="cartesian_linear segments on top (IK at every instant: about 0.3 s each)",
    )
    parser.add_argument("--spread", type=float, default=0.25, help="largest offset per joint [rad]")
    parser.add_argument("--dense", type=int, default=1000, help="instants of the dense check")
    args = parser.parse_args()
    robots = {"a465": Robot.a465(), "ur5": Robot.from_name("ur5")}
    names = sorted(CERTIFIABLE_INTERPOLATIONS - {"cartesian_linear"})
    rng = np.random.default_rng(args.seed)
    started = time.perf_counter()
    rows = []
    jobs = [names[k // 2 % len(names)] for k in range(args.count)]
    jobs += ["cartesian_linear"] * args.cartesian_count
    skipped = 0
    for k, name in enumerate(jobs):
        robot = robots["a465" if k % 2 == 0 else "ur5"]
        try:
            rows.append(check_random_segment(rng, robot, name, args.dense, args.spread))
        except InterpolationError:  # the Cartesian line leaves the workspace or changes branch
            skipped += 1
    wrong = [r for r in rows if r.certified and r.dense_min_px < r.certified_margin_px - 1e-9]
    violations = [r for r in rows if r.certified and r.dense_min_px < 0.0]
    ratios = [r.rate_ratio for r in rows if math.isfinite(r.rate_ratio)]
    clear = [r for r in rows if r.dense_min_px >= 5.0]
    certified_clear = [r for r in clear if r.certified]
    print(f"segments: {len(rows)} ({time.perf_counter() - started:.0f} s)")
    for name in sorted(set(jobs)):
        mine = [r for r in rows if r.interpolation == name]
        print(f"  {name}: {len(mine)}, certified {sum(r.certified for r in mine)}")
    print(f"cartesian_linear lines that could not be interpolated (skipped): {skipped}")
    print(f"certified: {sum(r.certified for r in rows)}")
    print(f"certified with a dense violation: {len(violations)}")
    print(f"certified with a dense margin below the certified margin: {len(wrong)}")
    print(
        f"largest measured fall / bound fall (one-interval joint_linear bound, "
        f"{len(ratios)} segments): {max(ratios):.4f}"
    )
    print(
        f"visible with >= 5 px at {args.dense} instants: {len(clear)}, certified: "
        f"{len(certified_clear)} ({100.0 * len(certified_clear) / max(len(clear), 1):.2f} %)"
    )


if __name__ == "__main__":
    main()
