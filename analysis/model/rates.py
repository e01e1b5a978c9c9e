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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..tolerances import RATE_TIE_FACTOR, RATE_TIE_RTOL
from .gains import a_matrix
from .geometry import proj, skew
from .trajectory import DesiredTrajectory


@dataclass(frozen=True)
class Theorem3:
    variant: str
    window: float
    rho: float
    sigma: float
    rate: float  # certified decay rate of ||x|| (1/s)
    b: float  # decay exponent of L: ln(1/(1-sigma))/T
    overshoot: float


def theorem3_printed(
    lam1: float, lam2: float, lam_sigma: float, mu: float, T: float, gamma: float, c: float
) -> Theorem3:
    """Theorem 3 exactly as printed (rho = lambda_2/(mu T gamma))."""
    rho = lam2 / (mu * T * gamma)
    sigma = 1.0 / ((1.0 + rho) * (1.0 + rho * c * T * T * gamma * lam_sigma))
    b = math.log(1.0 / (1.0 - sigma)) / T
    return Theorem3(
        "as_printed", T, rho, sigma, sigma / (2 * T), b, math.sqrt(lam2 / (lam1 * (1.0 - sigma)))
    )


def theorem3_tightened(
    lam1: float, lam2: float, lam_sigma: float, mu: float, T: float, gamma: float, c: float
) -> Theorem3:
    """Same argument with the proven tightenings (T^2/2, best rho, rate b/2)."""
    beta = c * T * T * gamma * lam_sigma / 2.0
    K = mu * T * gamma / lam2
    rho = 1.0 / math.sqrt(beta)
    sigma = K / (1.0 + math.sqrt(beta)) ** 2
    if not 0.0 < sigma < 1.0:
        raise ArithmeticError(f"sigma = {sigma} outside (0, 1): inconsistent constants")
    b = math.log(1.0 / (1.0 - sigma)) / T
    return Theorem3(
        "tightened", T, rho, sigma, b / 2.0, b, math.sqrt(lam2 / (lam1 * (1.0 - sigma)))
    )


# ----------------------------------------------------------------------------- exact local rate
@dataclass(frozen=True)
class LocalRate:
    rate: float
    method: str  # "exact (rotating frame)" | "Floquet (monodromy)" | "finite-horizon estimate"


def local_rate(traj: DesiredTrajectory, agent: int, kp: float, kd: float) -> LocalRate:
    edges = [e for e in traj.edges if e.i == agent]
    if traj.kind == "similarity":
        S0 = proj(traj.bearings(np.zeros(1), edges)[0]).sum(axis=0)
        K = skew(traj.axis)
        Z = np.zeros((3, 3))
        M = -a_matrix(kp, kd, S0) + traj.rate * np.block([[K, Z], [Z, K]])
        return LocalRate(float(-np.max(np.linalg.eigvals(M).real)), "exact (rotating frame)")
    from scipy.integrate import solve_ivp

    span = traj.period if traj.period is not None else traj.horizon

    def rhs(t, y):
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
    integral decays at min(b, c); when they coincide a factor 0.99 keeps the constant finite)."""
    ancestors: dict[int, set[int]] = {}
    rates: dict[int, float] = {}
    for i in order:
        if i == leader:
            ancestors[i] = set()
            continue
        anc = set()
        for j in neighbors[i]:
            if j != leader:
                anc |= {j} | ancestors[j]
        ancestors[i] = anc
        if not anc:
            rates[i] = own[i]
            continue
        up = min(rates[k] for k in anc)
        if tightened:
            r = min(own[i], up)
            rates[i] = r if abs(own[i] - up) > RATE_TIE_RTOL * r else RATE_TIE_FACTOR * r
        else:
            rates[i] = 0.5 * min(own[i], up)
    return rates


# ----------------------------------------------------------------------------- cascade envelopes
@dataclass(frozen=True)
class CascadeEnvelope:
    """||x~_ij(t)|| <= sum_k coef_k exp(-rate_k t) <= constant * exp(-rate * t) for the real,
    coupled loop, *conditional* on hypothesis H: the unforced transition matrix of every follower
    obeys its Theorem 3 envelope from any initial time (the step the paper's cascade argument,
    Khalil Thm 4.9, takes without proof)."""

    edge: tuple[int, int]
    terms: tuple[tuple[float, float], ...]  # (rate, coefficient)

    @property
    def rate(self) -> float:
        return min(r for r, _ in self.terms)

    @property
    def constant(self) -> float:
        return float(sum(c for _, c in self.terms))

    def __call__(self, t: np.ndarray) -> np.ndarray:
        return sum(c * np.exp(-r * t) for r, c in self.terms)


def _merge(terms: dict[float, float], rate: float, coef: float) -> None:
    key = round(rate, 12)
    terms[key] = terms.get(key, 0.0) + coef


def _convolve(r: float, K: float, beta: dict[float, float]) -> dict[float, float]:
    """Bound of K int_0^t exp(-r (t-s)) sum_rho C exp(-rho s) ds by a sum of exponentials
    (proofs_check prop.cascade_tight): K C/|r - rho| exp(-min(r, rho) t), and for rho = r
    K C t exp(-r t) <= K C/(e eps r) exp(-(1 - eps) r t) with eps = 0.01."""
    out: dict[float, float] = {}
    for rho, C in beta.items():
        if abs(r - rho) > 1e-9 * max(r, rho):
            _merge(out, min(r, rho), K * C / abs(r - rho))
        else:
            eps = 0.01
            _merge(out, (1 - eps) * r, K * C / (math.e * eps * r))
    return out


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
    ``own[i] = (K_i, r_i)`` is follower i's Theorem 3 envelope (overshoot, rate)."""
    env: dict[tuple[int, int], dict[float, float]] = {}
    delta: dict[int, dict[float, float]] = {leader: {}}
    for i in order:
        if i == leader:
            continue
        K, r = own[i]
        ci = math.hypot(*gains[i])
        for j in neighbors[i]:
            beta: dict[float, float] = {}
            for l in neighbors[i]:
                if l == j:
                    continue
                for src in (delta[j], delta[l]):
                    for rho, C in src.items():
                        _merge(beta, rho, ci * C)
            if j != leader:
                cj = math.hypot(*gains[j])
                for q in neighbors[j]:
                    for rho, C in env[(j, q)].items():
                        _merge(beta, rho, cj * C)
            terms = _convolve(r, K, beta)
            _merge(terms, r, K * x0[(i, j)])
            env[(i, j)] = terms
        first = neighbors[i][0]
        d = dict(env[(i, first)])
        for rho, C in delta[first].items():
            _merge(d, rho, C)
        delta[i] = d
    return {e: CascadeEnvelope(e, tuple(sorted(t.items()))) for e, t in env.items()}
