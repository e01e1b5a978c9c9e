"""Closed sets of statuses, evidence kinds and verdicts (grouped the way cvxpy's ``settings.py``
groups solver statuses).  An unknown value is an error when it is constructed: ``Status("fail")``
raises ``ValueError``, so a typo can never turn into a certificate.
"""

from __future__ import annotations

from collections.abc import Iterable
from enum import StrEnum


class Status(StrEnum):
    """Outcome of checking one hypothesis for one spec."""

    HOLDS = "holds"
    FAILS = "fails"
    UNDECIDED = "undecided"


class Evidence(StrEnum):
    """How a hypothesis was established, strongest first.

    ``EXACT``, ``CLOSED_FORM`` and ``VALIDATED`` are rigorous (a complete machine check, a closed
    form with a proven bound, interval/ball arithmetic with outward rounding); the others are
    evidence, not proof, and cap the verdict at SUPPORTED.
    """

    EXACT = "exact"
    CLOSED_FORM = "closed form"
    VALIDATED = "validated numerics"
    NUMERIC = "numeric"
    FINITE_HORIZON = "finite horizon"
    SIMULATION = "simulation"

    @property
    def rigorous(self) -> bool:
        """True for the kinds of evidence that count as proof (see the README's verdict table)."""
        return self in RIGOROUS


RIGOROUS = frozenset({Evidence.EXACT, Evidence.CLOSED_FORM, Evidence.VALIDATED})


class Verdict(StrEnum):
    """The verdict of ``certify``; ``exit_code`` is the CLI's exit status for it."""

    CERTIFIED = "CERTIFIED"
    SUPPORTED = "SUPPORTED"
    NOT_CERTIFIED = "NOT_CERTIFIED"
    INCONCLUSIVE = "INCONCLUSIVE"

    @property
    def exit_code(self) -> int:
        return _EXIT[self]


_EXIT = {
    Verdict.CERTIFIED: 0,
    Verdict.NOT_CERTIFIED: 1,
    Verdict.INCONCLUSIVE: 3,
    Verdict.SUPPORTED: 5,
}

# exit codes that are not verdicts
EXIT_INVALID_INPUT = 2
EXIT_INTERNAL_ERROR = 4


class SimMode(StrEnum):
    """Which system a simulation integrates (see :mod:`bearcert.model.simulate`)."""

    CLOSED_LOOP = "closed-loop"
    UNFORCED = "unforced"


class CollisionPolicy(StrEnum):
    """What a simulation does when two agents joined by an edge meet (Assumption 3 violated)."""

    RAISE = "raise"  # CollisionError naming the agents and the time
    STOP = "stop"  # end the run at the meeting and report it


class Route(StrEnum):
    """Certificate routes of ``certify`` (``--routes``): the Theorem 3 ones always run; the
    validated route (enclosure of the real closed loop) is optional."""

    AS_PRINTED = "as_printed"
    TIGHTENED = "tightened"
    CASCADE = "cascade"
    VALIDATED = "validated"


# certificate routes of ``certify --routes`` (the Theorem 3 ones always run; see certify)
ROUTES = tuple(r.value for r in Route)


def parse_routes(routes: Iterable[str] | str, field: str = "routes") -> tuple[Route, ...]:
    """``routes`` (route names or :class:`Route` values) as Routes; an unknown name is a
    :class:`~bearcert.errors.SpecError` naming ``field`` (the library's parameter; the CLI passes
    ``--routes``), never a silently skipped route."""
    from .errors import SpecError

    if isinstance(routes, str) or not isinstance(routes, Iterable):
        raise SpecError(field, f"must be a sequence of route names, got {routes!r}")
    out = []
    for r in routes:
        try:
            out.append(Route(r))
        except ValueError:
            raise SpecError(
                field, f"unknown route {r!r} (choose from {', '.join(ROUTES)})"
            ) from None
    return tuple(out)
