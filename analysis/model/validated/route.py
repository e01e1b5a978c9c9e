"""The validated route from a formation model (issue #12): local certificates and caps, a
certified region, the validated enclosure from the spec's initial condition until the region is
entered, and per-edge envelopes for all t >= 0.

Every number that enters a claim is rigorous: the local certificates and caps are verified in
exact rational arithmetic (or arb balls), the enclosure is interval arithmetic with outward
rounding, and the envelopes are assembled with upward rounding (:func:`region.combine`).  The data
(desired shape, scale, rate, axis, gains, initial positions and velocities) are the spec's own
numbers taken exactly (issue #22.2): the desired RELATIVE vectors s (p^0_j - p^0_i) and the
initial errors are formed in exact rationals / arb balls from them, never from rounded absolute
positions c(0) + s p^0, and the enclosure starts from an interval box that contains the exact
initial state.  Assumption 3 is certified for EVERY pair of agents (:mod:`.pairs`), and the line
of sight of every sensing edge is bounded (no third agent within a stated radius; a bound that
is not positive is reported as "occlusion not certified").  Exported numbers are rounded in the
safe direction.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

from ...errors import CannotProveError
from . import pairs
from . import region as rg
from .enclosure import enclose, lyapunov_weight
from .interval import Interval, fraction_enclosure
from .system import FormationSystem

LAMBDA_FRACTIONS = (0.8, 0.7, 0.6, 0.5)  # fractions of the exact local rate tried, best first
T_MAX = 3000.0  # s: longest enclosure attempted (the work budget usually ends it first)
FRACTIONS = ("0.01", "0.001")  # certified times to 1% / 0.1% of E_i (certificate/times.py)


@dataclass(frozen=True)
class EdgeResult:
    """||x~_ij(t)|| <= constant * exp(-rate * t) for all t >= 0 (real closed loop, this spec's
    initial condition), and certified times ``time_to["0.01"]``, ``time_to["0.001"]`` after which
    ||x~_ij(t)|| stays below that fraction of ``level`` = E_i, the largest initial edge error
    ||x~_kl(0)|| of follower i and its ancestors (certificate/times.py; the certificate's
    ``EdgeEnvelope``).  ``on_desired``: E_i = 0 exactly, follower i and its ancestors start on the
    desired motion and the error stays 0 (times 0).  Rates rounded down, constants and times up."""

    edge: tuple[int, int]  # spec ids (i, j): agent i senses agent j
    rate: float
    constant: float
    method: str
    x0: float  # ||x~_ij(0)|| (rounded down)
    time_to: dict[str, float | None]
    level: float = 0.0  # E_i (rounded down; the certified times use this lower bound)
    on_desired: bool = False


@dataclass(frozen=True)
class FollowerResult:
    envelopes: tuple[EdgeResult, ...]


@dataclass(frozen=True)
class RouteResult:
    ok: bool
    summary: str
    followers: dict[int, FollowerResult] = field(default_factory=dict)
    t_entry: float | None = None
    min_distance: float | None = None  # lower bound of every pair's distance, all t (down)
    pieces_t: tuple[float, ...] = ()
    pieces_bound: dict = field(default_factory=dict)
    lambda_fraction: float | None = None
    closest_pair: tuple[int, int] | None = None  # spec ids of the pair attaining min_distance
    pairs_checked: int = 0  # pairs given the time-resolved check (pairs.py)
    work: int = 0  # enclosure pieces evaluated (the work budget's unit)
    # line of sight (pairs.line_of_sight): no third agent within sight_radius of the segment of
    # any sensing edge, all t (rounded down; <= 0: not certified; None: no third agent)
    sight_radius: float | None = None
    sight_edge: tuple[int, int] | None = None  # spec ids of the edge attaining it
    sight_agent: int | None = None  # spec id of the third agent attaining it


def _fail(why: str, work: int = 0) -> RouteResult:
    return RouteResult(False, why, work=work)


@dataclass(frozen=True)
class _Data:
    ids: list[int]  # spec ids: leader first, then followers in topological order
    system: FormationSystem
    form: rg.Formation
    Z0: Interval  # rigorous box containing the exact initial state (issue #22.2)
    x0: dict  # region edge (i, j) (numbers) -> exact lower bound of ||x~_ij(0)||
    desired: tuple  # exact desired shape s p^0_a per number (leader 0 first); differences matter
    level: dict  # follower number -> exact lower bound of E_i (the times' reference, times.py)
    on_desired: frozenset  # followers whose E_i is exactly 0 (they and their ancestors start on
    # the desired motion, so their errors stay 0 for all t)


# ---------------------------------------------------------------- exact data (issue #22.2)
def _exact(x) -> Fraction:
    """The spec's number as an exact rational: the spec keeps positions as the IEEE doubles of
    the user's decimals, so Fraction(float) is exactly the value the user gave (to float
    precision); no sum is formed before this conversion."""
    return Fraction(float(x))


def _arb(x):
    from flint import arb

    if isinstance(x, Fraction):
        return arb(x.numerator) / arb(x.denominator)
    return x


def _motion_terms(spec, s: Fraction):
    """c(0), c'(0) (arb 3-vectors; exact when no sinusoid) and the rotation vector w a/|a| of the
    similarity motion p*(t) = c(t) + s R(t)^T p^0 (constant scale: s'(0) = 0)."""
    from flint import arb

    m = spec.motion
    tr = m.translation
    ph, fr = _arb(_exact(tr.phase)), _arb(_exact(tr.frequency))
    c0, c1 = [], []
    for k in range(3):
        amp = _exact(tr.amplitude[k])
        c0.append(_arb(_exact(tr.value[k])) + (_arb(amp) * ph.sin() if amp else arb(0)))
        c1.append(_arb(_exact(tr.velocity[k])) + (_arb(amp) * fr * ph.cos() if amp else arb(0)))
    ax = [_arb(_exact(x)) for x in m.axis]
    nrm = (ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2]).sqrt()
    w = _arb(_exact(m.rate))
    return c0, c1, [w * a / nrm for a in ax]


def _cross(a, b) -> list:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _initial_arb(spec, agents, shape, s: Fraction) -> list:
    """Exact initial errors z_i(0) = (e_i(0), u_i(0)) per follower (arb balls at 128 bits, exact
    zeros stay exact): e_i = (p_i - p_L) - s (p^0_i - p^0_L),
    u_i = (v_i - v_L) + w a x s (p^0_i - p^0_L) (system.initial_state, MATH.md), with a missing
    position or velocity the desired one c(0) + s p^0 / c'(0) - w a x s p^0.  When both agents
    take the desired value the difference is formed exactly, so the translation cancels exactly
    (a translation of 999,990 no longer rounds the shape)."""
    c0, c1, om = _motion_terms(spec, s)
    lead = agents[0]
    out = []
    for a in agents[1:]:
        b = [shape[a.id][k] - shape[lead.id][k] for k in range(3)]  # exact s (p^0_a - p^0_L)
        if a.position is None and lead.position is None:
            e = [_arb(Fraction(0))] * 3
        else:
            pa = [_arb(_exact(x)) for x in a.position] if a.position is not None else None
            pl = [_arb(_exact(x)) for x in lead.position] if lead.position is not None else None
            if pa is None:
                pa = [c0[k] + _arb(shape[a.id][k]) for k in range(3)]
            if pl is None:
                pl = [c0[k] + _arb(shape[lead.id][k]) for k in range(3)]
            e = [pa[k] - pl[k] - _arb(b[k]) for k in range(3)]
        rot = _cross(om, [_arb(x) for x in b])  # w a x s (p^0_a - p^0_L)
        if a.velocity is None and lead.velocity is None:
            u = [_arb(Fraction(0))] * 3  # (v*_a - v*_L) + w a x b = 0 exactly
        else:

            def vel(ag):
                if ag.velocity is not None:
                    return [_arb(_exact(x)) for x in ag.velocity]
                r = _cross(om, [_arb(x) for x in shape[ag.id]])
                return [c1[k] - r[k] for k in range(3)]

            va, vl = vel(a), vel(lead)
            u = [va[k] - vl[k] + rot[k] for k in range(3)]
        out.append(e + u)
    return out


def _norm_bounds(vals) -> tuple[Fraction, Fraction, bool]:
    """(lower, upper, exactly zero) of the Euclidean norm of an arb vector."""
    from .lyapunov import arb_lower, arb_upper

    sq = sum((v * v for v in vals), _arb(Fraction(0)))
    zero = all(v.is_zero() for v in vals)
    lo = max(arb_lower(sq), Fraction(0))
    return (rg.sqrt_down(lo) if lo > 0 else Fraction(0)), rg.sqrt_up(arb_upper(sq)), zero


def _build(model) -> _Data:
    from flint import ctx

    spec = model.spec
    leader = spec.leader.id
    ids = [leader] + [a for a in model.order if a != leader]
    num = {aid: k for k, aid in enumerate(ids)}
    s = _exact(spec.motion.scale.mean)
    # desired RELATIVE shape s p^0 (exact): never c(0) + s p^0 rounded, then differenced
    shape = {a.id: tuple(s * _exact(x) for x in a.desired) for a in spec.agents}
    desired = {num[a]: shape[a] for a in ids}
    parents = {num[a]: tuple(num[j] for j in model.by_id[a].neighbors) for a in ids[1:]}
    kp = {num[a]: Fraction(model.by_id[a].kp) for a in ids[1:]}
    kd = {num[a]: Fraction(model.by_id[a].kd) for a in ids[1:]}
    omega = _exact(spec.motion.rate)
    axis = tuple(_exact(x) for x in spec.motion.axis)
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
    old = ctx.prec
    ctx.prec = 128
    try:
        z = _initial_arb(spec, [model.by_id[a] for a in ids], shape, s)
        Z0 = Interval.from_arb([v for zi in z for v in zi])
        x0, zero = {}, {}
        for i, j in form.edges():
            xe = [
                (z[j - 1][c] if j != rg.LEADER else _arb(Fraction(0))) - z[i - 1][c]
                for c in range(6)
            ]
            x0[(i, j)], _hi, zero[(i, j)] = _norm_bounds(xe)
    finally:
        ctx.prec = old
    level, on_desired = {}, set()
    for i in followers:
        mine = [e for e in form.edges() if e[0] in _ancestors(form, i)]
        level[i] = max(x0[e] for e in mine)
        if all(zero[e] for e in mine):
            on_desired.add(i)
    return _Data(
        ids, system, form, Z0, x0, tuple(desired[k] for k in range(len(ids))), level,
        frozenset(on_desired),
    )  # fmt: skip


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


def run(model, *, budget: int | None = None, wall: float | None = None) -> RouteResult:
    """Run the validated route for a similarity motion with constant scale (checked by the
    caller).  ``budget`` is a WORK budget: enclosure pieces evaluated (accepted or rejected),
    counted over every lambda fraction tried (default ``VALIDATED_MAX_PIECES``), so the same
    spec gets the same verdict on a quiet and on a loaded machine.  Wall-clock time is only a
    safety net (``wall`` s, default ``VALIDATED_WALL_SAFETY``); its expiry is a named reason too.  Every step that
    could not be proven raises CannotProveError inside and becomes the route's one-line reason;
    any other exception is a bug and propagates."""
    from ...tolerances import VALIDATED_MAX_PIECES, VALIDATED_WALL_SAFETY

    budget = VALIDATED_MAX_PIECES if budget is None else int(budget)
    deadline = time.perf_counter() + (VALIDATED_WALL_SAFETY if wall is None else float(wall))
    try:
        data = _build(model)
    except ValueError as exc:  # FormationSystem's data checks (e.g. a zero desired edge)
        return _fail(f"could not build the rotating-frame system ({exc})")
    same = pairs.coincident_desired(data.desired)
    if same is not None:
        a, b = (data.ids[k] for k in same)
        return _fail(f"agents {a} and {b} have the same desired point: they meet as t -> inf")
    best = None
    meter = [0]  # enclosure work units used so far
    for frac in LAMBDA_FRACTIONS:
        if meter[0] >= budget:
            break
        try:
            certs = rg.certify_formation(data.form, {i: frac for i in data.form.followers})
            reg = rg.CascadeRegion(data.form, certs)
        except (ValueError, ArithmeticError, CannotProveError) as exc:
            best = best or _fail(f"no local certificate at {frac} x the exact rate ({exc})")
            continue
        try:
            res = _attempt(data, certs, reg, frac, (budget, meter, deadline))
        except CannotProveError as exc:
            best = _fail(f"{exc} (lambda = {frac:g} x exact local rate)", meter[0])
            if exc.budget_reached:
                break
            continue
        if res.ok:
            return res
        best = res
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


def _attempt(data: _Data, certs, reg, frac: float, budget: tuple) -> RouteResult:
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
    enc = _enclose(data, W, stop, budget)
    missing = [data.ids[i] for i in form.followers if i not in entered]
    if missing:  # pragma: no cover - "stopped" means every follower entered
        raise CannotProveError("enclosure", f"followers {missing} not inside their regions")
    return _assemble(data, subs, entered, enc, frac)


# ------------------------------------------------------- work budget (issue #22, deterministic)
def _enclose(data: _Data, W, stop, budget: tuple):
    """The enclosure from the exact initial box until every follower is inside its region, under
    the work budget (pieces evaluated, counted in ``meter``) and the wall-clock safety net;
    anything but "stopped" is a CannotProveError naming why."""
    limit, meter, deadline = budget
    left = limit - meter[0]
    wall = deadline - time.perf_counter()
    if left <= 0 or wall <= 0:
        which = "work budget" if left <= 0 else "wall-clock safety net"
        raise CannotProveError(
            "enclosure", f"{which} used up before the enclosure", budget_reached=True
        )
    enc = enclose(data.system, data.Z0, T_MAX, W=W, stop=stop, time_budget=wall, max_work=left)
    meter[0] += enc.work
    if enc.status == "stopped":
        return enc
    where = f"t = {float(enc.t[-1]) if len(enc.t) else 0.0:.4g} s"
    if enc.status.startswith("failed: work budget"):
        raise CannotProveError(
            "enclosure", f"work budget of {limit} pieces reached at {where} before the region",
            budget_reached=True,
        )  # fmt: skip
    if enc.status.startswith("failed: time budget"):
        raise CannotProveError(
            "enclosure", f"wall-clock safety net reached at {where} before the region",
            budget_reached=True,
        )  # fmt: skip
    if enc.status == "reached t_end":
        raise CannotProveError(
            "enclosure", f"did not reach the certified region by t = {T_MAX:g} s"
        )
    raise CannotProveError("enclosure", f"{enc.status.removeprefix('failed: ')} at {where}")


# --------------------------------------------- assembly: envelopes, times, every pair (#22)
def _assemble(data: _Data, subs: dict, entered: dict, enc, frac: float) -> RouteResult:
    """Per-edge envelopes and certified times (relative to E_i, times.py) and the rigorous
    minimum distance over EVERY pair of agents (pairs.py), every number rounded in the safe
    direction (rates and distances down, constants and times up)."""
    form, ids = data.form, data.ids
    t_all = [Fraction(float(x)) for x in enc.t]
    t_end = t_all[-1]
    sys_edges = [(e.i, e.j) for e in data.system.edge_list()]
    bounds = np.asarray(enc.edge_error_bounds())
    dist_enc = np.asarray(enc.min_distance_bounds())
    followers: dict[int, list[EdgeResult]] = {}
    pieces_bound = {}
    edge_low: dict[tuple[int, int], Fraction] = {}
    after = [Fraction(0)] * len(ids)  # sup_{t >= t_end} |y_a(t)|, leader 0
    for i in form.followers:
        k_i, betas = entered[i]
        keep, sub = subs[i]
        b_i = {k: betas[k] for k in keep}
        verdict = sub.inside(b_i)
        if not verdict:
            raise CannotProveError("region test", verdict.reason, ids[i])
        t0 = t_all[k_i]
        post = sub.edge_post_bounds(b_i)
        after[i] = sub.gy[i] * sub.comparison(b_i)[i].sup_upper(t_end - t0)
        mine = [e for e in form.edges() if e[0] == i]
        cols = [sys_edges.index(e) for e in mine]
        pieces = bounds[:k_i, cols]
        env = rg.combine(
            t_all[: k_i + 1], pieces.tolist(), mine, post, t0, {e: data.level[i] for e in mine}
        )
        for c, e in enumerate(mine):
            low = min(Fraction(float(dist_enc[:k_i, cols[c]].min())), verdict.min_distance[e])
            edge_low[(min(e), max(e))] = low
            ev = env[e]
            spec_edge = (ids[e[0]], ids[e[1]])
            times: dict[str, float | None]
            if i in data.on_desired:
                times = {k: 0.0 for k in FRACTIONS}
            else:
                times = {k: _t(ev.T, Fraction(k)) for k in FRACTIONS}
            followers.setdefault(ids[i], []).append(
                EdgeResult(
                    spec_edge,
                    _down(ev.r),
                    _up(ev.C),
                    f"validated enclosure to t = {float(t0):.4g} s, then the exact cascade "
                    f"comparison (lambda = {frac:g} x exact local rate)",
                    _down(data.x0[e]),
                    times,
                    _down(data.level[i]),
                    i in data.on_desired,
                )
            )
            pieces_bound[spec_edge] = tuple(float(x) for x in pieces[:, c])
    pb = pairs.min_pair_distance(data.desired, enc.piece_lo, enc.piece_hi, after, edge_low)
    closest = (ids[pb.pair[0]], ids[pb.pair[1]])
    if not pb.distance > 0:
        raise CannotProveError(
            "Assumption 3 (every pair)",
            f"no positive lower bound of the distance between agents {closest[0]} and {closest[1]}",
        )
    sight = pairs.line_of_sight(data.desired, form.edges(), enc.piece_lo, enc.piece_hi, after)
    t_entry = float(enc.t[-1])
    return RouteResult(
        True,
        f"every follower inside its certified region by t = {t_entry:.4g} s",
        {f: FollowerResult(tuple(es)) for f, es in followers.items()},
        t_entry,
        _down(pb.distance),
        tuple(float(x) for x in enc.t),
        pieces_bound,
        frac,
        closest,
        pb.checked,
        enc.work,
        None if sight.radius is None else _down(sight.radius),
        None if sight.edge is None else (ids[sight.edge[0]], ids[sight.edge[1]]),
        None if sight.agent is None else ids[sight.agent],
    )


def _down(x: Fraction) -> float:
    return fraction_enclosure(x)[0]


def _up(x: Fraction) -> float:
    return fraction_enclosure(x)[1]


def _t(T: dict, frac: Fraction) -> float | None:
    v = T.get(frac)
    return None if v is None else _up(v)
