"""Plain-text reports of plans for the terminal."""

from __future__ import annotations

import math

import numpy as np

from visway.planning.certificate import Certificate
from visway.planning.results import Candidate, Plan

__all__ = ["candidate_table", "certificate_lines", "plan_summary"]


def _fmt(value: float | None, spec: str) -> str:
    if value is None:
        return "-"
    if not math.isfinite(value):
        return "behind" if value < 0 else "inf"
    return format(value, spec)


def candidate_table(candidates: tuple[Candidate, ...], chosen: int | None = None) -> str:
    """A fixed-width table of IK candidates and their verdicts."""
    header = (
        f"{'#':>2}  {'q [deg]':<44} {'limits':<7} {'visible':<8} {'exit [s]':>8} "
        f"{'margin [px]':>11} {'dist [rad]':>10}  verdict"
    )
    lines = [header, "-" * len(header)]
    for c in candidates:
        q = " ".join(f"{v:7.1f}" for v in np.degrees(c.q))
        margin = _fmt(c.min_margin_px, "11.1f")
        if c.verdict in ("occluded", "collides") and margin == "behind":
            margin = "blocked"
        mark = ""
        if c.index == chosen:
            mark = " <- chosen" if c.visible else " <- goal, reached through waypoints"
        lines.append(
            f"{c.index:>2}  {q:<44} {'ok' if c.within_limits else 'OUT':<7} "
            f"{('yes' if c.visible else 'no') if c.min_margin_px is not None else '-':<8} "
            f"{_fmt(c.first_exit_time_s, '8.2f'):>8} {margin:>11} "
            f"{c.joint_distance:10.3f}  {c.verdict}{mark}"
        )
    return "\n".join(lines)


def _how(plan: Plan) -> str:
    m = plan.margin
    if m is None:
        return " (at the frames)"
    how = "proven for every instant" if m.proven else "refined sampling estimate"
    return f" over the whole motion ({how}; {m.instants} instants, tolerance {m.tolerance_px:g} px)"


def _compiling(plan: Plan) -> str:
    """The part of the planning time spent compiling kernels (an empty Numba cache)."""
    seconds = float(plan.extra.get("compile_s", 0.0))
    if seconds < 0.05:
        return ""
    return f" (of which {seconds:.1f} s compiling kernels, once: they are cached)"


def plan_summary(plan: Plan) -> str:
    """A few lines describing the chosen motion."""
    lines = [
        f"plan '{plan.task_name}': {plan.interpolation}, {plan.waypoint_count} waypoints, "
        f"{plan.trajectory.q.shape[0]} samples over {plan.trajectory.duration:.2f} s",
        f"  visible: {'yes' if plan.visible else 'no'}, min margin "
        f"{_fmt(plan.min_margin_px, '.1f')} px{_how(plan)}",
    ]
    if plan.attempts:
        tried = ", ".join(
            f"{a.strategy} ({a.outcome}, {a.time_s * 1e3:.0f} ms)" for a in plan.attempts
        )
        search = plan.extra.get("search")
        how = f" via {search}" if search else ""
        moved = plan.extra.get("optimised_from")
        if moved is not None:
            how += f", waypoints moved ({moved} inserted -> {plan.waypoint_count - 2})"
        lines.append(
            f"  strategy: {plan.strategy}{how}; tried {tried}; seed {plan.seed}, "
            f"planning time {plan.planning_time_s * 1e3:.0f} ms{_compiling(plan)}"
        )
    if plan.ibvs is not None:
        ib = plan.ibvs
        lines.append(
            f"  virtual IBVS: {ib.outcome} after {ib.iterations} iterations, "
            f"{ib.path_points} path points, min singular value {ib.min_singular_value:.2g}, "
            f"final error {ib.final_pixel_error:.3f} px"
        )
        lines.append(
            f"  data reduction: {ib.path_points} IBVS points -> {plan.waypoint_count} waypoints"
        )
    if plan.certificate is not None:
        lines.extend(certificate_lines(plan.certificate))
    if plan.verification is not None:
        v = plan.verification
        lines.append(
            f"  re-check at {v.factor:g}x frame rate ({v.samples} samples, reference FK): "
            f"{'passed' if v.passed else 'FAILED'}, min margin {_fmt(v.min_margin_px, '.1f')} px"
        )
    return "\n".join(lines)


_LEVEL_TEXT = {
    "sampled": "SAMPLED ONLY (no every-instant bound for this interpolation; not certified)",
    "uncertified": "NOT CERTIFIED",
    "certified": "certified over the whole continuous motion",
    "certified_under_uncertainty": "certified over the whole motion for every model in the "
    "uncertainty set",
}


def certificate_lines(cert: Certificate, limit: int = 12) -> list[str]:
    """The certificate: its level, the set's reduction, one line per segment (at most ``limit``)."""
    lines = [f"  certificate: {_LEVEL_TEXT[cert.level]} ({cert.method})"]
    if cert.uncertainty is not None:
        u = cert.uncertainty
        lines.append(
            f"    uncertainty set: worst-case reduction {u.reduction_px:.2f} px (border "
            f"{u.border_px:.2f} px), depth floor {u.min_depth_m:.3f} m, vertex displacement "
            f"<= {u.displacement_m * 1e3:.2f} mm; worst-case margin "
            f"{_fmt(cert.min_margin_px, '.2f')} px"
        )
    for seg in cert.segments[:limit]:
        verdict = "certified" if seg.certified else f"FAILED ({seg.failed_bound})"
        lines.append(
            f"    segment {seg.segment}: {verdict}, worst margin "
            f"{_fmt(seg.min_margin_px, '.2f')} px, {seg.steps} steps"
        )
    if len(cert.segments) > limit:
        lines.append(f"    ... {len(cert.segments) - limit} more segments")
    return lines
