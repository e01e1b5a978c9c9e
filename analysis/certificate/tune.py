"""``bearcert tune``: per follower, gains inside the admissible region that maximise the exact
local rate (optionally weighted against the transient overshoot or the control effort).

Admissible region (Section 4, after eq. [eq:ui]; decided exactly by
:func:`bearcert.model.gains.check_gains`): kd > 1/m and 0 < kp < 4/m - 4/(kd^2 m^3).  Tuning keeps
a relative *margin* delta inside it: kd >= (1 + delta)/m and kp <= (1 - delta)(4/m - 4/(kd^2 m^3)),
both decided in exact rational arithmetic on the decimal gains that are written out.

Objective.  For a similarity motion the linearised unforced error system of follower i is constant
in the rotating frame (see :mod:`bearcert.model.rates`): z' = M z with
M = [[w K, I], [-kp S, w K - kd m I]], S = sum_j pi(g_ij*(0)), K = [axis]x, and the exact local
rate is -max Re eig M.  The rotation is orthogonal, so norms are those of the original frame.  The
score maximised is log(rate) - weight * log(penalty), i.e. rate / penalty^weight, with penalty
``overshoot`` = sup_t ||exp(M t)||_2 (peak transient growth of the linearisation) or ``effort`` =
sup_t ||[kp S, kd m I] exp(M t)||_2 (peak control per unit initial error); weight 0 is the rate
alone.  Other motions use the model's Floquet / finite-horizon rate (numeric, slower; rate only).

Search: a coarse grid over (kp, kd), then a Nelder-Mead refinement (scipy.optimize) from the best
admissible grid point, then rounding to a few significant digits, an exact admissibility check and a
re-evaluation of the rate at the rounded gains with :func:`bearcert.model.rates.local_rate`.

Certified back-off.  The exact local rate is a linearisation: the whole certificate (``certify``)
needs the validated route (:mod:`bearcert.certificate.validated`: enclosure of the real nonlinear
loop until every follower is inside its certified region), and that route fails on gains that
are fast but poorly damped or that sit on the margin-shrunk boundary of the admissible region
(there the local Lyapunov caps of Section 4 shrink and the enclosure's tube widens before the
slowest follower gets inside: measured on paper-pyramid, the rate optimum kd_4 = 1.05 = (1 +
delta)/m).  So, when a time budget is given, :func:`tune` checks candidates in this order with
the validated route (a pure function of the spec, run exactly as ``certify`` runs it) and keeps
the first one it certifies:

1. the optimum of the requested objective;
2. the smooth-transient optimum, rate / overshoot^3 (overshoot = sup_t ||exp(M t)||), with every
   follower whose gains lie on the margin-shrunk boundary (relative slack below
   ``BOUNDARY_SLACK``) kept at its original gains;
3. the same with one more tuned follower kept at its original gains, deepest in the cascade first
   (at least one follower stays tuned).

Each candidate's validated route gets ``CANDIDATE_PIECES``; at most ``MAX_CANDIDATE_CHECKS``
are checked (a count: the same candidates on a quiet and on a loaded machine), and ``budget``
seconds are a wall-clock safety net that stops the search before a candidate (named when it
does).  A candidate that is not certified is reported with the route's one-line reason.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from decimal import Decimal
from enum import StrEnum
from fractions import Fraction
from typing import NamedTuple

import numpy as np

from ..errors import SpecError
from ..model.formation import Formation, as_formation
from ..model.gains import check_gains, kp_bound
from ..model.geometry import proj
from ..model.rates import local_rate
from ..spec import Spec


class Objective(StrEnum):
    """What the exact local rate is weighed against (``rate / penalty^weight``)."""

    RATE = "rate"  # nothing: the rate alone
    OVERSHOOT = "overshoot"
    EFFORT = "effort"


OBJECTIVES = tuple(o.value for o in Objective)
DEFAULT_MARGIN = 0.05
DEFAULT_DIGITS = 4
_PENALTY_STEPS = 80  # samples of sup_t (a weighting, not a bound: sampling is enough)
_STARTS = 6  # Nelder-Mead starts (the best grid points)
_PENALTY_GRID = 21  # coarse grid per axis when the penalty is on (each point costs ~80 SVDs)
# Issue #23: what decides is counted.  One candidate's validated route gets CANDIDATE_PIECES
# enclosure pieces (its work budget; paper-pyramid's smooth-transient optimum needs 1,424, about
# 8 s on a quiet machine, 57 s at a load of 12 on 2 cores: the same pieces, the same verdict).
# The seconds are wall-clock safety nets only: CANDIDATE_BUDGET per candidate (passed to the route
# as its ``wall``), DEFAULT_BUDGET for the search (checked before each candidate).
CANDIDATE_PIECES = 4_000
DEFAULT_BUDGET = 900.0  # s: safety net of all the checks together (0: no check)
CANDIDATE_BUDGET = 300.0  # s: safety net of one candidate's validated route
BACKOFF_WEIGHT = 3.0  # overshoot exponent of the back-off candidates (rate / overshoot^3)
# relative slack under which tuned gains count as "on the margin boundary" (a heuristic that only
# orders the candidates; soundness rests on the validated check of the candidate that is kept)
BOUNDARY_SLACK = 0.01
# at most this many candidates are checked (a count, issue #23: the same on a loaded machine);
# ``budget`` seconds are only a safety net stopping the search before a candidate
MAX_CANDIDATE_CHECKS = 3


@dataclass(frozen=True)
class RateGrid:
    """The rate over a rectangle of the (kp, kd) plane (for the figure): ``rate[a, b]`` at
    ``kd[a]``, ``kp[b]``; ``admissible[a, b]`` is the margin-shrunk admissible region."""

    kp: tuple[float, ...]
    kd: tuple[float, ...]
    rate: np.ndarray
    admissible: np.ndarray


@dataclass(frozen=True)
class TunedFollower:
    """Follower i before and after tuning.

    ``rate_*`` are exact local rates (1/s) from :func:`local_rate`; ``penalty_*`` the overshoot or
    effort of the objective (None for the rate objective); ``kd_margin``/``kp_margin`` the exact
    distances of the tuned gains to the two gain inequalities (Fractions, positive inside)."""

    agent: int
    m: int
    kp_before: Fraction
    kd_before: Fraction
    rate_before: float
    kp: Fraction
    kd: Fraction
    rate: float
    method: str
    penalty_before: float | None
    penalty: float | None
    kd_margin: Fraction
    kp_margin: Fraction
    grid: RateGrid | None

    @property
    def gain(self) -> float:
        """rate / rate_before (inf when the old rate was not positive)."""
        return self.rate / self.rate_before if self.rate_before > 0 else math.inf


@dataclass(frozen=True)
class Candidate:
    """One gain set checked with the validated route (see the module docstring for the order).

    ``certified`` is True when the validated route proved convergence and Assumption 3 for this
    spec, False when it did not (``reason`` is the route's one-line summary); ``kept`` are the
    followers left at their original gains; ``time_to_converge`` the certified time after which
    every follower's edge errors stay below 0.1% of their initial values (None unless
    certified)."""

    label: str
    followers: tuple[TunedFollower, ...]
    kept: tuple[int, ...]
    certified: bool
    reason: str
    seconds: float
    time_to_converge: float | None = None

    @property
    def rate_after(self) -> float:
        return min(f.rate for f in self.followers)


@dataclass(frozen=True, repr=False)  # a short repr: bearcert.output.notebook (issue #29 item 9)
class TuneResult:
    """The result of :func:`tune`: the original and the tuned spec and one row per follower.

    ``candidates`` are the gain sets checked with the validated route, in order; ``chosen`` the
    index of the certified one that ``tuned`` holds (None when none was certified or no check was
    run: ``tuned`` is then the optimum and ``check`` says why)."""

    spec: Spec
    tuned: Spec
    followers: tuple[TunedFollower, ...]
    objective: str
    weight: float
    margin: float
    candidates: tuple[Candidate, ...] = ()
    chosen: int | None = None
    check: str = "not checked"
    budget: float = 0.0

    @property
    def certified(self) -> bool:
        """True when the validated route certified the tuned spec."""
        return self.chosen is not None

    @property
    def rate_before(self) -> float:
        """Slowest follower's exact local rate before tuning."""
        return min(f.rate_before for f in self.followers)

    @property
    def rate_after(self) -> float:
        return min(f.rate for f in self.followers)

    def follower(self, agent: int) -> TunedFollower:
        """The tuned row of follower ``agent`` (spec id)."""
        return next(f for f in self.followers if f.agent == agent)


# ----------------------------------------------------------------------------- the linearisation
@dataclass(frozen=True)
class _Local:
    S: np.ndarray  # sum_j pi(g_ij*(0))
    K: np.ndarray  # w [axis]x
    m: int


def _matrices(loc: _Local, kp: np.ndarray, kd: np.ndarray) -> np.ndarray:
    """M = [[w K, I], [-kp S, w K - kd m I]] for every (kp, kd) pair (stack (N, 6, 6))."""
    kp, kd = np.asarray(kp, float).ravel(), np.asarray(kd, float).ravel()
    n = kp.size
    M = np.zeros((n, 6, 6))
    M[:, :3, :3] = loc.K
    M[:, :3, 3:] = np.eye(3)
    M[:, 3:, :3] = -kp[:, None, None] * loc.S
    M[:, 3:, 3:] = loc.K - (kd * loc.m)[:, None, None] * np.eye(3)
    return M


def _rates(loc: _Local, kp: np.ndarray, kd: np.ndarray) -> np.ndarray:
    M = _matrices(loc, kp, kd)
    return -np.max(np.linalg.eigvals(M).real, axis=-1)


def _penalty(
    loc: _Local, kp: np.ndarray, kd: np.ndarray, what: str, rate: np.ndarray
) -> np.ndarray:
    """sup_t ||G exp(M t)||_2 sampled on t in [0, 6/rate] (``_PENALTY_STEPS`` steps), G = I
    (overshoot) or the feedback [kp S, kd m I] (effort)."""
    kp, kd = np.asarray(kp, float).ravel(), np.asarray(kd, float).ravel()
    M = _matrices(loc, kp, kd)
    steps = _PENALTY_STEPS
    horizon = 6.0 / np.clip(rate, 1e-3, None)
    from scipy.linalg import expm  # stacks of matrices (scaling and squaring, Pade)

    E = expm(M * (horizon / steps)[:, None, None])
    if what == "overshoot":
        G = np.broadcast_to(np.eye(6), M.shape).copy()
    else:
        G = np.zeros((kp.size, 3, 6))
        G[:, :, :3] = kp[:, None, None] * loc.S
        G[:, :, 3:] = (kd * loc.m)[:, None, None] * np.eye(3)
    X = np.empty((steps + 1,) + G.shape)
    X[0] = G
    for q in range(steps):
        X[q + 1] = X[q] @ E
    return np.linalg.svd(X, compute_uv=False)[..., 0].max(axis=0)


# ----------------------------------------------------------------------------- admissible region
def _kd_min(m: int, margin: float) -> float:
    return (1.0 + margin) / m


def _kp_max(kd: np.ndarray | float, m: int, margin: float) -> np.ndarray | float:
    return (1.0 - margin) * (4.0 / m - 4.0 / (np.asarray(kd, float) ** 2 * m**3))


def _admissible(kp, kd, m: int, margin: float) -> np.ndarray:
    kp, kd = np.asarray(kp, float), np.asarray(kd, float)
    return (kd >= _kd_min(m, margin)) & (kp > 0) & (kp <= _kp_max(kd, m, margin))


def _exact_ok(kp: Fraction, kd: Fraction, m: int, margin: Fraction) -> bool:
    """kd >= (1 + delta)/m and 0 < kp <= (1 - delta) kp_bound(kd), in rational arithmetic, and
    the unshrunk inequalities of check_gains."""
    chk = check_gains(0, m, kp, kd)
    return chk.ok and kp > 0 and kd >= (1 + margin) / m and kp <= (1 - margin) * kp_bound(kd, m)


def _decimal(x: float, digits: int) -> Fraction:
    return Fraction(Decimal(f"{x:.{digits}g}"))


def _round_inside(
    kp: float, kd: float, m: int, margin: Fraction, digits: int
) -> tuple[Fraction, Fraction]:
    """The gains as short decimals, moved inward (kd up, kp down) until they are exactly inside
    the margin-shrunk region."""
    for d in range(digits, digits + 8):
        qd = _decimal(kd, d)
        step = Fraction(Decimal(f"1e{math.floor(math.log10(kd)) - d + 1}"))
        for _ in range(20):
            if qd >= (1 + margin) / m:
                break
            qd += step
        qp = _decimal(kp, d)
        stepp = Fraction(Decimal(f"1e{math.floor(math.log10(max(kp, 1e-12))) - d + 1}"))
        for _ in range(20):
            if _exact_ok(qp, qd, m, margin) or qp - stepp <= 0:
                break
            qp -= stepp
        if _exact_ok(qp, qd, m, margin):
            return qp, qd
    raise ArithmeticError(f"could not round kp={kp}, kd={kd} into the admissible region")


def _best_neighbour(kp, kd, m, margin, digits, score) -> tuple[Fraction, Fraction]:
    """Among the decimals kp, kd +- up to 3 units of their last digit, the exactly admissible pair
    with the best score (ties: the given pair)."""

    def ulp(x: Fraction) -> Fraction:
        return Fraction(Decimal(f"1e{math.floor(math.log10(float(x))) - digits + 1}"))

    up, ud = ulp(kp), ulp(kd)
    cands = [(kp, kd)] + [
        (kp + a * up, kd + b * ud) for a in range(-3, 4) for b in range(-3, 4) if a or b
    ]
    cands = [(p, d) for p, d in cands if p > 0 and _exact_ok(p, d, m, margin)]
    sc = score(np.array([float(p) for p, _ in cands]), np.array([float(d) for _, d in cands]))
    return cands[int(np.argmax(sc))]


# ----------------------------------------------------------------------------- per follower
def _tune_one(
    model: Formation,
    agent: int,
    objective: str,
    weight: float,
    margin: float,
    grid: int,
    kd_max: float | None,
    digits: int,
) -> TunedFollower:
    from scipy.optimize import minimize

    traj = model.traj
    a = model.spec.agent(agent)
    m = a.m
    rot = traj.rotation
    exact = rot is not None  # constant-coefficient local system in the rotating frame
    loc = None
    if exact:
        edges = traj.edges_of(agent)
        S0 = proj(traj.bearings(np.zeros(1), edges)[0]).sum(axis=0)
        assert rot is not None
        loc = _Local(S0, rot.skew_rate(), m)

    def rates(kp, kd):
        if loc is not None:
            return _rates(loc, kp, kd)
        return np.array(
            [
                local_rate(traj, agent, float(p), float(d)).rate
                for p, d in zip(kp.ravel(), kd.ravel())
            ]
        )

    def score(kp, kd):
        r = rates(kp, kd)
        s = np.where(r > 0, np.log(np.clip(r, 1e-300, None)), -np.inf)
        if weight > 0 and objective != "rate":
            s = s - weight * np.log(_penalty(loc, kp, kd, objective, r))
        return s

    kp_a, kd_a = a.gains
    kd_hi = kd_max if kd_max is not None else max(2.0 * float(kd_a), 20.0 / m)
    kd_lo = 0.5 / m
    n = grid if exact else min(grid, 9)
    kd_axis = np.geomspace(kd_lo, kd_hi, n)
    kp_axis = np.linspace(4.0 / m / n, 4.0 / m, n)
    KD, KP = np.meshgrid(kd_axis, kp_axis, indexing="ij")
    rate_grid = rates(KP, KD).reshape(KD.shape)
    # the search grid: (kd, s) with kp = s * kp_max(kd), every point admissible
    ns = min(n, _PENALTY_GRID) if (weight > 0 and objective != "rate") else n
    kd_s = np.geomspace(_kd_min(m, margin), kd_hi, ns)
    s_s = np.linspace(1.0 / ns, 1.0, ns)
    SD, SS = np.meshgrid(kd_s, s_s, indexing="ij")
    SP = SS * _kp_max(SD, m, margin)
    sc = score(SP.ravel(), SD.ravel())
    # the landscape has several local maxima (eigenvalue crossings): refine from the best few
    starts = [int(k) for k in np.argsort(-sc, kind="stable")[: _STARTS if exact else 1]]

    lo = (math.log(_kd_min(m, margin)), math.log(kd_hi))

    def neg(x):
        kd = math.exp(min(max(x[0], lo[0]), lo[1]))
        s = min(max(x[1], 1e-9), 1.0)
        v = float(score(np.array([s * _kp_max(kd, m, margin)]), np.array([kd]))[0])
        return -v if math.isfinite(v) else math.inf

    # Nelder-Mead inside the box (the rate is a max of eigenvalue real parts: not smooth)
    best_x, best_f = None, math.inf
    for k in starts:
        x0 = np.array([math.log(SD.ravel()[k]), SS.ravel()[k]])
        f0 = neg(x0)
        if f0 < best_f:
            best_x, best_f = x0, f0
        opt = minimize(neg, x0, method="Nelder-Mead", bounds=[lo, (1e-9, 1.0)],
                       options={"xatol": 1e-7, "fatol": 1e-12, "maxfev": 300 if exact else 30})  # fmt: skip
        if opt.fun < best_f:
            best_x, best_f = np.asarray(opt.x), float(opt.fun)
    if best_x is None:
        raise ArithmeticError(f"agent {agent}: no admissible gain with a positive local rate")
    # zoom grids around the best point: Nelder-Mead stalls on the non-smooth ridges of the rate
    step = np.array([(lo[1] - lo[0]) / ns, 1.0 / ns])
    if exact:
        for _ in range(8):
            U, V = np.meshgrid(
                np.linspace(-1, 1, 11) * step[0] + best_x[0],
                np.linspace(-1, 1, 11) * step[1] + best_x[1],
                indexing="ij",
            )
            U, V = np.clip(U, *lo).ravel(), np.clip(V, 1e-9, 1.0).ravel()
            kd_z = np.exp(U)
            sz = score(V * _kp_max(kd_z, m, margin), kd_z)
            q = int(np.argmax(sz))
            if -sz[q] < best_f:
                best_x, best_f = np.array([U[q], V[q]]), float(-sz[q])
            step = step / 3.0
    x = best_x
    kd_best = math.exp(x[0])
    kp_best = x[1] * float(_kp_max(kd_best, m, margin))
    kp_q, kd_q = _round_inside(kp_best, kd_best, m, Fraction(Decimal(str(margin))), digits)
    if exact:  # the optimum is often a cusp (eigenvalues meeting): pick the best nearby decimal
        kp_q, kd_q = _best_neighbour(kp_q, kd_q, m, Fraction(Decimal(str(margin))), digits, score)
    # the reported rates come from the model's own local_rate, not from the search code
    before = local_rate(traj, agent, float(kp_a), float(kd_a))
    after = local_rate(traj, agent, float(kp_q), float(kd_q))
    pen_b = pen_a = None
    if objective != "rate" and loc is not None:
        pen_b = float(_penalty(loc, np.array([float(kp_a)]), np.array([float(kd_a)]), objective,
                               np.array([before.rate]))[0])  # fmt: skip
        pen_a = float(_penalty(loc, np.array([float(kp_q)]), np.array([float(kd_q)]), objective,
                               np.array([after.rate]))[0])  # fmt: skip
    chk = check_gains(agent, m, kp_q, kd_q)
    fig_grid = RateGrid(
        tuple(float(v) for v in kp_axis),
        tuple(float(v) for v in kd_axis),
        rate_grid,
        _admissible(KP, KD, m, margin),
    )
    return TunedFollower(
        agent, m, a.kp, a.kd, before.rate, kp_q, kd_q, after.rate, after.method,  # type: ignore[arg-type]
        pen_b, pen_a, chk.kd_condition.margin, chk.kp_condition.margin, fig_grid,
    )  # fmt: skip


def _one_thread(fn, *args):
    """``fn(*args)`` with single-threaded BLAS (issue #27): the search evaluates thousands of 6 x 6
    eigenvalue problems and matrix exponentials (``_penalty``), where OpenBLAS's threads only
    contend for the cores: scipy's expm of one 6 x 6 matrix took 2.2 ms with 2 threads on this
    loaded 2-core machine and 0.33 ms with one.  The arithmetic is the same either way."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return fn(*args)


def tune(
    spec: Spec | Formation,
    *,
    objective: str = "rate",
    weight: float = 0.0,
    margin: float = DEFAULT_MARGIN,
    agents: list[int] | None = None,
    grid: int = 41,
    kd_max: float | None = None,
    digits: int = DEFAULT_DIGITS,
    budget: float | None = None,
) -> TuneResult:
    """Per follower, admissible gains (with a margin) that maximise the exact local rate, backed
    off until the validated route certifies them (module docstring).

    Parameters
    ----------
    spec : Spec or Formation
        The formation; its followers' current gains are the "before" column.
    objective : {"rate", "overshoot", "effort"}
        What the rate is weighed against (``rate``: nothing).
    weight : float
        Exponent w >= 0 of the penalty in rate / penalty^w (0: the rate alone).
    margin : float
        Relative margin delta in [0, 0.5) kept inside the admissible region of Section 4.
    agents : list of int, optional
        Followers to tune (default: all); the others keep their gains.
    grid : int
        Points per axis of the coarse grid (3..201).
    kd_max : float, optional
        Upper end of the kd search (default max(2 kd_current, 20/m)).
    digits : int
        Significant digits of the written gains (2..12).
    budget : float, optional
        Wall-clock safety net (seconds) of the validated checks of the candidates (default
        ``DEFAULT_BUDGET``; 0: no check, ``tuned`` is the optimum).  What decides is counted:
        ``CANDIDATE_PIECES`` enclosure pieces per candidate, ``MAX_CANDIDATE_CHECKS`` candidates.

    Returns
    -------
    TuneResult
        ``tuned`` is the spec with the new gains (built with :meth:`Spec.with_gains`): the first
        certified candidate, or the optimum when none was certified (``certified`` False).
    """
    budget = DEFAULT_BUDGET if budget is None else budget
    if not (isinstance(budget, (int, float)) and 0.0 <= budget <= 3600.0):
        raise SpecError("budget", f"must be a number of seconds in [0, 3600], got {budget!r}")
    if objective not in OBJECTIVES:
        raise SpecError("objective", f"must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
    objective = Objective(objective)
    if not (isinstance(weight, (int, float)) and 0.0 <= weight <= 100.0):
        raise SpecError("weight", f"must be a number in [0, 100], got {weight!r}")
    if not (isinstance(margin, (int, float)) and 0.0 <= margin < 0.5):
        raise SpecError("margin", f"must be a number in [0, 0.5), got {margin!r}")
    if not (isinstance(grid, int) and 3 <= grid <= 201):
        raise SpecError("grid", f"must be an integer in 3..201, got {grid!r}")
    if not (isinstance(digits, int) and 2 <= digits <= 12):
        raise SpecError("digits", f"must be an integer in 2..12, got {digits!r}")
    model = as_formation(spec)
    spec = model.spec
    followers = [a.id for a in spec.followers]
    if agents is not None:
        for aid in agents:
            if aid not in followers:
                raise SpecError("agents", f"{aid} is not a follower id of this spec")
        followers = [a for a in followers if a in agents]
    if kd_max is not None and not (0 < kd_max <= 1e4):
        raise SpecError("kd_max", f"must be in (0, 1e4], got {kd_max!r}")
    if objective != "rate" and weight > 0 and model.traj.rotation is None:
        raise SpecError(
            "objective",
            "overshoot/effort weighting needs a similarity motion (constant rotating-frame linearisation)",
        )
    if model.traj.rotation is not None:
        model.traj.check_bearings_defined()
    rows = tuple(
        _one_thread(_tune_one, model, aid, objective, weight, margin, grid, kd_max, digits)
        for aid in followers
    )
    tuned = _spec_with(spec, rows)
    args = (objective, float(weight), float(margin))
    if budget <= 0:
        return TuneResult(spec, tuned, rows, *args, check="not checked (budget 0)")
    from .validated import applicable

    why = applicable(model)
    if why is not None:
        return TuneResult(spec, tuned, rows, *args, check=f"validated route does not apply: {why}",
                          budget=float(budget))  # fmt: skip

    def backoff() -> tuple[TunedFollower, ...]:
        if objective == "overshoot" and weight >= BACKOFF_WEIGHT:
            return rows
        return tuple(
            _one_thread(_tune_one, model, aid, "overshoot", BACKOFF_WEIGHT, margin, grid, kd_max,
                        digits)
            for aid in followers
        )  # fmt: skip

    order = [a for a in reversed(model.order) if a in followers]  # deepest in the cascade first
    cands = _candidates(rows, backoff, order, float(margin), f"{objective} optimum")
    checked, chosen, safety = select_certified(
        cands, lambda p, sec: _validated_check(spec, p, sec), float(budget)
    )
    if chosen is None:
        why = checked[-1].reason if checked else "no candidate could be checked"
        within = (
            f"within the wall-clock safety net of {budget:g} s (budget reached)"
            if safety
            else f"among {len(checked)} candidates"
        )
        return TuneResult(spec, tuned, rows, *args, tuple(checked), None,
                          f"no candidate certified {within} (last: {why})",
                          float(budget))  # fmt: skip
    best = checked[chosen]
    return TuneResult(spec, _spec_with(spec, best.followers), best.followers, *args,
                      tuple(checked), chosen, f"certified: {best.label}", float(budget))  # fmt: skip


def _spec_with(spec: Spec, rows: tuple[TunedFollower, ...]) -> Spec:
    tuned = spec.with_gains(
        kp={r.agent: Decimal(decimal_text(r.kp)) for r in rows},
        kd={r.agent: Decimal(decimal_text(r.kd)) for r in rows},
    )
    for r in rows:  # the written gains are exactly the checked ones
        a = tuned.agent(r.agent)
        if (a.kp, a.kd) != (r.kp, r.kd):
            raise ArithmeticError(f"agent {r.agent}: tuned gains changed when the spec was built")
    return tuned


# ----------------------------------------------------------------------------- certified back-off
def on_boundary(row: TunedFollower, margin: float) -> bool:
    """True when the tuned gains lie within ``BOUNDARY_SLACK`` (relative) of the margin-shrunk
    boundary kd = (1 + delta)/m or kp = (1 - delta) (4/m - 4/(kd^2 m^3)) (exact arithmetic)."""
    delta = Fraction(Decimal(str(margin)))
    slack = Fraction(Decimal(str(BOUNDARY_SLACK)))
    kd_lo = (1 + delta) / row.m
    kp_hi = (1 - delta) * kp_bound(row.kd, row.m)
    return row.kd - kd_lo < slack * kd_lo or kp_hi - row.kp < slack * kp_hi


def _kept(row: TunedFollower) -> TunedFollower:
    """The row of a follower left at its original gains."""
    chk = check_gains(row.agent, row.m, row.kp_before, row.kd_before)
    return replace(
        row, kp=row.kp_before, kd=row.kd_before, rate=row.rate_before, penalty=row.penalty_before,
        kd_margin=chk.kd_condition.margin, kp_margin=chk.kp_condition.margin,
    )  # fmt: skip


@dataclass(frozen=True)
class _Proposal:
    label: str
    followers: tuple[TunedFollower, ...]
    kept: tuple[int, ...]


def _candidates(
    rows: tuple[TunedFollower, ...],
    backoff: Callable[[], tuple[TunedFollower, ...]],
    order: list[int],
    margin: float,
    first: str,
) -> Iterator[_Proposal]:
    """The candidates in the order of the module docstring (lazily: the back-off optimum is only
    computed when the optimum is rejected); duplicates and the all-original gain set skipped."""
    seen: set[tuple] = set()

    def make(label, base, kept):
        fs = tuple(_kept(r) if r.agent in kept else r for r in base)
        key = tuple((f.agent, f.kp, f.kd) for f in fs)
        tuned_any = any(f.agent not in kept for f in fs)
        if key in seen or not tuned_any:
            return None
        seen.add(key)
        return _Proposal(label, fs, tuple(a for a in order if a in kept))

    p = make(first, rows, ())
    if p is not None:
        yield p
    smooth = backoff()
    kept = tuple(r.agent for r in smooth if on_boundary(r, margin))
    label = f"smooth-transient optimum (rate / overshoot^{BACKOFF_WEIGHT:g})"
    if kept:
        label += f", followers {list(kept)} on the margin boundary kept at their gains"
    p = make(label, smooth, kept)
    if p is not None:
        yield p
    rest = [a for a in order if a not in kept]
    for k in range(1, len(rest)):
        more = kept + tuple(rest[:k])
        p = make(
            f"smooth-transient optimum, followers {[a for a in order if a in more]} kept at their "
            "gains (deepest first)",
            smooth,
            more,
        )
        if p is not None:
            yield p


class Selection(NamedTuple):
    """What :func:`select_certified` checked: the candidates, the index of the certified one
    (None if none) and whether the wall-clock safety net stopped the search (named in the
    result's ``check`` text; issue #23)."""

    checked: list[Candidate]
    chosen: int | None
    safety_reached: bool


def select_certified(
    proposals,
    check: Callable,
    budget: float,
    clock: Callable[[], float] = time.perf_counter,
    max_checks: int = MAX_CANDIDATE_CHECKS,
) -> Selection:
    """Check the proposals in order until one is certified, ``max_checks`` were checked, or the
    wall-clock safety net ``budget`` (seconds) is reached.

    Deterministic (issue #23): ``check(proposal, seconds)`` returns (certified, reason,
    time_to_converge) and is always given ``CANDIDATE_BUDGET`` (the route's wall-clock safety
    net; its work budget is CANDIDATE_PIECES), never "what is left"; the number of candidates is a count.  Wall time only stops the search
    as a safety net (``safety_reached``), before a candidate, never inside one."""
    start = clock()
    out: list[Candidate] = []
    for p in proposals:
        if len(out) >= max_checks:
            break
        if clock() - start > budget:
            return Selection(out, None, True)
        t0 = clock()
        ok, reason, ttc = check(p, CANDIDATE_BUDGET)
        out.append(Candidate(p.label, p.followers, p.kept, bool(ok), reason, clock() - t0, ttc))
        if ok:
            return Selection(out, len(out) - 1, False)
    return Selection(out, None, False)


@dataclass(frozen=True)
class _RateRow:  # what validated_group reads of certify's rate rows: the exact local rate
    local: object


def _validated_check(spec: Spec, proposal: _Proposal, seconds: float):
    """The validated route on the spec with the proposal's gains, as ``certify`` runs it
    (:func:`bearcert.certificate.validated.validated_group`), with the work budget
    CANDIDATE_PIECES and ``seconds`` of wall time as its safety net."""
    from .validated import validated_group

    model = as_formation(_spec_with(spec, proposal.followers))
    rows = [
        _RateRow(local_rate(model.traj, a.id, float(a.gains[0]), float(a.gains[1])))
        for a in model.spec.followers
    ]
    _hyps, cert = validated_group(model, rows, budget=CANDIDATE_PIECES, wall=seconds)
    if not cert.ok:
        return False, cert.summary, None
    times = [f.time_to_converge.get("0.001") for f in cert.followers.values()]
    ttc = None if any(t is None for t in times) else max(times)
    return True, cert.summary, ttc


def decimal_text(x: Fraction) -> str:
    """A gain's exact decimal text (the tuned gains are short decimals by construction)."""
    d = Decimal(x.numerator) / Decimal(x.denominator)
    if Fraction(d) != x:
        raise ArithmeticError(f"{x} has no short decimal form")
    s = format(d.normalize(), "f")
    return s if "." in s or "e" in s.lower() else s + ".0"
