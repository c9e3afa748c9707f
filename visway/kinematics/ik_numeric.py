"""Numeric inverse kinematics: every solution of a flange pose, for any serial arm.

Deterministic multi-start damped least squares on the flange chain
(:attr:`visway.kinematics.robot.Robot.flange_chain`), compiled with Numba (``ik_dls_runs`` and
``ik_distinct_rows`` in :mod:`visway._kernels`):

* seeds: scrambled Halton points (fixed by ``seed``) inside the joint limits, the same
  for every pose; a revolute joint whose range exceeds one turn is seeded over the one
  turn around its mid-range;
* step: ``dq = (J^T J + lambda I)^-1 J^T e`` with ``e`` the flange pose error in the
  flange frame (position [m], rotation vector [rad]), ``J`` the flange Jacobian in the
  same frame and the error-based damping ``lambda = damping * e^T e + 1e-12``
  (Levenberg-Marquardt after Sugihara, 2011: Gauss-Newton near a solution); a step longer
  than ``max_step`` on some joint is scaled down; revolute angles are then wrapped to the
  turn around their mid-range and every joint is clamped to its limits;
* accepted: position and rotation error below ``tolerance``, then checked again by
  forward kinematics;
* de-duplicated: two solutions are one when every joint differs by less than
  ``duplicate_tolerance`` (revolute joints modulo 2 pi); with ``turn_equivalents``
  each one comes back with every ``+- 2 pi k`` variant its limits allow (a full turn of a
  joint is another motion for the interpolating controller).

Redundant arms (more than 6 joints): besides ``restarts`` free runs, one joint
(``free_joint``) is held at ``sweep`` values spread over its range while the others are
solved (``sweep_restarts`` seeds each), so the solutions spread along the self-motion;
of more than ``max_solutions`` distinct ones the farthest-point subset (joint space) is
kept.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from visway._checks import integer_at_least, positive_number
from visway._kernels import DlsParams, camera_poses, ik_distinct_rows, ik_dls_runs
from visway.errors import InvalidInputError
from visway.geometry import as_transform
from visway.typing import FloatArray

if TYPE_CHECKING:
    from visway.kinematics.chain import KinematicChain
    from visway.kinematics.limits import JointLimits

__all__ = ["NumericIk", "NumericIkSolver", "halton"]

_TWO_PI = 2.0 * math.pi


def halton(count: int, dim: int, seed: int) -> FloatArray:
    """Scrambled Halton points (count, dim) in [0, 1): one random digit permutation per axis.

    Args:
        count: Number of points.
        dim: Dimension (any; axis ``j`` uses the ``j``-th prime as base).
        seed: Seed of the digit permutations.
    """
    rng = np.random.default_rng(seed)
    primes: list[int] = []
    candidate = 2
    while len(primes) < dim:
        if all(candidate % p for p in primes):
            primes.append(candidate)
        candidate += 1
    out = np.zeros((count, dim))
    index = np.arange(1, count + 1)
    for j, base in enumerate(primes):
        perm = rng.permutation(base)
        k = index.copy()
        scale = 1.0 / base
        for _ in range(math.ceil(45.0 / math.log2(base))):
            out[:, j] += perm[k % base] * scale
            k //= base
            scale /= base
    return out


@dataclass(frozen=True)
class NumericIk:
    """Settings of the numeric IK enumerator (see the module text for the method).

    Attributes:
        restarts: Seeds per pose (per swept value on redundant arms).
        seed: Seed of the scrambled Halton sequence (same settings, same solutions).
        tolerance: Accepted flange pose error: position [m] and rotation [rad].
        max_iterations: DLS iterations per seed.
        damping: Weight ``w`` of the damping ``lambda = w e^T e + 1e-12``.
        max_step: Longest joint step per iteration [rad]; longer steps are scaled down.
        max_solutions: Most distinct solutions (modulo 2 pi) returned; the
            farthest-point subset is kept when more are found.
        free_joint: Joint (0-based) swept on redundant arms; default the third joint
            (index 2: the upper-arm rotation of Panda-like arms).
        sweep: Values of ``free_joint`` tried (redundant arms only).
        sweep_restarts: Seeds per swept value (redundant arms; ``restarts`` more seeds
            run with no joint held).
        duplicate_tolerance: Per-joint distance [rad] below which two solutions are one.
        turn_equivalents: Also return the ``+- 2 pi k`` variants inside the limits.
    """

    restarts: int = 64
    seed: int = 0
    tolerance: float = 1e-10
    max_iterations: int = 100
    damping: float = 0.05
    max_step: float = 1.0
    max_solutions: int = 16
    free_joint: int | None = None
    sweep: int = 12
    sweep_restarts: int = 16
    duplicate_tolerance: float = 1e-6
    turn_equivalents: bool = True

    def __post_init__(self) -> None:
        for name in ("restarts", "max_iterations", "max_solutions", "sweep", "sweep_restarts"):
            integer_at_least(getattr(self, name), 1, f"NumericIk.{name}")
        for name in ("tolerance", "duplicate_tolerance", "damping", "max_step"):
            positive_number(getattr(self, name), f"NumericIk.{name}")

    def bind(self, chain: KinematicChain, limits: JointLimits) -> NumericIkSolver:
        """A solver for one arm: ``chain`` must end at the flange (tip = flange frame)."""
        return NumericIkSolver(self, chain, limits)


class NumericIkSolver:
    """:class:`NumericIk` bound to a flange chain and its limits; call it with a pose.

    Args:
        settings: The enumerator settings.
        chain: The flange chain (:attr:`visway.kinematics.robot.Robot.flange_chain`).
        limits: Joint limits; solutions are inside them.
    """

    def __init__(self, settings: NumericIk, chain: KinematicChain, limits: JointLimits) -> None:
        self.settings = settings
        self.chain = chain
        # Plain tuples, not the NamedTuples: Numba types them faster (see visway._kernels).
        self._kernel_chain = chain.kernel_chain().astuple()
        n = int(chain.joint_types.shape[0])
        if limits.dof != n:
            raise InvalidInputError(
                f"limits have {limits.dof} joints, the chain {n}",
                received=limits.dof,
                expected=n,
            )
        self.dof = n
        self.revolute = np.asarray(chain.joint_types) == 0
        self.lower = np.array(limits.lower, dtype=np.float64)
        self.upper = np.array(limits.upper, dtype=np.float64)
        centre = 0.5 * (self.lower + self.upper)
        self.window = np.where(self.revolute, centre - math.pi, -np.inf)
        free = settings.free_joint
        if free is not None and not 0 <= free < n:
            raise InvalidInputError(
                f"NumericIk.free_joint must be in [0, {n}), got {free}",
                received=free,
                expected=f"0..{n - 1}",
            )
        self.free_joint = -1 if n <= 6 else (min(2, n - 1) if free is None else free)
        lo = np.where(self.revolute, np.maximum(self.lower, centre - math.pi), self.lower)
        hi = np.where(self.revolute, np.minimum(self.upper, centre + math.pi), self.upper)
        unit = halton(settings.restarts, n, settings.seed)
        blocks = [lo + unit * (hi - lo)]
        held = [np.full(settings.restarts, -1, dtype=np.int64)]
        if self.free_joint >= 0:
            j, m = self.free_joint, settings.sweep_restarts
            values = lo[j] + (np.arange(settings.sweep) + 0.5) / settings.sweep * (hi[j] - lo[j])
            for value in values:
                block = blocks[0][:m].copy()
                block[:, j] = value
                blocks.append(block)
                held.append(np.full(m, j, dtype=np.int64))
        self.seeds: FloatArray = np.ascontiguousarray(np.concatenate(blocks))
        self.held: NDArray[np.int64] = np.concatenate(held)
        self._params = DlsParams(
            self.lower,
            self.upper,
            self.window,
            settings.tolerance,
            settings.max_iterations,
            settings.damping,
            settings.max_step,
        ).astuple()

    def __call__(self, flange_in_base: Any) -> FloatArray:
        """All solutions (K, n) [rad] of a flange pose (4, 4) inside the limits; K may be 0."""
        return self.solve(flange_in_base)

    def solve(self, flange_in_base: Any, hints: Any = None) -> FloatArray:
        """All solutions of a flange pose, inside the limits.

        Args:
            flange_in_base: (4, 4) flange pose in the base frame.
            hints: Optional extra seeds (m, n) [rad] tried before the fixed ones (e.g.
                the previous solutions along a path).

        Returns:
            (K, n) joint solutions [rad], sorted; K = 0 when none was found.
        """
        target = np.ascontiguousarray(as_transform(flange_in_base, "flange_in_base"))
        seeds, held = self.seeds, self.held
        if hints is not None:
            extra = np.asarray(hints, dtype=np.float64).reshape(-1, self.dof)
            seeds = np.concatenate([np.clip(extra, self.lower, self.upper), seeds])
            held = np.concatenate([np.full(extra.shape[0], -1, dtype=np.int64), held])
        q, err = self._runs(target, seeds, held)
        q = q[err < self.settings.tolerance]
        q = self._distinct(q)
        q = self._checked(q, target)
        if self.settings.turn_equivalents:
            q = self._turns(q)
        order = np.lexsort(np.round(q, 6).T[::-1]) if q.shape[0] else np.zeros(0, int)
        out: FloatArray = q[order]
        return out

    def nearest(self, flange_in_base: Any, q_hint: Any) -> FloatArray | None:
        """The solution reached from ``q_hint`` (n,) [rad] by one DLS run, or None.

        Of its ``+- 2 pi k`` variants inside the limits, the one nearest ``q_hint``. For
        redundant arms this is a point of the self-motion near the hint (e.g. to snap
        the end of a virtual IBVS path to an exact solution).
        """
        target = np.ascontiguousarray(as_transform(flange_in_base, "flange_in_base"))
        hint = np.asarray(q_hint, dtype=np.float64).reshape(1, self.dof)
        q, err = self._runs(target, np.clip(hint, self.lower, self.upper), np.full(1, -1))
        q = self._checked(q[err < self.settings.tolerance], target)
        if q.shape[0] == 0:
            return None
        variants = self._turns(q)
        out: FloatArray = variants[int(np.argmin(np.max(np.abs(variants - hint), axis=1)))]
        return out

    # ----------------------------------------------------------------- internals
    def _runs(
        self, target: FloatArray, seeds: FloatArray, held: NDArray[np.int64]
    ) -> tuple[FloatArray, FloatArray]:
        q, err, _ = ik_dls_runs(
            self._kernel_chain,
            self._params,
            target,
            np.ascontiguousarray(seeds),
            held.astype(np.int64),
        )
        return q, err

    def _gap(self, a: FloatArray, b: FloatArray) -> FloatArray:
        """Per-joint distance (..., n) of ``a`` and ``b``, revolute joints modulo 2 pi."""
        d = np.abs(a - b)
        wrapped = np.minimum(d % _TWO_PI, _TWO_PI - d % _TWO_PI)
        out: FloatArray = np.where(self.revolute, wrapped, d)
        return out

    def _distinct(self, q: FloatArray) -> FloatArray:
        """Drop repeated solutions; keep the farthest-point subset of ``max_solutions``."""
        sols: FloatArray = q[ik_distinct_rows(q, self.revolute, self.settings.duplicate_tolerance)]
        limit = self.settings.max_solutions
        if sols.shape[0] <= limit:
            return sols
        chosen = [0]
        gap = np.linalg.norm(self._gap(sols, sols[0]), axis=1)
        while len(chosen) < limit:
            nxt = int(np.argmax(gap))
            chosen.append(nxt)
            gap = np.minimum(gap, np.linalg.norm(self._gap(sols, sols[nxt]), axis=1))
        out: FloatArray = sols[sorted(chosen)]
        return out

    def _checked(self, q: FloatArray, target: FloatArray) -> FloatArray:
        """Keep the rows whose forward kinematics reach ``target`` (re-check)."""
        if q.shape[0] == 0:
            return q
        poses = camera_poses(self._kernel_chain, np.ascontiguousarray(q))
        slack = 10.0 * self.settings.tolerance
        ok = np.max(np.abs(poses - target), axis=(1, 2)) <= slack
        out: FloatArray = q[ok]
        return out

    def _turns(self, q: FloatArray) -> FloatArray:
        """Every ``+- 2 pi k`` variant of each row inside the limits (the row included)."""
        rows: list[tuple[float, ...]] = []
        for row in q:
            k_lo = np.ceil((self.lower - 1e-9 - row) / _TWO_PI)
            k_hi = np.floor((self.upper + 1e-9 - row) / _TWO_PI)
            options = [
                row[i] + _TWO_PI * np.arange(k_lo[i], k_hi[i] + 1)
                if self.revolute[i] and k_hi[i] >= k_lo[i]
                else np.array([row[i]])
                for i in range(self.dof)
            ]
            rows.extend(itertools.product(*options))
        return np.array(rows, dtype=np.float64).reshape(-1, self.dof)
