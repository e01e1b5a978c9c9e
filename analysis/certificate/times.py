"""Time to converge (#14, #22.4, #29.2): per follower and for the formation, the time after which
every edge error ||x~_ij(t)|| of follower i stays below 1% / 0.1% of

    E_i = max { ||x~_kl(0)|| : (k, l) an edge, k = i or k an ancestor of i },

the follower's and its ancestors' whole initial edge error (:func:`reference_levels`).  Relative
to the edge's own ||x~_ij(0)|| the measure was false or meaningless for an edge that starts on
its desired value while an ancestor does not (its error rises from 0 and then decays: "time to
1%: 1126 s" claimed ||x~_43(t)|| <= 0.01 x 0).  E_i = 0 means follower i and its ancestors start
on the desired motion: the error stays 0 for all t (the ancestors' subsystem is autonomous with
equilibrium 0), time 0, said as "starts on the desired motion".

* *Certified* from an envelope ||x~_ij(t)|| <= f(t) valid for all t >= 0: the first time after
  which f stays below the target, found by the same rigorous search the validated route uses
  (:meth:`ExpPoly.first_time_below` of model/validated/region.py, arb enclosures; the
  validated route's own times come from ``combine`` of model/validated/region.py).  In
  ``rates`` and ``simulate`` the envelope is the cascade envelope of Theorem 3 + the Proposition
  (:func:`bearcert.model.rates.cascade_envelopes`), which is conditional on hypothesis H; only
  ``certify``'s validated route gives unconditional times.
* *Simulated* from a run's sampled edge errors by
  :func:`fraction_time` (this module) (None: not reached by the end of the run).

A follower's time is the largest over its edges; the formation's the largest over its followers;
tables list the slowest follower first.  The validated route (model/validated/route.py) applies
the same definition with an exact lower bound of E_i (a smaller target: the time is never early).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

from .validated import FRACTIONS

DEFINITION = (
    "time after which every edge error ||x~_ij(t)|| of follower i stays below the fraction of E_i, "
    "the largest initial edge error ||x~_kl(0)|| of follower i and its ancestors"
)
ON_DESIRED = "starts on the desired motion (E_i = 0: the error stays 0)"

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
    known = [v for v in values if v is not None]
    return None if not values or len(known) < len(values) else max(known)


def reference_levels(x0: dict, neighbors: dict) -> dict:
    """E_i per follower i: the largest ||x~_kl(0)|| over the edges (k, l) of i and of every
    ancestor k of i.  ``x0``: edge (i, j) -> ||x~_ij(0)|| (floats or Fractions);
    ``neighbors``: follower -> its neighbours (the leader is absent or has none).

    Linear in the size of the graph (issue #29): the ancestors of i are i and the ancestors of
    its neighbours, so E_i = max(own_i, max over the follower neighbours j of E_j), with own_i the
    largest initial error of i's own edges, evaluated parents first (an iterative depth-first
    post-order: no recursion limit on a deep chain).  The maximum over a union of ancestor sets is
    the maximum of the maxima, so this is the definition above (tested against it)."""
    fol = [i for i in neighbors if neighbors[i]]
    level: dict = {}
    on_path: set = set()  # a cycle (not a valid sensing graph) must not loop: its back edge is cut
    for root in fol:
        if root in level:
            continue
        stack = [(root, iter(neighbors[root]))]
        on_path.add(root)
        while stack:
            i, it = stack[-1]
            for j in it:
                if neighbors.get(j) and j not in level and j not in on_path:
                    stack.append((j, iter(neighbors[j])))
                    on_path.add(j)
                    break
            else:  # every follower neighbour of i is done
                stack.pop()
                on_path.discard(i)
                best = max(x0[(i, j)] for j in neighbors[i])
                for j in neighbors[i]:
                    if j in level and level[j] > best:
                        best = level[j]
                level[i] = best
    return {i: level[i] for i in fol}


def envelope_time(log_terms, x0: float, frac: str) -> float | None:
    """Certified time after which sum_k exp(lc_k - r_k t) <= frac * x0 for all later t (the
    cascade envelope's (rate, ln coefficient) terms; x0 the reference level E_i); None when it
    cannot be decided (a coefficient beyond the float range, a rate that is not positive);
    x0 = 0 gives 0 (the follower starts on the desired motion)."""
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
    level = reference_levels(x0, {a.id: tuple(a.neighbors) for a in spec.agents})
    return {
        r.agent: {
            k: _slowest([envelope_time(e.log_terms, level[r.agent], k) for e in r.envelopes])
            for k in FRACTIONS
        }
        for r in rows
    }


def fraction_time(t, err, frac: float, level: float) -> float | None:
    """First sampled time after which err stays below frac * level (None if never by the end of
    the run); level = E_i (0: starts on the desired motion, time 0)."""
    import numpy as np

    if level <= 0:
        return 0.0
    above = np.nonzero(np.asarray(err) > frac * level)[0]
    if above.size == 0:
        return 0.0
    k = int(above[-1])
    return None if k + 1 >= len(t) else float(t[k + 1])


def simulated_times(closed, followers) -> dict[int, dict[str, float | None]]:
    """Per follower (``followers``: objects with ``id`` and ``neighbors``), the simulated times
    to 1% / 0.1% of E_i in a closed-loop run (a :class:`bearcert.model.simulate.SimulationResult`);
    the ancestors are found through ``followers``' neighbours."""
    nbrs = {a.id: tuple(a.neighbors) for a in followers}
    errs = {(i, j): closed.edge_error(i, j) for i, js in nbrs.items() for j in js}
    level = reference_levels({e: float(v[0]) for e, v in errs.items()}, nbrs)
    return {
        a.id: {
            k: _slowest(
                [
                    fraction_time(closed.t, errs[(a.id, j)], float(k), level[a.id])
                    for j in a.neighbors
                ]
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
        else {k: _slowest([(f.simulated or {}).get(k) for f in rows]) for k in FRACTIONS}
    )
    return ConvergenceTimes(tuple(rows), form_c, form_s, certified_from, tf)
