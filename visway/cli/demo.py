"""``visway demo``: the paper's built-in experiments, planned into one folder each."""

from __future__ import annotations

from pathlib import Path

from visway.cli.places import check_output_dir
from visway.cli.plan import run_plan
from visway.io.scenario import BUILTIN_SCENARIOS

__all__ = ["run_demo"]


def run_demo(out: Path) -> int:
    """Plan every built-in experiment into ``out/<name>/`` (overwriting earlier demo output).

    Raises:
        OutputPlaceError: ``out`` cannot be written (checked before anything is planned).
    """
    check_output_dir(out, "--out")
    code = 0
    for name in BUILTIN_SCENARIOS:
        if not _available(name):
            continue
        code = max(
            code, run_plan(name, out / name, force=True, preview_html=True, compare_damping=True)
        )
        print()
    return code


def _available(name: str) -> bool:
    from importlib import resources

    return resources.files("visway.data").joinpath(f"{name}.toml").is_file()
