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

import time
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

from . import region as rg
from .enclosure import enclose, lyapunov_weight
from .system import FormationSystem

LAMBDA_FRACTIONS = (0.8, 0.7, 0.6, 0.5)  # fractions of the exact local rate tried, best first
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


def _betas(data: _Data, certs, lo, hi) -> dict:
    return {
        i: _beta_box(certs[i].P, lo[6 * (i - 1) : 6 * i], hi[6 * (i - 1) : 6 * i])
        for i in data.form.followers
    }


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
            reg = rg.CascadeRegion(data.form, certs)
        except (ValueError, ArithmeticError) as exc:
            best = best or _fail(f"no local certificate at {frac} x the exact rate ({exc})")
            continue
        res = _attempt(data, certs, reg, frac, budget - (time.perf_counter() - start))
        if res.ok:
            return res
        best = res
        if time.perf_counter() - start > budget:
            break
    return best or _fail("no local certificate could be verified")


def _ancestors(form: rg.Formation, i: int) -> tuple[int, ...]:
    """Follower i and every follower it depends on, in topological order."""
    need, stack = {i}, [i]
    while stack:
        for j in form.parents[stack.pop()]:
            if j != rg.LEADER and j not in need:
                need.add(j)
                stack.append(j)
    return tuple(k for k in form.followers if k in need)


def _sub_region(form: rg.Formation, certs, i: int):
    """The cascade region of follower i and its ancestors only: once they are inside it, follower
    i's bounds hold for all later t whatever the other followers do (they do not influence i)."""
    keep = _ancestors(form, i)
    sub = rg.Formation(
        keep,
        {k: form.parents[k] for k in keep},
        {k: form.kp[k] for k in keep},
        {k: form.kd[k] for k in keep},
        {e: form.d[e] for e in form.d if e[0] in keep},
        form.s,
        form.omega,
        form.axis,
    )
    return keep, rg.CascadeRegion(sub, {k: certs[k] for k in keep})


def _attempt(data: _Data, certs, reg, frac: float, budget: float) -> RouteResult:
    if budget <= 1.0:
        return _fail("time budget exhausted before the enclosure")
    form = data.form
    subs = {i: _sub_region(form, certs, i) for i in form.followers}
    # inside(beta) holds whenever every beta_k <= alpha_i (the bounds are monotone in beta)
    alpha = {i: r.max_scale({k: Fraction(1) for k in keep}) for i, (keep, r) in subs.items()}
    entered: dict[int, tuple[int, dict]] = {}  # follower -> (piece end index, betas there)
    ends = [0]
    absP = {i: np.abs(np.array([[float(x) for x in row] for row in certs[i].P])) for i in certs}
    alpha_f = {i: float(a) for i, a in alpha.items()}

    def stop(_t, box) -> bool:
        ends[0] += 1
        lo, hi = np.asarray(box.lo), np.asarray(box.hi)
        m = np.maximum(np.abs(lo), np.abs(hi))
        # a float screen (never decisive: the exact Fraction bound below decides)
        quick = {
            i: float(np.sqrt(m[6 * (i - 1) : 6 * i] @ absP[i] @ m[6 * (i - 1) : 6 * i]))
            for i in form.followers
        }
        ready = [
            i
            for i, (keep, _r) in subs.items()
            if i not in entered and max(quick[k] for k in keep) <= 0.999 * alpha_f[i]
        ]
        if ready:
            betas = _betas(data, certs, lo, hi)
            for i in ready:
                if max(betas[k] for k in subs[i][0]) <= alpha[i]:
                    entered[i] = (ends[0], betas)
        return len(entered) == len(subs)

    W = lyapunov_weight(data.system)
    enc = enclose(data.system, data.Z0, T_MAX, W=W, stop=stop, time_budget=budget)
    if enc.status != "stopped":
        reached = float(enc.t[-1]) if len(enc.t) else 0.0
        missing = [data.ids[i] for i in form.followers if i not in entered]
        return _fail(
            f"the enclosure did not reach the certified region ({enc.status}; t = {reached:.4g} s; "
            f"followers {missing} not inside)"
        )
    t_all = [Fraction(float(x)) for x in enc.t]
    sys_edges = [(e.i, e.j) for e in data.system.edge_list()]
    bounds = np.asarray(enc.edge_error_bounds())
    dist_enc = np.asarray(enc.min_distance_bounds())
    ids = data.ids
    followers: dict[int, list[EdgeResult]] = {}
    pieces_bound = {}
    dmin = float("inf")
    for i in form.followers:
        k_i, betas = entered[i]
        keep, sub = subs[i]
        verdict = sub.inside({k: betas[k] for k in keep})
        if not verdict:
            return _fail(f"region test failed for follower {ids[i]}: {verdict.reason}")
        t0 = t_all[k_i]
        post = sub.edge_post_bounds({k: betas[k] for k in keep})
        mine = [e for e in form.edges() if e[0] == i]
        cols = [sys_edges.index(e) for e in mine]
        pieces = bounds[:k_i, cols]
        env = rg.combine(t_all[: k_i + 1], pieces.tolist(), mine, post, t0, data.x0)
        dmin = min(dmin, float(dist_enc[:k_i, cols].min()))
        dmin = min(dmin, min(float(verdict.min_distance[e]) for e in mine))
        for c, e in enumerate(mine):
            ev = env[e]
            spec_edge = (ids[e[0]], ids[e[1]])
            followers.setdefault(ids[i], []).append(
                EdgeResult(
                    spec_edge,
                    float(ev.r),
                    float(ev.C),
                    f"validated enclosure to t = {float(t0):.4g} s, then the exact cascade "
                    f"comparison (lambda = {frac:g} x exact local rate)",
                    float(data.x0[e]),
                    {"0.01": _t(ev.T, Fraction(1, 100)), "0.001": _t(ev.T, Fraction(1, 1000))},
                )
            )
            pieces_bound[spec_edge] = tuple(float(x) for x in pieces[:, c])
    if not dmin > 0:
        return _fail("the distance bound is not positive (no proof of Assumption 3)")
    t_entry = float(enc.t[-1])
    return RouteResult(
        True,
        f"every follower inside its certified region by t = {t_entry:.4g} s",
        {f: FollowerResult(tuple(es)) for f, es in followers.items()},
        t_entry,
        dmin,
        tuple(float(x) for x in enc.t),
        pieces_bound,
        frac,
    )


def _t(T: dict, frac: Fraction) -> float | None:
    v = T.get(frac)
    return None if v is None else float(v)
