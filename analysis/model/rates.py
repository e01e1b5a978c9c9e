"""Certified rates: Theorem 3 [thm:ES] per follower, the cascade bound (Proposition [prop:rate]),
and the exact local rate of the linearised unforced error system.

Theorem 3, *as printed*: rho = lambda_2/(mu T gamma), sigma = 1/((1+rho)(1 + rho c T^2 gamma
lambda_Sigma)), rate sigma/(2T), overshoot sqrt(lambda_2/(lambda_1 (1 - sigma))), with the paper
route gamma and the corrected Lemma A2 constant c (proofs_check errata lemma2.gamma2,
lemmaA1.gamma, lemmaA2.hypothesis).

*Tightened* (each step proven in proofs_check): beta = c T^2 gamma lambda_Sigma / 2 (thm3.tightened,
Schwarz with tau - t), the best rho = 1/sqrt(beta) giving sigma = mu T gamma/(lambda_2 (1 +
sqrt(beta))^2), the envelope rate b/2 = ln(1/(1-sigma))/(2T) (thm3.rate), tight gamma and c, and
the window T chosen by a search.

Here mu is the PE level of Sigma_i = blkdiag(sum pi*, I), i.e. min(mu_S, 1).

Exact local rate: near the desired formation the error obeys x' = -A_i(g_i*(t)) x.  For a
constant-rate rotation, z = blkdiag(R, R) x turns it into z' = (-A_i(g_i*(0)) + w blkdiag(K, K)) z
(K = [a]x) with constant coefficients, so the rate is -max Re eig of that matrix (exact); otherwise
the Floquet exponent of the monodromy matrix over one period (numeric), or a finite-horizon
estimate (labelled).

Extremes (issue #18): Theorem 3 is evaluated in logarithms (ln rho, ln sigma, ln rate), with
log1p for ln(1/(1 - sigma)) (the naive form is exactly 0 once sigma < 1e-16), so a rate of 1e-40
is 1e-40 and not 0, and a rate below the smallest normal float (2.2e-308) is reported by
``Theorem3.resolution`` with its exact-in-logs value ``log_rate`` instead of a silent 0.0.  Cascade
envelope coefficients are kept as logarithms (``log_terms``): a 200-agent chain has a constant of
1e600 or more, which ``CascadeEnvelope.log10_constant`` states; ``constant`` is then inf and
``overflow`` is True.  :func:`rate_order` checks as printed <= tightened <= exact local.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np

from ..errors import SimulationBudgetError
from ..tolerances import LOCAL_RATE_SECONDS, MAX_RHS_EVALUATIONS, RATE_TIE_FACTOR, RATE_TIE_RTOL
from .gains import a_matrix
from .geometry import proj, skew
from .trajectory import DesiredTrajectory

_LN_FLOAT_MIN = math.log(sys.float_info.min)  # below: subnormal or 0, not a meaningful float
_LN_FLOAT_MAX = math.log(sys.float_info.max)


@dataclass(frozen=True)
class Theorem3:
    variant: str
    window: float
    rho: float
    sigma: float
    rate: float  # certified decay rate of ||x|| (1/s); 0.0 only with ``resolution`` set
    b: float  # decay exponent of L: ln(1/(1-sigma))/T
    overshoot: float
    log_rate: float = math.nan  # ln(rate), finite even when rate underflows
    resolution: str | None = None  # e.g. "rate below floating-point resolution (1e-420)"

    @property
    def log10_rate(self) -> float:
        return self.log_rate / math.log(10.0)


def _softplus(x: float) -> float:
    """ln(1 + e^x) without overflow or loss of precision at either end."""
    if x > 35.0:
        return x + math.log1p(math.exp(-x))
    return math.log1p(math.exp(x))


def _exp(x: float) -> float:
    """e^x, inf past the float range (flagged by the caller), 0 below it."""
    return math.exp(x) if x < _LN_FLOAT_MAX else math.inf


def _logs(**values: float) -> dict[str, float]:
    out = {}
    for name, v in values.items():
        if not (v > 0 and math.isfinite(v)):
            raise ArithmeticError(f"Theorem 3 needs {name} > 0 and finite, got {v}")
        out[name] = math.log(v)
    return out


def _finish(
    variant: str, T: float, log_rho: float, log_sigma: float, lam1: float, lam2: float, half: bool
) -> Theorem3:
    """sigma, b = ln(1/(1 - sigma))/T (log1p), the rate (sigma/(2T) as printed, b/2 tightened),
    the overshoot sqrt(lambda_2/(lambda_1 (1 - sigma))) and the resolution flags."""
    if not log_sigma < 0.0:
        raise ArithmeticError(
            f"sigma = exp({log_sigma:.6g}) outside (0, 1): inconsistent constants"
        )
    sigma = math.exp(log_sigma)
    neg_l1m = -math.log1p(-sigma)  # ln(1/(1 - sigma)) > 0, = sigma (1 + sigma/2 + ...)
    b = neg_l1m / T
    # ln b: exact form while sigma is a normal float, else ln sigma - ln T (ln(1/(1-s)) = s here)
    log_b = (math.log(neg_l1m) if sigma > sys.float_info.min else log_sigma) - math.log(T)
    if half:
        rate, log_rate = b / 2.0, log_b - math.log(2.0)
    else:
        rate, log_rate = sigma / (2.0 * T), log_sigma - math.log(2.0 * T)
    notes = []
    if log_rate < _LN_FLOAT_MIN:
        rate = 0.0
        notes.append(
            f"rate below floating-point resolution (about 1e{log_rate / math.log(10):.0f} 1/s)"
        )
    if log_rho > _LN_FLOAT_MAX:
        notes.append(f"rho overflows a float (about 1e{log_rho / math.log(10):.0f})")
    overshoot = math.sqrt(lam2 / lam1) * math.exp(0.5 * neg_l1m)
    return Theorem3(
        variant,
        T,
        _exp(log_rho),
        sigma,
        rate,
        b,
        overshoot,
        log_rate,
        "; ".join(notes) or None,
    )


def theorem3_printed(
    lam1: float, lam2: float, lam_sigma: float, mu: float, T: float, gamma: float, c: float
) -> Theorem3:
    """Theorem 3 exactly as printed (rho = lambda_2/(mu T gamma)),
    sigma = 1/((1 + rho)(1 + rho c T^2 gamma lambda_Sigma)), evaluated in logarithms."""
    L = _logs(lam1=lam1, lam2=lam2, lam_sigma=lam_sigma, mu=mu, T=T, gamma=gamma, c=c)
    log_rho = L["lam2"] - L["mu"] - L["T"] - L["gamma"]
    log_x2 = log_rho + L["c"] + 2.0 * L["T"] + L["gamma"] + L["lam_sigma"]
    log_sigma = -_softplus(log_rho) - _softplus(log_x2)
    return _finish("as_printed", T, log_rho, log_sigma, lam1, lam2, half=False)


def theorem3_tightened(
    lam1: float, lam2: float, lam_sigma: float, mu: float, T: float, gamma: float, c: float
) -> Theorem3:
    """Same argument with the proven tightenings (T^2/2, best rho, rate b/2):
    beta = c T^2 gamma lambda_Sigma/2, rho = 1/sqrt(beta), sigma = K/(1 + sqrt(beta))^2 with
    K = mu T gamma/lambda_2, evaluated in logarithms."""
    L = _logs(lam1=lam1, lam2=lam2, lam_sigma=lam_sigma, mu=mu, T=T, gamma=gamma, c=c)
    log_beta = L["c"] + 2.0 * L["T"] + L["gamma"] + L["lam_sigma"] - math.log(2.0)
    log_K = L["mu"] + L["T"] + L["gamma"] - L["lam2"]
    log_sigma = log_K - 2.0 * _softplus(0.5 * log_beta)
    return _finish("tightened", T, -0.5 * log_beta, log_sigma, lam1, lam2, half=True)


def best_tightened(
    lam1: float,
    lam2: float,
    lam_sigma: float,
    mus,
    windows,
    gamma: float,
    c: float,
) -> Theorem3 | None:
    """The candidate window with the largest tightened Theorem 3 rate, the same choice as calling
    :func:`theorem3_tightened` for every (mu_k, T_k) with mu_k > 0 in order and keeping the first
    strictly best one (issue #17: one vectorised pass instead of a Python call per window).

    The rates of all candidates are computed in numpy from the same logarithmic formulas; only the
    candidates within 1e-6 (relative) of the numpy maximum -- the float evaluations differ by a few
    ulps at most -- are re-evaluated by :func:`theorem3_tightened`, in the original order, so the
    result is the scalar loop's.  Any inconsistent candidate (sigma outside (0, 1)) falls back to
    the scalar loop, which raises as before."""
    mus = np.asarray(mus, dtype=float)
    windows = np.asarray(windows, dtype=float)
    ok = mus > 0
    if not ok.any():
        return None
    idx = np.nonzero(ok)[0]

    def scalar(ks):
        best = None
        for k in ks:
            cand = theorem3_tightened(lam1, lam2, lam_sigma, float(mus[k]), float(windows[k]), gamma, c)
            if best is None or cand.rate > best.rate:
                best = cand
        return best

    if not all(v > 0 and math.isfinite(v) for v in (lam1, lam2, lam_sigma, gamma, c)):
        return scalar(idx)
    with np.errstate(all="ignore"):
        T, mu = windows[idx], mus[idx]
        log_beta = math.log(c) + 2.0 * np.log(T) + math.log(gamma) + math.log(lam_sigma) - math.log(2.0)
        log_K = np.log(mu) + np.log(T) + math.log(gamma) - math.log(lam2)
        log_sigma = log_K - 2.0 * np.logaddexp(0.0, 0.5 * log_beta)
        if not np.all(np.isfinite(log_sigma)) or np.any(log_sigma >= 0.0):
            return scalar(idx)
        rate = -np.log1p(-np.exp(log_sigma)) / T / 2.0
    if not np.all(np.isfinite(rate)) or np.max(rate) < 1e-290:  # near underflow: the scalar loop
        return scalar(idx)
    top = idx[rate >= np.max(rate) * (1.0 - 1e-6)]
    return scalar(top)


def rate_order(
    printed: Theorem3 | None, tightened: Theorem3 | None, exact_local: float | None
) -> str | None:
    """None when as printed <= tightened <= exact local holds (compared through ln rate, so an
    underflowed rate still compares); else a one-line description: a bug in bearcert (each
    tightening is proven in proofs_check, and a certified rate above the exact local rate of the
    linearisation is impossible)."""
    rel = 1e-9  # the logs are float: allow their rounding
    if printed is not None and tightened is not None:
        if printed.log_rate > tightened.log_rate + rel * max(1.0, abs(tightened.log_rate)):
            return (
                f"bug: as-printed rate {printed.rate:.4g} > tightened {tightened.rate:.4g} "
                "(the tightening can only increase it)"
            )
    best = tightened or printed
    if best is not None and exact_local is not None and math.isfinite(exact_local):
        if best.rate > exact_local * (1 + rel) + 1e-300:
            return f"bug: certified rate {best.rate:.4g} > exact local rate {exact_local:.4g}"
    return None


# ----------------------------------------------------------------------------- exact local rate
@dataclass(frozen=True)
class LocalRate:
    rate: float
    method: str  # "exact (rotating frame)" | "Floquet (monodromy)" | "finite-horizon estimate"


def local_rate(traj: DesiredTrajectory, agent: int, kp: float, kd: float) -> LocalRate:
    edges = traj.edges_of(agent)
    rot = traj.rotation
    if rot is not None:
        S0 = proj(traj.bearings(np.zeros(1), edges)[0]).sum(axis=0)
        K = skew(rot.axis)
        Z = np.zeros((3, 3))
        M = -a_matrix(kp, kd, S0) + rot.rate * np.block([[K, Z], [Z, K]])
        return LocalRate(float(-np.max(np.linalg.eigvals(M).real)), "exact (rotating frame)")
    from scipy.integrate import solve_ivp

    span = traj.period if traj.period is not None else traj.horizon
    assert span is not None  # a motion without a rigid rotation has a period or a horizon
    from ..errors import CannotProveError
    from .budget import WorkBudget

    # the budget is a count of right-hand-side evaluations (deterministic, issue #23); the
    # wall clock LOCAL_RATE_SECONDS is a safety net only: never a hang (issue #16)
    budget = WorkBudget(MAX_RHS_EVALUATIONS, LOCAL_RATE_SECONDS, "exact local rate")

    calls = [0]

    def rhs(t, y):
        calls[0] += 1
        why = None
        if calls[0] > MAX_RHS_EVALUATIONS:
            why = f"{MAX_RHS_EVALUATIONS} right-hand-side evaluations"
        elif calls[0] % 64 == 0:
            try:
                budget.check_wall()
            except CannotProveError:
                why = f"its wall-clock safety net of {LOCAL_RATE_SECONDS:g} s (budget reached)"
        if why is not None:
            raise SimulationBudgetError(
                f"the monodromy of follower {agent} (exact local rate) exceeded {why}; stopped "
                f"at t = {t:.4g} s of {span:.4g} s"
            )
        S = proj(traj.bearings(np.array([t]), edges)[0]).sum(axis=0)
        return (-a_matrix(kp, kd, S) @ y.reshape(6, 6)).ravel()

    sol = solve_ivp(rhs, (0.0, span), np.eye(6).ravel(), rtol=1e-10, atol=1e-12, method="DOP853")
    Phi = sol.y[:, -1].reshape(6, 6)
    if traj.period is not None:
        rho = float(np.max(np.abs(np.linalg.eigvals(Phi))))
        return LocalRate(-math.log(rho) / span, "Floquet (monodromy over one period)")
    return LocalRate(-math.log(float(np.linalg.norm(Phi, 2))) / span, "finite-horizon estimate")


# ----------------------------------------------------------------------------- cascade
def cascade(
    order: list[int],
    neighbors: dict[int, tuple[int, ...]],
    leader: int,
    own: dict[int, float],
    tightened: bool,
) -> dict[int, float]:
    """Cascade rates (Proposition [prop:rate]) for any leader-follower graph.

    The perturbation of follower i comes from the errors of every follower it depends on (its
    ancestors in the sensing graph), so c_i = 1/2 min(b_i, min_k c_k) as printed, or
    min(b_i, min_k c_k) tightened (prop.cascade_tight: for b != c the variation-of-constants
    integral decays at min(b, c); when they coincide a factor 0.99 keeps the constant finite).

    min over the ancestors is carried as a running minimum, low[i] = min(c_i, min_{k anc i} c_k)
    = min(c_i, min_{j in N_i, j not leader} low[j]): linear in the number of edges (issue #17),
    not in the sum of the ancestor-set sizes."""
    low: dict[int, float] = {}
    rates: dict[int, float] = {}
    for i in order:
        if i == leader:
            continue
        ups = [low[j] for j in neighbors[i] if j != leader]
        if not ups:
            rates[i] = low[i] = own[i]
            continue
        up = min(ups)
        if tightened:
            r = min(own[i], up)
            rates[i] = r if abs(own[i] - up) > RATE_TIE_RTOL * r else RATE_TIE_FACTOR * r
        else:
            rates[i] = 0.5 * min(own[i], up)
        low[i] = min(rates[i], up)
    return rates


# ----------------------------------------------------------------------------- cascade envelopes
def _logsumexp(a: float, b: float) -> float:
    if a == -math.inf:
        return b
    if b == -math.inf:
        return a
    hi, lo = (a, b) if a >= b else (b, a)
    return hi + math.log1p(math.exp(lo - hi))


@dataclass(frozen=True)
class CascadeEnvelope:
    """||x~_ij(t)|| <= sum_k coef_k exp(-rate_k t) <= constant * exp(-rate * t) for the real,
    coupled loop, *conditional* on hypothesis H: the unforced transition matrix of every follower
    obeys its Theorem 3 envelope from any initial time (the step the paper's cascade argument,
    Khalil Thm 4.9, takes without proof).

    The coefficients are held as natural logarithms (``log_terms``): on long chains they exceed
    the float range (1e87 at 20 agents, past 1e308 near 200), and a constant of inf is not a
    bound.  ``terms``/``constant`` are the float views (inf where ``overflow``)."""

    edge: tuple[int, int]
    log_terms: tuple[tuple[float, float], ...]  # (rate, ln coefficient)

    @property
    def terms(self) -> tuple[tuple[float, float], ...]:
        return tuple((r, _exp(lc)) for r, lc in self.log_terms)

    @property
    def rate(self) -> float:
        return min(r for r, _ in self.log_terms)

    @property
    def log_constant(self) -> float:
        out = -math.inf
        for _, lc in self.log_terms:
            out = _logsumexp(out, lc)
        return out

    @property
    def log10_constant(self) -> float:
        return self.log_constant / math.log(10.0)

    @property
    def overflow(self) -> bool:
        """True when the constant is beyond the float range (``constant`` is then inf)."""
        return self.log_constant >= _LN_FLOAT_MAX

    @property
    def constant(self) -> float:
        return _exp(self.log_constant)

    def __call__(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        with np.errstate(over="ignore"):
            return np.asarray(sum(np.exp(lc - r * t) for r, lc in self.log_terms))


def _rate_key(rate: float) -> float:
    """``rate`` rounded DOWN to 12 significant digits (terms within 1e-12 relative merge; rounding
    down keeps exp(-key t) >= exp(-rate t), so the merged sum still bounds)."""
    if rate <= 0 or not math.isfinite(rate):
        return rate
    e = math.floor(math.log10(rate)) - 11
    q = 10.0**e
    k = math.floor(rate / q) * q
    return k if k <= rate else math.nextafter(k, 0.0)


def _merge(terms: dict[float, float], rate: float, log_coef: float) -> None:
    key = _rate_key(rate)
    terms[key] = _logsumexp(terms.get(key, -math.inf), log_coef)


def _convolve(r: float, log_K: float, beta: dict[float, float]) -> dict[float, float]:
    """Bound of K int_0^t exp(-r (t-s)) sum_rho C exp(-rho s) ds by a sum of exponentials
    (proofs_check prop.cascade_tight): K C/|r - rho| exp(-min(r, rho) t), and for rho = r
    K C t exp(-r t) <= K C/(e eps r) exp(-(1 - eps) r t) with eps = 0.01.  In logarithms."""
    out: dict[float, float] = {}
    for rho, log_C in beta.items():
        if abs(r - rho) > 1e-9 * max(r, rho):
            _merge(out, min(r, rho), log_K + log_C - math.log(abs(r - rho)))
        else:
            eps = 0.01
            _merge(out, (1 - eps) * r, log_K + log_C - math.log(math.e * eps * r))
    return out


def _ln(x: float) -> float:
    return math.log(x) if x > 0 else -math.inf


def cascade_envelopes(
    order: list[int],
    neighbors: dict[int, tuple[int, ...]],
    leader: int,
    gains: dict[int, tuple[float, float]],
    own: dict[int, tuple[float, float]],
    x0: dict[tuple[int, int], float],
) -> dict[tuple[int, int], CascadeEnvelope]:
    """Per-edge envelopes of the coupled loop (eq. [eq:states_i_re] with the B of check
    closedloop.cascade_B): ||B x_up|| <= sqrt(kp_i^2 + kd_i^2) sum_{l in N_i, l != j} ||x~_jl||
    + sqrt(kp_j^2 + kd_j^2) sum_{q in N_j} ||x~_jq||, with ||x~_jl|| <= ||delta_j|| + ||delta_l|| and
    ||delta_k|| <= the sum of the edge errors on the path k -> first neighbor -> ... -> leader.
    ``own[i] = (K_i, r_i)`` is follower i's Theorem 3 envelope (overshoot, rate).  Coefficients
    are accumulated as logarithms (no overflow on long chains)."""
    env: dict[tuple[int, int], dict[float, float]] = {}
    delta: dict[int, dict[float, float]] = {leader: {}}
    for i in order:
        if i == leader:
            continue
        K, r = own[i]
        log_K = _ln(K)
        log_ci = _ln(math.hypot(*(float(g) for g in gains[i])))
        for j in neighbors[i]:
            beta: dict[float, float] = {}
            for l in neighbors[i]:
                if l == j:
                    continue
                for src in (delta[j], delta[l]):
                    for rho, lc in src.items():
                        _merge(beta, rho, log_ci + lc)
            if j != leader:
                log_cj = _ln(math.hypot(*(float(g) for g in gains[j])))
                for q in neighbors[j]:
                    for rho, lc in env[(j, q)].items():
                        _merge(beta, rho, log_cj + lc)
            terms = _convolve(r, log_K, beta)
            _merge(terms, r, log_K + _ln(x0[(i, j)]))
            env[(i, j)] = {k: v for k, v in terms.items() if v > -math.inf} or {r: -math.inf}
        first = neighbors[i][0]
        d = dict(env[(i, first)])
        for rho, lc in delta[first].items():
            _merge(d, rho, lc)
        delta[i] = d
    return {e: CascadeEnvelope(e, tuple(sorted(t.items()))) for e, t in env.items()}
