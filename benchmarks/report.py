"""Turn pytest-benchmark's JSON (``--benchmark-json``) into ``benchmarks/RESULTS.md``.

Usage: ``python benchmarks/report.py [bench.json] [RESULTS.md]``.
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent

from benchmarks.baselines import peer_available  # noqa: E402
from benchmarks.common import machine  # noqa: E402

#: Profile notes quoted where a goal is missed (measured while doing the speed work).
PROFILE_NOTES = {
    "kernel": (
        "Profile: the kernel runs a block of 256 samples joint by joint so the arithmetic "
        "vectorises (AVX2, 4 doubles); 12 scalar libm sin/cos calls per sample (6 joints) "
        "remain and alone cost about 55-65 ns per sample on this machine, the rest "
        "(~30-40 ns) is the chain products and the 8-vertex projection. Timings at N=1e5 "
        "are the most exposed to the concurrent load: one call lasts ~10 ms, longer than a "
        "scheduler slice, so on a shared 2-core machine most calls are preempted while the "
        "~0.1 ms calls at N=1e3/1e4 mostly are not; the 'min per unit' column of the "
        "N=1e5 case (an unpreempted call) is the figure to compare with the goal."
    ),
    "ik": (
        "Profile: `a465_ik` runs the closed form in a Numba kernel (`a465_ik_kernel`: 8 "
        "branches, each checked against the forward kinematics); what remains is the Python "
        "call, the input check and the result array."
    ),
    "plan1": (
        "Profile: the plan of experiment 1 is Python orchestration (pose chain, the IK above, "
        "joint-limit checks, Trajectory objects, candidate records); since issue 18 every "
        "accepted motion also carries the proof that it is visible at every instant (about "
        "1,070 checked instants, ~2 ms here: see the 'motion check' cases), which is most of "
        "the time now; the 1 ms goal predates that guarantee."
    ),
    "plan2": (
        "Profile: ~1,060 IBVS iterations at ~4 us each (camera pose and Jacobian, the 8-vertex "
        "interaction matrix and its normal equations, the eigenvalues of the 6x6 Gram matrix "
        "J J^T for the damping, two 6x6 solves); the remaining time is the candidate checks, "
        "the waypoint recursion and Python orchestration. Since issues 18 and 12 the "
        "recursion proves every segment visible at every instant (~4 ms for the final "
        "motion: 'motion check' cases) and the plan is offered to the fewest-waypoint "
        "shortening (each hop tried is proven too); the 10 ms goal predates both. The "
        "baseline runs the IBVS steps per iteration in NumPy + Pinocchio."
    ),
    "certify": (
        "Profile (timeit on paper_experiment_1, 2026-12-25): one kernel call per motion, "
        "about 5 us for a motion with no step (Numba's dispatch of the eleven arguments and "
        "the boxed result ~3.8 us, the buffers, the two waypoints' geometry), then the "
        "series bound's walk: 3 points yes/no (12 us), 4 resolved to 0.5 px (18 us). Around "
        "the call, ~7 us of Python (the interpolator's checked plan ~2.6 us, the kernel's "
        "wrapper ~1 us, the certificate ~1.2 us, the result and the worst instant's time). "
        "The figures move by up to 2x between days on this shared machine: compare the "
        "ratio to the frame-rate sampling check of the same run."
    ),
    "cold": (
        "Profile: a fresh process spends its time importing Pinocchio, NumPy, SciPy and "
        "Numba and loading the cached kernels; with an empty cache every kernel is compiled."
    ),
}


def _fmt_time(seconds: float) -> str:
    if seconds >= 1.0:
        return f"{seconds:.3f} s"
    if seconds >= 1e-3:
        return f"{seconds * 1e3:.3f} ms"
    if seconds >= 1e-6:
        return f"{seconds * 1e6:.2f} us"
    return f"{seconds * 1e9:.1f} ns"


def _rows(data: dict[str, Any]) -> dict[str, list[dict[str, Any]]]:
    cases: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for b in data["benchmarks"]:
        info = b.get("extra_info", {})
        if "case" not in info:
            continue
        st = b["stats"]
        per = int(info.get("per", 1))
        cases[info["case"]].append(
            {
                "variant": info["variant"],
                "median": st["median"],
                "per_unit": st["median"] / per,
                "unit": info.get("unit", "call"),
                "rounds": st["rounds"],
                "iterations": st.get("iterations", 1),
                "min": st["min"],
                "iqr": st["iqr"],
                "info": info,
            }
        )
    return cases


def _find(rows: list[dict[str, Any]], prefix: str) -> dict[str, Any] | None:
    return next((r for r in rows if r["variant"].startswith(prefix)), None)


def _goal_lines(cases: dict[str, list[dict[str, Any]]]) -> list[str]:
    out = ["| case | goal | measured | verdict |", "|---|---|---|---|"]
    missed: list[str] = []

    def add(case: str, goal: str, measured: str, ok: bool | None, note: str | None) -> None:
        verdict = "n/a" if ok is None else ("met" if ok else "**missed**")
        out.append(f"| {case} | {goal} | {measured} | {verdict} |")
        if ok is False and note and not any(m.endswith(note) or note.endswith(m) for m in missed):
            missed.append(note)

    base_1e3 = _find(cases.get("visibility kernel, N=1000", []), "baseline")
    for n in (1000, 100000):
        rows = cases.get(f"visibility kernel, N={n}", [])
        v = _find(rows, "visway")
        if v is None:
            continue
        ns = v["per_unit"] * 1e9
        add(
            f"visibility kernel N={n}",
            "<= 100 ns/sample",
            f"{ns:.1f} ns/sample",
            ns <= 100,
            f"Kernel N={n}: {ns - 100:+.1f} ns over. " + PROFILE_NOTES["kernel"],
        )
        if base_1e3:
            ratio = base_1e3["per_unit"] / v["per_unit"]
            add(
                f"visibility kernel N={n}",
                ">= 100x Pinocchio+NumPy loop (per sample, N=1000)",
                f"{ratio:.0f}x",
                ratio >= 100,
                PROFILE_NOTES["kernel"],
            )
        before = _find(rows, "before")
        if before:
            add(
                f"visibility kernel N={n}",
                "speed-up over the pre-issue kernel (reported)",
                f"{before['per_unit'] / v['per_unit']:.2f}x",
                None,
                None,
            )
    for case, rows in cases.items():
        if case.startswith("batch"):
            par, one = _find(rows, "visway"), _find(rows, "baseline")
            if par and one:
                ratio = one["median"] / par["median"]
                add(
                    case,
                    ">= 1.7x the one-thread figure (2 cores)",
                    f"{ratio:.2f}x",
                    ratio >= 1.7,
                    f"Batch: {ratio:.2f}x against 1.7x. The two threads only reach the goal "
                    "when the second core is free: check the load average of the run (another "
                    "process on the machine takes the second thread's core).",
                )
    rows = cases.get("A465 IK, one pose, all solutions", [])
    v, peer = _find(rows, "visway a465_ik"), _find(rows, "peer")
    if v:
        us = v["median"] * 1e6
        add(
            "A465 IK (a465_ik)",
            "<= 5 us per pose",
            f"{us:.1f} us",
            us <= 5,
            f"IK: {us / 5:.1f}x over the 5 us goal. " + PROFILE_NOTES["ik"],
        )
        if peer:
            add(
                "A465 IK (a465_ik)",
                "ratio to RTB analytic_ik().solve (reported)",
                f"{peer['median'] / v['median']:.1f}x faster",
                None,
                None,
            )
    for key, case, goal_s, factor in (
        ("plan1", "experiment 1, whole plan", 1e-3, None),
        ("plan2", "experiment 2, whole plan", 10e-3, 20.0),
    ):
        rows = cases.get(case, [])
        v = _find(rows, "visway plan(verify_factor=None)")
        vd = _find(rows, "visway plan(verify_factor=10.0)")
        base = _find(rows, "baseline")
        peer = _find(rows, "peer")
        if v:
            add(
                f"{case}, verify_factor=None",
                f"<= {_fmt_time(goal_s)} warm",
                _fmt_time(v["median"]),
                v["median"] <= goal_s,
                f"{case}: {_fmt_time(v['median'] - goal_s)} over. " + PROFILE_NOTES[key],
            )
        if vd:
            add(
                f"{case}, default (verify_factor=10)",
                f"<= {_fmt_time(goal_s)} warm (reported)",
                _fmt_time(vd["median"]),
                None,
                None,
            )
        if v and base:
            ratio = base["median"] / v["median"]
            if factor:
                add(
                    f"{case}, verify_factor=None",
                    f">= {factor:g}x Pinocchio+NumPy loop",
                    f"{ratio:.1f}x",
                    ratio >= factor,
                    PROFILE_NOTES[key],
                )
            else:
                add(
                    f"{case}, verify_factor=None",
                    "ratio to Pinocchio+NumPy loop (reported)",
                    f"{ratio:.1f}x",
                    None,
                    None,
                )
        if v and peer:
            add(
                f"{case}, verify_factor=None",
                "ratio to RTB + MVTB (reported)",
                f"{peer['median'] / v['median']:.1f}x",
                None,
                None,
            )
    for case, rows in sorted(cases.items()):
        if not case.startswith("certificate, "):
            continue
        base = _find(rows, "baseline: frame-rate sampling check")
        for prefix in ("visway certificate yes/no", "visway certificate, path"):
            v = _find(rows, prefix)
            if v is None:
                continue
            what = "yes/no" if "yes/no" in prefix else "resolved (0.5 px)"
            add(
                f"{case}, {what}",
                "<= 30 us per segment, one core",
                _fmt_time(v["per_unit"]),
                v["per_unit"] <= 30e-6,
                f"{case}, {what}: {_fmt_time(v['per_unit'] - 30e-6)} per segment over. "
                + PROFILE_NOTES["certify"],
            )
            if base:
                add(
                    f"{case}, {what}",
                    "ratio to the frame-rate sampling check (reported; goal --certify <= 2x)",
                    f"{v['median'] / base['median']:.2f}x",
                    None,
                    None,
                )
    rows = cases.get("cold start, fresh process", [])
    warm, empty = _find(rows, "visway, Numba cache warm"), _find(rows, "visway, Numba cache empty")
    if warm:
        add(
            "cold start",
            "<= 2 s, Numba cache warm",
            _fmt_time(warm["median"]),
            warm["median"] <= 2.0,
            PROFILE_NOTES["cold"],
        )
    if empty:
        add("cold start", "empty Numba cache (reported)", _fmt_time(empty["median"]), None, None)
    if missed:
        out += ["", "### Missed goals: by how much, and what the profile shows", ""]
        out += [f"- {m}" for m in missed]
    return out


def render(data: dict[str, Any], mach: dict[str, str]) -> str:
    """The Markdown report."""
    cases = _rows(data)
    lines = [
        "# Benchmark results",
        "",
        "Generated by `make bench` (`pytest benchmarks --benchmark-json=...` then "
        "`python benchmarks/report.py`) from a real run; do not edit by hand. "
        "How to read the figures: `docs/performance.md`.",
        "",
        f"Run: {data.get('datetime', '?')}",
        "",
        "## Machine",
        "",
        "| | |",
        "|---|---|",
    ]
    run_machine = data.get("machine_info", {})
    lines.append(
        f"| CPU | {mach.get('cpu')} ({run_machine.get('cpu', {}).get('arch_string_raw', '')}) |"
    )
    keys = (
        "cores",
        "numba_threads",
        "python",
        "numpy",
        "numba",
        "pinocchio",
        "roboticstoolbox-python",
        "machinevision-toolbox-python",
        "pytest-benchmark",
        "platform",
    )
    lines += [f"| {k} | {mach.get(k, '?')} |" for k in keys]
    load_start = data.get("load_at_start", "?")
    lines.append(f"| load average (1/5/15 min) at start of run | {load_start} |")
    lines.append(f"| load average when the report was written | {mach.get('load_avg')} |")
    lines.append(
        f"| busiest processes when the report was written | {mach.get('top_processes', '?')} |"
    )
    reason = peer_available()
    lines += [
        "",
        "The machine has 2 cores that may be shared with other work (the load average above "
        "says how busy it was), so figures are medians and ratios are taken between cases "
        "measured in the same run.",
        "",
        "Peer toolchain (Robotics Toolbox + Machine Vision Toolbox): "
        + (
            "installed, peer cases ran."
            if reason is None
            else f"**not available**: `{reason}`; peer cases were skipped."
        ),
        "",
        "## Goals",
        "",
    ]
    lines += _goal_lines(cases)
    lines += [
        "",
        "## All cases",
        "",
        "Ratio: the variant's median over the case's visway median (> 1: visway is faster).",
        "",
        "| case | variant | median | per unit | min per unit | rounds x iterations | IQR | ratio |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for case in sorted(cases):
        rows = cases[case]
        ref = _find(rows, "visway")
        for r in rows:
            ratio = f"{r['per_unit'] / ref['per_unit']:.2f}" if ref else ""
            per = f"{_fmt_time(r['per_unit'])}/{r['unit']}" if r["unit"] != "call" else ""
            per_min = _fmt_time(r["min"] / int(r["info"].get("per", 1)))
            extra = {
                k: v for k, v in r["info"].items() if k not in ("case", "variant", "per", "unit")
            }
            note = f" ({', '.join(f'{k}={v}' for k, v in extra.items())})" if extra else ""
            lines.append(
                f"| {case} | {r['variant']}{note} | {_fmt_time(r['median'])} | {per} | {per_min} | "
                f"{r['rounds']} x {r['iterations']} | {_fmt_time(r['iqr'])} | {ratio} |"
            )
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> int:
    src = Path(argv[1]) if len(argv) > 1 else HERE / "bench.json"
    dst = Path(argv[2]) if len(argv) > 2 else HERE / "RESULTS.md"
    data = json.loads(src.read_text())
    load_file = src.with_suffix(".load")
    if load_file.is_file():
        data["load_at_start"] = load_file.read_text().strip()
    dst.write_text(render(data, machine()))
    print(f"wrote {dst}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
