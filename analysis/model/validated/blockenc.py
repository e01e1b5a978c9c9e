"""Block-triangular validated enclosure (issue #24 item 3; docs/validated note, section 6b).

The error system is a cascade in the topological order: follower f's block z_f = (y_f, u_f)
obeys  z_f' = f_f(z_f, z_parents)  (system.py).  Instead of one weighted norm of the whole
6F-dimensional error, every follower gets its own 6x6 weight W_f and its own error radius
||e_f||_{W_f} <= r_f, and the coupling to the parents enters as an *input*:

* Shared time grid; on each piece the float Taylor polynomial P (untrusted) of the followers
  still *active* (not yet left); a follower that has left (it and, with ``hold``, its children are
  inside their certified regions, compose.try_enter) has P_f = 0 and its state is bounded by its
  certified envelope  |z_f(t)|_inf <= E_f(t_c)  for t >= t_c  (``bound``, the route's
  gz_f min(peak_f, C_f e^{-r_f t_c}); t_c the chunk start, after its entry time).
* Defect delta = P' - F(P) per block, exactly as in :mod:`.enclosure` (interval Taylor AD with
  the Lagrange remainder; the defect of block f is weighted by W_f): D_f >= int ||delta_f||_{W_f}.
* With e = Z - P, by the mean-value theorem on the segment between P and Z (inside the tube box),
      e_f' = A_ff e_f + sum_{j in N_f, follower} A_fj e_j - delta_f,
  A_ff in J_ff(tube) (6x6 interval), A_fj = [0 0; Dh_fj kd_f I] in the edge's interval
  Jacobian.  Hence (log norm of the diagonal block, |W A e| <= |W||A||e| componentwise)
      D+ ||e_f||_{W_f} <= mu_f ||e_f||_{W_f} + sum_j G_fj rbar_j + ||delta_f||_{W_f},
  G_fj >= ||W_f A_fj W_j^{-1}||_2 (every A_fj in the interval matrix) and rbar_j = rsup_j for an
  active parent; G_fj >= || |W_f A_fj| E_j ||_2 and rbar_j = 1 for a parent that has left
  (P_j = 0, e_j = z_j, |z_j| <= E_j componentwise).
* Gronwall per block (as in :mod:`.enclosure`, step 4) with the input:
      ||e_f(tau)|| <= M_f (r_f + D_f + h in_f) =: rsup_f,   in_f = sum_j G_fj rbar_j,
      r_f^+ <= exp(int mu_f) r_f + M_f (D_f + h in_f) + jump_f,
  computed level by level along the topological order (a parent's rsup before its children's).
* Bootstrap on the tube hypothesis ||e_f|| <= rho_f for EVERY active block at once: if every
  rsup_f < rho_f, then no block leaves its tube first (first-exit time argument: at the first
  time T* some block reached rho_f, every bound above holds on [0, T*] and gives
  ||e_f(T*)|| <= rsup_f < rho_f), so the hypothesis and the bounds hold on the whole piece.

Cost per piece: the interval AD is linear in the number of edges; the log norms are of 6x6
blocks (vectorised over the followers), the coupling one 6x6 product per edge, so memory and time
per piece are linear in the number of edges (the whole-system enclosure's eigen-decomposition of
a 6F x 6F matrix is what made 30 followers unreachable).  Every bound is rigorous (outward
rounding, arb exp); the float Taylor pieces, weights, step control and exit policy only propose.

The initial condition may be a BOX of states (``Z0`` an Interval): the initial radii are
||W_f rad_f|| (issue #26 reuses this).  The result is an :class:`.enclosure.Enclosure` of the
full state: for a block that has left, its piece and node boxes are its envelope box
[-E_f, E_f] (rigorous, not tight).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from .enclosure import (
    Enclosure,
    EncOutcome,
    _as_box,
    _Engine,
    _exp_upper,
    _make_weight,
    _sym_lognorm,
    float_pieces,
)
from .interval import UNIT_ROUNDOFF, Interval, imatmul, up

__all__ = ["block_enclose", "BlockWeights", "block_weights", "leaving"]

_TINY = 2.0**-1074


class BlockWeights:
    """Per-block weights W_I (d_I x d_I float, invertible; block I = a group of consecutive
    followers in topological order, d_I = 6 |I|): ||z_I||_{W_I} = ||W_I z_I||_2, with an interval
    enclosure of W_I^{-1} and c_I >= the row norms of W_I^{-1} (enclosure._make_weight)."""

    def __init__(self, Ws, groups):
        self.groups = [np.asarray(g, dtype=int) for g in groups]
        self.m = len(self.groups)
        self.cols = [(6 * g[:, None] + np.arange(6)[None, :]).reshape(-1) for g in self.groups]
        wds = [_make_weight(np.asarray(W, dtype=float), len(c)) for W, c in zip(Ws, self.cols)]
        self.W = [w.W for w in wds]
        self.absW = [np.abs(w.W) for w in wds]
        self.Winv = [w.Winv for w in wds]
        self.c = np.concatenate([w.c for w in wds])  # (n,): the groups are consecutive
        self.start = np.array([c[0] for c in self.cols])

    @property
    def identity(self) -> bool:
        return False

    def norm_upper(self, M) -> np.ndarray:
        """(..., m) upper bounds of || |W_I| M_I ||_2 for a nonneg float M (..., n)."""
        M = np.asarray(M, dtype=float)
        out = np.empty(M.shape[:-1] + (self.m,))
        for I, cols in enumerate(self.cols):
            WM = imatmul(Interval.point(M[..., cols][..., None, :]), self.absW[I].T)[..., 0, :]
            out[..., I] = Interval(np.maximum(WM.lo, 0.0), WM.hi).sqr().sum(-1).sqrt().hi
        return out


def consecutive_groups(F: int, size: int) -> list[np.ndarray]:
    """Followers 0..F-1 in consecutive groups of ``size`` (topological order)."""
    size = max(1, int(size))
    return [np.arange(a, min(F, a + size)) for a in range(0, F, size)]


def leaving(system, groups, ins: set[int], hold: str, gone=None) -> np.ndarray:
    """The groups that leave the block enclosure once the followers ``ins`` (0-based) are
    inside their regions (block_enclose, step 0; an untrusted policy): a group whose followers
    are all inside leaves at once ("entry"), once its children are inside too ("children"), or
    once every child outside the group has left ("descendants"; children lie in later groups,
    so one pass from the last group is the fixpoint).  ``gone``: the groups already left."""
    gone = np.zeros(len(groups), dtype=bool) if gone is None else gone.copy()
    gid = np.empty(system.F, dtype=int)
    for I, g in enumerate(groups):
        gid[g] = I
    children: list[list[int]] = [[] for _ in range(system.F)]
    for e in system.edge_list():
        if e.j != 0:
            children[e.j - 1].append(e.i - 1)
    for I in range(len(groups) - 1, -1, -1):
        g = groups[I]
        if gone[I] or not all(int(f) in ins for f in g):
            continue
        kids = [c for f in g for c in children[f]]
        if hold == "children" and not all(c in ins for c in kids):
            continue
        if hold == "descendants" and not all(gid[c] == I or gone[gid[c]] for c in kids):
            continue
        gone[I] = True
    return gone


def block_weights(system, groups, margin: float = 0.05) -> list[np.ndarray]:
    """W_I = P_I^{1/2}, (B_I - a I)^T P_I + P_I (B_I - a I) = -I, B_I the block's own part of
    the linearisation (docs/validated note, section 1: follower blocks and the edges inside the
    group; a = 0 when B_I is Hurwitz with abscissa < -margin).  Float; any invertible W is
    valid (rigour does not depend on it)."""
    from scipy.linalg import solve_continuous_lyapunov

    om = system.omega_vec
    Kom = np.array([[0, -om[2], om[1]], [om[2], 0, -om[0]], [-om[1], om[0], 0]])
    out = []
    for g in groups:
        loc = {int(f): 6 * k for k, f in enumerate(g)}
        d = 6 * len(g)
        B = np.zeros((d, d))
        for f in g:
            o = loc[int(f)]
            kp, kd = float(system.kp_exact[f]), float(system.kd_exact[f])
            B[o : o + 3, o : o + 3] = Kom
            B[o : o + 3, o + 3 : o + 6] = np.eye(3)
            B[o + 3 : o + 6, o + 3 : o + 6] = Kom - kd * len(system.parents[f]) * np.eye(3)
            for j, dv in zip(system.parents[f], system.d_exact[f]):
                v = np.array([float(x) for x in dv])
                P = np.eye(3) - np.outer(v, v) / (v @ v)
                B[o + 3 : o + 6, o : o + 3] -= kp * P
                if j - 1 in loc:
                    oj = loc[j - 1]
                    B[o + 3 : o + 6, oj : oj + 3] += kp * P
                    B[o + 3 : o + 6, oj + 3 : oj + 6] += kd * np.eye(3)
        absc = float(np.max(np.linalg.eigvals(B).real))
        a = 0.0 if absc < -margin else absc + margin
        P = solve_continuous_lyapunov((B - a * np.eye(d)).T, -np.eye(d))
        lam, U = np.linalg.eigh(0.5 * (P + P.T))
        if lam.min() <= 0:
            raise ValueError(f"Lyapunov solve failed for the block of followers {list(g + 1)}")
        out.append((U * np.sqrt(lam)) @ U.T)
    return out


def _sum_up(vals, seg, nseg: int, count: int) -> np.ndarray:
    """Upper bounds of the sums of nonneg floats ``vals`` grouped by ``seg`` (at most ``count``
    terms per group): the float sum, however ordered, is within gamma_{count-1} of the exact one
    (Higham (4.4)); 2 (count + 1) u also covers the rounding of the product, then one ulp up."""
    s = np.zeros(nseg)
    np.add.at(s, seg, vals)
    return up(s * (1.0 + 2.0 * (count + 1) * UNIT_ROUNDOFF) + count * _TINY)


def _kom(om: Interval) -> Interval:
    K = Interval.zeros((3, 3))
    K[0, 1], K[0, 2], K[1, 0] = -om[2], om[1], om[2]
    K[1, 2], K[2, 0], K[2, 1] = -om[0], -om[1], om[0]
    return K


def edge_jacobians(system, box: Interval) -> Interval:
    """(B, E, 3, 3) enclosure of dh_ij/dq_ij over the boxes (B, n) (system.py's formula,
    dh/dq = s kp [c I + q (d - 2 c q)^T / b], a = q.d, b = q.q, c = a/b; the Jacobian blocks of
    follower i's u-row: -Dh towards y_i, +Dh towards y_j, kd_i I towards u_j)."""
    C = system._ci
    q = system.q_edges(box)  # (B, E, 3)
    a = (q * C.d).sum(-1)
    b = q.sqr().sum(-1)
    c = a / b
    dm2cq = C.d - (c[..., None] * q) * 2.0
    outer = q[..., :, None] * dm2cq[..., None, :]
    return (outer / b[..., None, None] + c[..., None, None] * np.eye(3)) * C.skp[:, None, None]


class _Blocks:
    """Index data of the active blocks for one chunk (blocks: groups of followers, bw.groups)."""

    def __init__(self, system, bw: BlockWeights, active: np.ndarray):
        S = self.S = system
        self.bw = bw
        gid = np.empty(S.F, dtype=int)
        off = np.empty(S.F, dtype=int)  # follower's offset inside its block
        for I, g in enumerate(bw.groups):
            gid[g] = I
            off[g] = 6 * np.arange(len(g))
        self.act = np.nonzero(active)[0]  # active blocks (topological order)
        self.pos = -np.ones(bw.m, dtype=int)
        self.pos[self.act] = np.arange(len(self.act))
        A = len(self.act)
        edges = S.edge_list()
        self.members = []  # per active block: (follower, offset, [(edge, parent offset or None)])
        cpl = []  # coupling edges: (edge, child block pos, u-row offset, parent f, parent block)
        for a, I in enumerate(self.act.tolist()):
            mem = []
            for f in bw.groups[I]:
                own: list[tuple[int, int | None]] = []
                for e in (e for e in edges if e.i - 1 == f):
                    j = e.j - 1
                    if j >= 0 and gid[j] == I:
                        own.append((e.index, int(off[j])))
                    else:
                        own.append((e.index, None))
                        if j >= 0:
                            cpl.append((e.index, a, int(off[f]), j, int(gid[j])))
                mem.append((int(f), int(off[f]), own))
            self.members.append(mem)
        self.cpl = [c[0] for c in cpl]
        self.cpl_child = np.array([c[1] for c in cpl], dtype=int)
        self.cpl_row = [c[2] for c in cpl]
        self.cpl_parent = np.array([c[3] for c in cpl], dtype=int)  # parent follower
        self.cpl_pblock = np.array([c[4] for c in cpl], dtype=int)
        self.cpl_poff = [int(off[c[3]]) for c in cpl]
        self.cpl_active = active[self.cpl_pblock] if cpl else np.zeros(0, dtype=bool)
        lev = np.zeros(A, dtype=int)
        for k in range(len(cpl)):  # blocks are consecutive in topological order
            if self.cpl_active[k]:
                c, p = self.cpl_child[k], self.pos[self.cpl_pblock[k]]
                lev[c] = max(lev[c], lev[p] + 1)
        self.levels = [np.nonzero(lev == L)[0] for L in range(int(lev.max()) + 1 if A else 0)]
        self.cpl_level = lev[self.cpl_child] if cpl else np.zeros(0, dtype=int)
        cnt = np.bincount(self.cpl_child, minlength=A) if cpl else np.zeros(1, dtype=int)
        self.deg_max_in = max(1, int(cnt.max(initial=0)))
        self.kd = S._ci.kd
        self.kdm = S._ci.kdm
        self.Kom = _kom(S._ci.om)
        cols = [bw.cols[I] for I in self.act]
        self.cols = np.concatenate(cols) if cols else np.zeros(0, dtype=int)
        self.sizes = np.array([len(c) for c in cols], dtype=int)


def block_enclose(
    system,
    Z0,
    t_end,
    *,
    group: int = 6,
    weights=None,
    stop: Callable | None = None,
    inside: Callable | None = None,
    bound: Callable | None = None,
    hold: str = "entry",
    max_pieces: int = 100000,
    time_budget: float = 120.0,
    max_work: int | None = None,
    order: int = 16,
    tol: float = 1e-16,
    chunk: int = 96,
    hull_sub: int = 4,
    h_max: float = 10.0,
    h_min: float = 1e-10,
    mu_slack: float = 0.1,
    log_growth_budget: float = 4.6,
    max_radius: float = 1e3,
    min_distance: float | None = None,
    _defect_scale: float = 1.0,
    _coupling_scale: float = 1.0,
) -> Enclosure:
    """Validated block-triangular enclosure of Z' = F(Z), Z(0) in Z0, on [0, t_end] (module
    docstring).  ``weights``: per-follower 6 x 6 weights (default :func:`block_weights`).
    ``stop(t, box)`` as in :func:`.enclosure.enclose` (called at every piece end with the node
    box of the full state).  ``inside()`` returns the follower numbers (1-based) proven inside
    their regions; ``bound(i, t)`` a float >= |z_i(t')|_inf for every t' >= t for such a follower
    (t after its entry), as a pair (bound of the y components, bound of the u components).
    Checked at each chunk start, such a follower leaves the enclosure: ``hold`` = "entry" at
    once, "children" once its children are inside too, "descendants" once its children have
    left (so a parent keeps its tight enclosure while any descendant is still enclosed).  ``max_work`` counts pieces evaluated.
    ``_defect_scale``, ``_coupling_scale`` are deliberate-breakage hooks for mutation tests."""
    t_clock = time.perf_counter()
    S = system
    n, F = S.n, S.F
    box0 = _as_box(Z0, n)
    groups = consecutive_groups(F, group)
    bw = BlockWeights(block_weights(S, groups) if weights is None else weights, groups)
    m_blk = bw.m
    eng = _Engine(S, bw, order, hull_sub, _defect_scale, False, None)  # type: ignore[arg-type]
    t_end = float(t_end)
    x = box0.mid()
    r = (
        bw.norm_upper(box0.rad_upper(x)[None, :])[0]
        if np.any(box0.lo != box0.hi)
        else np.zeros(m_blk)
    )
    chunk = max(2, min(chunk, 120000 // n))
    if min_distance is None:
        min_distance = 1e-6 * float(np.min(np.linalg.norm(S._cf.sd, axis=-1)))
    ts, plo, phi, nlo, nhi = [0.0], [], [], [box0.lo.copy()], [box0.hi.copy()]
    rad, radn, xap, mus, dfs = [], [float(np.max(r, initial=0.0))], [x.copy()], [], []
    gone = np.zeros(m_blk, dtype=bool)  # blocks that have left the enclosure
    Eb = np.zeros((F, 6))  # envelope half-widths of the followers that have left
    status = None
    outcome: EncOutcome | None = None
    fail_reason = ""
    step_factor = 1.0
    chunk_cur = min(8, chunk)
    work = 0
    t = 0.0
    s = hull_sub
    try:
        while t < t_end and status is None:
            if time.perf_counter() - t_clock > time_budget:
                status = "failed: time budget exceeded"
                outcome = EncOutcome.TIME_BUDGET
                break
            if max_work is not None and work >= max_work:
                status = "failed: work budget reached"
                outcome = EncOutcome.WORK_BUDGET
                break
            if len(ts) - 1 >= max_pieces:
                status = "failed: max_pieces reached"
                outcome = EncOutcome.MAX_PIECES
                break
            # ---- 0. who has left (untrusted policy; the bounds used are the route's proofs)
            if inside is not None:
                gone = leaving(S, bw.groups, {int(i) - 1 for i in inside()}, hold, gone)
                for I in np.nonzero(gone)[0].tolist():
                    for f in bw.groups[I]:
                        ey, eu = (float(v) for v in bound(int(f) + 1, t))  # type: ignore[misc]
                        if not (np.isfinite(ey) and np.isfinite(eu) and ey >= 0 and eu >= 0):
                            raise ValueError(f"bound of follower {f + 1} is not finite and >= 0")
                        Eb[f] = [ey, ey, ey, eu, eu, eu]
            if np.all(gone):
                status = "stopped"
                outcome = EncOutcome.STOPPED
                break
            fgone = np.zeros(F, dtype=bool)
            for I in np.nonzero(gone)[0].tolist():
                fgone[bw.groups[I]] = True
            exn = np.repeat(fgone, 6)
            x = np.where(exn, 0.0, x)
            Ebn = np.where(exn, Eb.reshape(-1), 0.0)
            Ebx = Ebn.reshape(F, 6)
            blk = _Blocks(S, bw, ~gone)
            act = blk.act
            # ---- 1. float Taylor pieces (approximation only)
            cap = min(chunk_cur, max_pieces - (len(ts) - 1))
            if max_work is not None:
                cap = min(cap, max_work - work)

            def taylor(z):
                A = S.taylor_fast(z, order) if n <= 600 else S.taylor(z, order)
                A[:, exn] = 0.0  # the followers that have left are frozen
                return A

            As, t0s, t1s, xn, hq = float_pieces(
                taylor, x, t, t_end, cap, order, tol, h_max, h_min, step_factor
            )
            if not As:
                status = (
                    "failed: approximate solution breaks down "
                    "(step size below h_min or non-finite Taylor series)"
                )
                outcome = EncOutcome.FAILED
                break
            Aa = np.array(As)
            t0a, t1a, xna = np.array(t0s), np.array(t1s), np.array(xn)
            ev = eng.evaluate(Aa, t0a, t1a, xna)
            Kc = len(As)
            work += Kc
            fin = ev["finite"]
            D, jump = ev["D"][:, act], ev["jump"][:, act]  # (Kc, A)
            hup = ev["hI"].hi
            subs = ev["subs"]
            wid = np.max((subs.hi - subs.lo) / bw.c[None, None, :], axis=1)  # (Kc, n)
            wid = np.maximum.reduceat(wid, bw.start, axis=1)[:, act]
            # ---- 2. bootstrap + block Gronwall recursion (rigorous, upward rounding)
            base = np.sum(D[fin] + jump[fin], axis=0) if np.any(fin) else np.zeros(len(act))
            rho = np.tile(np.maximum(np.maximum(4.0 * r[act], 4.0 * base), 1e-13), (Kc, 1))
            mu = np.full((Kc, s, len(act)), np.inf)
            lmid = np.full((Kc, s, len(act)), np.nan)
            G = np.full((Kc, len(blk.cpl)), np.inf)
            need = np.ones(Kc, dtype=bool)
            rr = r[act].copy()
            k, tries, accepted = 0, 0, []
            piece_fail = None
            poor = False
            while k < Kc:
                if not fin[k]:
                    piece_fail = "non-finite defect/enclosure (q_ij may vanish)"
                    break
                if need[k]:
                    idx = np.nonzero(need & (np.arange(Kc) >= k))[0]
                    mu[idx], lmid[idx], G[idx] = _tube_bounds(
                        blk, bw, subs[idx], rho[idx], exn, Ebx, _coupling_scale
                    )
                    need[idx] = False
                if not (np.all(np.isfinite(mu[k])) and np.all(np.isfinite(G[k]))):
                    piece_fail = "Jacobian enclosure unbounded on the tube (q_ij may vanish)"
                    break
                gap = np.nanmax(mu[k] - lmid[k], axis=0)
                slack = np.maximum(
                    mu_slack * np.maximum(1.0, np.nanmax(np.abs(lmid[k]), axis=0)),
                    log_growth_budget / max(t_end, 1e-300),
                )
                if step_factor > 1e-2 and (
                    np.any(D[k] > 1e3 * hq[k]) or np.any((gap > slack) & (wid[k] > 4.0 * rho[k]))
                ):
                    poor = True
                    break
                # int_0^h mu <= sum_j mu_j len_j (upper lengths where mu_j >= 0, lower where < 0)
                eint = np.zeros(len(act))
                pint = np.zeros(len(act))
                for j in range(s):
                    mj = mu[k, j]
                    eint = up(eint + up(mj * np.where(mj >= 0, ev["dt"][k, j], ev["dtlo"][k, j])))
                    pint = up(pint + up(np.maximum(mj, 0.0) * ev["dt"][k, j]))
                Eup = np.array([_exp_upper(float(v)) for v in eint])
                Mx = np.maximum(1.0, np.array([_exp_upper(float(v)) for v in pint]))
                rsup, inp = _block_sup(blk, G[k], rr, D[k], Mx, float(hup[k]))
                bad = ~(rsup < rho[k])
                if np.any(bad):
                    tries += 1
                    if tries > 4:
                        piece_fail = "bootstrap failed (error radius grows too fast)"
                        break
                    rho[k:, bad] = np.maximum(rho[k:, bad], 4.0 * rsup[bad])
                    need[k:] = True
                    continue
                tries = 0
                forced = up(D[k] + up(float(hup[k]) * inp))  # int of defect + input
                rend = up(up(Eup * rr) + up(Mx * forced))
                rnext = up(rend + jump[k])
                if not np.all(rnext <= max_radius):
                    piece_fail = "error radius exceeds max_radius"
                    break
                accepted.append((k, rsup, rend, rnext))
                rr = rnext
                k += 1
            # ---- 3. record accepted pieces (full-state boxes), stop predicate
            cact, cols = bw.c[blk.cols], blk.cols
            e_act = np.nonzero(~fgone[S._ei - 1])[0]  # edges whose follower is enclosed
            for k, rsup, rend, rnext in accepted:
                hb, eb = ev["hull"][k].copy(), ev["endbox"][k].copy()
                hb[cols] = hb[cols].widen(up(cact * np.repeat(rsup, blk.sizes)))
                eb[cols] = eb[cols].widen(up(cact * np.repeat(rend, blk.sizes)))
                for bx in (hb, eb):
                    bx.lo[exn], bx.hi[exn] = -Ebn[exn], Ebn[exn]
                ts.append(float(t1a[k]))
                plo.append(hb.lo)
                phi.append(hb.hi)
                nlo.append(eb.lo)
                nhi.append(eb.hi)
                rad.append(float(np.max(rsup, initial=0.0)))
                radn.append(float(np.max(rend, initial=0.0)))
                xap.append(np.where(exn, 0.0, xna[k]))
                mus.append(float(np.max(mu[k], initial=-np.inf)))
                dfs.append(float(np.max(D[k], initial=0.0)))
                x = xna[k]
                t = float(t1a[k])
                r[act] = rnext
                qmin = S.q_edges(hb).mig()[e_act]
                dmin = Interval.point(qmin).sqr().sum(-1).sqrt().lo
                if len(dmin) and np.min(dmin) < min_distance:
                    ed = S.edge_list()[int(e_act[int(np.argmin(dmin))])]
                    status = (
                        f"failed: near collision: distance lower bound {float(np.min(dmin)):.3g} "
                        f"< min_distance for edge ({ed.i},{ed.j})"
                    )
                    outcome = EncOutcome.FAILED
                    break
                if stop is not None and bool(stop(t, eb)):
                    status = "stopped"
                    outcome = EncOutcome.STOPPED
                    break
            if status is not None:
                break
            if piece_fail is not None or poor:
                step_factor *= 0.5 if accepted else 0.25
                chunk_cur = min(8, chunk)
                if piece_fail is not None:
                    fail_reason = piece_fail
                    if step_factor < 1e-9:
                        status = f"failed: {piece_fail}"
                        outcome = EncOutcome.FAILED
            else:
                step_factor = min(1.0, step_factor * 1.25)
                chunk_cur = min(chunk, 2 * chunk_cur)
    except (OverflowError, FloatingPointError) as exc:  # numbers beyond the float range
        status = f"failed: floating-point range exceeded ({exc})"
        outcome = EncOutcome.FAILED
    K = len(ts) - 1
    if status is None:
        outcome = EncOutcome.REACHED_END if t >= t_end else EncOutcome.FAILED
        status = "reached t_end" if t >= t_end else f"failed: {fail_reason or 'unknown'}"
    return Enclosure(
        t=np.array(ts),
        piece_lo=np.array(plo).reshape(K, n),
        piece_hi=np.array(phi).reshape(K, n),
        node_lo=np.array(nlo).reshape(K + 1, n),
        node_hi=np.array(nhi).reshape(K + 1, n),
        end_lo=np.array(nlo[-1]),
        end_hi=np.array(nhi[-1]),
        radius=np.array(rad),
        radius_nodes=np.array(radn),
        x_approx=np.array(xap).reshape(K + 1, n),
        mu=np.array(mus),
        defect=np.array(dfs),
        status=status,
        outcome=outcome if outcome is not None else EncOutcome.FAILED,
        t_reached=float(ts[-1]),
        elapsed=time.perf_counter() - t_clock,
        order=order,
        system=S,
        work=work,
    )


def _tube_bounds(blk: _Blocks, bw: BlockWeights, subs: Interval, rho, exn, Eb, cscale: float):
    """On the tube of the pieces (subs (m, s, n) sub-interval hulls of P, rho (m, A) radii of the
    active blocks; followers of blocks that have left: their envelope box): (mu (m, s, A) upper
    bounds of the log norms mu_{W_I}(J_II), their float midpoint values, G (m, C) coupling
    constants of the edges entering an active block from another follower block (max over the
    sub-intervals))."""
    m, s, n = subs.shape
    A = len(blk.act)
    rad = np.zeros((m, n))
    rad[:, blk.cols] = up(bw.c[blk.cols][None, :] * np.repeat(rho, blk.sizes, axis=1))
    box = subs.widen(rad[:, None, :]).reshape(m * s, n)
    Ebn = Eb.reshape(-1)
    box.lo[:, exn] = -Ebn[exn]
    box.hi[:, exn] = Ebn[exn]
    Dh = edge_jacobians(blk.S, box)  # (B, E, 3, 3)
    B = m * s
    eye = np.eye(3)
    mu = np.empty((m, s, A))
    lmid = np.empty((m, s, A))
    for a, I in enumerate(blk.act):
        # J_II: per follower [[w K, I], [-sum_e Dh_e, w K - kd m I]], per edge inside the block
        # [Dh_e, kd I] towards the parent's (y, u)
        d = len(bw.cols[I])
        J = Interval.zeros((B, d, d))
        for f, o, own in blk.members[a]:
            J[:, o : o + 3, o : o + 3] = blk.Kom
            J[:, o : o + 3, o + 3 : o + 6] = eye
            J[:, o + 3 : o + 6, o + 3 : o + 6] = blk.Kom - blk.kdm[f] * eye
            acc = Interval.zeros((B, 3, 3))
            for e, oj in own:
                acc = acc - Dh[:, e]
                if oj is not None:
                    J[:, o + 3 : o + 6, oj : oj + 3] = J[:, o + 3 : o + 6, oj : oj + 3] + Dh[:, e]
                    J[:, o + 3 : o + 6, oj + 3 : oj + 6] = (
                        J[:, o + 3 : o + 6, oj + 3 : oj + 6] + blk.kd[e] * eye
                    )
            J[:, o + 3 : o + 6, o : o + 3] = acc
        Aw = imatmul(imatmul(bw.W[I], J), bw.Winv[I])
        mu_a, lm_a = _sym_lognorm((Aw + Aw.T) * 0.5)
        mu[:, :, a] = mu_a.reshape(m, s)
        lmid[:, :, a] = lm_a.reshape(m, s)
    # coupling of edge (f, j), f in block I, j in block J: M = W_I[:, u_f] [Dh kd_f I] (the
    # columns of W_I A_fj).  Active J: G >= ||M W_J^{-1}[rows of j]||_2 (so ||W_I A e_j|| <= G
    # ||e_J||_{W_J}), bounded by min(||.||_F, sqrt(||.||_1 ||.||_inf)) of its magnitude; J has
    # left: G >= || |M| E_j ||_2 (|e_j| = |z_j| <= E_j componentwise, then rbar = 1)
    C = len(blk.cpl)
    g = np.empty((B, C))
    for k, e in enumerate(blk.cpl):
        I, o = blk.act[blk.cpl_child[k]], blk.cpl_row[k]
        Arow = Interval.zeros((B, 3, 6))
        Arow[:, :, :3] = Dh[:, e]
        Arow[:, :, 3:] = blk.kd[e] * eye
        Mw = imatmul(bw.W[I][:, o + 3 : o + 6], Arow)  # (B, d_I, 6)
        if blk.cpl_active[k]:
            Jb, oj = blk.cpl_pblock[k], blk.cpl_poff[k]
            Mj = imatmul(Mw, bw.Winv[Jb][oj : oj + 6, :]).mag()
            fro = Interval.point(Mj).sqr().sum(-1).sum(-1).sqrt().hi
            n1 = Interval.point(Mj).sum(-2).hi.max(axis=-1)
            ninf = Interval.point(Mj).sum(-1).hi.max(axis=-1)
            g[:, k] = np.minimum(fro, (Interval.point(n1) * ninf).sqrt().hi)
        else:
            ME = imatmul(Mw.mag(), Eb[blk.cpl_parent[k]][:, None])[..., 0]  # (B, d_I)
            g[:, k] = ME.sqr().sum(-1).sqrt().hi
    G = np.max((g * cscale).reshape(m, s, C), axis=1) if C else np.zeros((m, 0))
    return mu, lmid, G


def _block_sup(blk: _Blocks, G, rr, D, Mx, hup: float):
    """rsup (A,) and the input bounds in_I (A,), level by level along the topological order:
    rsup_I = M_I (r_I + D_I + h in_I), in_I = sum_e G_e rbar_e (rbar: the parent block's rsup
    when it is active, 1 when it has left: its G already carries the envelope E_j), rounded up."""
    A = len(blk.act)
    inp = np.zeros(A)
    rsup = np.zeros(A)
    ex = ~blk.cpl_active
    if np.any(ex):  # parents that have left: their envelope
        inp = _sum_up(G[ex], blk.cpl_child[ex], A, blk.deg_max_in)
    for L, fs in enumerate(blk.levels):
        if L > 0:
            sel = blk.cpl_active & (blk.cpl_level == L)
            par = blk.pos[blk.cpl_pblock[sel]]
            add = _sum_up(up(G[sel] * rsup[par]), blk.cpl_child[sel], A, blk.deg_max_in)
            inp[fs] = up(inp[fs] + add[fs])
        rsup[fs] = up(Mx[fs] * up(up(rr[fs] + D[fs]) + up(hup * inp[fs])))
    return rsup, inp
