"""Planner settings: which strategies to try, in what order, within what time budget."""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from typing import Any

from visway._checks import number_in_range
from visway.errors import InvalidInputError
from visway.planning.constrained_ibvs import ConstrainedIbvsOptions
from visway.planning.motion_check import MotionCheckOptions
from visway.planning.sampling import SamplingOptions
from visway.planning.waypoints import WaypointOptions
from visway.vision.uncertainty_set import ModelUncertainty

__all__ = ["DEFAULT_STRATEGIES", "STRATEGY_NAMES", "PlannerOptions"]

#: Every strategy, in the order the planner tries them.
STRATEGY_NAMES = ("direct", "ibvs", "constrained_ibvs", "sampling")
#: What :class:`PlannerOptions` tries by default: all of them.
DEFAULT_STRATEGIES = STRATEGY_NAMES


@dataclass(frozen=True)
class PlannerOptions:
    """Planner settings.

    Attributes:
        verify_factor: Re-check the returned plan with the reference implementation at this
            multiple of the frame rate (1 to 10,000); ``None`` skips the re-check.
        use_waypoints: When no IK solution keeps the target in view, try the strategies
            after ``direct`` (otherwise raise :class:`NoVisiblePlanError`).
        strategies: The strategies to try, in :data:`STRATEGY_NAMES` order: ``direct`` (the
            IK candidates), ``ibvs`` (the paper's virtual IBVS and eq. 13 recursion),
            ``constrained_ibvs`` (IBVS as a QP with joint-limit and image constraints) and
            ``sampling`` (informed waypoints, then RRT-Connect).
        time_budget_s: Wall time [s] the strategies after ``direct`` may take together
            (0.01 to 3,600), less the time Numba spends compiling kernels
            (:mod:`visway.planning.budget`); the sampling search stops when it runs out.
        seed: Seed of the randomised strategies (a non-negative integer).
        shorten: Shorten every waypoint plan to the fewest waypoints the controller connects
            visibly (then the shortest joint distance among those). The paper's built-in
            experiments turn it off, so their plans stay the paper's.
        waypoints: Settings of the waypoint search and its IBVS run.
        constrained: Settings of the constrained IBVS.
        sampling: Settings of the joint-space search.
        motion: Settings of the continuous-motion margin every accepted motion must pass
            (:mod:`visway.planning.motion_check`).
        certify: Require a certificate for every segment (:mod:`visway.planning.certificate`):
            an interpolation without an every-instant bound (``hermite``) is refused with a
            :class:`~visway.errors.CertificationError` before any work.
        uncertainty: The model uncertainty set the plan must hold for
            (:class:`~visway.vision.uncertainty.ModelUncertainty`); its worst-case
            reduction is subtracted from every margin. None: the model is exact.
    """

    verify_factor: float | None = 10.0
    use_waypoints: bool = True
    strategies: tuple[str, ...] = DEFAULT_STRATEGIES
    time_budget_s: float = 2.0
    seed: int = 0
    shorten: bool = True
    waypoints: WaypointOptions = field(default_factory=WaypointOptions)
    constrained: ConstrainedIbvsOptions = field(default_factory=ConstrainedIbvsOptions)
    sampling: SamplingOptions = field(default_factory=SamplingOptions)
    motion: MotionCheckOptions = field(default_factory=MotionCheckOptions)
    certify: bool = False
    uncertainty: ModelUncertainty | None = None

    def __post_init__(self) -> None:
        if self.verify_factor is not None:
            number_in_range(self.verify_factor, 1.0, 10_000.0, "verify_factor")
        number_in_range(self.time_budget_s, 0.01, 3600.0, "time_budget_s", "s")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InvalidInputError(
                f"seed must be a non-negative integer, got {self.seed!r}",
                received=self.seed,
                expected="integer >= 0",
            )
        object.__setattr__(self, "strategies", _strategies(self.strategies))
        for name, kind in (
            ("waypoints", WaypointOptions),
            ("constrained", ConstrainedIbvsOptions),
            ("sampling", SamplingOptions),
            ("motion", MotionCheckOptions),
        ):
            _require(getattr(self, name), kind, name)
        if not isinstance(self.certify, bool):
            raise InvalidInputError(
                f"certify must be True or False, got {self.certify!r}",
                received=self.certify,
                expected="bool",
            )
        if self.uncertainty is not None:
            _require(self.uncertainty, ModelUncertainty, "uncertainty")


def _require(value: Any, kind: type, name: str) -> None:
    if not isinstance(value, kind):
        raise InvalidInputError(
            f"{name} must be a {kind.__name__}, got {type(value).__name__}",
            received=type(value).__name__,
            expected=kind.__name__,
        )


def _strategies(value: Any) -> tuple[str, ...]:
    items = (value,) if isinstance(value, str) else tuple(value)
    for item in items:
        if item not in STRATEGY_NAMES:
            close = difflib.get_close_matches(str(item), STRATEGY_NAMES, n=1)
            hint = f" Did you mean '{close[0]}'?" if close else ""
            raise InvalidInputError(
                f"unknown strategy {item!r}; valid: {', '.join(STRATEGY_NAMES)}.{hint}",
                received=item,
                expected=STRATEGY_NAMES,
            )
    if not items or len(set(items)) != len(items):
        raise InvalidInputError(
            f"strategies must name each strategy at most once, got {list(items)}",
            received=list(items),
            expected="a non-empty subset of " + ", ".join(STRATEGY_NAMES),
        )
    return tuple(s for s in STRATEGY_NAMES if s in items)
