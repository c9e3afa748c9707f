"""The ``visway`` command line: parse, call, print, exit codes.

Exit codes: 0 success; 1 no visible plan, or ``check`` found a violation; 2 bad input
(file, scenario, arguments).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from visway.errors import NoVisiblePlanError, VisWayError

__all__ = ["main"]

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="visway",
        description="Plan eye-in-hand robot motions that keep the target in view.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="plan the paper's built-in experiments")
    demo.add_argument("--out", type=Path, default=Path("out"), help="output folder")
    plan = sub.add_parser("plan", help="plan a scenario (TOML file or built-in name)")
    plan.add_argument("scenario", help="scenario TOML file, or paper_experiment_1 / _2")
    plan.add_argument("--out", type=Path, default=None, help="write plan.json and figures here")
    plan.add_argument("--force", action="store_true", help="overwrite an existing plan.json")
    plan.add_argument("--interpolation", default=None, help="override the interpolation")
    plan.add_argument(
        "--no-waypoints",
        action="store_true",
        help="fail instead of searching waypoints with virtual IBVS",
    )
    check = sub.add_parser("check", help="re-verify a plan.json independently")
    check.add_argument("plan", type=Path)
    check.add_argument(
        "--factor",
        type=float,
        default=10.0,
        help="sampling rate as a multiple of the camera frame rate",
    )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``visway`` console script."""
    args = _parser().parse_args(argv)
    try:
        if args.command == "demo":
            from visway.demo import run_demo

            return run_demo(args.out)
        if args.command == "plan":
            from visway.demo import run_plan

            return run_plan(
                args.scenario,
                args.out,
                force=args.force,
                interpolation=args.interpolation,
                use_waypoints=not args.no_waypoints,
            )
        if args.command == "check":
            from visway.check import run_check

            return run_check(args.plan, args.factor)
    except NoVisiblePlanError as exc:
        print(f"visway: no visible plan: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except VisWayError as exc:
        print(f"visway: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
