"""Per-segment certificates of a motion: the every-instant proof, segment by segment.

The certificate restates what :func:`visway.planning.motion_check.motion_margin` established
(conservative advancement: every checked interval carries a proven lower bound on the margin
anywhere inside it, from the chain's geometry or the Cartesian path) as one verdict per
segment, with the worst certified margin and the number of advancement steps, and names the
bound that failed where one did. Interpolations without a bound (``hermite``) are
``sampled_only``: their certificate says so and certifies nothing.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

from visway.errors import CertificationError
from visway.planning.motion_check import MotionMargin
from visway.vision.uncertainty import UncertaintyMargin

__all__ = [
    "CERTIFICATE_LEVELS",
    "FAILED_BOUNDS",
    "Certificate",
    "SegmentCertificate",
    "certificate_from",
]

#: What a plan carries, weakest first.
CERTIFICATE_LEVELS = ("uncertified", "sampled", "certified", "certified_under_uncertainty")
#: Which bound failed in a segment that is not certified.
FAILED_BOUNDS = ("image_border", "near_plane", "instant_limit", "sampled_only")
_METHODS = {"bound": "conservative_advancement", "refined_sampling": "refined_sampling"}


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


class SegmentCertificate(NamedTuple):
    """The verdict on one segment (between two waypoints).

    Attributes:
        segment: 0-based index.
        certified: Every vertex stays inside the image minus the border (for every model
            of the uncertainty set, when one was given) at every instant of the segment.
        min_margin_px: The worst certified margin [px] (a proven lower bound; for a
            ``sampled_only`` segment the estimate); ``inf`` for a segment of zero duration,
            ``-inf`` when a vertex may reach the near plane.
        steps: Advancement steps: the checked intervals the segment was cut into.
        failed_bound: None when certified, else one of :data:`FAILED_BOUNDS`.
    """

    segment: int
    certified: bool
    min_margin_px: float
    steps: int
    failed_bound: str | None

    def to_dict(self) -> dict[str, Any]:
        """One entry of ``certificate.segments`` in a plan file."""
        return {
            "segment": self.segment,
            "certified": self.certified,
            "min_margin_px": _finite(self.min_margin_px),
            "steps": self.steps,
            "failed_bound": self.failed_bound,
        }


class Certificate(NamedTuple):
    """The certificate of a whole motion.

    Attributes:
        method: ``conservative_advancement`` (a proof) or ``refined_sampling`` (none).
        level: One of :data:`CERTIFICATE_LEVELS`.
        certified: Every segment is certified.
        min_margin_px: The worst certified margin over the motion [px].
        tolerance_px: Largest amount [px] the certified margin lies below the true minimum.
        instants: Instants checked.
        segments: One verdict per segment.
        uncertainty: The uncertainty set and its reduction, when one was given.
    """

    method: str
    level: str
    certified: bool
    min_margin_px: float
    tolerance_px: float
    instants: int
    segments: tuple[SegmentCertificate, ...]
    uncertainty: UncertaintyMargin | None = None

    def failure(self) -> CertificationError | None:
        """The error naming the first segment that failed and its bound, or None."""
        if self.method != "conservative_advancement":
            return CertificationError(
                "the motion is sampled only: its interpolation has no every-instant bound "
                "(hermite); use joint_linear, lspb, quintic, joint_sequential or "
                "cartesian_linear to certify",
                segment=None,
                bound="sampled_only",
                received=self.method,
                expected="conservative_advancement",
            )
        for seg in self.segments:
            if not seg.certified:
                what = {
                    "image_border": f"the margin bound falls to {seg.min_margin_px:.2f} px "
                    "(below the border)",
                    "near_plane": "a vertex may reach the near plane (depth floor)",
                    "instant_limit": "the advancement ran out of instants before it closed",
                }[str(seg.failed_bound)]
                under = " for the uncertainty set" if self.uncertainty is not None else ""
                return CertificationError(
                    f"segment {seg.segment} is not certified{under}: {what} after "
                    f"{seg.steps} steps",
                    segment=seg.segment,
                    bound=str(seg.failed_bound),
                    received=_finite(seg.min_margin_px),
                    expected="margin >= 0 px at every instant",
                )
        return None

    def require(self) -> None:
        """Raise the :class:`CertificationError` of :meth:`failure`, if any."""
        error = self.failure()
        if error is not None:
            raise error

    def to_dict(self) -> dict[str, Any]:
        """The ``certificate`` object of a plan file."""
        return {
            "method": self.method,
            "level": self.level,
            "certified": self.certified,
            "min_margin_px": _finite(self.min_margin_px),
            "tolerance_px": self.tolerance_px,
            "instants": self.instants,
            "segments": [s.to_dict() for s in self.segments],
        }


def _failed(bound: bool, value: float, complete: bool) -> str | None:
    """The bound that failed in a segment of margin ``value`` [px], or None (certified)."""
    if not bound:
        return "sampled_only"
    if value == -math.inf:
        return "near_plane"
    if not value >= 0.0:
        return "image_border"
    if not complete:
        return "instant_limit"
    return None


def certificate_from(
    margin: MotionMargin, uncertainty: UncertaintyMargin | None = None
) -> Certificate:
    """The certificate of a motion from its established margin.

    Args:
        margin: What :func:`visway.planning.motion_check.motion_margin` established (with
            the border and near plane of the uncertainty set, when one was given).
        uncertainty: The set's reduction the margin was established under, or None.
    """
    segments = []
    steps = margin.segment_steps.tolist()
    done = margin.segment_complete.tolist()
    bound = margin.method == "bound"
    certified = bool(margin.complete)
    for j, value in enumerate(margin.segment_min_px.tolist()):
        failed = _failed(bound, value, done[j])
        certified = certified and failed is None
        segments.append(SegmentCertificate(j, failed is None, value, steps[j], failed))
    certified = certified and bool(segments)
    if margin.method != "bound":
        level = "sampled"
    elif not certified:
        level = "uncertified"
    elif uncertainty is not None and not uncertainty.uncertainty.exact:
        level = "certified_under_uncertainty"
    else:
        level = "certified"
    return Certificate(  # by position: the fields in order (a per-motion cost)
        _METHODS[margin.method],
        level,
        certified,
        margin.min_margin_px,
        margin.tolerance_px,
        margin.instants,
        tuple(segments),
        uncertainty,
    )
