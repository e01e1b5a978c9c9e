"""Time to converge (#14): per follower and for the formation, the time after which every edge
error ||x~_ij(t)|| of the follower stays below 1% / 0.1% of its initial value ||x~_ij(0)||.

* *Certified* from an envelope ||x~_ij(t)|| <= f(t) valid for all t >= 0: the first time after
  which f stays below the target, found by the same rigorous search the validated route uses
  (:meth:`bearcert.model.validated.region.ExpPoly.first_time_below`, arb enclosures; the
  validated route's own times come from :func:`bearcert.model.validated.region.combine`).  In
  ``rates`` and ``simulate`` the envelope is the cascade envelope of Theorem 3 + the Proposition
  (:func:`bearcert.model.rates.cascade_envelopes`), which is conditional on hypothesis H; only
  ``certify``'s validated route gives unconditional times.
* *Simulated* from a run's sampled edge errors by
  :func:`bearcert.certificate.validated.fraction_time` (None: not reached by the end of the run).

A follower's time is the largest over its edges; the formation's the largest over its followers;
tables list the slowest follower first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

from .validated import FRACTIONS

_TOL = Fraction(1, 100)  # s: resolution of the certified-time search (the time is rounded up)


@dataclass(frozen=True)
class FollowerTimes:
    """One follower's times (s) to 1% and 0.1% (keys of ``FRACTIONS``); None: not certified /
    not reached."""

    agent: int
    certified: dict[str, float | None]
    simulated: dict[str, float | None] | None  # None: no run


@dataclass(frozen=True)
class ConvergenceTimes:
    """Times to converge of every follower (slowest first) and of the formation."""

    followers: tuple[FollowerTimes, ...]
    formation_certified: dict[str, float | None]
    formation_simulated: dict[str, float | None] | None
    certified_from: str  # which envelope the certified times come from
    tf: float | None = None  # end of the simulated run (None: no run)


def _slowest(values: list[float | None]) -> float | None:
    return None if not values or any(v is None for v in values) else max(values)


def envelope_time(log_terms, x0: float, frac: str) -> float | None:
    """Certified time after which sum_k exp(lc_k - r_k t) <= frac * x0 for all later t (the
    cascade envelope's (rate, ln coefficient) terms); None when it cannot be decided (a
    coefficient beyond the float range, a rate that is not positive, x0 = 0 gives 0)."""
    from ..model.validated.region import ExpPoly

    if x0 <= 0:
        return 0.0
    if not log_terms or any(r <= 0 or not math.isfinite(r) for r, _ in log_terms):
        return None
    if any(lc > 700.0 for _, lc in log_terms):
        return None
    # coefficients rounded up by two ulps (math.exp is within one): the search bounds this f
    terms = {
        (0, Fraction(r)): Fraction(math.nextafter(math.nextafter(math.exp(lc), math.inf), math.inf))
        for r, lc in log_terms
        if lc > -math.inf
    }
    if not terms:
        return 0.0
    target = Fraction(frac) * Fraction(x0)
    try:
        return float(ExpPoly(terms).first_time_below(target, 0, _TOL))
    except (ValueError, ArithmeticError, RuntimeError, OverflowError):  # no horizon found
        return None


def cascade_times(spec, rows, traj=None) -> dict[int, dict[str, float | None]]:
    """Per follower, certified times to 1% / 0.1% from the cascade envelopes of ``rows``
    (:func:`bearcert.certificate.ratecert.analyse_rates`); {} when there are none."""
    import numpy as np

    from ..model.trajectory import DesiredTrajectory
    from .pecert import initial_errors

    if not rows or not all(r.envelopes for r in rows):
        return {}
    traj = traj or DesiredTrajectory(spec)
    x0 = {e: float(np.linalg.norm(v)) for e, v in initial_errors(spec, traj).items()}
    return {
        r.agent: {
            k: _slowest([envelope_time(e.log_terms, x0[e.edge], k) for e in r.envelopes])
            for k in FRACTIONS
        }
        for r in rows
    }


def simulated_times(closed, followers) -> dict[int, dict[str, float | None]]:
    """Per follower (``followers``: objects with ``id`` and ``neighbors``), the simulated times
    to 1% / 0.1% of a closed-loop run (a :class:`bearcert.model.simulate.SimulationResult`)."""
    from .validated import fraction_time

    return {
        a.id: {
            k: _slowest(
                [fraction_time(closed.t, closed.edge_error(a.id, j), float(k)) for j in a.neighbors]
            )
            for k in FRACTIONS
        }
        for a in followers
    }


def convergence_times(
    certified: dict[int, dict[str, float | None]],
    simulated: dict[int, dict[str, float | None]] | None,
    agents: list[int],
    certified_from: str,
    tf: float | None = None,
) -> ConvergenceTimes:
    """The table: one row per follower, slowest first: by the simulated 0.1% time when there is a
    run, else by the certified one (a time that is unknown or not reached counts as the slowest)."""
    empty = {k: None for k in FRACTIONS}
    rows = [
        FollowerTimes(a, certified.get(a, dict(empty)),
                      None if simulated is None else simulated.get(a, dict(empty)))
        for a in agents
    ]  # fmt: skip

    def key(f: FollowerTimes):
        t = (f.simulated if f.simulated is not None else f.certified).get("0.001")
        return (-(math.inf if t is None else t), f.agent)

    rows.sort(key=key)
    form_c = {k: _slowest([f.certified.get(k) for f in rows]) for k in FRACTIONS}
    form_s = (
        None
        if simulated is None
        else {k: _slowest([f.simulated.get(k) for f in rows]) for k in FRACTIONS}
    )
    return ConvergenceTimes(tuple(rows), form_c, form_s, certified_from, tf)
