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

import math
import time
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import numpy as np

from ...errors import CannotProveError
from . import compose as cp
from . import pairs, peakgain
from . import region as rg
from .blockenc import block_enclose, consecutive_groups, leaving
from .enclosure import EncOutcome, enclose, lyapunov_weight
from .interval import Interval, fraction_enclosure
from .lyapunov import exact_rate_float, lmax_upper
from .system import FormationSystem, SinusoidalScale

LAMBDA_FRACTIONS = (0.9, 0.85, 0.8, 0.7, 0.6, 0.5)  # fractions of the exact local rate tried, best first
T_MAX = 3000.0  # s: longest enclosure attempted (the work budget usually ends it first)
# line-of-sight bound (edge, third agent, enclosure piece) triples evaluated at most (work units)
SIGHT_MAX_TRIPLES = 20_000_000
# followers from which on the block-triangular enclosure (blockenc.py) replaces the whole-system
# one; BLOCK_HOLD: a follower stays in the block enclosure until its children have entered too
BLOCK_FROM = 9
BLOCK_HOLD = "descendants"
BLOCK_GROUP = 6  # followers per block (consecutive in topological order)
KERNEL_ENTRY = True  # the peak-gain entry test (peakgain.py) where the comparison test fails
KERNEL_STEPS_PER_UNIT = 256  # kernel steps (float 6 x 6) per work unit (one enclosure piece)
REENTRY_EVERY = 8  # piece ends between two peak-gain re-entries of one follower (route._attempt)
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
    sight_checked: bool = True  # False: beyond SIGHT_MAX_TRIPLES, the line of sight not checked
    # spec ids of the followers that entered by the peak-gain test (peakgain.py): the result then
    # also rests on its claims (proofs_check.status.DEPENDS_ON_FOR_PEAK_GAIN)
    peak_gain: tuple[int, ...] = ()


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


def _motion_terms(spec):
    """c(0), c'(0) (arb 3-vectors; exact when no sinusoid) and the rotation vector w a/|a| of the
    similarity motion p*(t) = c(t) + s(t) R(t)^T p^0."""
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


def sinusoidal_scale(spec) -> SinusoidalScale | None:
    """The spec's scale s(t) = mean + amplitude sin(frequency t + phase) (spec.Scale, frequency in
    rad/s) with its numbers taken exactly, or None when it is constant (amplitude 0)."""
    sc = spec.motion.scale
    if sc.amplitude == 0.0:
        return None
    return SinusoidalScale(*(_exact(x) for x in (sc.mean, sc.amplitude, sc.frequency, sc.phase)))


def _cross(a, b) -> list:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _times(s, x: Fraction):
    """s x as an arb ball: exact product first when s is a Fraction (constant scale)."""
    return _arb(s * x) if isinstance(s, Fraction) else s * _arb(x)


def _initial_arb(spec, agents, p0, s0, s1) -> list:
    """Exact initial errors z_i(0) = (e_i(0), u_i(0)) per follower (arb balls at 128 bits, exact
    zeros stay exact): with b = p^0_i - p^0_L (exact) and s0 = s(0), s1 = s'(0) (Fractions for a
    constant scale: s1 = 0; arb balls for a sinusoid),
    e_i = (p_i - p_L) - s0 b,  u_i = (v_i - v_L) + w a x s0 b - s1 b   (system.initial_state,
    docs/validated.md sections 1 and 1b: p*' = c' + s' R^T p^0 + s (R^T)' p^0), with a missing
    position or velocity the desired one c(0) + s0 p^0 / c'(0) + s1 p^0 - w a x s0 p^0.  When
    both agents take the desired value the difference is formed exactly, so the translation
    cancels exactly (a translation of 999,990 no longer rounds the shape)."""
    c0, c1, om = _motion_terms(spec)
    lead = agents[0]
    moving = not (isinstance(s1, Fraction) and s1 == 0)
    out = []
    for a in agents[1:]:
        b0 = [p0[a.id][k] - p0[lead.id][k] for k in range(3)]  # exact p^0_a - p^0_L
        b = [_times(s0, x) for x in b0]  # s(0) (p^0_a - p^0_L)
        if a.position is None and lead.position is None:
            e = [_arb(Fraction(0))] * 3
        else:
            pa = [_arb(_exact(x)) for x in a.position] if a.position is not None else None
            pl = [_arb(_exact(x)) for x in lead.position] if lead.position is not None else None
            if pa is None:
                pa = [c0[k] + _times(s0, p0[a.id][k]) for k in range(3)]
            if pl is None:
                pl = [c0[k] + _times(s0, p0[lead.id][k]) for k in range(3)]
            e = [pa[k] - pl[k] - b[k] for k in range(3)]
        rot = _cross(om, b)  # w a x s(0) (p^0_a - p^0_L)
        drift = [_times(s1, x) for x in b0] if moving else None  # s'(0) (p^0_a - p^0_L)
        if a.velocity is None and lead.velocity is None:
            u = [_arb(Fraction(0))] * 3  # (v*_a - v*_L) + w a x s0 b - s1 b = 0 exactly
        else:

            def vel(ag):
                if ag.velocity is not None:
                    return [_arb(_exact(x)) for x in ag.velocity]
                r = _cross(om, [_times(s0, x) for x in p0[ag.id]])
                v = [c1[k] - r[k] for k in range(3)]
                return [v[k] + _times(s1, p0[ag.id][k]) for k in range(3)] if moving else v

            va, vl = vel(a), vel(lead)
            u = [va[k] - vl[k] + rot[k] for k in range(3)]
            if drift is not None:
                u = [u[k] - drift[k] for k in range(3)]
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
    scale = sinusoidal_scale(spec)
    p0 = {a.id: tuple(_exact(x) for x in a.desired) for a in spec.agents}
    # the scale of the desired shape the caps, distances and pairs use: the constant s, or for a
    # sinusoid s_min = mean - |amplitude| <= s(t) for all t (docs/validated note, section 1b)
    s = _exact(spec.motion.scale.mean) if scale is None else scale.s_min
    # desired RELATIVE shape s p^0 (exact): never c(0) + s p^0 rounded, then differenced
    shape = {a: tuple(s * x for x in p) for a, p in p0.items()}
    desired = {num[a]: shape[a] for a in ids}
    parents = {num[a]: tuple(num[j] for j in model.by_id[a].neighbors) for a in ids[1:]}
    kp = {num[a]: Fraction(model.by_id[a].kp) for a in ids[1:]}
    kd = {num[a]: Fraction(model.by_id[a].kd) for a in ids[1:]}
    omega = _exact(spec.motion.rate)
    axis = tuple(_exact(x) for x in spec.motion.axis)
    followers = tuple(range(1, len(ids)))
    form = rg.Formation.from_positions(desired, parents, kp, kd, 1, omega, axis, followers)
    if scale is None:
        d_sys = [[form.d[(k, j)] for j in parents[k]] for k in followers]  # s d_ij, s constant
    else:  # q_ij = s(t) d_ij with d_ij = p^0_j - p^0_i (system.py, the phase states)
        p0n = {num[a]: p0[a] for a in ids}
        d_sys = [
            [tuple(p0n[j][c] - p0n[k][c] for c in range(3)) for j in parents[k]] for k in followers
        ]
    system = FormationSystem(
        [list(parents[k]) for k in followers],
        [kp[k] for k in followers],
        [kd[k] for k in followers],
        d_sys,
        1,
        omega,
        axis,
        scale=scale,
    )
    old = ctx.prec
    ctx.prec = 128
    try:
        agents = [model.by_id[a] for a in ids]
        if scale is None:
            z = _initial_arb(spec, agents, p0, s, Fraction(0))
            phase = []
        else:
            s0, s1, si, co = scale.initial_arb()
            z = _initial_arb(spec, agents, p0, s0, s1)
            phase = [si, co]  # sigma(0) = sin(phase), kappa(0) = cos(phase)
        Z0 = Interval.from_arb([v for zi in z for v in zi] + phase)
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


def run(
    model,
    *,
    budget: int | None = None,
    wall: float | None = None,
    data: _Data | None = None,
    fractions: tuple[float, ...] = LAMBDA_FRACTIONS,
    _unit: bool = True,
) -> RouteResult:
    """Run the validated route for a similarity motion with a constant or sinusoidal scale
    (checked by the caller: certificate.validated.applicable).  ``budget`` is a WORK budget: enclosure pieces evaluated (accepted or rejected),
    counted over every lambda fraction tried (default ``VALIDATED_MAX_PIECES``), so the same
    spec gets the same verdict on a quiet and on a loaded machine.  Wall-clock time is only a
    safety net (``wall`` s, default ``VALIDATED_WALL_SAFETY``); its expiry is a named reason too.  Every step that
    could not be proven raises CannotProveError inside and becomes the route's one-line reason;
    any other exception is a bug and propagates."""
    from ...tolerances import VALIDATED_MAX_PIECES, VALIDATED_WALL_SAFETY

    if data is None and _unit:
        # the route proves the formation measured in a power-of-two unit of the order of its
        # median desired edge (units.py; exact, claim validated.scale_equivariance), so that the
        # same formation in millimetres and in kilometres is proven alike
        from . import units

        scaled, k = units.normalized(model)
        if k:
            res = run(scaled, budget=budget, wall=wall, fractions=fractions, _unit=False)
            return units.rescale(res, k)

    budget = VALIDATED_MAX_PIECES if budget is None else int(budget)
    deadline = time.perf_counter() + (VALIDATED_WALL_SAFETY if wall is None else float(wall))
    try:
        # ``data``: a prebuilt problem, e.g. with a box of initial states (certificate/region.py);
        # ``fractions``: the lambda fractions tried, best rate first
        data = _build(model) if data is None else data
    except ValueError as exc:  # FormationSystem's data checks (e.g. a zero desired edge)
        return _fail(f"could not build the rotating-frame system ({exc})")
    same = pairs.coincident_desired(data.desired)
    if same is not None:
        a, b = (data.ids[k] for k in same)
        return _fail(f"agents {a} and {b} have the same desired point: they meet as t -> inf")
    best = None
    meter = [0]  # enclosure work units used so far
    memo: dict = {}  # the last enclosure computed, replayed by the next fraction (_replay)
    # the peak-gain entry test (peakgain.py): from the start for the block enclosure's sizes (there the
    # comparison test alone does not get far), else only after the comparison test alone failed
    # at every fraction (so what it certifies, e.g. the paper example's rates, is kept)
    if not KERNEL_ENTRY or data.system.scale is not None:
        passes: tuple[bool, ...] = (False,)
    else:
        passes = (True,) if _uses_blocks(data.system) else (False, True)
    for use_kernel, frac in ((u, f) for u in passes for f in fractions):
        if meter[0] >= budget:
            break
        try:
            certs = rg.certify_formation(data.form, {i: frac for i in data.form.followers})
            loc = cp.prepare(data.form, certs)
        except CannotProveError as exc:
            best = best or _fail(f"no local certificate at {frac} x the exact rate ({exc})")
            continue
        try:
            res = _attempt(data, loc, frac, (budget, meter, deadline), memo, use_kernel)
        except CannotProveError as exc:
            best = _fail(f"{exc} (lambda = {frac:g} x exact local rate)", meter[0])
            if exc.budget_reached:
                break
            continue
        if res.ok:
            return res
        best = res
    return best or _fail("no local certificate could be verified")


def _outward_sum(vectors, toward: float) -> np.ndarray:
    """The sum of float vectors rounded toward -inf or +inf after every addition (so that sums
    of the lower / upper ends of boxes enclose the sum of the boxes)."""
    acc = np.asarray(vectors[0], dtype=float).copy()
    for v in vectors[1:]:
        acc = np.nextafter(acc + np.asarray(v, dtype=float), toward)
    return acc


def _ancestors(form: rg.Formation, i: int) -> tuple[int, ...]:
    """Follower i and every follower it depends on, in topological order."""
    need, stack = {i}, [i]
    while stack:
        for j in form.parents[stack.pop()]:
            if j != rg.LEADER and j not in need:
                need.add(j)
                stack.append(j)
    return tuple(k for k in form.followers if k in need)


def _box(Z) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) of a point (float vector) or an interval box (lo/hi attributes)."""
    if hasattr(Z, "lo") and hasattr(Z, "hi"):
        return np.asarray(Z.lo, dtype=float), np.asarray(Z.hi, dtype=float)
    z = np.asarray(Z, dtype=float)
    return z, z


def _attempt(
    data: _Data,
    loc: dict,
    frac: float,
    budget: tuple,
    memo: dict | None = None,
    use_kernel: bool = False,
) -> RouteResult:
    """One attempt at one lambda fraction: per-follower entry along the topological order
    (compose.try_enter) at piece ends of the enclosure, then the edge envelopes.  ``memo``: the
    previous fraction's enclosure, replayed first (:func:`_replay`)."""
    form = data.form
    entered: dict[int, cp.Entered | cp.KEntered] = {}  # follower -> its entry record (compose.py)
    kernel_used: set[int] = set()  # followers whose peak-gain records a replayed enclosure used
    why: dict[int, str] = {}
    ends = [0]
    absP = {i: np.abs(np.array([[float(x) for x in r] for r in loc[i].cert.P])) for i in loc}
    screen = {i: 0.999 * float(min(loc[i].margin.values())) / float(loc[i].gy) for i in loc}

    kgains: dict = {}  # follower -> peakgain.KernelGains (computed when first needed)

    blocks = _uses_blocks(data.system)

    def kernel_test(i: int, k: int, t: float, Zlo: np.ndarray, Zhi: np.ndarray) -> cp.KEntered | str:
        """the peak-gain entry test (peakgain.py) at piece end k with the enclosure's box [Zlo, Zhi]
        of the whole error state at t."""
        if i not in kgains:
            c = loc[i].cert
            slow = exact_rate_float(c.B_float())
            kgains[i] = peakgain.gains(i, c, loc[i].gy, loc[i].gz, slow)
            kgains[i].mu = rg.sqrt_up(lmax_upper([list(r) for r in c.P]))
            # its float 6 x 6 steps count as work, KERNEL_STEPS_PER_UNIT per enclosure piece
            budget[1][0] += -(-kgains[i].work // KERNEL_STEPS_PER_UNIT)
        sl = slice(6 * (i - 1), 6 * i)
        par = [j for j in form.parents[i] if j != rg.LEADER]
        # the parents' y_j(t) from the same box where it is theirs: the initial box, or the
        # whole-system enclosure (the block enclosure drops a follower that has left)
        if par and (k == 0 or not blocks):
            ylo = _outward_sum([Zlo[6 * (j - 1) : 6 * (j - 1) + 3] for j in par], -math.inf)
            yhi = _outward_sum([Zhi[6 * (j - 1) : 6 * (j - 1) + 3] for j in par], math.inf)
            x0 = (*peakgain.homogeneous_x(loc[i].cert, Zlo[sl], Zhi[sl], ylo, yhi), True)
        elif par:
            x0 = (*peakgain.homogeneous_x(loc[i].cert, Zlo[sl], Zhi[sl]), False)
        else:
            z3 = np.zeros(3)
            x0 = (*peakgain.homogeneous_x(loc[i].cert, Zlo[sl], Zhi[sl], z3, z3), True)
        return cp.kernel_enter(i, k, Fraction(t), x0, form, loc, entered, kgains[i], kgains[i].mu)

    children: dict[int, list[int]] = {i: [] for i in form.followers}
    for i in form.followers:
        for j in form.parents[i]:
            if j != rg.LEADER:
                children[j].append(i)

    def reenter(i: int, k: int, t: float, lo: np.ndarray, hi: np.ndarray) -> None:
        """A sharper peak-gain record of follower i at this piece end, where none of its children
        has entered yet (so no record depends on the old one) and one is still waiting: the box
        (the enclosure's, or the envelope of a follower that has left it; a true bound either
        way) is compared with the old record's bound first (a float screen)."""
        old = entered[i]
        if not isinstance(old, cp.KEntered) or any(c in entered for c in children[i]):
            return
        if not children[i] or k - old.k < REENTRY_EVERY:
            return
        zi = np.maximum(np.abs(lo), np.abs(hi))[6 * (i - 1) : 6 * i]
        if float(np.linalg.norm(zi)) > 0.5 * float(cp.z_env(old, loc, Fraction(t))):
            return
        new = kernel_test(i, k, t, lo, hi)
        if isinstance(new, cp.KEntered) and new.r >= old.r:
            if cp.y_env(new, loc, Fraction(t)) < cp.y_env(old, loc, Fraction(t)):
                entered[i] = new

    def test(k: int, t: float, lo: np.ndarray, hi: np.ndarray) -> bool:
        m = np.maximum(np.abs(lo), np.abs(hi))
        for i in form.followers:  # topological order: parents are decided first
            if i in entered and use_kernel and k > 0:
                reenter(i, k, t, lo, hi)
            if i in entered or any(j != rg.LEADER and j not in entered for j in form.parents[i]):
                continue
            # with use_kernel the kernel test first (its records bound the children's inputs far
            # more tightly), then the comparison test; else the comparison test alone
            res: cp.Entered | cp.KEntered | str = kernel_test(i, k, t, lo, hi) if use_kernel else ""
            if isinstance(res, str):
                zi = m[6 * (i - 1) : 6 * i]
                if float(np.sqrt(zi @ absP[i] @ zi)) > screen[i]:  # float screen, never decisive
                    cres: cp.Entered | str = "beta too large for its caps"
                else:
                    sl = slice(6 * (i - 1), 6 * i)
                    b = _beta_box(loc[i].cert.P, lo[sl], hi[sl])
                    cres = cp.try_enter(i, k, Fraction(t), b, form, loc, entered)
                res = cres if not isinstance(cres, str) else "; ".join(x for x in (cres, res) if x)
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
        piece_lo = piece_hi = np.zeros((0, len(lo0)))
        work = 0
    else:
        def stop(t, box) -> bool:
            ends[0] += 1
            return test(ends[0], t, np.asarray(box.lo), np.asarray(box.hi))

        from threadpoolctl import threadpool_limits

        # single-threaded BLAS: the enclosure's batched (6F x 6F) eigh / products are ~25x slower
        # with OpenBLAS threads on a loaded machine (measured at F = 30), and one thread makes
        # the float proposals (hence the pieces) independent of the machine's thread count
        with threadpool_limits(limits=1, user_api="blas"):
            try:
                enc: Any = _replay(data, memo, stop, budget, entered) if memo else None
                if enc is not None:  # its boxes may carry the previous fraction's peak-gain records
                    kernel_used |= set((memo or {}).get("kernel", ()))
                if enc is None:  # a fresh enclosure: the replay's entries are forgotten
                    entered.clear()
                    why.clear()
                    ends[0] = 0
                    enc = _enclose(data, stop, budget, entered, loc, memo)
            except CannotProveError as exc:
                missing = [i for i in form.followers if i not in entered]
                if not missing:  # pragma: no cover - every follower entered: "stopped"
                    raise
                first = missing[0]
                raise CannotProveError(
                    exc.step,
                    f"{exc.detail}; followers {[data.ids[i] for i in missing]} not inside; "
                    f"follower {data.ids[first]}: {why.get(first, 'a parent has not entered')}",
                    data.ids[first],
                    budget_reached=exc.budget_reached,
                ) from None
        t_all = [Fraction(float(x)) for x in enc.t]
        bounds = np.asarray(enc.edge_error_bounds())
        dist_enc = np.asarray(enc.min_distance_bounds())
        t_end, t_floats = float(enc.t[-1]), tuple(float(x) for x in enc.t)
        piece_lo, piece_hi, work = enc.piece_lo, enc.piece_hi, enc.work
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
    e_low: dict[tuple[int, int], Fraction] = {}  # region edge -> best lower bound, all t >= 0
    for recs, parents_recs in assignments:
        envs, d_a, e_a = _assemble(data, loc, recs, parents_recs, t_all, bounds, dist_enc, frac)
        for i, d in d_a.items():  # each is a rigorous lower bound of the same quantity
            d_fol[i] = max(d_fol.get(i, -math.inf), d)
        for e, d in e_a.items():
            e_low[e] = max(e_low.get(e, d), d)
        for e, (er, pb) in envs.items():
            if e not in chosen or _slower(chosen[e][0], er):
                chosen[e] = (er, pb)
    followers: dict[int, list[EdgeResult]] = {}
    pieces_bound = {}
    for e, (er, pb) in chosen.items():
        followers.setdefault(e[0], []).append(er)
        pieces_bound[e] = pb
    if not min(d_fol.values()) > 0:
        raise CannotProveError("Assumption 3", "the edge-length bound is not positive")
    # every pair of agents, not only the sensing edges (issue #22.1, pairs.py): before t_end the
    # enclosure's boxes, after it each follower's envelope (its first proof, valid for t >= t_i)
    after = [Fraction(0)] * len(data.ids)
    for i, ei in entered.items():
        after[i] = cp.yu_after(ei, loc, Fraction(t_end))[0]
    edge_low = {(min(e), max(e)): d for e, d in e_low.items()}
    piece_lo, piece_hi, factor = _error_pieces(data, piece_lo, piece_hi)
    pb = pairs.min_pair_distance(data.desired, piece_lo, piece_hi, after, edge_low, factor)
    closest = (data.ids[pb.pair[0]], data.ids[pb.pair[1]])
    if not pb.distance > 0:
        raise CannotProveError(
            "Assumption 3 (every pair)",
            f"no positive lower bound of the distance between agents {closest[0]} and {closest[1]}",
        )
    # line of sight of every sensing edge (pairs.line_of_sight, O(E n K)): only where that is
    # affordable; beyond it the outputs say "occlusion not checked"
    sight = pairs.SightBound(None, None, None)
    sight_checked = len(form.edges()) * len(data.ids) * max(1, len(piece_lo)) <= SIGHT_MAX_TRIPLES
    if sight_checked:
        sight = pairs.line_of_sight(data.desired, form.edges(), piece_lo, piece_hi, after, factor)
    return RouteResult(
        True,
        f"every follower inside caps proven invariant by t = {t_end:.4g} s",
        {f: FollowerResult(tuple(es)) for f, es in followers.items()},
        t_end,
        _down(pb.distance),
        t_floats,
        pieces_bound,
        frac,
        closest,
        pb.checked,
        work,
        None if sight.radius is None else _down(sight.radius),
        None if sight.edge is None else (data.ids[sight.edge[0]], data.ids[sight.edge[1]]),
        None if sight.agent is None else data.ids[sight.agent],
        sight_checked,
        tuple(sorted(data.ids[i] for i in kernel_used | {
            i for i, e in entered.items() if isinstance(e, cp.KEntered)})),
    )


PHASE_WEIGHT = 1.0  # weight of the phase states (sigma, kappa) in the enclosure's norm


def _weight(system: FormationSystem) -> np.ndarray:
    """The enclosure's weight (untrusted proposal: any invertible W gives a valid enclosure):
    enclosure.lyapunov_weight of the error system, and with a sinusoidal scale
    blkdiag(W_z, c I_2), c = PHASE_WEIGHT.  The phase block of the Jacobian is a rotation (log
    norm 0 in any multiple of the identity); its coupling column dh/dsigma enters the weighted log
    norm divided by c, while the phase's own rounding-level defects are multiplied by c.  Measured
    (enclosure pieces to reach t = 60 s on breathing-pyramid / 20 s on a 2 rad/s breathing spec):
    c = 0.1: 1909 / over 4000; c = 1: 398 / 646; c = 10: 316 / 644; c = 1e3 stalls on the fast
    one (pieces of 5e-4 s: the step control then reacts to the magnified phase defect).  c = 1 is
    also the geometric mean of W_z's singular values on these specs (0.76 - 0.91)."""
    if system.scale is None:
        return lyapunov_weight(system)
    nz = system.nz
    Bz = system.linearisation()[:nz, :nz]

    class _ErrorPart:  # lyapunov_weight only asks for the linearisation
        @staticmethod
        def linearisation():
            return Bz

    W = np.zeros((system.n, system.n))
    W[:nz, :nz] = lyapunov_weight(_ErrorPart)
    W[nz:, nz:] = PHASE_WEIGHT * np.eye(system.n - nz)
    return W


def _error_pieces(data: _Data, piece_lo, piece_hi):
    """(lo, hi, factor): the enclosure's piece boxes of the error components (y_i, u_i) and, with
    a sinusoidal scale, per piece an interval containing s(t)/s_min there (the phase states'
    boxes, system.scale_bounds; pairs.py's ``factor``), else None."""
    S = data.system
    lo, hi = np.asarray(piece_lo, dtype=float), np.asarray(piece_hi, dtype=float)
    if S.scale is None:
        return lo, hi, None
    sb = S.scale_bounds(Interval(lo, hi)) if len(lo) else Interval(np.zeros(0), np.zeros(0))
    factor = sb / Interval.from_fraction(S.scale.s_min)
    return lo[:, : S.nz], hi[:, : S.nz], factor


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
    the followers in ``recs`` (their entry records; parents' records in ``entered``), the
    rigorous lower bound of each one's edge lengths for all t >= 0 (follower -> bound) and per
    region edge (edge -> bound); rates rounded down, constants and times up."""
    form, ids = data.form, data.ids
    sys_edges = [(e.i, e.j) for e in data.system.edge_list()]
    out: dict[tuple[int, int], tuple[EdgeResult, tuple[float, ...]]] = {}
    dmin: dict[int, float] = {}
    elow: dict[tuple[int, int], Fraction] = {}
    for i in form.followers:
        if i not in recs:
            continue
        ei = recs[i]
        k_i = ei.k
        mine = [e for e in form.edges() if e[0] == i]
        cols = [sys_edges.index(e) for e in mine]
        post = {(i, j): cp.edge_post(ei, j, loc, entered) for (_i, j) in mine}
        pieces = bounds[:k_i, cols]
        # certified times relative to E_i (certificate/times.py, issue #22.4 / #29.2)
        env = rg.combine(
            t_all[: k_i + 1], pieces.tolist(), mine, post, ei.t, {e: data.level[i] for e in mine}
        )
        md = cp.min_distance(ei, loc)
        for c, e in enumerate(mine):
            low = md[e[1]]
            if k_i > 0:
                low = min(low, Fraction(float(dist_enc[:k_i, cols[c]].min())))
            elow[e] = low
        dmin[i] = float(min(elow[e] for e in mine))
        for c, e in enumerate(mine):
            ev = env[e]
            spec_edge = (ids[e[0]], ids[e[1]])
            times: dict[str, float | None]
            if i in data.on_desired:  # E_i = 0: the error stays 0 for all t
                times = {k: 0.0 for k in FRACTIONS}
            else:
                times = {k: _t(ev.T, Fraction(k)) for k in FRACTIONS}
            er = EdgeResult(
                spec_edge,
                _down(ev.r),
                _up(ev.C),
                f"validated enclosure to t = {float(ei.t):.4g} s, then "
                + (
                    f"the peak-gain bound (weight r = {float(ei.r):.4g} 1/s, local certificate at "
                    f"lambda = {frac:g} x exact local rate)"
                    if isinstance(ei, cp.KEntered)
                    else f"the compositional comparison (lambda = {frac:g} x exact local rate)"
                ),
                _down(data.x0[e]),
                times,
                _down(data.level[i]),
                i in data.on_desired,
            )
            out[spec_edge] = (er, tuple(float(x) for x in pieces[:, c]))
    return out, dmin, elow


def _slower(a: EdgeResult, b: EdgeResult) -> bool:
    """True when b's certified time to 0.1% is strictly earlier than a's (None: never)."""
    ta, tb = a.time_to["0.001"], b.time_to["0.001"]
    return tb is not None and (ta is None or tb < ta)


def _replay(data: _Data, memo: dict, stop, budget: tuple, entered: dict):
    """The previous fraction's enclosure ``memo["enc"]`` replayed with this fraction's entry
    tests (issue #24: the six fractions otherwise compute it six times).  It is a rigorous
    enclosure of the same true solution from the same box ``data.Z0`` whatever entries steered
    it (a block that left carries an envelope proven by the previous fraction's certificates, a
    true bound), so entering at its piece ends is sound.  Returns it cut at the piece end where
    every follower has entered; None when a fresh enclosure is needed; raises the recorded
    failure when a fresh run would repeat it exactly: it ended in a failure (not a budget), its
    work fits in the budget left, and no entry steered it or would steer the fresh run (the
    whole-system enclosure is never steered; the block enclosure only by a group leaving,
    blockenc.leaving)."""
    prev = memo.get("enc")
    if prev is None:
        return None
    for k in range(1, len(prev.t)):
        if stop(float(prev.t[k]), Interval(prev.node_lo[k], prev.node_hi[k])):
            return _cut(prev, k)
    limit, meter, _deadline = budget
    if prev.ok or prev.outcome in (EncOutcome.WORK_BUDGET, EncOutcome.TIME_BUDGET):
        return None
    if prev.work > limit - meter[0]:
        return None
    if _uses_blocks(data.system):
        groups = consecutive_groups(data.system.F, BLOCK_GROUP)
        for ins in (memo["entered"], frozenset(entered)):
            if leaving(data.system, groups, {i - 1 for i in ins}, BLOCK_HOLD).any():
                return None
    raise _enclosure_error(prev, limit)


def _uses_blocks(system: FormationSystem) -> bool:
    """The block-triangular enclosure (blockenc.py) from BLOCK_FROM followers on; it knows the
    error states only, so a sinusoidal scale's phase states (#25) keep the whole-system enclosure
    (with _weight's phase block)."""
    return system.F >= BLOCK_FROM and system.scale is None


def _cut(enc, k: int):
    """The enclosure ``enc`` on its first k pieces (t[0..k]), stopped there."""
    from dataclasses import replace

    return replace(
        enc, t=enc.t[: k + 1], piece_lo=enc.piece_lo[:k], piece_hi=enc.piece_hi[:k],
        node_lo=enc.node_lo[: k + 1], node_hi=enc.node_hi[: k + 1], end_lo=enc.node_lo[k].copy(),
        end_hi=enc.node_hi[k].copy(), radius=enc.radius[:k], radius_nodes=enc.radius_nodes[: k + 1],
        x_approx=enc.x_approx[: k + 1], mu=enc.mu[:k], defect=enc.defect[:k], status="stopped", outcome=EncOutcome.STOPPED,
        t_reached=float(enc.t[k]),
    )  # fmt: skip


# ------------------------------------------------------- work budget (issue #22, deterministic)
def _enclose(data: _Data, stop, budget: tuple, entered: dict, loc: dict, memo: dict | None = None):
    """The enclosure from the exact initial box until every follower is inside its region, under
    the work budget (pieces evaluated, counted in ``meter``) and the wall-clock safety net;
    anything but "stopped" is a CannotProveError naming why.  From ``BLOCK_FROM`` followers on
    the block-triangular enclosure (blockenc.py): a follower in ``entered`` leaves it, its
    children then take its certified envelope |z_i(t)| <= gz_i min(peak_i, C_i e^{-r_i t})
    (t >= t_i, compose.py) as their input; below, the whole-system enclosure (enclosure.py).
    ``memo`` keeps the enclosure and the entries for the next fraction's :func:`_replay`."""
    limit, meter, deadline = budget
    left = limit - meter[0]
    wall = deadline - time.perf_counter()
    if left <= 0 or wall <= 0:
        which = "work budget" if left <= 0 else "wall-clock safety net"
        raise CannotProveError(
            "enclosure", f"{which} used up before the enclosure", budget_reached=True
        )
    if _uses_blocks(data.system):

        def bound(i: int, t: float) -> tuple[float, float]:
            """(|y_i(t')|_inf, |u_i(t')|_inf) <= (gy_i, gz_i) beta_i(t') <= (gy_i, gz_i) min(peak_i,
            C_i e^{-r_i t}) for every t' >= t >= t_i (compose.Entered; |y| <= gy beta,
            |u| <= |z| <= gz beta, region.py (c), (d)), rounded up."""
            ei = entered[i]
            if Fraction(t) < ei.t:
                raise ValueError(f"follower {i}'s envelope asked for before its entry")
            ay, au = cp.yu_after(ei, loc, Fraction(t))
            return _up(ay), _up(au)

        enc = block_enclose(
            data.system, data.Z0, T_MAX, stop=stop, inside=lambda: tuple(entered),
            bound=bound, hold=BLOCK_HOLD, group=BLOCK_GROUP, time_budget=wall, max_work=left,
        )  # fmt: skip
    else:
        W = _weight(data.system)
        enc = enclose(data.system, data.Z0, T_MAX, W=W, stop=stop, time_budget=wall, max_work=left)
    meter[0] += enc.work
    if memo is not None:  # for the next fraction (_replay); "kernel": the followers whose
        # peak-gain records steered it (their envelopes are in the boxes of a block that left)
        kernel = frozenset(i for i, e in entered.items() if isinstance(e, cp.KEntered))
        memo.update(enc=enc, entered=frozenset(entered), kernel=kernel)
    if enc.outcome is EncOutcome.STOPPED:
        return enc
    raise _enclosure_error(enc, limit)


def _enclosure_error(enc, limit: int) -> CannotProveError:
    """The named reason of an enclosure that did not stop (``limit``: the work budget)."""
    where = f"t = {float(enc.t[-1]) if len(enc.t) else 0.0:.4g} s"
    if enc.outcome is EncOutcome.WORK_BUDGET:
        return CannotProveError(
            "enclosure", f"work budget of {limit} pieces reached at {where} before the region",
            budget_reached=True,
        )  # fmt: skip
    if enc.outcome is EncOutcome.TIME_BUDGET:
        return CannotProveError(
            "enclosure", f"wall-clock safety net reached at {where} before the region",
            budget_reached=True,
        )  # fmt: skip
    if enc.outcome is EncOutcome.REACHED_END:
        return CannotProveError(
            "enclosure", f"did not reach the certified region by t = {T_MAX:g} s"
        )
    return CannotProveError("enclosure", f"{enc.status.removeprefix('failed: ')} at {where}")


def _down(x: Fraction) -> float:
    return fraction_enclosure(x)[0]


def _up(x: Fraction) -> float:
    return fraction_enclosure(x)[1]


def _t(T: dict, frac: Fraction) -> float | None:
    v = T.get(frac)
    return None if v is None else _up(v)
