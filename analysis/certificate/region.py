"""``bearcert region``: a certified and a falsified radius of the set of initial conditions
(issue #26).

The question a designer asks: how far off may every follower start?  For a radius r, the set is

    X0(r) = { ||p_i(0) - c_i|| <= r and ||v_i(0) - w_i|| <= r for every follower i },

the leader on its desired trajectory, with (c_i, w_i) the desired state at t = 0
(``around="desired"``) or the spec's initial state (``around="initial"``).

* **Certified radius r_cert** (proof).  The validated route (model/validated/) is run from the
  interval box  z_i(0) in center_i +- r  (every component of every follower's rotating-frame error
  (e_i, u_i); e_i moves with p_i and u_i with v_i one to one, so the box contains X0(r)).  The
  enclosure is interval arithmetic, so one successful run proves, for EVERY initial state of the
  box at once, the local certificates' caps, the compositional envelopes, and a positive distance
  between every pair of agents for all t >= 0.  r_cert is the largest radius of a bisection whose
  run succeeded (rounded down); the route's own work budget per run, and the number of runs, are
  counted (deterministic).
* **Falsified radius r_fals** (search, :mod:`falsify`): the smallest radius at which an initial
  state was found that collides or diverges, re-simulated at rtol 1e-11.  The true radius of the
  certified property lies in [r_cert, r_fals]; without a counterexample r_fals is unknown beyond
  the searched radius.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from ..errors import SpecError
from ..model.formation import Formation, as_formation
from .falsify import Falsification, falsify

AROUND = ("desired", "initial")
BISECTION_STEPS = 5  # runs of the validated route after the first success (work budget)
HALVINGS = 10  # at most this many halvings of the radius before the first success
ROUTE_FRACTIONS = (0.5,)  # lambda / exact local rate: the largest caps (a set needs room, not rate)
ROUTE_BUDGET = 600  # enclosure pieces per run of the route from a box (work units)


@dataclass(frozen=True)
class RouteRun:
    """One validated-route run from the box of radius ``radius``; ``envelopes``: spec edge ->
    (rate, constant) of ||x~_ij(t)|| <= constant exp(-rate t), valid for EVERY initial state of
    the box, when the run succeeded; ``min_distance``: every pair's certified distance."""

    radius: float
    ok: bool
    detail: str
    envelopes: tuple[tuple[tuple[int, int], float, float], ...] = ()
    min_distance: float | None = None


@dataclass(frozen=True)
class RegionResult:
    """The certified radius (proof), the falsified radius (search) and their evidence."""

    name: str
    around: str
    r_cert: float | None  # None: the route does not apply or no radius > 0 was certified
    cert_detail: str
    runs: tuple[RouteRun, ...]
    falsification: Falsification
    applies: bool  # the validated route applies to this formation

    @property
    def r_fals(self) -> float | None:
        return self.falsification.r_fals

    @property
    def ratio(self) -> float | None:
        if self.r_cert is None or self.r_fals is None or self.r_fals <= 0:
            return None
        return self.r_cert / self.r_fals

    @property
    def certified_run(self) -> RouteRun | None:
        """The successful route run at the largest certified radius (its envelopes hold for every
        initial state of the ball of radius r_cert)."""
        ok = [r for r in self.runs if r.ok]
        return max(ok, key=lambda r: r.radius) if ok else None

    @property
    def limiting(self) -> str | None:
        """The reason of the smallest radius that could not be certified (names the follower
        and the step), or None."""
        bad = [r for r in self.runs if not r.ok]
        if not bad:
            return None
        ok = [r.radius for r in self.runs if r.ok]
        above = [r for r in bad if not ok or r.radius > max(ok)]
        return min(above or bad, key=lambda r: r.radius).detail


def _initial_set(model: Formation, around: str, radius: float):
    """The route's data with the initial state replaced by the box center +- radius (outward
    rounded), centred on the desired state (exactly 0 in error coordinates) or on the spec's
    initial state."""
    from ..model.validated import route
    from ..model.validated.interval import Interval

    data = route._build(model)
    r = float(radius)
    if around == "desired":
        lo = np.zeros(len(data.Z0.lo))
        hi = lo.copy()
    else:
        lo, hi = np.asarray(data.Z0.lo, float), np.asarray(data.Z0.hi, float)
    box = Interval(np.nextafter(lo - r, -np.inf), np.nextafter(hi + r, np.inf))
    nz = data.system.nz  # a sinusoidal scale's phase states (after the errors) stay exact
    box.lo[nz:], box.hi[nz:] = data.Z0.lo[nz:], data.Z0.hi[nz:]
    zero = {e: Fraction(0) for e in data.x0}
    level = {i: Fraction(0) for i in data.level}
    return dataclasses.replace(data, Z0=box, x0=zero, level=level, on_desired=frozenset())


def _route_applies(model: Formation) -> str | None:
    """None when the validated route applies, else why not (one line)."""
    from .validated import applicable

    return applicable(model)


def certified_radius(
    model: Formation, around: str, r_hi: float, *, budget: int | None = None
) -> tuple[float | None, str, tuple[RouteRun, ...]]:
    """Largest radius certified by the validated route from the box (module docstring): halve
    r_hi until a run succeeds, then bisect between the best success and the smallest failure."""
    from ..model.validated import route

    runs: list[RouteRun] = []

    def attempt(r: float) -> bool:
        res = route.run(
            model,
            budget=ROUTE_BUDGET if budget is None else budget,
            data=_initial_set(model, around, r),
            fractions=ROUTE_FRACTIONS,
        )
        env = tuple(
            (e.edge, e.rate, e.constant) for f in res.followers.values() for e in f.envelopes
        )
        runs.append(RouteRun(r, bool(res.ok), res.summary, env, res.min_distance))
        return bool(res.ok)

    good, bad = None, None
    r = r_hi
    for _ in range(HALVINGS + 1):
        if attempt(r):
            good = r
            break
        bad = r
        r /= 2.0
    if good is None:
        return None, f"no radius >= {r_hi / 2**HALVINGS:.3g} certified", tuple(runs)
    if bad is not None:
        for _ in range(BISECTION_STEPS):
            mid = 0.5 * (good + bad)
            if attempt(mid):
                good = mid
            else:
                bad = mid
    # rounded down to 4 significant digits: the box of the reported radius is inside the box
    # that was certified
    rep = float(f"{good:.4g}")
    if rep > good:
        rep = float(np.nextafter(rep - 10 ** (np.floor(np.log10(good)) - 3), 0.0))
    return rep, f"validated route from the box of radius {good:.6g}", tuple(runs)


def region(
    spec_or_model,
    around: str = "desired",
    *,
    r_max: float | None = None,
    search_budget: int = 400,
    route_budget: int | None = None,
    seed: int = 0,
) -> RegionResult:
    """Certified and falsified radius of the initial conditions (module docstring).

    Parameters
    ----------
    spec_or_model : Spec or Formation
        The formation.
    around : {"desired", "initial"}
        Centre of the ball: the desired state at t = 0 or the spec's initial state.
    r_max : float, optional
        Largest radius searched by the falsification (default: the longest desired neighbour
        distance) and the first radius tried by the certificate (the falsified radius when one is
        found, which bounds the true radius).
    search_budget : int
        Initial states the falsification may simulate (work units).
    route_budget : int, optional
        Enclosure pieces per validated-route run (default: the route's own budget).
    seed : int
        Seed of the falsification's random directions.
    """
    if around not in AROUND:
        raise SpecError("around", f"must be one of {', '.join(AROUND)}, got {around!r}")
    if r_max is not None and not (0 < r_max <= 1e3):
        raise SpecError("r_max", f"must be in (0, 1e3], got {r_max!r}")
    if not (isinstance(search_budget, int) and 1 <= search_budget <= 100_000):
        raise SpecError("search_budget", f"must be an integer in 1..100000, got {search_budget!r}")
    model = as_formation(spec_or_model)
    fals = falsify(model, around, r_max=r_max, budget=search_budget, seed=seed)
    why = _route_applies(model)
    if why is not None:
        return RegionResult(model.spec.name, around, None, why, (), fals, False)
    r_hi = fals.r_fals if fals.r_fals is not None else fals.r_max
    r_cert, detail, runs = certified_radius(model, around, r_hi, budget=route_budget)
    return RegionResult(model.spec.name, around, r_cert, detail, runs, fals, True)
