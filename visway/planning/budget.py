"""The planning budget's clock: wall time less the time Numba spends compiling kernels.

The time budget (:attr:`visway.planning.options.PlannerOptions.time_budget_s`) bounds the
search, not the one-off compilation of the kernels it calls. On a machine whose Numba cache
is empty (a fresh install, or a kernel file changed) the first plan compiles dozens of
kernels, about a minute in all, in the middle of its strategies; on the wall clock that
would spend the whole budget and end in ``time_budget_exhausted`` where the same task plans
in a tenth of a second once the cache is warm. Every deadline of the planner is therefore a
value of :func:`clock`, which stops while Numba compiles: Numba signals each compilation
(a cache miss: loading a kernel from the cache is not one) with its ``numba:compile``
event, and a listener registered at import adds the outermost events' durations up.

The reported planning times (``planning_time_s``, each attempt's ``elapsed_s``) stay wall
time, compilation included.
"""

from __future__ import annotations

import threading
import time

from numba.core import event

__all__ = ["clock", "compile_seconds"]


class _CompileTimer(event.Listener):  # type: ignore[misc]
    """Adds up the wall time of the outermost ``numba:compile`` events, per thread."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self._local = threading.local()

    def on_start(self, evt: event.Event) -> None:
        depth = getattr(self._local, "depth", 0)
        if depth == 0:
            self._local.started = time.perf_counter()
        self._local.depth = depth + 1

    def on_end(self, evt: event.Event) -> None:
        self._local.depth -= 1
        if self._local.depth == 0:
            self.seconds += time.perf_counter() - self._local.started


_TIMER = _CompileTimer()
event.register("numba:compile", _TIMER)  # type: ignore[no-untyped-call]


def compile_seconds() -> float:
    """Wall time [s] this process has spent compiling kernels so far (finished ones)."""
    return _TIMER.seconds


def clock() -> float:
    """``time.perf_counter()`` [s] less :func:`compile_seconds`: the budget's clock."""
    return time.perf_counter() - _TIMER.seconds
