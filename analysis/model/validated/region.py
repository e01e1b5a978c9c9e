"""Formation data, coupling constants, output gains, exact exponential polynomials and the
per-edge envelopes of the validated route (docs/validated note, sections 3 and 7).

Paper: Tang, Cunha, Hamel, Silvestre (bearing leader-follower formation control in 3-D).
The paper proves exponential stability of each edge error x~_ij (Theorem 2 "thm:fullstate",
via Lemmas 1-2 and appendix Theorem 3 "thm:ES"), with cascade rates as in the appendix
Proposition ("prop:rate"), all under Assumption 3 (no collision, bearings well defined).  Here
the existential statements are replaced by explicit, machine-checked constants, for the
rotating-frame error coordinates z_i = (y_i, u_i) of the docs/validated note, section 1.

Notation.  beta_i = ||z_i||_{P_i} = sqrt(z_i^T P_i z_i), with (P_i, lambda_i) of a verified
LocalCertificate (vpkg.lyapunov).  Leader: z_0 = 0.  For follower i,
    z_i' = M_i(G) z_i + sum_{j in N_i, j follower} c_ij,   c_ij = [0; kp_i pi(q_ij) y_j + kd_i u_j],
M_i(G) = B_i with pi(q_ij/|q_ij|) in place of pi(d_ij/|d_ij|)   (exact: F(Z) = M(G) Z).

(a) Coupling constants (exact rational arithmetic + rational square-root upper bounds).
    ||c_ij||_{P_i}^2 <= mu_i |w|^2,  w = kp_i pi y_j + kd_i u_j,  mu_i >= lambda_max(P_i[3:,3:])
    (verified: mu_i I - P_uu > 0).  |w| <= kp|y_j| + kd|u_j| (||pi|| <= 1)
    <= sqrt(kp^2/a + kd^2) sqrt(a|y_j|^2 + |u_j|^2)   (Cauchy-Schwarz, any a > 0)
    <= sqrt(kp^2/a + kd^2) sqrt(nu_j(a)) beta_j,  with nu_j(a) P_j - diag(aI, I) > 0 verified.
    L_ij := sqrt_up(mu_i (kp^2/a + kd^2) nu_j(a)),  a chosen in floats to make L_ij small.
(b) Comparison.  While every bearing of follower i is inside its cap, the verified cap LMI gives
        d/dt V_i <= -2 lambda_i V_i + 2 beta_i sum_j ||c_ij||_{P_i}
    (Cauchy-Schwarz in the P_i inner product), hence D+ beta_i <= -lambda_i beta_i + sum_j L_ij
    beta_j (also at beta_i = 0).  How this is integrated along the topological order, the
    region's invariance and the entry test are in :mod:`.compose` (one single exponential per
    follower, claims compositional.*).
(c) Output gains.  |y_i| <= gy_i beta_i, gy_i = sqrt_up(nu), nu P_i - diag(I, 0) > 0 verified
    (at least as tight as 1/sqrt(lambda_min(P_i))); the cap test is s|d_ij| sin_cap_ij >
    gy_i sup beta_i + gy_j sup beta_j (compose.try_enter).
(d) Edge envelopes.  ||x~_ij(t0+tau)|| = ||z_j - z_i|| <= gz_i beta_i + gz_j beta_j,
    gz = sqrt_up(nu), nu P - I > 0 verified (|z| <= ||z||_P / sqrt(lambda_min P)).
(e) combine(): pieces on [0, t0] from the validated enclosure plus (d) give
    ||x~_ij(t)|| <= C_ij e^{-r_ij t} for all t >= 0 and certified times to frac*||x~_ij(0)||.

All exponentials/square roots are bounded by arb balls (python-flint) or exact integer square
roots, i.e. rounded in the safe direction.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from .lyapunov import (
    F,
    LocalCertificate,
    _prec,
    arb_lower,
    arb_upper,
    gen_eig_upper,
    lmax_upper,
    mfloat,
    round_up_short,
    sqrt_down,  # noqa: F401 - re-exported (route._build)
    sqrt_up,
    to_arb,
)

LEADER = 0

# ----------------------------------------------------------------------------------------------
# exact exponential polynomials  f(tau) = sum c tau^n e^{-mu tau}
# ----------------------------------------------------------------------------------------------


def _exp_up(x) -> Fraction:
    x = F(x)
    if x < -4000:
        x = Fraction(-4000)  # exp is increasing: still an upper bound
    with _prec(128):
        return arb_upper(to_arb(x).exp())


def _exp_down(x) -> Fraction:
    with _prec(128):
        return arb_lower(to_arb(x).exp())


_BIG = 4000  # e^{-x} for x > _BIG is enclosed by [0, e^{-_BIG}] (avoids huge arb exponents)


def _expneg(x):
    """Ball containing exp(-x) for an arb ball x (x >= 0 assumed where it is large)."""
    if x > _BIG:
        return to_arb(0).union(to_arb(-_BIG).exp())
    return (-x).exp()


class ExpPoly:
    """f(tau) = sum_k c_k tau^{n_k} exp(-mu_k tau), exact rational c_k, mu_k, integer n_k >= 0."""

    __slots__ = ("terms",)

    def __init__(self, terms=None):
        t = {}
        for (n, mu), c in (terms or {}).items():
            c = F(c)
            if c != 0:
                key = (int(n), F(mu))
                t[key] = t.get(key, Fraction(0)) + c
                if t[key] == 0:
                    del t[key]
        self.terms = t

    @staticmethod
    def exp(c, mu) -> ExpPoly:
        return ExpPoly({(0, F(mu)): F(c)})

    def __add__(self, o):
        t = dict(self.terms)
        for k, c in o.terms.items():
            t[k] = t.get(k, Fraction(0)) + c
        return ExpPoly(t)

    def scale(self, a) -> ExpPoly:
        a = F(a)
        return ExpPoly({k: a * c for k, c in self.terms.items()})

    def __repr__(self):
        return (
            " + ".join(
                f"{float(c):.6g}*t^{n}*exp(-{float(mu):.6g}t)"
                for (n, mu), c in sorted(self.terms.items())
            )
            or "0"
        )

    def rates(self):
        return {mu for (n, mu) in self.terms}

    def shift_rate(self, r) -> ExpPoly:
        """f(tau) * exp(r tau)."""
        r = F(r)
        return ExpPoly({(n, mu - r): c for (n, mu), c in self.terms.items()})

    # ---- rigorous evaluation ---------------------------------------------------------------
    @staticmethod
    def _g_range(n, mu, a, b):
        """(lo, hi) arb enclosures of min/max over s in [a, b] (a >= 0) of s^n e^{-mu s}."""

        def g(s):
            s = to_arb(s)
            return (s**n if n else to_arb(1)) * _expneg(to_arb(mu) * s)

        ga, gb = g(a), g(b)
        if mu <= 0 or n == 0:
            inc = (mu < 0) or (mu == 0 and n > 0)
            if mu == 0 and n == 0:
                return ga, ga
            return (ga, gb) if inc else (gb, ga)
        p = Fraction(n) / mu
        if b <= p:
            return ga, gb
        if a >= p:
            return gb, ga
        lo = to_arb(min(arb_lower(ga), arb_lower(gb)))
        return lo, g(p)

    def upper_on(self, a, b) -> Fraction:
        """Rational upper bound of max_{[a, b]} f (0 <= a <= b), per-term monotone ranges."""
        a, b = F(a), F(b)
        with _prec(128):
            tot = to_arb(0)
            for (n, mu), c in self.terms.items():
                lo, hi = self._g_range(n, mu, a, b)
                tot = tot + (to_arb(c) * hi if c > 0 else to_arb(c) * lo)
            return arb_upper(tot)

    def value_lower(self, t) -> Fraction:
        t = F(t)
        with _prec(128):
            tot = to_arb(0)
            tt = to_arb(t)
            for (n, mu), c in self.terms.items():
                tot = tot + to_arb(c) * (tt**n if n else to_arb(1)) * _expneg(to_arb(mu) * tt)
            return arb_lower(tot)

    def value_float(self, t: float) -> float:
        return float(
            sum(float(c) * t**n * math.exp(-float(mu) * t) for (n, mu), c in self.terms.items())
        )

    def tail_upper(self, A) -> Fraction:
        """Upper bound of sup_{s >= A} f(s) from the positive terms only (A >= 0)."""
        A = F(A)
        tot = Fraction(0)
        for (n, mu), c in self.terms.items():
            if c <= 0:
                continue
            if mu < 0 or (mu == 0 and n > 0):
                return None  # type: ignore[return-value]  # unbounded: callers test for None
            if mu == 0:
                tot += c
            elif n == 0:
                tot += c * _exp_up(-mu * A)
            else:
                p = Fraction(n) / mu
                s = max(A, p)
                with _prec(128):
                    v = to_arb(c) * to_arb(s) ** n * _expneg(to_arb(mu) * to_arb(s))
                tot += arb_upper(v)
        return tot

    def _horizon(self, start=Fraction(0)):
        A = F(start)
        for n, mu in self.terms:
            if mu > 0:
                A = max(A, Fraction(n) / mu + 1 / mu)
        return max(A, Fraction(1))

    def sup_upper(self, start=0, rtol=Fraction(1, 2000), max_iter=20000) -> Fraction:
        """Rigorous upper bound of sup_{tau >= start} f(tau): arb branch-and-bound on
        [start, A] (per-term monotone range enclosures) plus the positive-term tail bound on
        [A, inf)."""
        start = F(start)
        if not self.terms:
            return Fraction(0)
        A = self._horizon(start)
        xs = [start + (A - start) * Fraction(k, 64) for k in range(65)]
        lb = max(Fraction(0), max(self.value_lower(x) for x in xs))
        c0 = sum((c for (n, mu), c in self.terms.items() if mu == 0 and c > 0), Fraction(0))
        for _ in range(60):
            tl = self.tail_upper(A)
            if tl is None:
                raise ValueError("unbounded exponential polynomial")
            if tl <= lb * rtol or tl == 0 or tl - c0 <= (c0 + lb) * rtol:
                break
            A = 2 * A
        tail = self.tail_upper(A)
        grid = [start + (A - start) * Fraction(k, 128) for k in range(129)]
        heap: list[tuple] = []
        cnt = 0
        for a, b in zip(grid[:-1], grid[1:]):
            u = self.upper_on(a, b)
            heapq.heappush(heap, (-float(u), cnt, a, b, u))
            cnt += 1
        it = 0
        while it < max_iter:
            _, _, a, b, u = heap[0]
            if u <= max(lb, tail) * (1 + rtol) or b - a < Fraction(1, 10**9):
                break
            heapq.heappop(heap)
            m = (a + b) / 2
            lb = max(lb, self.value_lower(m))
            for x, y in ((a, m), (m, b)):
                uu = self.upper_on(x, y)
                heapq.heappush(heap, (-float(uu), cnt, x, y, uu))
                cnt += 1
            it += 1
        res = max([tail] + [h[4] for h in heap])  # exact max over all remaining pieces
        return round_up_short(res, 10**15)

    def first_time_below(self, target, start=0, tol=Fraction(1, 100), max_iter=200000) -> Fraction:
        """A time T >= start (rational) such that f(tau) <= target for ALL tau >= T, certified;
        T is within tol of the earliest such time of this bound (resolution of the search)."""
        target, start = F(target), F(start)
        if not self.terms:
            return start
        if target <= 0:
            raise ValueError("target must be > 0")
        A = self._horizon(start)
        for _ in range(400):
            tl = self.tail_upper(A)
            if tl is None:
                raise ValueError("unbounded")
            if tl <= target:
                break
            A = 2 * A
        else:
            raise RuntimeError("no horizon")
        n0 = 256
        grid = [start + (A - start) * Fraction(k, n0) for k in range(n0 + 1)]
        stack = list(zip(grid[:-1], grid[1:]))  # rightmost interval at the end
        it = 0
        while stack:
            a, b = stack.pop()
            if self.upper_on(a, b) <= target:
                continue
            it += 1
            if b - a <= tol or self.value_lower(b) > target or it > max_iter:
                return b
            m = (a + b) / 2
            stack.append((a, m))
            stack.append((m, b))
        return start


def single_exponential(f: ExpPoly, r=None, backoff=Fraction(1, 20)):
    """(C, r) with f(tau) <= C exp(-r tau) for all tau >= 0 (C rigorous upper bound).
    Default r: the slowest rate of f, lowered by the factor (1 - backoff) if a polynomial factor
    sits at that rate."""
    if not f.terms:
        return Fraction(0), Fraction(0)
    if r is None:
        mus = [mu for (n, mu), c in f.terms.items()]
        rmin = min(mus)
        poly = any(n > 0 and mu == rmin for (n, mu) in f.terms)
        r = rmin * (1 - backoff) if poly else rmin
    r = F(r)
    C = f.shift_rate(r).sup_upper(0)
    return C, r


# ----------------------------------------------------------------------------------------------
# formation data
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Formation:
    """followers: ids in topological order; parents[i]: tuple of neighbour ids (LEADER = 0);
    kp[i], kd[i]; d[(i, j)] = p*_j(0) - p*_i(0); s, omega, axis common (docs/validated note)."""

    followers: tuple
    parents: dict
    kp: dict
    kd: dict
    d: dict
    s: Fraction
    omega: Fraction
    axis: tuple

    @staticmethod
    def from_positions(
        desired: dict, parents: dict, kp, kd, s, omega, axis, followers=None
    ) -> Formation:
        followers = tuple(followers if followers is not None else [i for i in parents])
        kpd = kp if isinstance(kp, dict) else {i: kp for i in followers}
        kdd = kd if isinstance(kd, dict) else {i: kd for i in followers}
        d = {}
        for i in followers:
            for j in parents[i]:
                d[(i, j)] = tuple(F(desired[j][k]) - F(desired[i][k]) for k in range(3))
        return Formation(
            followers,
            {i: tuple(parents[i]) for i in followers},
            {i: F(kpd[i]) for i in followers},
            {i: F(kdd[i]) for i in followers},
            d,
            F(s),
            F(omega),
            tuple(F(x) for x in axis),
        )

    def edges(self):
        return [(i, j) for i in self.followers for j in self.parents[i]]

    def follower_data(self, i):
        """Arguments for lyapunov.certify_local."""
        return dict(
            kp=self.kp[i],
            kd=self.kd[i],
            ds=[self.d[(i, j)] for j in self.parents[i]],
            s=self.s,
            omega=self.omega,
            axis=self.axis,
        )


def certify_formation(form: Formation, lam_fracs=None, **kw) -> dict:
    """Certificates for all followers; lam_fracs: dict i -> fraction of the exact rate."""
    from .lyapunov import certify_local

    lam_fracs = lam_fracs or {}
    return {
        i: certify_local(**form.follower_data(i), lam_frac=lam_fracs.get(i, 0.5), **kw)
        for i in form.followers
    }


# ----------------------------------------------------------------------------------------------
# the region
# ----------------------------------------------------------------------------------------------


def _diag_block(a, b):
    return [[(a if k < 3 else b) if k == l else Fraction(0) for l in range(6)] for k in range(6)]


def output_gain(P, which: str) -> Fraction:
    """g with |y| <= g ||z||_P (which='y') or |z| <= g ||z||_P (which='z'); exact PD checks."""
    D = _diag_block(Fraction(1), Fraction(0) if which == "y" else Fraction(1))
    nu = gen_eig_upper(D, [list(r) for r in P])
    return sqrt_up(nu)


def coupling_constant(cert_i: LocalCertificate, cert_j: LocalCertificate) -> Fraction:
    """Rigorous L_ij >= sup ||[0; kp_i pi y_j + kd_i u_j]||_{P_i} / ||z_j||_{P_j} over all
    orthogonal projectors pi (||pi|| <= 1).  See module docstring (a)."""
    import scipy.linalg as sla

    kp, kd = cert_i.kp, cert_i.kd
    Pi = [list(r) for r in cert_i.P]
    Pj = [list(r) for r in cert_j.P]
    Puu = [r[3:6] for r in Pi[3:6]]
    mu = lmax_upper(Puu)
    Pjf = mfloat(Pj)

    def obj(la):
        a = math.exp(la)
        nu = float(np.max(sla.eigh(np.diag([a, a, a, 1, 1, 1]), Pjf, eigvals_only=True)))
        return (float(kp) ** 2 / a + float(kd) ** 2) * nu

    xs = np.linspace(-12, 12, 241)
    k = int(np.argmin([obj(x) for x in xs]))
    a = Fraction(math.exp(xs[k])).limit_denominator(10**6)
    if a <= 0:
        a = Fraction(1)
    nu = gen_eig_upper(_diag_block(a, Fraction(1)), Pj)
    return sqrt_up(mu * (kp * kp / a + kd * kd) * nu)


# ----------------------------------------------------------------------------------------------
# (e) combine transient pieces and post-t0 bounds
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class EdgeEnvelope:
    edge: tuple
    C: Fraction  # ||x~(t)|| <= C exp(-r t) for all t >= 0
    r: Fraction
    T: dict  # frac -> certified time (for all t >= T: bound <= frac*||x~(0)||)
    x0_norm: Fraction

    def as_floats(self):
        return dict(
            edge=self.edge,
            C=float(self.C),
            r=float(self.r),
            T={k: float(v) for k, v in self.T.items()},
        )


def combine(
    t_pieces,
    piece_bounds,
    edges,
    post: dict,
    t0,
    x0_norms: dict,
    fracs=(Fraction(1, 100), Fraction(1, 1000)),
    rates: dict | None = None,
    backoff=Fraction(1, 20),
    tol=Fraction(1, 100),
) -> dict:
    """Per edge one envelope valid for all t >= 0.

    t_pieces: K+1 increasing endpoints 0 = t_0 < ... < t_K = t0 (floats converted exactly)
    piece_bounds: K x E array, piece_bounds[k][e] >= max_{t in [t_k, t_{k+1}]} ||x~_e(t)||
        (rigorous, e.g. Enclosure.edge_error_bounds()); columns ordered as `edges`.
    post: edge -> ExpPoly f_e with ||x~_e(t0 + tau)|| <= f_e(tau) (compose.edge_post)
    x0_norms: edge -> LOWER bound of ||x~_e(0)|| (the 1%/0.1% targets are frac * this).
    rates: optional edge -> r_e (default: slowest rate of f_e, see single_exponential).
    Returns edge -> EdgeEnvelope(C, r, T) with
        C = max( max_k bound_k e^{r t_{k+1}},  C_post e^{r t0} )   (rounded up),
        T[frac] = certified time from the tighter piecewise bound.
    """
    ts = [F(t) for t in t_pieces]
    t0 = F(t0)
    K = len(ts) - 1
    if ts[0] != 0 or any(b <= a for a, b in zip(ts[:-1], ts[1:])) or ts[-1] != t0:
        raise ValueError("t_pieces must increase from 0 to t0")
    pb = [[F(x) for x in row] for row in piece_bounds] if K > 0 else []
    if len(pb) != K:
        raise ValueError("piece_bounds must have one row per piece")
    out = {}
    for e_idx, e in enumerate(edges):
        f = post[e]
        r = None if rates is None else rates.get(e)
        Cpost, r = single_exponential(f, r, backoff)
        C = Cpost * _exp_up(r * t0)
        for k in range(K):
            C = max(C, pb[k][e_idx] * _exp_up(r * ts[k + 1]))
        C = round_up_short(C, 10**12)
        x0 = F(x0_norms[e])
        T: dict[Fraction, Fraction | None] = {}
        for fr in fracs:
            target = F(fr) * x0
            if target <= 0:
                T[fr] = None
                continue
            Tpost = f.first_time_below(target, 0, tol)
            if Tpost > 0:
                T[fr] = t0 + Tpost
            else:
                last_bad = None
                for k in range(K):
                    if pb[k][e_idx] > target:
                        last_bad = k
                T[fr] = Fraction(0) if last_bad is None else ts[last_bad + 1]
        out[e] = EdgeEnvelope(e, C, r, T, x0)
    return out
