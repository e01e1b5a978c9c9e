"""Theorem 3 [thm:ES] (appendix): exponential stability of x' = -A(t) x under PE."""

from __future__ import annotations

import math

import sympy as sp

from ..core import EV_NUMERIC, NUMERIC, UNDECIDED, Domain, Step
from ..registry import claim
from ..steps import argument, identity, monotone
from ._symbols import finish

rho, mu, T, gam, c_, lamS, lam2, lam1, sig = sp.symbols(
    "rho mu T gamma c lambda_Sigma lambda_2 lambda_1 sigma", positive=True
)


@claim(
    "thm3.young",
    "Theorem 3 [thm:ES], proof",
    "||a + b||^2 >= rho/(1+rho) ||a||^2 - rho ||b||^2",
    "difference = ||a/sqrt(1+rho) + sqrt(1+rho) b||^2",
    "symbolic identity",
    "rho > 0, a, b in R^3",
)
def _young():
    a = sp.Matrix(sp.symbols("a1:4", real=True))
    b = sp.Matrix(sp.symbols("b1:4", real=True))
    diff = ((a + b).T * (a + b))[0] - rho / (1 + rho) * (a.T * a)[0] + rho * (b.T * b)[0]
    w = a / sp.sqrt(1 + rho) + sp.sqrt(1 + rho) * b
    return finish(
        [identity("difference is the square ||w||^2", sp.expand(diff - (w.T * w)[0]))],
        "a sum of squares",
    )


@claim(
    "thm3.sigma",
    "Theorem 3 [thm:ES], proof and statement",
    "From L(t+T) - L(t) <= -mu T gamma rho/(1+rho) ||x||^2 + c rho gamma lambda_Sigma T^2 (L(t) - L(t+T)) follows L(t+T) <= (1 - sigma) L(t) "
    "with sigma = rho mu T gamma / ((1+rho)(1 + rho c T^2 gamma lambda_Sigma) lambda_2); with rho = lambda_2/(mu T gamma), "
    "sigma = 1/((1+rho)(1 + rho c T^2 gamma lambda_Sigma)) < 1",
    "D = L(t) - L(t+T): D (1 + b) >= k ||x||^2 >= (k/lambda_2) L(t);  L(t) - k L(t)/((1+b) lambda_2) = (1 - sigma) L(t)",
    "symbolic identity",
    "all constants > 0",
)
def _sigma():
    general = rho * mu * T * gam / ((1 + rho) * (1 + rho * c_ * T**2 * gam * lamS) * lam2)
    r = lam2 / (mu * T * gam)
    simplified = 1 / ((1 + r) * (1 + r * c_ * T**2 * gam * lamS))
    beta, L = sp.symbols("beta L", positive=True)
    k = mu * T * gam * rho / (1 + rho)
    b = rho * c_ * T**2 * gam * lamS
    s = 1 / ((1 + rho) * (1 + rho * beta))
    steps = [
        argument(
            "the integral estimate (eq. [eq:intL])",
            "int_t^{t+T} of the PE bound with Young's inequality (thm3.young) and the Schwarz bound on the "
            "velocity term give D >= k ||x(t)||^2 - b D, k = mu T gamma rho/(1+rho), b = rho c T^2 gamma lambda_Sigma",
            fact="Fubini's theorem and the Cauchy-Schwarz inequality for integrals "
            "(Rudin, Real and Complex Analysis, 8.8 and 3.5)",
        ),
        identity(
            "rearrangement: L - k L/((1 + b) lambda_2) = (1 - sigma) L",
            sp.together(L - k * L / ((1 + b) * lam2) - (1 - general) * L),
            note="D (1 + b) >= k ||x||^2 >= k L/lambda_2 and L(t+T) = L(t) - D",
        ),
        identity(
            "sigma at rho = lambda_2/(mu T gamma)", sp.together(general.subs(rho, r) - simplified)
        ),
        identity(
            "1/sigma - 1 = rho + rho beta + rho^2 beta > 0 (so sigma < 1)",
            sp.expand(1 / s - 1 - (rho + rho * beta + rho**2 * beta)),
        ),
    ]
    return finish(
        steps, "the algebra is machine-checked; the integral estimate is the paper's argument"
    )


def _envelope_step() -> Step:
    """The norm envelope as a nonnegative combination: with X = ||x||^2, E = exp(-b t) > 0,
    lambda_2 E X0/(lambda_1 (1 - sigma)) - Xt = E/(lambda_1 (1-sigma)) [lambda_2 X0 - L0]
    + [E L0/(1-sigma) - Lt]/lambda_1 + [Lt - lambda_1 Xt]/lambda_1, every bracket >= 0."""
    l1, l2, E, X0, Xt, L0, Lt = sp.symbols("lambda_1 lambda_2 E X0 Xt L0 Lt", positive=True)
    w1, w2, w3 = E / (l1 * (1 - sig)), 1 / l1, 1 / l1
    combo = (
        l2 * E * X0 / (l1 * (1 - sig))
        - Xt
        - (w1 * (l2 * X0 - L0) + w2 * (E * L0 / (1 - sig) - Lt) + w3 * (Lt - l1 * Xt))
    )
    e = sp.Symbol("e", positive=True)  # sigma = 1 - e (sigma < 1)
    signs = all(w.subs(sig, 1 - e).is_positive for w in (w1, w2, w3))
    st = identity(
        "norm envelope: lambda_2 E ||x(0)||^2/(lambda_1 (1-sigma)) - ||x(t)||^2 = a nonnegative combination "
        "of [lambda_2 ||x(0)||^2 - L(0)], [E L(0)/(1-sigma) - L(t)], [L(t) - lambda_1 ||x(t)||^2]",
        combo,
        Domain(positive=[l1, l2, E, X0, Xt, L0, Lt, sig], ranges={sig: (0.01, 0.99)}),
        note="brackets >= 0 by lemma2.alpha_bound's quadratic-form bounds and the step above; weights "
        + ("positive (sign inference, sigma = 1 - e)" if signs else "sign not inferred")
        + "; square roots keep the order, and exp(-b t/2) <= exp(-sigma t/(2T)) as b >= sigma/T",
    )
    return st if signs else Step(st.name, UNDECIDED, st.evidence, st.detail)


@claim(
    "thm3.rate",
    "Theorem 3 [thm:ES], end of proof",
    "b = ln(1/(1-sigma))/T > sigma/T and ||x(t)|| <= sqrt(lambda_2/(lambda_1 (1-sigma))) ||x(0)|| exp(-sigma t/(2T))",
    "f(sigma) = -ln(1 - sigma) - sigma: f(0) = 0, f'(sigma) = sigma/(1 - sigma) > 0 on (0, 1); L(t) <= (1-sigma)^(N-1) L(0) <= exp(-b t) L(0)/(1-sigma)",
    "symbolic inequality",
    "0 < sigma < 1, T > 0; N the smallest integer with t <= N T",
)
def _rate():
    f = -sp.log(1 - sig) - sig
    N, t = sp.symbols("N t", positive=True)
    b = sp.log(1 / (1 - sig)) / T
    lhs_log = (N - 1) * sp.log(1 - sig)
    rhs_log = sp.expand_log(-b * N * T - sp.log(1 - sig), force=True)
    bb = sp.Symbol("b", positive=True)
    steps = [
        identity("f'(sigma) = sigma/(1 - sigma)", sp.diff(f, sig) - sig / (1 - sig)),
        identity("f(0) = 0", f.subs(sig, 0)),
        monotone("f is increasing on (0, 1), so f > 0 there: b > sigma/T", f, sig, interval=(0, 1)),
        identity(
            "(1-sigma)^(N-1) = exp(-b N T)/(1-sigma) (logarithms)",
            sp.expand(sp.expand_log(lhs_log - rhs_log, force=True)),
        ),
        monotone("exp(-b t) is decreasing in t (t <= N T)", sp.exp(-bb * t), t, increasing=False),
        _envelope_step(),
    ]
    return finish(steps, "the printed rate sigma/(2T) is valid and b/2 is a proven tightening")


@claim(
    "thm3.tightened",
    "Theorem 3 [thm:ES] (tightenings used by analysis/rates.py)",
    "The same argument gives (i) the factor T^2/2 instead of T^2 (Schwarz with tau - t instead of T), "
    "(ii) the best rho = 1/sqrt(beta), sigma* = mu T gamma / (lambda_2 (1 + sqrt(beta))^2), beta = c T^2 gamma lambda_Sigma / 2",
    "int_t^{t+T} (tau - t) int_t^tau g ds dtau = int_t^{t+T} g(s) (T^2 - (s-t)^2)/2 ds <= T^2/2 int g;  "
    "d/drho [rho/((1+rho)(1+rho beta))] = 0 at rho = 1/sqrt(beta)",
    "symbolic identity",
    "g >= 0; all constants > 0",
)
def _tight():
    t, s, tau = sp.symbols("t s tau", real=True)
    inner = sp.integrate(tau - t, (tau, s, t + T))
    beta, K = sp.symbols("beta K", positive=True)
    f = rho * K / ((1 + rho) * (1 + rho * beta))
    num = sp.numer(sp.together(sp.diff(f, rho)))
    steps = [
        identity(
            "inner integral = (T^2 - (s-t)^2)/2 (<= T^2/2)",
            sp.expand(inner - (T**2 - (s - t) ** 2) / 2),
        ),
        identity(
            "numerator of f'(rho) = K (1 - beta rho^2)",
            sp.expand(num - K * (1 - beta * rho**2)),
            note="positive below rho = 1/sqrt(beta), negative above: the unique maximum",
        ),
        identity(
            "f(1/sqrt(beta)) = K/(1 + sqrt(beta))^2",
            f.subs(rho, 1 / sp.sqrt(beta)) - K / (1 + sp.sqrt(beta)) ** 2,
        ),
        argument(
            "inside Theorem 3's proof",
            "the Schwarz step with weight (tau - t) replaces c T^2 by c T^2/2 in b; the rest of thm3.sigma is unchanged",
            fact="the Cauchy-Schwarz inequality for integrals with the weight (tau - t) "
            "(Rudin, Real and Complex Analysis, 3.5)",
        ),
    ]
    return finish(steps, "both tightenings' algebra is machine-checked")


def rotating_frame_supremum(
    kp: float = 3.0, kd: float = 10.0, w: float = 0.4
) -> tuple[float, float]:
    """(sup over x(0) and t of L(t+T)/L(t), T) for x' = -A_2(g*(t)) x with g*(t) = R(t)^T e1 about e_z.

    In coordinates rotating with R(t) the system is z' = M z, M = [[w K, I], [-kp pi0, w K - kd I]],
    and P commutes with blkdiag(R, R), so L(t+T)/L(t) = |P^1/2 e^{MT} P^-1/2 u|^2 for a unit u:
    the supremum is ||P^1/2 e^{MT} P^-1/2||_2^2 (floating point)."""
    import numpy as np
    from scipy.linalg import expm, sqrtm

    K = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    pi0 = np.diag([0.0, 1.0, 1.0])
    I3, Tw = np.eye(3), math.pi / w
    M = np.block([[w * K, I3], [-kp * pi0, w * K - kd * I3]])
    P = 0.5 * np.block([[I3, I3 / kd], [I3 / kd, I3]])
    Ph = np.real(sqrtm(P))
    G = Ph @ expm(M * Tw) @ np.linalg.inv(Ph)
    return float(np.linalg.norm(G, 2) ** 2), Tw


@claim(
    "thm3.numeric_sanity",
    "Theorem 3 [thm:ES] with Lemma 2's constants (numeric sanity check)",
    "For the Section 5 agent 2, the linearised unforced system x' = -A_2(g*(t)) x (desired bearings) satisfies "
    "L(t+T) <= q L(t) for every x(0) and t with q = sup L(t+T)/L(t) < 1",
    "rotating frame: q = ||P^1/2 exp(M T) P^-1/2||_2^2, T = pi/w, M = [[w K, I],[-kp pi(g0), w K - kd I]]",
    "numeric",
    "floating-point expm and 2-norm (evidence, not proof); the linearised system (desired bearings), not the nonlinear loop",
)
def _numeric():
    q, Tw = rotating_frame_supremum()
    steps = [
        Step(
            "supremum over all initial states and all t, in floating point",
            NUMERIC,
            EV_NUMERIC,
            f"||P^1/2 e^(M T) P^-1/2||^2 = {q:.6f} at T = {Tw:.6g} s (kp = 3, kd = 10, w = 0.4)",
        )
    ]
    return finish(
        steps,
        f"sup_(x(0), t) L(t+T)/L(t) = {q:.5f} < 1 for the linearised system (rotating frame, exact formula evaluated "
        "in floating point)",
        data={"sup_ratio": q, "window": Tw},
    )
