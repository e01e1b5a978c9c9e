"""Validated enclosure of the solution of Z' = F(Z) (docs/validated note, section 6).

Method (a-posteriori Taylor defect + logarithmic-norm Gronwall bound)
--------------------------------------------------------------------
1. *Approximation.*  A float Taylor integrator produces pieces
   [t_k, t_{k+1}] and on each a polynomial P_k(tau) = sum_{m<=N} a_{k,m} tau^m,
   tau = t - t_k, with exactly known float coefficients (the float Taylor
   series of the solution through the float point x_k = P_{k-1}(t_k - t_{k-1})).
   x~(t) = P_k(t - t_k) is continuous on each piece; it may jump at t_k.

2. *Defect.*  delta(tau) = P_k'(tau) - F(P_k(tau)).  Its Taylor coefficients
   delta_m (m < N) at tau = 0 are computed by interval Taylor-mode automatic
   differentiation of F (:meth:`FormationSystem.rhs_series`) with the point
   coefficients a_{k,m}; the degree-N Lagrange remainder is enclosed by the
   same AD run with the polynomial re-expanded about an *interval* centre
   tau0 in T = [0, h_k]:  since deg P_k' = N-1, delta^{(N)}(xi)/N! =
   -(F o P_k)^{(N)}(xi)/N!, which is the N-th coefficient of that run.  So,
   componentwise, for tau in [0, h_k]:
        |delta(tau)| <= sum_{m<N} |delta_m| tau^m + |R_N| tau^N  =: sum_m M_m tau^m,
   and with the weight W (||z||_W = ||W z||_2)
        ||delta(tau)||_W <= sum_m c_m tau^m,   c_m >= || |W| M_m ||_2,
        int_0^h ||delta||_W <= D_k := sum_m c_m h^{m+1}/(m+1).

3. *Log norm.*  With e = x - x~ (x the true solution),
   e' = A(t) e - delta,  A(t) = int_0^1 J(x~ + theta e) d theta.  If ||e||_W <= rho_k
   on the piece, A(t) lies in the interval matrix J(T_k) enclosing the Jacobian
   over the tube T_k = hull(P_k([0,h_k])) + {||e||_W <= rho_k} (a box via
   |e_i| <= ||row_i(W^{-1})||_2 ||e||_W).  mu_W(A) = lambda_max(sym(W A W^{-1}))
   is bounded for every A in the interval matrix by
        lambda_max(S_mid) + ||S_rad||_2         (Weyl; S = sym(W J W^{-1})),
   lambda_max(S_mid) rigorously from a float eigendecomposition S_mid ~ Q L Q^T:
   X = Q^T S_mid Q in interval arithmetic, Gershgorin on X, and Ostrowski's
   theorem  lambda_max(S) = lambda_max(X)/theta, theta in [1-eps, 1+eps],
   eps >= ||Q^T Q - I||_2.  This is done separately on s sub-intervals
   [c_j, c_{j+1}] of the piece (``hull_sub``, default 4; c_j = fl(h j/s)),
   giving a piecewise-constant bound mu_{k,j}(tau) of the log norm along the
   piece; the products W J W^{-1}, Q^T S Q use the rigorous mid-radius matrix
   product :func:`.interval.imatmul` (gamma_k error bound of the float matrix
   product).

4. *Gronwall.*  D+ ||e||_W <= mu(tau) ||e||_W + ||delta||_W (standard log-norm
   inequality), hence for tau in [0, h_k], with I(a,b) = int_a^b mu,
        ||e(tau)||_W <= e^{I(0,tau)} r_k + int_0^tau e^{I(s,tau)}||delta(s)||_W ds
                     <= M_k (r_k + D_k) =: rsup_k,   M_k = exp(sum_j max(mu_j,0) len_j) >= 1,
        r_{k+1}^- <= exp(sum_j mu_j len_j) r_k + M_k D_k,
   (len_j: upper bounds of the sub-interval lengths where mu_j >= 0, lower
   bounds where mu_j < 0),
        r_{k+1}    = r_{k+1}^- + ||P_k(h_k) - x_{k+1}||_W      (the jump).
   *Bootstrap:* the tube hypothesis ||e|| <= rho_k is verified by checking
   rsup_k < rho_k: if the error left the rho_k-ball, at the first exit time it
   would equal rho_k > rsup_k although the bound holds up to that time; so it
   never leaves (first-exit argument), which also shows that the true solution
   exists on the piece (it stays in a compact set on which F is smooth: every
   interval q_ij of the tube excludes 0, otherwise J(T_k) is unbounded and the
   piece is rejected).  If the check fails, rho is enlarged (mu recomputed) or
   the piece shortened.
   All quantities entering the bounds are computed with outward rounding
   (:mod:`.interval`); exp is bounded with python-flint arb; the recursion
   rounds upward.

What is proven (for status "reached t_end"/"stopped", up to ``t[-1]``): the
solution of Z' = F(Z) from every Z(0) in the given box exists on [0, t[-1]],
Z(t) in [piece_lo[k], piece_hi[k]] for t in [t[k], t[k+1]],
||Z(t) - x~(t)||_W <= radius[k] there, Z(t[k]) in [node_lo[k], node_hi[k]],
Z(t[-1]) in [end_lo, end_hi]; hence the bounds of :meth:`Enclosure.edge_error_bounds`
(||x~_ij|| = ||(y_j - y_i, u_j - u_i)||, docs/validated note) and of
:meth:`Enclosure.min_distance_bounds` (|q_ij| = actual distance |p_j - p_i| > 0:
no collision).  For status "failed: ..." the same holds on the pieces returned.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np

from .interval import Interval, arb_enclosure, down, imatmul, up

__all__ = ["enclose", "Enclosure", "lyapunov_weight", "WeightData"]


# --------------------------------------------------------------------- weight
@dataclass(frozen=True)
class WeightData:
    """W (exact float matrix), |W|, an interval enclosure of W^{-1}, and
    c_i >= ||row_i(W^{-1})||_2 so that |e_i| <= c_i ||e||_W."""

    W: np.ndarray | None
    absW: np.ndarray | None
    Winv: Interval | None
    c: np.ndarray

    @property
    def identity(self):
        return self.W is None


def _norm2_upper_rows(M):
    """Upper bound of ||M_i||_2 for each row of the nonneg float array M (..., n)."""
    return Interval.point(M).sqr().sum(-1).sqrt().hi


def _make_weight(W, n) -> WeightData:
    if W is None:
        return WeightData(None, None, None, np.ones(n))
    W = np.array(W, dtype=np.float64)
    if W.shape != (n, n) or not np.all(np.isfinite(W)):
        raise ValueError("W must be a finite (n, n) matrix")
    V = np.linalg.inv(W)
    Ep = imatmul(W, V)
    Ep = Interval(np.eye(n)) - Ep  # I - W V
    Em = Ep.mag()
    n1 = Interval.point(Em).sum(0).hi.max()
    ninf = Interval.point(Em).sum(1).hi.max()
    eps = float(up(np.sqrt(up(n1 * ninf))))
    if not eps < 0.5:
        raise ValueError("W is too ill-conditioned to invert rigorously")
    nV = float(Interval.point(np.abs(V)).sqr().sum(-1).sum(-1).sqrt().hi)  # ||V||_F
    beta = float((Interval(nV) * eps / (1.0 - Interval(eps))).hi)
    Winv = Interval(V).widen(beta)
    c = up(_norm2_upper_rows(np.abs(V)) + beta)
    return WeightData(W, np.abs(W), Winv, c)


def _wnorm_upper(wd, M):
    """Upper bound of || |W| M ||_2 along the last axis for nonneg float M (..., n); a block
    weight (:class:`.blockenc.BlockWeights`) gives one bound per block, shape (..., F)."""
    per_block = getattr(wd, "norm_upper", None)
    if per_block is not None:
        return per_block(M)
    if wd.identity:
        return _norm2_upper_rows(M)
    assert wd.absW is not None  # a non-identity weight carries |W|
    WM = imatmul(Interval.point(M)[..., None, :], wd.absW.T)[..., 0, :]
    return Interval(np.maximum(WM.lo, 0.0), WM.hi).sqr().sum(-1).sqrt().hi


def lyapunov_weight(system, Q=None, margin: float = 0.05):
    """W = P^{1/2} with (B - a I)^T P + P (B - a I) = -Q (B = linearisation, default Q = I).

    a = 0 if B is Hurwitz with spectral abscissa < -margin, else
    a = max Re eig(B) + margin.  A convenience for a good weighted norm near
    the formation (any invertible W gives a valid enclosure; with a = 0 this
    one makes mu_W(B) < 0).  Float computation; rigour does not depend on it.
    """
    from scipy.linalg import solve_continuous_lyapunov

    B = system.linearisation()
    n = B.shape[0]
    Q = np.eye(n) if Q is None else Q
    absc = float(np.max(np.linalg.eigvals(B).real))
    a = 0.0 if absc < -margin else absc + margin
    Bs = B - a * np.eye(n)
    P = solve_continuous_lyapunov(Bs.T, -Q)
    P = 0.5 * (P + P.T)
    lam, U = np.linalg.eigh(P)
    if lam.min() <= 0:
        raise ValueError("Lyapunov solve failed to give P > 0")
    return (U * np.sqrt(lam)) @ U.T


# --------------------------------------------------------------- the result
class EncOutcome(Enum):
    """How an enclosure run ended (issue #23: typed, so that no caller reads ``status``, which is
    display text).  STOPPED and REACHED_END are successes (the enclosure holds up to ``t[-1]``);
    the budgets are named so that the route can say which one ran out."""

    STOPPED = "stopped"  # the caller's stop predicate accepted
    REACHED_END = "reached t_end"
    WORK_BUDGET = "work budget"  # max_work pieces evaluated
    TIME_BUDGET = "time budget"  # the wall-clock safety net
    MAX_PIECES = "max pieces"
    FAILED = "failed"  # could not prove: the reason is in ``status``


@dataclass(frozen=True)
class Enclosure:
    """Validated enclosure (see module docstring for what is proven).

    t: (K+1,) piece endpoints;  piece_lo/hi: (K, n) hull of the true solution
    over each piece;  node_lo/hi: (K+1, n) enclosure at the endpoints;
    end_lo/hi: (n,) enclosure at t[-1];  radius: (K,) W-norm error radius over
    each piece;  radius_nodes: (K+1,);  x_approx: (K+1, n) approximate values at
    the endpoints;  mu: (K,) log-norm bounds;  defect: (K,) integrated defect bounds.
    """

    t: np.ndarray
    piece_lo: np.ndarray
    piece_hi: np.ndarray
    node_lo: np.ndarray
    node_hi: np.ndarray
    end_lo: np.ndarray
    end_hi: np.ndarray
    radius: np.ndarray
    radius_nodes: np.ndarray
    x_approx: np.ndarray
    mu: np.ndarray
    defect: np.ndarray
    status: str
    t_reached: float
    elapsed: float
    order: int
    system: Any = field(repr=False, compare=False, default=None)  # the FormationSystem
    work: int = 0  # pieces evaluated, accepted or rejected (the unit of ``max_work``)
    outcome: EncOutcome = EncOutcome.FAILED  # how the run ended (typed; ``status`` is its text)

    @property
    def ok(self) -> bool:
        return self.outcome in (EncOutcome.STOPPED, EncOutcome.REACHED_END)

    @property
    def final_radius(self) -> float:
        return float(self.radius_nodes[-1])

    def pieces(self) -> Interval:
        return Interval(self.piece_lo, self.piece_hi)

    def nodes(self) -> Interval:
        return Interval(self.node_lo, self.node_hi)

    def edge_error_bounds(self, nodes: bool = False) -> np.ndarray:
        """(K, E) rigorous upper bounds of ||x~_ij(t)|| = ||(y_j-y_i, u_j-u_i)|| on each piece."""
        box = self.nodes() if nodes else self.pieces()
        ee = self.system.edge_errors(box)  # (K, E, 6)
        return Interval.point(ee.mag()).sqr().sum(-1).sqrt().hi

    def min_distance_bounds(self, nodes: bool = False) -> np.ndarray:
        """(K, E) rigorous LOWER bounds of |q_ij(t)| = |p_j - p_i| on each piece."""
        box = self.nodes() if nodes else self.pieces()
        q = self.system.q_edges(box)  # (K, E, 3)
        return Interval.point(q.mig()).sqr().sum(-1).sqrt().lo


# ------------------------------------------------------------ the machinery
def _horner(A, tau):
    """Interval Horner evaluation of polynomials A (K, N+1, n) (float) at tau (Interval (K,))."""
    N = A.shape[1] - 1
    tt = tau[:, None] if isinstance(tau, Interval) else tau[:, None]
    acc = Interval.point(A[:, N])
    for m in range(N - 1, -1, -1):
        acc = acc * tt + A[:, m]
    return acc


def _binom_table(N):
    C = np.zeros((N + 1, N + 1))
    for m in range(N + 1):
        for k in range(N + 1 - m):
            C[m, k] = float(math.comb(m + k, m))  # exact for N <= 50
    return C


def _reexpand(A, T):
    """Interval enclosure of the Taylor coefficients of P(tau0 + sigma) in sigma, tau0 in T.

    A: (K, N+1, n) float; T: Interval (K,).  X_m = sum_k C(m+k, m) a_{m+k} tau0^k.
    """
    K, N1, n = A.shape
    N = N1 - 1
    C = _binom_table(N)
    # G[:, m, k, :] = C(m+k,m) a_{m+k}  (zero where m+k > N)
    idx = np.arange(N1)[:, None] + np.arange(N1)[None, :]
    valid = idx <= N
    Aext = np.concatenate([A, np.zeros((K, N1, n))], axis=1)
    Graw = Aext[:, idx, :]  # (K, N1, N1, n)
    Gi = Interval.point(Graw) * (C * valid)[None, :, :, None]
    tt = T[:, None, None]
    acc = Gi[:, :, N]
    for k in range(N - 1, -1, -1):
        acc = acc * tt + Gi[:, :, k]
    return acc  # (K, N1, n)


def _exp_upper(x: float) -> float:
    from flint import arb, ctx

    old = ctx.prec
    ctx.prec = 80
    try:
        return arb_enclosure(arb(x).exp())[1]
    finally:
        ctx.prec = old


def _mul_up(a, b):
    return float(np.nextafter(a * b, np.inf))


def _add_up(a, b):
    return float(np.nextafter(a + b, np.inf))


class _Engine:
    def __init__(
        self, system, wd: WeightData, order, hull_sub, defect_scale, drop_jac_radius, mu_override
    ):
        self.S = system
        self.wd = wd
        self.N = order
        self.hull_sub = hull_sub
        self.defect_scale = defect_scale
        self.drop_jac_radius = drop_jac_radius
        self.mu_override = mu_override

    # ---- per-chunk quantities that do not depend on rho
    def evaluate(self, A, t0, t1, xnext):
        S, N, wd = self.S, self.N, self.wd
        K, N1, n = A.shape
        hI = Interval(t1) - Interval(t0)  # encloses the exact piece length
        hI = Interval(np.maximum(hI.lo, 0.0), hI.hi)
        hhi = hI.hi
        T = Interval(np.zeros(K), hhi)
        # defect coefficients at tau = 0 (point coefficients)
        # (one batched AD run: rows 0..K-1 point coefficients at tau = 0, rows
        #  K..2K-1 the polynomial re-expanded about tau0 in T for the remainder)
        Xt = _reexpand(A, T)
        Fall = S.rhs_series(Interval.concatenate([Interval.point(A), Xt], axis=0))
        Fp = Fall[:K]
        dcoef = (
            Interval.point(A[:, 1:]) * np.arange(1, N1, dtype=np.float64)[None, :, None] - Fp[:, :N]
        )
        # Lagrange remainder over T
        R = Fall[K:, N]
        M = np.concatenate([dcoef.mag(), R.mag()[:, None, :]], axis=1)  # (K, N+1, n)
        cm = _wnorm_upper(wd, M)  # (K, N+1), or (K, N+1, F) for a block weight
        # D = sum_m c_m h^{m+1}/(m+1)
        hp = Interval.point(hhi.reshape((K,) + (1,) * (cm.ndim - 2)))
        D = Interval.zeros((K,) + cm.shape[2:])
        pw = hp
        for m in range(N1):
            D = D + (Interval.point(cm[:, m]) * pw) / float(m + 1)
            pw = pw * hp
        Dk = D.hi * self.defect_scale
        finite = np.all(np.isfinite(Dk.reshape(K, -1)), axis=1)
        finite &= np.all(np.isfinite(M), axis=(1, 2))
        # end box and jump
        endbox = _horner(A, hI)
        jump = _wnorm_upper(wd, (endbox - xnext).mag()) * self.defect_scale
        # hull of P over [0, h]
        # Partition [0, h_true] at c_j = fl(hhi * fl(j/s)), j = 1..s-1 (c_0 = 0,
        # c_s = h_true); sub-interval j is enclosed by tau in [down(c_j), up(c_{j+1})].
        s = self.hull_sub
        c = [np.zeros(K)] + [hhi * (j / s) for j in range(1, s)]
        if s > 1 and not np.all(c[-1] < hI.lo):
            finite = finite & (c[-1] < hI.lo)
        subs = []
        dt = np.zeros((K, s))
        dtlo = np.zeros((K, s))
        for j in range(s):
            lo = down(c[j]) if j > 0 else np.zeros(K)
            hi = up(c[j + 1]) if j < s - 1 else hhi
            subs.append(_horner(A, Interval(np.maximum(lo, 0.0), hi)))
            if j < s - 1:
                dt[:, j] = up(c[j + 1] - c[j])
                dtlo[:, j] = np.maximum(down(c[j + 1] - c[j]), 0.0)
            else:
                dt[:, j] = up(hhi - c[j])
                dtlo[:, j] = np.maximum(down(hI.lo - c[j]), 0.0)
        hull = subs[0]
        for sb in subs[1:]:
            hull = hull.hull(sb)
        subs = Interval.stack(subs, axis=1)  # (K, s, n)
        # max sub-hull width in units of the W-ball's box radius (for step control only)
        width = np.max((subs.hi - subs.lo) / self.wd.c[None, None, :], axis=(1, 2))
        finite &= np.all(hull.isfinite(), axis=1) & np.all(endbox.isfinite(), axis=1)
        finite &= np.all(np.isfinite(jump.reshape(K, -1)), axis=1)
        return dict(
            hI=hI,
            D=Dk,
            jump=jump,
            endbox=endbox,
            hull=hull,
            subs=subs,
            dt=dt,
            dtlo=dtlo,
            width=width,
            finite=finite,
        )

    # ---- log-norm bound over the tube
    def mu(self, subs: Interval, rho):
        """(K, s) upper bounds of mu_W(J) over the tube around each sub-interval hull."""
        K, s, n = subs.shape
        m, lm = self._mu_boxes(subs.reshape(K * s, n), np.repeat(rho, s))
        return m.reshape(K, s), lm.reshape(K, s)

    def _mu_boxes(self, hull: Interval, rho):
        S, wd = self.S, self.wd
        if self.mu_override is not None:
            v = np.full(hull.shape[0], float(self.mu_override))
            return v, v
        K, n = hull.shape
        box = hull.widen(up(wd.c[None, :] * rho[:, None]))
        J = S.jac_interval(box)
        if wd.identity:
            Aw = J
        else:
            Aw = imatmul(imatmul(wd.W, J), wd.Winv)
        return _sym_lognorm((Aw + Aw.T) * 0.5, self.drop_jac_radius)


def _sym_lognorm(Sy: Interval, drop_jac_radius: bool = False):
    """(upper bounds of lambda_max(S) for every symmetric S in the interval matrices Sy (B, n, n),
    float lambda_max of their midpoints) (module docstring, step 3: Weyl + Gershgorin +
    Ostrowski); inf / nan where Sy is unbounded or the eigenvector check fails."""
    n = Sy.shape[-1]
    ok = np.all(Sy.isfinite(), axis=(1, 2))
    Sy = Interval(
        np.where(ok[:, None, None], Sy.lo, 0.0), np.where(ok[:, None, None], Sy.hi, 0.0)
    )
    Sm = Sy.mid()
    Sr = Sy.rad_upper(Sm)
    if drop_jac_radius:
        Sr = np.zeros_like(Sr)
    lam, Q = np.linalg.eigh(Sm)
    QT = np.swapaxes(Q, -1, -2)
    X = imatmul(QT, imatmul(Sm, Q))
    G = imatmul(QT, Q) - np.eye(n)
    eps = Interval.point(G.mag()).sum(-1).hi.max(axis=-1)
    Xm = X.mag()
    diag = np.arange(n)
    Xm[:, diag, diag] = 0.0
    off = Interval.point(Xm).sum(-1).hi
    g = (Interval(X.hi[:, diag, diag]) + off).hi.max(axis=-1)
    with np.errstate(all="ignore"):
        lam_pos = (Interval(g) / (1.0 - Interval(eps))).hi
        lam_neg = (Interval(g) / (1.0 + Interval(eps))).hi
    lam_up = np.where(g >= 0, lam_pos, lam_neg)
    srn = Interval.point(Sr).sum(-1).hi.max(axis=-1)
    mu = up(lam_up + srn)
    bad = (~ok) | ~(eps < 0.5) | ~np.isfinite(mu)
    return np.where(bad, np.inf, mu), np.where(bad, np.nan, lam[:, -1])


def _as_box(Z0, n):
    if isinstance(Z0, Interval):
        box = Z0
    elif isinstance(Z0, tuple) and len(Z0) == 2:
        box = Interval(np.asarray(Z0[0], float), np.asarray(Z0[1], float))
    else:
        z = np.asarray(Z0, dtype=np.float64)
        box = Interval(z, z.copy())
    if box.shape != (n,):
        raise ValueError(f"Z0 must have shape ({n},)")
    if not (np.all(box.isfinite()) and np.all(box.lo <= box.hi)):
        raise ValueError("Z0 must be a finite, nonempty box")
    return box


def float_pieces(taylor, x, t, t_end, cap, order, tol, h_max, h_min, step_factor):
    """Up to ``cap`` float Taylor pieces of the approximate solution from (t, x) (untrusted: the
    rigorous step encloses the true solution around whatever these propose).  ``taylor(z)`` gives
    the coefficient array A (order + 1, n) at z; the step is the usual last-two-coefficients rule
    h = min(h_max, (tol s / |A_{p-1}|)^(1/(p-1)), (tol s / |A_p|)^(1/p)) x step_factor, s =
    max(1, |A_0|), never below h_min; a piece ending within 1e-3 h of t_end ends at t_end.
    Returns the lists (A, t0, t1, x(t1), tol s tau) of the pieces made (shared by enclose and
    blockenc.block_enclose)."""
    As, t0s, t1s, xn, hq = [], [], [], [], []
    xs, tc = x, t
    for _ in range(cap):
        A = taylor(xs)
        if not np.all(np.isfinite(A)):
            break
        scale = max(1.0, float(np.abs(A[0]).max()))
        nu1 = float(np.abs(A[order - 1]).max())
        nu2 = float(np.abs(A[order]).max())
        h = h_max
        if nu1 > 0:
            h = min(h, (tol * scale / nu1) ** (1.0 / (order - 1)))
        if nu2 > 0:
            h = min(h, (tol * scale / nu2) ** (1.0 / order))
        h *= step_factor
        if not h >= h_min:
            break
        t1 = tc + h
        if t1 >= t_end or t_end - t1 < 1e-3 * h:
            t1 = t_end
        tau = t1 - tc
        xnext = A[order].copy()
        for m in range(order - 1, -1, -1):
            xnext = xnext * tau + A[m]
        if not np.all(np.isfinite(xnext)):
            break
        As.append(A)
        t0s.append(tc)
        t1s.append(t1)
        xn.append(xnext)
        hq.append(tol * scale * max(tau, 1e-300))
        xs, tc = xnext, t1
        if t1 >= t_end:
            break
    return As, t0s, t1s, xn, hq


def enclose(
    system,
    Z0,
    t_end,
    *,
    W=None,
    stop: Callable | None = None,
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
    _drop_jacobian_radius: bool = False,
    _mu_override: float | None = None,
) -> Enclosure:
    """Validated enclosure of Z' = F(Z), Z(0) in Z0, on [0, t_end] (module docstring).

    Z0: float vector (a point: it is taken as the exact real vector of those
    floats) or an Interval / (lo, hi) box.  W: weight matrix of the norm
    ||z||_W = ||W z||_2 (default identity).  stop(t, box) is called at each
    piece end with an Interval enclosure of Z(t); returning True ends the run
    with status "stopped".

    Step control (heuristic, it never affects rigour): the Taylor step
    h = min((tol*scale/|a_N|)^(1/N), (tol*scale/|a_{N-1}|)^(1/(N-1)), h_max) is
    multiplied by a factor that a controller adapts from the rigorous results:
    pieces whose integrated defect exceeds 1e3*tol*scale*h, or whose
    log-norm bound exceeds the midpoint's log norm by more than
    max(mu_slack*max(1, |mu_mid|), log_growth_budget/t_end) (wide tube), make the controller halve the factor and redo the rest of
    the chunk; good chunks let it grow back.

    min_distance: a validated piece whose lower bound of some |q_ij| is below
    this ends the run with status "failed: near collision ..." (default
    1e-6 * min_ij s|d_ij|); the pieces before it are returned.

    max_work: a deterministic work budget, the number of pieces evaluated
    (accepted or rejected); reaching it ends the run with status
    "failed: work budget reached".  ``time_budget`` (wall clock) is a safety
    net only: a verdict should rest on ``max_work``.

    Could-not-prove conditions are reported in ``status`` ("failed: ...") with
    the pieces validated so far; any other exception (a bug, or a broken
    ``stop`` predicate) propagates (issue #22).  ``_defect_scale``, ``_drop_jacobian_radius``,
    ``_mu_override`` are deliberate-breakage hooks for mutation tests only.
    """
    t_start_clock = time.perf_counter()
    S = system
    n = S.n
    box0 = _as_box(Z0, n)
    wd = _make_weight(W, n)
    eng = _Engine(S, wd, order, hull_sub, _defect_scale, _drop_jacobian_radius, _mu_override)
    t_end = float(t_end)
    x = box0.mid()
    r = (
        float(_wnorm_upper(wd, box0.rad_upper(x)[None, :])[0])
        if np.any(box0.lo != box0.hi)
        else 0.0
    )
    t = 0.0
    ts, plo, phi, nlo, nhi, rad, radn, xap, mus, dfs = (
        [0.0],
        [],
        [],
        [],
        [],
        [],
        [r],
        [x.copy()],
        [],
        [],
    )
    nlo.append(box0.lo.copy())
    nhi.append(box0.hi.copy())
    status = None
    outcome: EncOutcome | None = None
    step_factor = 1.0
    fail_reason = ""
    last_endbox = box0
    chunk_cur = min(8, chunk)
    if min_distance is None:
        min_distance = 1e-6 * float(np.min(np.linalg.norm(S._cf.sd, axis=-1)))
    work = 0

    try:
        while t < t_end and status is None:
            if time.perf_counter() - t_start_clock > time_budget:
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
            # ---- 1. float Taylor pieces (approximation only)
            cap = min(chunk_cur, max_pieces - (len(ts) - 1))
            if max_work is not None:
                cap = min(cap, max_work - work)
            As, t0s, t1s, xn, hq = float_pieces(
                lambda z: S.taylor_fast(z, order), x, t, t_end, cap, order, tol, h_max, h_min,
                step_factor,
            )  # fmt: skip
            if not As:
                status = (
                    "failed: approximate solution breaks down "
                    "(step size below h_min or non-finite Taylor series)"
                )
                outcome = EncOutcome.FAILED
                break
            A = np.array(As)
            t0a, t1a, xna = np.array(t0s), np.array(t1s), np.array(xn)
            ev = eng.evaluate(A, t0a, t1a, xna)
            Kc = len(As)
            work += Kc
            fin = ev["finite"]
            # ---- 2. bootstrap + Gronwall recursion (rigorous, upward rounding)
            base = float(np.sum(ev["D"][fin] + ev["jump"][fin])) if np.any(fin) else 0.0
            rho = np.full(Kc, max(4.0 * r, 4.0 * base, 1e-13))
            mu = np.full((Kc, hull_sub), np.inf)
            lmid = np.full((Kc, hull_sub), np.nan)
            need = np.ones(Kc, dtype=bool)
            k = 0
            tries = 0
            accepted = []
            piece_fail = None
            poor = False
            rr = r
            while k < Kc:
                if not fin[k]:
                    piece_fail = "non-finite defect/enclosure (q_ij may vanish)"
                    break
                if need[k]:
                    idx = np.nonzero(need & (np.arange(Kc) >= k))[0]
                    mu[idx], lmid[idx] = eng.mu(ev["subs"][idx], rho[idx])
                    need[idx] = False
                if not np.all(np.isfinite(mu[k])):
                    piece_fail = "Jacobian enclosure unbounded on the tube (q_ij may vanish)"
                    break
                # quality control (heuristic): stop the chunk at a poor piece
                if (
                    step_factor > 1e-2
                    and _mu_override is None
                    and (
                        ev["D"][k] > 1e3 * hq[k]
                        or (
                            np.nanmax(mu[k] - lmid[k])
                            > max(
                                mu_slack * max(1.0, float(np.nanmax(np.abs(lmid[k])))),
                                log_growth_budget / max(t_end, 1e-300),
                            )
                            and ev["width"][k] > 4.0 * rho[k]
                        )
                    )
                ):
                    poor = True
                    break
                # int_0^h mu <= sum_j mu_j len_j (upper lengths if mu_j >= 0, lower if < 0)
                dtj = ev["dt"][k]
                dlo = ev["dtlo"][k]
                eint = 0.0
                pint = 0.0
                for j in range(hull_sub):
                    mj = float(mu[k, j])
                    eint = _add_up(eint, _mul_up(mj, dtj[j] if mj >= 0 else dlo[j]))
                    if mj > 0:
                        pint = _add_up(pint, _mul_up(mj, dtj[j]))
                Eup = _exp_upper(eint)
                Mx = max(1.0, _exp_upper(pint))
                Dk = float(ev["D"][k])
                rsup = _mul_up(Mx, _add_up(rr, Dk))
                if not rsup < rho[k]:
                    tries += 1
                    if tries > 4:
                        piece_fail = "bootstrap failed (error radius grows too fast)"
                        break
                    rho[k:] = np.maximum(rho[k:], 4.0 * rsup)
                    need[k:] = True
                    continue
                tries = 0
                rend = _add_up(_mul_up(Eup, rr), _mul_up(Mx, Dk))
                rnext = _add_up(rend, float(ev["jump"][k]))
                if not (rnext <= max_radius):
                    piece_fail = "error radius exceeds max_radius"
                    break
                accepted.append((k, rsup, rend, rnext))
                rr = rnext
                k += 1
            # ---- 3. record accepted pieces, stop predicate
            for k, rsup, rend, rnext in accepted:
                hb = ev["hull"][k].widen(up(wd.c * rsup))
                eb = ev["endbox"][k].widen(up(wd.c * rend))
                ts.append(float(t1a[k]))
                plo.append(hb.lo)
                phi.append(hb.hi)
                nlo.append(eb.lo)
                nhi.append(eb.hi)
                rad.append(rsup)
                radn.append(rend)
                xap.append(xna[k].copy())
                mus.append(float(np.max(mu[k])))
                dfs.append(float(ev["D"][k]))
                x = xna[k]
                t = float(t1a[k])
                r = rnext
                last_endbox = eb
                qmin = S.q_edges(hb).mig()
                dmin = Interval.point(qmin).sqr().sum(-1).sqrt().lo
                if np.min(dmin) < min_distance:
                    e_bad = int(np.argmin(dmin))
                    ed = S.edge_list()[e_bad]
                    status = (
                        f"failed: near collision: distance lower bound {float(np.min(dmin)):.3g} "
                        f"< min_distance for edge ({ed.i},{ed.j})"
                    )
                    outcome = EncOutcome.FAILED
                    break
                if stop is not None:
                    want = bool(stop(t, eb))  # a broken predicate is a bug: it propagates
                    if want:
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
    K = min(
        len(ts) - 1,
        len(plo),
        len(phi),
        len(nlo) - 1,
        len(nhi) - 1,
        len(rad),
        len(radn) - 1,
        len(xap) - 1,
        len(mus),
        len(dfs),
    )
    ts, plo, phi, nlo, nhi = ts[: K + 1], plo[:K], phi[:K], nlo[: K + 1], nhi[: K + 1]
    rad, radn, xap, mus, dfs = rad[:K], radn[: K + 1], xap[: K + 1], mus[:K], dfs[:K]
    last_endbox = Interval(nlo[-1], nhi[-1])  # node 0 is the initial box
    if status is None:
        outcome = EncOutcome.REACHED_END if t >= t_end else EncOutcome.FAILED
        status = "reached t_end" if t >= t_end else f"failed: {fail_reason or 'unknown'}"
    return Enclosure(
        t=np.array(ts),
        piece_lo=np.array(plo).reshape(K, n),
        piece_hi=np.array(phi).reshape(K, n),
        node_lo=np.array(nlo).reshape(K + 1, n),
        node_hi=np.array(nhi).reshape(K + 1, n),
        end_lo=last_endbox.lo.copy(),
        end_hi=last_endbox.hi.copy(),
        radius=np.array(rad),
        radius_nodes=np.array(radn),
        x_approx=np.array(xap).reshape(K + 1, n),
        mu=np.array(mus),
        defect=np.array(dfs),
        status=status,
        outcome=outcome if outcome is not None else EncOutcome.FAILED,
        t_reached=float(ts[-1]),
        elapsed=time.perf_counter() - t_start_clock,
        order=order,
        system=S,
        work=work,
    )
