"""Deterministic work budgets (issue #23, item 4).

A budget that can change a verdict or a number is counted in *work units* (one ball evaluation
of a cover cell, one lambda_min check of a window, one symbolic call), so the same spec gives
the same verdict and the same numbers on a quiet and on a loaded machine.  Wall-clock time is
only a safety net: when it expires the step raises
:class:`~bearcert.errors.CannotProveError` with ``budget_reached=True`` (a typed, named reason:
the step is undecided and the verdict says so), never a silent fallback.

The clock is injectable (``clock=``) so that tests can run a proof with a slowed clock and check
that nothing changes.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

from ..errors import CannotProveError

Clock = Callable[[], float]

_clock: list[Clock] = [time.monotonic]


def current_clock() -> Clock:
    """The clock new budgets use (``time.monotonic`` unless :func:`use_clock` is active)."""
    return _clock[-1]


@contextlib.contextmanager
def use_clock(clock: Clock) -> Iterator[None]:
    """Budgets created inside the block use ``clock`` (the tests' seam: a slowed clock shows that
    no verdict or number depends on wall time)."""
    _clock.append(clock)
    try:
        yield
    finally:
        _clock.pop()


@dataclass
class WorkBudget:
    """``units`` work units for the step ``step``; ``safety_seconds`` of wall time as a net.

    :meth:`tick` charges one unit (or ``n``) and returns True once the units are spent (the
    caller stops refining: a deterministic decision).  Past the wall-clock net, :meth:`tick`
    raises :class:`CannotProveError` (budget_reached) naming the step.  A child budget
    (:meth:`child`) charges its parent too and is spent when either is.
    """

    units: int
    safety_seconds: float
    step: str = "proof"
    clock: Clock = field(default_factory=current_clock)
    parent: WorkBudget | None = None
    used: int = 0
    _start: float = field(default=0.0, init=False)

    def __post_init__(self) -> None:
        if self.units < 0 or not self.safety_seconds >= 0:
            raise ValueError("a budget needs units >= 0 and safety_seconds >= 0")
        self._start = self.clock()

    def remaining(self) -> int:
        left = self.units - self.used
        if self.parent is not None:
            left = min(left, self.parent.remaining())
        return max(0, left)

    def spent(self) -> bool:
        """True once the units are used up (this budget's or a parent's); no charge."""
        return self.remaining() <= 0

    def tick(self, n: int = 1) -> bool:
        """Charge ``n`` units; True when the budget is spent (stop), after the safety check."""
        self.check_wall()
        b: WorkBudget | None = self
        while b is not None:
            b.used += n
            b = b.parent
        return self.spent()

    def check_wall(self) -> None:
        """Raise CannotProveError(budget_reached=True) past the wall-clock safety net."""
        b: WorkBudget | None = self
        while b is not None:
            if b.clock() - b._start > b.safety_seconds:
                raise CannotProveError(
                    b.step,
                    f"wall-clock safety net of {b.safety_seconds:g} s reached "
                    f"({b.used} of {b.units} work units used)",
                    budget_reached=True,
                )
            b = b.parent

    def seconds_left(self) -> float:
        """Wall seconds left before the safety net (for the sympy time limit)."""
        left = self.safety_seconds - (self.clock() - self._start)
        if self.parent is not None:
            left = min(left, self.parent.seconds_left())
        return left

    def child(self, units: int, step: str, safety_seconds: float | None = None) -> WorkBudget:
        """A sub-budget of at most ``units`` (and what is left here), charging this one too."""
        return WorkBudget(
            units,
            self.safety_seconds if safety_seconds is None else safety_seconds,
            step,
            self.clock,
            parent=self,
        )
