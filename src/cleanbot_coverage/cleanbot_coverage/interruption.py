"""Stopping a coverage plan half-way: a goal's cancel or a node's shutdown reaches the planner's inner loops.

A plan takes seconds to minutes (patches of a dense cloud, IK samples, the GTSP improver, the motion's checks),
and a cancel must not wait for the next stage boundary (issue 13: 35 s after a cancel, minutes with many IK
samples). The caller wraps the plan in `interruptible(should_stop)`; the long loops call `check_interrupted()`
every few iterations, which raises PlanInterrupted once should_stop() is true. The check is cheap (a context
variable and one call), and without an enclosing `interruptible` it does nothing, so the benchmarks and the
tests plan exactly as before. A context variable rather than an argument: the loops sit five calls deep in
modules (surface_patches, euclidean_graph, gtsp, arm_motion) that know nothing of goals, and a plan runs in one
thread.
"""
from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar

_should_stop: ContextVar[Callable[[], bool] | None] = ContextVar("coverage_should_stop", default=None)


class PlanInterrupted(Exception):
    """The plan was stopped from outside (interruptible's should_stop said so)."""


@contextmanager
def interruptible(should_stop: Callable[[], bool]) -> Iterator[None]:
    """Within this block, check_interrupted() raises PlanInterrupted once should_stop() returns true."""
    token = _should_stop.set(should_stop)
    try:
        yield
    finally:
        _should_stop.reset(token)


def check_interrupted() -> None:
    should_stop = _should_stop.get()
    if should_stop is not None and should_stop():
        raise PlanInterrupted()
