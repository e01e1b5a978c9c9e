"""Compositional validated certificate: one single-exponential envelope per follower, built along
the topological order, at a cost that depends on the follower's in-degree only (issue #24).

The mathematics is in the docs/validated note (sections 4 and 5); the claims are
``compositional.comparison``, ``compositional.peak`` and ``compositional.invariance`` in
proofs_check's claims module ``compositional``.  Notation as in :mod:`.region`: beta_i = ||z_i||_{P_i},
(P_i, lambda_i) a verified local certificate, L_ij the coupling constants (region.py (a)), gy_i,
gz_i the output gains (region.py (c), (d)), margin_ij = s |d_ij| sin(cap_ij) (rational lower bound).

Induction along the topological order.  Every parent j of follower i has entered at t_j <= t_i with
    beta_j(t) <= C_j e^{-r_j t}  for all t >= t_j           (its envelope; leader: beta = 0).
Entry test of follower i at t_i (a piece end of the validated enclosure), b_i >= beta_i(t_i):
  * rate:  r_i = lambda_i if i has no follower parent, else r_i = min(min_j r_j, lambda_i (1 - eps))
    (so 0 < r_i < lambda_i and r_i <= r_j; the loss eps is relative to i's own lambda and does not
    compound: once min_j r_j < lambda_i (1 - eps) no loss at all);
  * c_j = C_j e^{-r_j t_i} >= beta_j(t_i + tau) e^{r_j tau};  K = sum_j L_ij c_j;
  * while i's bearings are in their caps (region.py (b)),
        D+ beta_i <= -lambda_i beta_i + sum_j L_ij beta_j <= -lambda_i beta_i + K e^{-r_i tau},
    so by the scalar comparison lemma (Khalil, Lemma 3.4) and the closed form of the convolution
    (claim compositional.comparison), for tau = t - t_i >= 0,
        beta_i(t_i + tau) <= w_i(tau) := b_i e^{-lambda_i tau} + K (e^{-r_i tau} - e^{-lambda_i tau}) / (lambda_i - r_i)
                           <= max(b_i, K / (lambda_i - r_i)) e^{-r_i tau}      (a convex combination),
    i.e. C_i = max(b_i, K/(lambda_i - r_i)) e^{r_i t_i}  (rounded up);
  * peak_i >= sup_{tau >= 0} w_i(tau), in closed form (claim compositional.peak): with
    B = K/(lambda_i - r_i), p = r_i/(lambda_i - r_i), x = e^{-(lambda_i - r_i) tau} in (0, 1],
    w_i = x^p (B + (b_i - B) x); its maximum is b_i if b_i >= B or x* >= 1, else x*^p B/(p + 1),
    x* = p B / ((p + 1)(B - b_i));
  * the caps hold for all t >= t_i (claim compositional.invariance, first exit time): for every
    edge (i, j),  S_ij := gy_i peak_i + gy_j min(peak_j, c_j) < margin_ij  (strict, exact).
    Then |q_ij(t)| >= s|d_ij| - S_ij > 0 for all t >= t_i.
Edge bound after entry: ||x~_ij(t_i + tau)|| <= gz_i w_i(tau) + gz_j c_j e^{-r_j tau} (an
:class:`.region.ExpPoly` with three terms; region.combine turns it and the enclosure's pieces on
[0, t_i] into one envelope C e^{-r t} for all t >= 0 and certified times).

Everything here is exact rational arithmetic or arb balls rounded in the safe direction (the
trusted kernel); the choice of eps and of the entry times is heuristic and never affects rigour.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from ...errors import CannotProveError
from . import region as rg
from .lyapunov import F, LocalCertificate, _prec, arb_upper, round_up_short, sqrt_down, to_arb
from .region import LEADER, ExpPoly, Formation

EPS = Fraction(1, 10)  # default relative rate loss of a follower with follower parents
_DEN = 10**15  # denominators of the rounded-up constants


def _exp_up(x: Fraction) -> Fraction:
    """Rational upper bound of e^x (arb)."""
    with _prec(128):
        return arb_upper(to_arb(F(x)).exp())


# ----------------------------------------------------------------------------------------------
# the scalar bounds (claims compositional.comparison and compositional.peak)
# ----------------------------------------------------------------------------------------------


def post_rate(lam: Fraction, parent_rates: list[Fraction], eps: Fraction = EPS) -> Fraction:
    """r_i: lambda_i without follower parents, else min(min_j r_j, lambda_i (1 - eps))."""
    lam, eps = F(lam), F(eps)
    if not parent_rates:
        return lam
    if not 0 < eps < 1:
        raise ValueError("eps must be in (0, 1)")
    return min(min(F(r) for r in parent_rates), lam * (1 - eps))


def envelope_constant(lam: Fraction, r: Fraction, b: Fraction, K: Fraction) -> Fraction:
    """A >= sup_{tau >= 0} e^{r tau} w(tau), w = b e^{-lam tau} + K (e^{-r tau} - e^{-lam tau})/(lam - r)
    (w = b e^{-lam tau} when K = 0 and r = lam): max(b, K/(lam - r)), exact."""
    lam, r, b, K = F(lam), F(r), F(b), F(K)
    if b < 0 or K < 0 or r <= 0:
        raise ValueError("need b, K >= 0 and r > 0")
    if K == 0:
        if r > lam:
            raise ValueError("need r <= lambda")
        return b
    if not r < lam:
        raise ValueError("need r < lambda when K > 0")
    return max(b, K / (lam - r))


def peak_upper(lam: Fraction, r: Fraction, b: Fraction, K: Fraction) -> Fraction:
    """Rational upper bound of sup_{tau >= 0} w(tau) (closed form, module docstring)."""
    lam, r, b, K = F(lam), F(r), F(b), F(K)
    envelope_constant(lam, r, b, K)  # checks the hypotheses
    if K == 0:
        return b
    B = K / (lam - r)
    if b >= B:
        return b
    p = r / (lam - r)
    xs = p * B / ((p + 1) * (B - b))
    if xs >= 1:
        return b  # w is increasing in x on (0, 1]: the maximum is at x = 1 (tau = 0)
    with _prec(192):
        x = to_arb(xs)
        val = x ** to_arb(p) * (to_arb(B) + (to_arb(b) - to_arb(B)) * x)  # = w at its maximiser
        up = arb_upper(val)
    return min(round_up_short(up, _DEN), max(b, B))


def post_bound(lam: Fraction, r: Fraction, b: Fraction, K: Fraction) -> ExpPoly:
    """w(tau) as an exact ExpPoly (module docstring)."""
    lam, r, b, K = F(lam), F(r), F(b), F(K)
    if K == 0:
        return ExpPoly.exp(b, lam)
    B = K / (lam - r)
    return ExpPoly({(0, lam): b - B, (0, r): B})


# ----------------------------------------------------------------------------------------------
# per-follower data and the entry test
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Local:
    """Constants of one follower that do not depend on the state: certificate, output gains,
    coupling constants L[j] (follower parents) and cap margins margin[j] (every parent)."""

    cert: LocalCertificate
    gy: Fraction
    gz: Fraction
    L: dict
    margin: dict
    dist: dict  # j -> rational lower bound of s |d_ij|


def prepare(form: Formation, certs: dict) -> dict:
    """Local data of every follower (exact); certs: follower -> LocalCertificate."""
    out: dict[int, Local] = {}
    fol = set(form.followers)
    for i in form.followers:
        c = certs[i]
        ds = tuple(tuple(F(x) for x in form.d[(i, j)]) for j in form.parents[i])
        if (c.kp, c.kd, tuple(c.ds), c.s, c.omega, tuple(c.axis)) != (
            form.kp[i], form.kd[i], ds, form.s, form.omega, tuple(form.axis)
        ):  # fmt: skip
            raise ValueError(f"certificate of follower {i} does not match the formation data")
        if not c.reverify():
            raise CannotProveError("local certificate", "fails re-verification", i)
        L, margin, dist = {}, {}, {}
        for k, j in enumerate(form.parents[i]):
            if j in fol:
                if j not in out:
                    raise ValueError("followers not in topological order")
                L[j] = rg.coupling_constant(c, out[j].cert)
            dist[j] = form.s * sqrt_down(sum(x * x for x in form.d[(i, j)]))
            margin[j] = dist[j] * c.sin_caps[k]
        out[i] = Local(c, rg.output_gain(c.P, "y"), rg.output_gain(c.P, "z"), L, margin, dist)
    return out


@dataclass(frozen=True)
class Entered:
    """Follower i entered at t (piece end index k): beta_i(t + tau) <= w(tau) for tau >= 0,
    beta_i(t') <= C e^{-r t'} for t' >= t, sup_{t' >= t} beta_i <= peak; per edge (i, j): S[j] >=
    sup |y_j - y_i| < margin (so |q_ij| >= s|d_ij| - S[j]) and c[j] = C_j e^{-r_j t} (parents)."""

    follower: int
    k: int
    t: Fraction
    lam: Fraction
    r: Fraction
    b: Fraction
    K: Fraction
    C: Fraction
    peak: Fraction
    S: dict
    c: dict

    def w(self) -> ExpPoly:
        return post_bound(self.lam, self.r, self.b, self.K)


def try_enter(
    i: int,
    k: int,
    t: Fraction,
    b: Fraction,
    form: Formation,
    loc: dict,
    entered: dict,
    eps: Fraction = EPS,
) -> Entered | str:
    """The entry test of follower i at t (= piece end k) with b >= beta_i(t): an Entered record,
    or the reason (a string) why the caps are not proven invariant from here.  Every parent must
    have entered at a time <= t."""
    t, b = F(t), F(b)
    li = loc[i]
    lam = li.cert.lambda_
    c: dict[int, Fraction] = {}
    rates = []
    K = Fraction(0)
    for j in form.parents[i]:
        if j == LEADER:
            continue
        ej = entered[j]
        if ej.t > t:
            raise ValueError(f"parent {j} of follower {i} entered after t")
        c[j] = round_up_short(ej.C * _exp_up(-ej.r * t), _DEN)
        rates.append(ej.r)
        K += li.L[j] * c[j]
    r = post_rate(lam, rates, eps)
    K = round_up_short(K, _DEN) if K else K
    peak = peak_upper(lam, r, b, K)
    S: dict[int, Fraction] = {}
    bad = []
    for j in form.parents[i]:
        s_ij = li.gy * peak
        if j != LEADER:
            ej = entered[j]
            s_ij += loc[j].gy * min(ej.peak, c[j])
        S[j] = s_ij
        if not s_ij < li.margin[j]:
            bad.append(f"edge ({i}, {j}): sup |y_j - y_i| bound {float(s_ij):.4g} >= cap margin "
                       f"{float(li.margin[j]):.4g}")  # fmt: skip
    if bad:
        return "; ".join(bad)
    C = round_up_short(envelope_constant(lam, r, b, K) * _exp_up(r * t), _DEN)
    return Entered(i, k, t, lam, r, b, K, C, peak, S, c)


def edge_post(e: Entered, j: int, loc: dict, entered: dict) -> ExpPoly:
    """||x~_ij(t_i + tau)|| <= gz_i w_i(tau) + gz_j c_j e^{-r_j tau} (tau >= 0) as an ExpPoly."""
    i = e.follower
    f = e.w().scale(loc[i].gz)
    if j != LEADER:
        f = f + ExpPoly.exp(loc[j].gz * e.c[j], entered[j].r)
    return f


def min_distance(e: Entered, loc: dict) -> dict:
    """j -> rational lower bound of |q_ij(t)| for all t >= t_i (invariance)."""
    li = loc[e.follower]
    return {j: li.dist[j] - e.S[j] for j in e.S}
