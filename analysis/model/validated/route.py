"""The validated route from a formation model (issue #12): local certificates and caps, a
certified region, the validated enclosure from the spec's initial condition until the region is
entered, and per-edge envelopes for all t >= 0.

Every number that enters a claim is rigorous: the local certificates and caps are verified in
exact rational arithmetic (or arb balls), the enclosure is interval arithmetic with outward
rounding, and the envelopes are assembled with upward rounding (:func:`region.combine`).  The data
(desired positions, rate, axis, gains, initial state) are taken at their exact IEEE-double
values, i.e. exactly as every other stage of bearcert reads the spec.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

from ...errors import CannotProveError
from . import compose as cp
from . import region as rg
from .enclosure import enclose, lyapunov_weight
from .system import FormationSystem

LAMBDA_FRACTIONS = (0.9, 0.85, 0.8, 0.7, 0.6, 0.5)  # fractions of the exact local rate tried, best first
T_MAX = 3000.0  # s: longest enclosure attempted (the time budget usually ends it first)


@dataclass(frozen=True)
class EdgeResult:
    """||x~_ij(t)|| <= constant * exp(-rate * t) for all t >= 0 (real closed loop, this spec's
    initial condition), and certified times ``time_to["0.01"]``, ``time_to["0.001"]`` after which
    ||x~_ij|| stays below that fraction of ||x~_ij(0)|| (the certificate's ``EdgeEnvelope``)."""

    edge: tuple[int, int]  # spec ids (i, j): agent i senses agent j
    rate: float
    constant: float
    method: str
    x0: float
    time_to: dict[str, float | None]


@dataclass(frozen=True)
class FollowerResult:
    envelopes: tuple[EdgeResult, ...]


@dataclass(frozen=True)
class RouteResult:
    ok: bool
    summary: str
    followers: dict[int, FollowerResult] = field(default_factory=dict)
    t_entry: float | None = None
    min_distance: float | None = None
    pieces_t: tuple[float, ...] = ()
    pieces_bound: dict = field(default_factory=dict)
    lambda_fraction: float | None = None


def _fail(why: str) -> RouteResult:
    return RouteResult(False, why)


@dataclass(frozen=True)
class _Data:
    ids: list[int]  # spec ids: leader first, then followers in topological order
    system: FormationSystem
    form: rg.Formation
    Z0: np.ndarray
    x0: dict  # region edge (i, j) (numbers) -> exact lower bound of ||x~_ij(0)||


def _build(model) -> _Data:
    from ..trajectory import initial_states

    spec, traj = model.spec, model.traj
    leader = spec.leader.id
    ids = [leader] + [a for a in model.order if a != leader]
    num = {aid: k for k, aid in enumerate(ids)}
    p_star = traj.positions(np.zeros(1))[0]
    p, v = initial_states(spec, traj)
    idx = traj.index
    desired = {num[a]: tuple(Fraction(float(x)) for x in p_star[idx[a]]) for a in ids}
    parents = {num[a]: tuple(num[j] for j in model.by_id[a].neighbors) for a in ids[1:]}
    kp = {num[a]: Fraction(model.by_id[a].kp) for a in ids[1:]}
    kd = {num[a]: Fraction(model.by_id[a].kd) for a in ids[1:]}
    omega = Fraction(float(traj.rotation.rate))
    axis = tuple(Fraction(float(x)) for x in spec.motion.axis)
    followers = tuple(range(1, len(ids)))
    form = rg.Formation.from_positions(desired, parents, kp, kd, 1, omega, axis, followers)
    system = FormationSystem(
        [list(parents[k]) for k in followers],
        [kp[k] for k in followers],
        [kd[k] for k in followers],
        [[form.d[(k, j)] for j in parents[k]] for k in followers],
        1,
        omega,
        axis,
    )
    P0 = [[Fraction(float(x)) for x in p[idx[a]]] for a in ids]
    V0 = [[Fraction(float(x)) for x in v[idx[a]]] for a in ids]
    base = [list(desired[num[a]]) for a in ids]
    Z0 = system.initial_state(P0, V0, base=base)
    x0 = {}
    for i, j in form.edges():
        zi = Z0[6 * (i - 1) : 6 * i]
        zj = Z0[6 * (j - 1) : 6 * j] if j != rg.LEADER else np.zeros(6)
        sq = sum(Fraction(float(a)) ** 2 for a in (zj - zi))
        x0[(i, j)] = rg.sqrt_down(sq) if sq > 0 else Fraction(0)
    return _Data(ids, system, form, Z0, x0)


def _beta_box(P, lo: np.ndarray, hi: np.ndarray) -> Fraction:
    """Rigorous upper bound of sup sqrt(z^T P z) over the box [lo, hi] (6-vector):
    z^T P z <= |z|^T |P| |z| with |z| <= max(|lo|, |hi|) componentwise."""
    m = [Fraction(float(max(abs(a), abs(b)))) for a, b in zip(lo, hi)]
    v = sum(m[a] * abs(Fraction(P[a][b])) * m[b] for a in range(6) for b in range(6))
    return rg.sqrt_up(v)


def run(model, *, budget: float = 60.0) -> RouteResult:
    """Run the validated route for a similarity motion with constant scale (checked by the
    caller); ``budget`` bounds the wall-clock time of the enclosure."""
    start = time.perf_counter()
    try:
        data = _build(model)
    except (ValueError, ZeroDivisionError, ArithmeticError) as exc:
        return _fail(f"could not build the rotating-frame system ({exc})")
    best = None
    for frac in LAMBDA_FRACTIONS:
        if time.perf_counter() - start > budget:
            break
        try:
            certs = rg.certify_formation(data.form, {i: frac for i in data.form.followers})
            loc = cp.prepare(data.form, certs)
        except CannotProveError as exc:
            best = best or _fail(f"no local certificate at {frac} x the exact rate ({exc})")
            continue
        res = _attempt(data, loc, frac, budget - (time.perf_counter() - start))
        if res.ok:
            return res
        best = res
        if time.perf_counter() - start > budget:
            break
    return best or _fail("no local certificate could be verified")


def _box(Z) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) of a point (float vector) or an interval box (lo/hi attributes)."""
    if hasattr(Z, "lo") and hasattr(Z, "hi"):
        return np.asarray(Z.lo, dtype=float), np.asarray(Z.hi, dtype=float)
    z = np.asarray(Z, dtype=float)
    return z, z


def _attempt(data: _Data, loc: dict, frac: float, budget: float) -> RouteResult:
    """One attempt at one lambda fraction: per-follower entry along the topological order
    (compose.try_enter) at piece ends of the whole-system enclosure, then the edge envelopes."""
    form = data.form
    entered: dict[int, cp.Entered] = {}  # follower -> its entry record (compose.py)
    why: dict[int, str] = {}
    ends = [0]
    absP = {i: np.abs(np.array([[float(x) for x in r] for r in loc[i].cert.P])) for i in loc}
    screen = {i: 0.999 * float(min(loc[i].margin.values())) / float(loc[i].gy) for i in loc}

    def test(k: int, t: float, lo: np.ndarray, hi: np.ndarray) -> bool:
        m = np.maximum(np.abs(lo), np.abs(hi))
        for i in form.followers:  # topological order: parents are decided first
            if i in entered or any(j != rg.LEADER and j not in entered for j in form.parents[i]):
                continue
            zi = m[6 * (i - 1) : 6 * i]
            if float(np.sqrt(zi @ absP[i] @ zi)) > screen[i]:  # float screen, never decisive
                why[i] = "beta too large for its caps"
                continue
            sl = slice(6 * (i - 1), 6 * i)
            b = _beta_box(loc[i].cert.P, lo[sl], hi[sl])
            res = cp.try_enter(i, k, Fraction(t), b, form, loc, entered)
            if isinstance(res, str):
                why[i] = res
            else:
                entered[i] = res
        return len(entered) == len(form.followers)

    lo0, hi0 = _box(data.Z0)
    t_all = [Fraction(0)]
    t_floats: tuple[float, ...]
    if test(0, 0.0, lo0, hi0):
        bounds = np.zeros((0, len(data.system.edge_list())))
        dist_enc = bounds
        t_end, t_floats = 0.0, (0.0,)
    else:
        if budget <= 1.0:
            return _fail("time budget exhausted before the enclosure")

        def stop(t, box) -> bool:
            ends[0] += 1
            return test(ends[0], t, np.asarray(box.lo), np.asarray(box.hi))

        from threadpoolctl import threadpool_limits

        # single-threaded BLAS: the enclosure's batched (6F x 6F) eigh / products are ~25x slower
        # with OpenBLAS threads on a loaded machine (measured at F = 30), and one thread makes
        # the float proposals (hence the pieces) independent of the machine's thread count
        with threadpool_limits(limits=1, user_api="blas"):
            W = lyapunov_weight(data.system)
            enc = enclose(data.system, data.Z0, T_MAX, W=W, stop=stop, time_budget=budget)
        if enc.status != "stopped":
            reached = float(enc.t[-1]) if len(enc.t) else 0.0
            missing = [i for i in form.followers if i not in entered]
            first = missing[0]
            return _fail(
                f"the enclosure did not reach the certified region ({enc.status}; t = "
                f"{reached:.4g} s; followers {[data.ids[i] for i in missing]} not inside; "
                f"follower {data.ids[first]}: {why.get(first, 'a parent has not entered')})"
            )
        t_all = [Fraction(float(x)) for x in enc.t]
        bounds = np.asarray(enc.edge_error_bounds())
        dist_enc = np.asarray(enc.min_distance_bounds())
        t_end, t_floats = float(enc.t[-1]), tuple(float(x) for x in enc.t)
    assignments = [(entered, entered)]
    if len(t_all) > 1:
        # second proofs: each follower entering at the last piece end instead (its b there is the
        # enclosure's tight box), with its parents' records from the first proof (proven, entered
        # earlier); each edge keeps the sharper of its two envelopes
        K = len(t_all) - 1
        late, best = _enter_late(data, loc, entered, K, t_all[K], enc.node_lo[K], enc.node_hi[K])
        if late:
            assignments.append((late, best))
    chosen: dict[tuple[int, int], tuple[EdgeResult, tuple[float, ...]]] = {}
    d_fol: dict[int, float] = {}  # follower -> best lower bound of its edge lengths, all t >= 0
    for recs, parents_recs in assignments:
        envs, d_a = _assemble(data, loc, recs, parents_recs, t_all, bounds, dist_enc, frac)
        for i, d in d_a.items():  # each is a rigorous lower bound of the same quantity
            d_fol[i] = max(d_fol.get(i, -math.inf), d)
        for e, (er, pb) in envs.items():
            if e not in chosen or _slower(chosen[e][0], er):
                chosen[e] = (er, pb)
    followers: dict[int, list[EdgeResult]] = {}
    pieces_bound = {}
    for e, (er, pb) in chosen.items():
        followers.setdefault(e[0], []).append(er)
        pieces_bound[e] = pb
    dmin = min(d_fol.values())
    if not dmin > 0:
        return _fail("the distance bound is not positive (no proof of Assumption 3)")
    return RouteResult(
        True,
        f"every follower inside its certified region by t = {t_end:.4g} s",
        {f: FollowerResult(tuple(es)) for f, es in followers.items()},
        t_end,
        dmin,
        t_floats,
        pieces_bound,
        frac,
    )


def _enter_late(
    data: _Data, loc: dict, entered: dict, k: int, t: Fraction, lo, hi
) -> tuple[dict, dict]:
    """Second proofs at the last piece end t (box [lo, hi]), in topological order: (late, best)
    with late[i] follower i's record entering at t (left out where the test fails there) and
    best[i] the record (first proof or late) whose envelope is smaller at t; each late record
    uses its parents' records in ``best`` (all proven, entered at or before t), so a follower
    whose first proof is already at t is proven again with its parents' sharper records."""
    late: dict[int, cp.Entered] = {}
    best = dict(entered)
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    for i in data.form.followers:
        sl = slice(6 * (i - 1), 6 * i)
        b = _beta_box(loc[i].cert.P, lo[sl], hi[sl])
        res = cp.try_enter(i, k, t, b, data.form, loc, best)
        if isinstance(res, str):
            continue
        late[i] = res
        if res.r == entered[i].r and res.C < entered[i].C:  # same rate: compare the constants
            best[i] = res
    return late, best


def _assemble(
    data: _Data, loc: dict, recs: dict, entered: dict, t_all, bounds, dist_enc, frac: float
):
    """Per-edge envelopes (spec edge -> (EdgeResult, enclosure piece bounds before the entry)) of
    the followers in ``recs`` (their entry records; parents' records in ``entered``) and the
    rigorous lower bound of each one's edge lengths for all t >= 0 (follower -> bound)."""
    form, ids = data.form, data.ids
    sys_edges = [(e.i, e.j) for e in data.system.edge_list()]
    out: dict[tuple[int, int], tuple[EdgeResult, tuple[float, ...]]] = {}
    dmin: dict[int, float] = {}
    for i in form.followers:
        if i not in recs:
            continue
        ei = recs[i]
        k_i = ei.k
        mine = [e for e in form.edges() if e[0] == i]
        cols = [sys_edges.index(e) for e in mine]
        post = {(i, j): cp.edge_post(ei, j, loc, entered) for (_i, j) in mine}
        pieces = bounds[:k_i, cols]
        env = rg.combine(t_all[: k_i + 1], pieces.tolist(), mine, post, ei.t, data.x0)
        d_i = min(float(v) for v in cp.min_distance(ei, loc).values())
        if k_i > 0:
            d_i = min(d_i, float(dist_enc[:k_i, cols].min()))
        dmin[i] = d_i
        for c, e in enumerate(mine):
            ev = env[e]
            spec_edge = (ids[e[0]], ids[e[1]])
            er = EdgeResult(
                spec_edge,
                float(ev.r),
                float(ev.C),
                f"validated enclosure to t = {float(ei.t):.4g} s, then the compositional "
                f"comparison (lambda = {frac:g} x exact local rate)",
                float(data.x0[e]),
                {"0.01": _t(ev.T, Fraction(1, 100)), "0.001": _t(ev.T, Fraction(1, 1000))},
            )
            out[spec_edge] = (er, tuple(float(x) for x in pieces[:, c]))
    return out, dmin


def _slower(a: EdgeResult, b: EdgeResult) -> bool:
    """True when b's certified time to 0.1% is strictly earlier than a's (None: never)."""
    ta, tb = a.time_to["0.001"], b.time_to["0.001"]
    return tb is not None and (ta is None or tb < ta)


def _t(T: dict, frac: Fraction) -> float | None:
    v = T.get(frac)
    return None if v is None else float(v)
