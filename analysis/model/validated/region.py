"""Coupled cascade loop, certified region and per-edge envelopes (MATH.md steps 3 and 5).

Paper: Tang, Cunha, Hamel, Silvestre (bearing leader-follower formation control in 3-D).
The paper proves exponential stability of each edge error x~_ij (Theorem 2 "thm:fullstate",
via Lemmas 1-2 and appendix Theorem 3 "thm:ES"), with cascade rates as in the appendix
Proposition ("prop:rate"), all under Assumption 3 (no collision, bearings well defined).  Here
the existential statements are replaced by explicit, machine-checked constants, for the
rotating-frame error coordinates z_i = (y_i, u_i) of MATH.md.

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
(b) Comparison.  While every bearing is inside its cap, the verified cap LMI gives
        d/dt V_i <= -2 lambda_i V_i + 2 beta_i sum_j ||c_ij||_{P_i}
    hence D+ beta_i <= -lambda_i beta_i + sum_j L_ij beta_j (also at beta_i = 0), and by the
    scalar comparison lemma, inductively along the topological order (L_ij >= 0),
        beta_i(t0 + tau) <= w_i(tau),  w_i = b_i e^{-lambda_i tau} + sum_j L_ij (e^{-lambda_i .} * w_j)(tau).
    w_i is computed EXACTLY as a finite sum  sum_k c_k tau^{n_k} e^{-mu_k tau}  with rational
    c_k, mu_k (class ExpPoly; ties lambda_i = mu are handled by the exact tau^{n+1}/(n+1) rule).
    To keep the exact formula well conditioned, lambda_i is lowered (never raised: a smaller
    lambda keeps both verified LMIs valid, re-verified) so that each parent rate mu either equals
    lambda_i or differs from it by >= sep*lambda_i.
(c) Region test.  |y_i| <= gy_i beta_i, gy_i = sqrt_up(nu), nu P_i - diag(I, 0) > 0 verified
    (this is at least as tight as 1/sqrt(lambda_min(P_i))).  For every edge (i, j) we bound
    rigorously  S_ij >= sup_{tau >= 0} (gy_i w_i(tau) + gy_j w_j(tau))  (arb interval
    branch-and-bound on [0, A] plus a positive-term tail bound on [A, inf)) and require
        S_ij < s |d_ij| sin_cap_ij     (strict; |d_ij| bounded below by a rational sqrt).
    FIRST-EXIT-TIME ARGUMENT (prose, not machine-checked): let T* = sup{T >= t0: on [t0, T] the
    solution exists and every |y_j - y_i| <= s|d_ij| sin_cap_ij}.  At t0 the bound holds with
    strict inequality.  On [t0, T*) every bearing q_ij is within angle theta_ij of d_ij
    (|q - s d| <= s|d| sin theta  =>  angle <= theta), so the cap LMI and (b) apply and
    |y_j - y_i| <= |y_i| + |y_j| <= gy_i w_i + gy_j w_j <= S_ij < s|d_ij| sin_cap_ij.  If T* were
    finite, by continuity this strict bound holds at T* and on a neighbourhood after it (and
    the solution extends since F is smooth where all q_ij != 0 and z stays bounded),
    contradicting maximality.  Hence T* = inf: the bounds hold for all t >= t0, and every distance
    |q_ij(t)| >= s|d_ij| - S_ij > 0 (Assumption 3 holds for t >= t0).
(d) Edge envelopes.  ||x~_ij(t0+tau)|| = ||z_j - z_i|| <= gz_i w_i(tau) + gz_j w_j(tau),
    gz = sqrt_up(nu), nu P - I > 0 verified (|z| <= ||z||_P / sqrt(lambda_min P)).
(e) combine(): pieces on [0, t0] from the validated enclosure plus (d) give
    ||x~_ij(t)|| <= C_ij e^{-r_ij t} for all t >= 0 and certified times to frac*||x~_ij(0)||.

All exponentials/square roots are bounded by arb balls (python-flint) or exact integer square
roots, i.e. rounded in the safe direction.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field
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
    sqrt_down,
    sqrt_up,
    to_arb,
)

LEADER = 0

# Steps of the certificate with their evidence kind (for bearcert's report).
EVIDENCE_STEPS = (
    {
        "step": "1 local certificate P_i > 0, B_i^T P_i + P_i B_i + 2 lambda_i P_i <= -q0 I",
        "paper": "Lemma 1/2, Theorem 2 (thm:fullstate), appendix Theorem 3 (thm:ES)",
        "evidence": "exact rational (rational K) / validated numerics (arb) (irrational K)",
    },
    {
        "step": "2 cap: LMI holds for every bearing within theta_ij of d_ij (Young/Petersen bound)",
        "paper": "Assumption 3 (bearings well defined); linearisation of eq. (ui)",
        "evidence": "exact rational / validated numerics (arb); the identities "
        "||pi(g)-pi(d)|| = sin(angle) and the Young inequality are prose (standard)",
    },
    {
        "step": "3a coupling constants L_ij, output gains gy_i, gz_i",
        "paper": "Theorem 2 proof (bounded B_km), appendix Proposition (prop:rate)",
        "evidence": "exact rational (PD tests) + exact integer square-root upper bounds",
    },
    {
        "step": "3b cascade comparison beta_i <= w_i (sum of tau^n e^{-mu tau}, exact rationals)",
        "paper": "appendix Proposition (prop:rate), Khalil Thm 4.9-type argument",
        "evidence": "exact rational formula; comparison lemma is prose (standard)",
    },
    {
        "step": "3c region test sup(gy_i w_i + gy_j w_j) < s |d_ij| sin_cap_ij",
        "paper": "Assumption 3 (no collision) made a theorem for t >= t0",
        "evidence": "validated numerics (arb interval branch-and-bound)",
    },
    {
        "step": "3c first-exit-time argument (bounds valid for all t >= t0, distances > 0)",
        "paper": "Assumption 3",
        "evidence": "argument in prose (region.py module docstring)",
    },
    {
        "step": "5 envelopes C_ij e^{-r_ij t} for all t >= 0 and times to 1% / 0.1%",
        "paper": "Theorem 2 (ES of x~_ij), Theorem 3 bound form",
        "evidence": "validated numerics (arb) over rigorous enclosure pieces + (3d)",
    },
)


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

    def conv(self, lam) -> ExpPoly:
        """Exact  g(tau) = int_0^tau exp(-lam (tau - s)) f(s) ds."""
        lam = F(lam)
        out = {}

        def add(n, mu, c):
            out[(n, mu)] = out.get((n, mu), Fraction(0)) + c

        for (n, mu), c in self.terms.items():
            d = mu - lam
            if d == 0:
                add(n + 1, lam, c / (n + 1))
            else:
                nf = math.factorial(n)
                add(0, lam, c * nf / d ** (n + 1))
                for k in range(n + 1):
                    add(k, mu, -c * Fraction(nf, math.factorial(k)) / d ** (n + 1 - k))
        return ExpPoly(out)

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
                return None  # unbounded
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
        heap = []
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
    kp[i], kd[i]; d[(i, j)] = p*_j(0) - p*_i(0); s, omega, axis common (MATH.md)."""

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


def choose_lambdas(form: Formation, beta_shape_fn, fracs=(0.5, 0.6, 0.7, 0.8, 0.9, 0.95), **kw):
    """Try a common fraction of the exact rate for all followers (candidates fracs) and return
    a list of (frac, certs, region) ordered as tried.  beta_shape_fn(region) -> dict of beta
    (the caller's notion of the state to be covered); entries where region.inside() holds are
    usable.  This only orders candidates; every returned region is rigorous on its own."""
    out = []
    for fr in fracs:
        certs = certify_formation(form, {i: fr for i in form.followers}, **kw)
        reg = CascadeRegion(form, certs)
        out.append((fr, certs, reg, reg.inside(beta_shape_fn(reg))))
    return out


def lambda_candidates_for(cert: LocalCertificate, fracs=(0.5, 0.6, 0.7, 0.8, 0.9, 0.95)):
    from .lyapunov import lambda_candidates

    return lambda_candidates(cert.exact_rate_float, fracs)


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


@dataclass
class RegionVerdict:
    ok: bool
    reason: str
    sup_bounds: dict = field(default_factory=dict)  # edge -> S_ij (rational upper bound)
    margins: dict = field(default_factory=dict)  # edge -> s|d| sin cap (rational lower bd)
    min_distance: dict = field(default_factory=dict)  # edge -> rational lower bound of |q_ij|

    def __bool__(self):
        return self.ok


def _snap_rate(lam: Fraction, parent_rates, sep: Fraction) -> Fraction:
    def good(x):
        return all(mu == x or abs(mu - x) >= sep * x for mu in parent_rates)

    cands = sorted({lam} | {mu for mu in parent_rates if 0 < mu <= lam}, reverse=True)
    for x in cands:
        if good(x):
            return x
    x = lam
    for _ in range(200):
        x = x * (1 - sep / 2)
        if good(x):
            return x
    raise RuntimeError("rate snapping failed")


class CascadeRegion:
    """Certified region and post-t0 bounds for a whole formation (MATH.md steps 3, 5).

    region = CascadeRegion(formation, certs)        # certs: dict follower -> LocalCertificate
    region.inside(beta_t0) -> RegionVerdict (bool-able, .reason)
    region.comparison(beta_t0) -> {i: ExpPoly w_i(tau)},  beta_i(t0 + tau) <= w_i(tau)
    region.edge_post_bounds(beta_t0) -> {(i,j): ExpPoly},  ||x~_ij(t0+tau)|| <= f_ij(tau)
    region.follower_single_exp(beta_t0) -> {i: (C_i, r_i)},  beta_i(t0+tau) <= C_i e^{-r_i tau}
    region.max_scale(beta_shape) -> largest (rational, strict) alpha with inside(alpha*shape).
    Attributes: lam (effective rates), L (coupling constants), gy, gz (output gains).
    """

    def __init__(self, form: Formation, certs: dict, *, sep=Fraction(1, 10)):
        self.form = form
        self.sep = F(sep)
        self.certs = {}
        self.lam = {}
        self.rates = {}
        self.L = {}
        self.gy = {}
        self.gz = {}
        self.margin = {}
        fol = set(form.followers)
        for i in form.followers:
            c = certs[i]
            self._check_cert(i, c)
            for j in form.parents[i]:
                if j != LEADER and j not in self.certs:
                    raise ValueError("followers not in topological order")
            prates = set()
            for j in form.parents[i]:
                if j in fol:
                    prates |= self.rates[j]
            lam = _snap_rate(c.lambda_, prates, self.sep)
            if lam != c.lambda_:
                c = c.with_lambda(lam)  # re-verified exactly
            self.certs[i] = c
            self.lam[i] = lam
            self.rates[i] = prates | {lam}
            self.gy[i] = output_gain(c.P, "y")
            self.gz[i] = output_gain(c.P, "z")
            for k, j in enumerate(form.parents[i]):
                dd = sum(x * x for x in form.d[(i, j)])
                self.margin[(i, j)] = form.s * sqrt_down(dd) * c.sin_caps[k]
                if j in fol:
                    self.L[(i, j)] = coupling_constant(c, self.certs[j])

    def _check_cert(self, i, c: LocalCertificate):
        f = self.form
        ds = tuple(tuple(F(x) for x in f.d[(i, j)]) for j in f.parents[i])
        if (
            c.kp != f.kp[i]
            or c.kd != f.kd[i]
            or tuple(c.ds) != ds
            or c.omega != f.omega
            or tuple(c.axis) != tuple(f.axis)
        ):
            raise ValueError(f"certificate of follower {i} does not match the formation data")
        if not c.reverify():
            raise ValueError(f"certificate of follower {i} fails re-verification")

    def evidence(self):
        return {i: c.evidence for i, c in self.certs.items()}

    # ---- (b) comparison ----------------------------------------------------------------------
    def comparison(self, beta_t0: dict) -> dict:
        w = {}
        for i in self.form.followers:
            b = F(beta_t0[i])
            if b < 0:
                raise ValueError("beta must be >= 0")
            wi = ExpPoly.exp(b, self.lam[i])
            for j in self.form.parents[i]:
                if j == LEADER:
                    continue
                wi = wi + w[j].conv(self.lam[i]).scale(self.L[(i, j)])
            w[i] = wi
        return w

    def _edge_combo(self, w, gains, i, j):
        f = w[i].scale(gains[i])
        if j != LEADER:
            f = f + w[j].scale(gains[j])
        return f

    # ---- (c) region test ---------------------------------------------------------------------
    def inside(self, beta_t0: dict) -> RegionVerdict:
        """True iff the certified bounds started from beta_t0 keep every edge strictly inside
        its cap for all t >= t0 (module docstring (c); first-exit-time argument in prose)."""
        w = self.comparison(beta_t0)
        sups, mins = {}, {}
        bad = []
        for i, j in self.form.edges():
            h = self._edge_combo(w, self.gy, i, j)
            S = h.sup_upper(0)
            sups[(i, j)] = S
            mg = self.margin[(i, j)]
            dd = sum(x * x for x in self.form.d[(i, j)])
            mins[(i, j)] = self.form.s * sqrt_down(dd) - S
            if not mg > S:
                bad.append(
                    f"edge {(i, j)}: sup |y_j - y_i| bound {float(S):.4g} >= cap margin "
                    f"{float(mg):.4g}"
                )
        ok = not bad
        reason = (
            (
                "all edges stay strictly inside their caps for all t >= t0 "
                "(first-exit-time argument); distances bounded away from 0"
            )
            if ok
            else "; ".join(bad)
        )
        return RegionVerdict(ok, reason, sups, dict(self.margin), mins)

    def max_scale(self, beta_shape: dict) -> Fraction:
        """Largest alpha (rational, rounded down) such that inside(alpha * beta_shape) holds
        strictly; uses linearity of w in beta.  The returned alpha is re-checked."""
        w = self.comparison(beta_shape)
        alpha = None
        for i, j in self.form.edges():
            S = self._edge_combo(w, self.gy, i, j).sup_upper(0)
            if S > 0:
                a = self.margin[(i, j)] / S
                alpha = a if alpha is None else min(alpha, a)
        if alpha is None:
            return Fraction(10**12)
        alpha = Fraction(math.floor(alpha * Fraction(999, 1000) * 10**9), 10**9)
        if not self.inside({k: alpha * F(v) for k, v in beta_shape.items()}):
            alpha = alpha * Fraction(9, 10)
        return alpha

    # ---- (d) edge envelopes ------------------------------------------------------------------
    def edge_post_bounds(self, beta_t0: dict) -> dict:
        w = self.comparison(beta_t0)
        return {(i, j): self._edge_combo(w, self.gz, i, j) for (i, j) in self.form.edges()}

    def follower_single_exp(self, beta_t0: dict, backoff=Fraction(1, 20)) -> dict:
        w = self.comparison(beta_t0)
        return {i: single_exponential(w[i], backoff=backoff) for i in self.form.followers}

    def edge_single_exp(self, beta_t0: dict, backoff=Fraction(1, 20)) -> dict:
        return {
            e: single_exponential(f, backoff=backoff)
            for e, f in self.edge_post_bounds(beta_t0).items()
        }


def beta_upper(P, z) -> Fraction:
    """Rigorous upper bound of sqrt(z^T P z) for exact (Fraction) z and rational P."""
    z = [F(x) for x in z]
    v = sum(z[a] * F(P[a][b]) * z[b] for a in range(6) for b in range(6))
    return sqrt_up(v)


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
    post: edge -> ExpPoly f_e with ||x~_e(t0 + tau)|| <= f_e(tau) (CascadeRegion.edge_post_bounds)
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
        T = {}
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
