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
from .lyapunov import (
    F,
    LocalCertificate,
    _prec,
    arb_upper,
    round_up_short,
    sqrt_down,
    sqrt_up,
    to_arb,
)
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
            yj = loc[j].gy * min(ej.peak, c[j])
            if isinstance(ej, KEntered):  # its own bound of |y_j| is sharper than gy_j beta_j
                yj = min(yj, _peak_y(ej, loc, t))
            s_ij += yj
        S[j] = s_ij
        if not s_ij < li.margin[j]:
            bad.append(f"edge ({i}, {j}): sup |y_j - y_i| bound {float(s_ij):.4g} >= cap margin "
                       f"{float(li.margin[j]):.4g}")  # fmt: skip
    if bad:
        return "; ".join(bad)
    C = round_up_short(envelope_constant(lam, r, b, K) * _exp_up(r * t), _DEN)
    return Entered(i, k, t, lam, r, b, K, C, peak, S, c)


def edge_post(e, j: int, loc: dict, entered: dict) -> ExpPoly:
    """||x~_ij(t_i + tau)|| <= |z_i| + |z_j| as an ExpPoly (tau >= 0): gz_i w_i(tau) + gz_j c_j
    e^{-r_j tau} for a comparison record (the parent's part from its own record where that is a
    kernel record); Z_i e^{-r_i tau} + cz_j e^{-r_j tau} for a kernel record."""
    i = e.follower
    if isinstance(e, KEntered):
        f = ExpPoly.exp(e.Z, e.r)
        if j != LEADER:
            f = f + ExpPoly.exp(e.cz[j], entered[j].r)
        return f
    f = e.w().scale(loc[i].gz)
    if j != LEADER:
        ej = entered[j]
        part = loc[j].gz * e.c[j]
        if isinstance(ej, KEntered):
            part = min(part, z_env(ej, loc, e.t))
        f = f + ExpPoly.exp(part, ej.r)
    return f


def min_distance(e: Entered, loc: dict) -> dict:
    """j -> rational lower bound of |q_ij(t)| for all t >= t_i (invariance)."""
    li = loc[e.follower]
    return {j: li.dist[j] - e.S[j] for j in e.S}


# ----------------------------------------------------------------------------------------------
# the kernel (peak-to-peak) entry test: peakgain.py, claim compositional.peak_gain_entry
# ----------------------------------------------------------------------------------------------

KERNEL_FRACS = (
    Fraction(1, 2),
    Fraction(1, 4),
    Fraction(1, 8),
)  # r_i <= frac * lambda_i tried, best rate first


@dataclass(frozen=True)
class KEntered:
    """Follower i entered at t (piece end k) by the kernel test (peakgain.py): for all tau >= 0
    |y_i(t + tau)| <= min(Ybar, Y e^{-r tau}), |u_i(t + tau)| <= U e^{-r tau}, |z_i| <= Z e^{-r tau}
    (Z >= sqrt(Y^2 + U^2)); per edge (i, j): S[j] >= sup |y_j - y_i| (so |q_ij| >= s|d_ij| - S[j])
    and cz[j] >= sup_{tau >= 0} e^{r_j tau} |z_j(t + tau)| (parents).  C and peak are the same
    bound in the P_i norm (beta_i <= mu_i |z_i|, mu_i^2 >= lambda_max(P_i)) for the Lyapunov-based
    consumers: beta_i(t') <= C e^{-r t'} and <= peak for t' >= t."""

    follower: int
    k: int
    t: Fraction
    r: Fraction
    Y: Fraction
    U: Fraction
    Z: Fraction
    S: dict
    cz: dict
    C: Fraction
    peak: Fraction
    Ybar: Fraction  # sup_{tau >= 0} |y_i(t + tau)| <= Ybar


def _env(e, loc: dict, t: Fraction, which: str) -> Fraction:
    """A with |y_i(t')| (which = "y") or |z_i(t')| (which = "z") <= A e^{-r_i (t' - t)} for all
    t' >= t >= t_i (e: follower i's record; a comparison record through gy_i / gz_i)."""
    t = F(t)
    if t < e.t:
        raise ValueError("envelope asked for before the entry")
    if isinstance(e, KEntered):
        return round_up_short((e.Y if which == "y" else e.Z) * _exp_up(-e.r * (t - e.t)), _DEN)
    g = loc[e.follower].gy if which == "y" else loc[e.follower].gz
    return round_up_short(g * e.C * _exp_up(-e.r * t), _DEN)


def y_env(e, loc: dict, t: Fraction) -> Fraction:
    return _env(e, loc, t, "y")


def z_env(e, loc: dict, t: Fraction) -> Fraction:
    return _env(e, loc, t, "z")


def yu_after(e, loc: dict, t: Fraction) -> tuple[Fraction, Fraction]:
    """(Ay, Au): sup_{t' >= t} |y_i(t')| <= Ay and |u_i(t')| <= Au (t >= t_i)."""
    t = F(t)
    if isinstance(e, KEntered):
        f = _exp_up(-e.r * (t - e.t))
        return min(e.Ybar, round_up_short(e.Y * f, _DEN)), round_up_short(e.U * f, _DEN)
    m = min(e.peak, e.C * _exp_up(-e.r * t))
    return round_up_short(loc[e.follower].gy * m, _DEN), round_up_short(
        loc[e.follower].gz * m, _DEN
    )


def _quadratic_bound(A2: Fraction, A1: Fraction, A0: Fraction) -> Fraction | None:
    """A rational Y >= 0 with A2 Y^2 + A1 Y + A0 < 0 near the smaller root (exact check), or
    None (A2 > 0, A0 > 0)."""
    disc = A1 * A1 - 4 * A2 * A0
    if not (disc > 0 and A1 < 0):
        return None
    sd = float(disc) ** 0.5
    for w in (0.998, 0.99, 0.9, 0.5, 0.0):
        Y = round_up_short(Fraction((-float(A1) - w * sd) / (2 * float(A2))), _DEN)
        if Y >= 0 and A2 * Y * Y + A1 * Y + A0 < 0:
            return Y
    return None


def kernel_enter(
    i: int,
    k: int,
    t: Fraction,
    x0,
    form: Formation,
    loc: dict,
    entered: dict,
    kg,
    mu: Fraction,
    fracs=KERNEL_FRACS,
) -> KEntered | str:
    """the peak-gain entry test of follower i at t (piece end k) with T z_i(t) within x0[1] of the
    float vector x0[0] up to T w - E kd v, |w| <= x0[2], |v| <= x0[3] (peakgain.homogeneous_x; module peakgain.py docstring; claim
    compositional.peak_gain_entry): a KEntered record or the reason.  x0[4] is True when x0 already
    contains the parents' part -[0; kd sum_j y_j(t)] of x_i(t), else it is bounded here through
    the parents' envelopes.  kg: the follower's peakgain.KernelGains; mu: a rational with
    mu^2 >= lambda_max(P_i)."""
    t = F(t)
    xv, xr, zr, sr, with_parents = x0
    zr, sr = Fraction(zr), Fraction(sr)
    li = loc[i]
    kp, kd = li.cert.kp, li.cert.kd
    par = form.parents[i]
    c: dict[int, Fraction] = {}
    cz: dict[int, Fraction] = {}
    rates = []
    for j in par:
        if j == LEADER:
            c[j] = cz[j] = Fraction(0)
            continue
        ej = entered[j]
        if ej.t > t:
            raise ValueError(f"parent {j} of follower {i} entered after t")
        c[j], cz[j] = y_env(ej, loc, t), z_env(ej, loc, t)
        rates.append(ej.r)
    csum = sum(c.values(), Fraction(0))

    def alpha(cn: str, r: Fraction, parents: Fraction) -> Fraction:
        """Bound of sup_s e^{r s} |C e^{A s} x_i(t)| (the homogeneous part, module peakgain.py);
        ``parents`` bounds |sum_j y_j(t)| where x0 leaves the parents' part out."""
        v = kg.sup_vec(cn, xv, xr, r) + kg.sup((cn, "T"), r) * zr + kg.sup((cn, "E"), r) * kd * sr
        return v if with_parents else v + kg.sup((cn, "E"), r) * kd * parents

    def inputs(cn: str, r: Fraction, cc: dict) -> Fraction:
        return sum((kg.integral((cn, n), r) * cc[j] for n, j in enumerate(par)), Fraction(0))

    def record(r: Fraction, Y: Fraction, Ybar: Fraction, S: dict, pert_u: Fraction) -> KEntered:
        """The record, with U >= sup e^{r s}|u_i| (u_i = C_u x_i + kd sum_j y_j); pert_u bounds
        the perturbation's part of it."""
        U = round_up_short(alpha("u", r, csum) + inputs("u", r, c) + pert_u + kd * csum, _DEN)
        Z = sqrt_up(Y * Y + U * U)
        peak = round_up_short(mu * Z, _DEN)
        C = round_up_short(peak * _exp_up(r * t), _DEN)
        return KEntered(i, k, t, r, Y, U, Z, S, cz, C, peak, Ybar)

    def quadratic(r: Fraction, gain: Fraction, cc: dict, parents: Fraction):
        """Y solving alpha + sum_j G_j c_j + sum_j a_j (Y + c_j)^2 < Y, a_j = kp gain/(s|d_ij|)."""
        a = {j: kp * gain / li.dist[j] for j in par}
        al = alpha("y", r, parents)
        A2 = sum(a.values(), Fraction(0))
        A1 = 2 * sum((a[j] * cc[j] for j in par), Fraction(0)) - 1
        A0 = al + inputs("y", r, cc) + sum((a[j] * cc[j] * cc[j] for j in par), Fraction(0))
        return _quadratic_bound(A2, A1, A0), al, A0 - al, A2

    rs = [r for r in (min([F(f) * li.cert.lambda_] + rates) for f in fracs) if r > 0]
    # one step, weighted (r > 0): the perturbation decays like e^{-2 r s}, its gain is the decay
    # gain D(r) (peakgain.KernelGains.decay_gain); the bound then also keeps the bearings defined
    for r in rs:
        Y = quadratic(r, kg.decay_gain(("y", "E"), r), c, csum)[0]
        if Y is None or not all(Y + c[j] < li.dist[j] for j in par):
            continue
        S = {j: Y + c[j] for j in par}
        pert = (
            kg.decay_gain(("u", "E"), r)
            * kp
            * sum((S[j] ** 2 / li.dist[j] for j in par), Fraction(0))
        )
        return record(r, Y, Y, S, pert)
    # step 1, peaks (weight r = 0): Ybar >= sup |y_i| and every bearing stays defined
    cbar = {j: c[j] if j == LEADER else min(c[j], _peak_y(entered[j], loc, t)) for j in par}
    r0 = Fraction(0)
    Yb, al0, inp0, A2 = quadratic(r0, kg.integral(("y", "E"), r0), cbar, sum(cbar.values(), r0))
    if Yb is None:
        return (f"kernel peak bound has no solution (homogeneous {float(al0):.3g}, parents "
                f"{float(inp0):.3g}, quadratic {float(A2):.3g})")  # fmt: skip
    bad = [j for j in par if not Yb + cbar[j] < li.dist[j]]
    if bad:
        return f"kernel peak bound {float(Yb):.3g} reaches the edge to {bad[0]}"
    S = {j: Yb + cbar[j] for j in par}  # sup |y_i - y_j| for all t >= t_i
    # step 2, the rate r: with |y_i - y_j| <= S[j] known, the perturbation is linear,
    # e^{r s}|p(s)| <= kp sum_j S[j] (Y + c_j) / (s|d_ij|)_low
    why = "no rate"
    for r in rs:
        GyE = kg.integral(("y", "E"), r)
        b = {j: kp * GyE * S[j] / li.dist[j] for j in par}
        lin = 1 - sum(b.values(), Fraction(0))
        if not lin > 0:
            why = f"kernel rate bound: perturbation gain {float(1 - lin):.3g} >= 1 at r = {float(r):.3g}"
            continue
        rhs = alpha("y", r, csum) + inputs("y", r, c) + sum((b[j] * c[j] for j in par), Fraction(0))
        Y = round_up_short(rhs / lin * Fraction(1000001, 1000000), _DEN)  # Y lin > rhs strictly
        GuE = kg.integral(("u", "E"), r)
        pert = GuE * kp * sum((S[j] * (Y + c[j]) / li.dist[j] for j in par), Fraction(0))
        return record(r, Y, min(Yb, Y), S, pert)
    return why


def _peak_y(e, loc: dict, t: Fraction) -> Fraction:
    """A with |y_i(t')| <= A for all t' >= t >= t_i."""
    if isinstance(e, KEntered):
        return min(e.Ybar, y_env(e, loc, t))
    return round_up_short(loc[e.follower].gy * min(e.peak, e.C * _exp_up(-e.r * F(t))), _DEN)
