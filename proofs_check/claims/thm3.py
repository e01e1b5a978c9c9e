"""Theorem 3 [thm:ES] (appendix): exponential stability of x' = -A(t) x under PE."""

from __future__ import annotations

import math

import sympy as sp

from ..core import EV_NUMERIC, EV_SIGN, NUMERIC, PROVEN, UNDECIDED, Domain, Step
from ..registry import claim
from ..steps import given, identity, monotone, rule
from ._symbols import coplanar_steps, finish, generic_psd_sum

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


def window_steps(*, tight: bool = False, weights: dict[int, sp.Expr] | None = None) -> list[Step]:
    """The integral estimate of one window [t, t+T] (eq. [eq:intL]) as seven integral inequalities,
    each a kernel rule on its premises, and their exact linear combination

        (1 + b) D - k X = sum_i w_i B_i,   every w_i > 0,  every bracket B_i >= 0,

    D = L(t) - L(t+T), X = |x(t)|^2, k = mu T gamma rho/(1+rho), b = rho c T^2 gamma lambda_Sigma
    (``tight``: the weight (tau - t) in the Schwarz step, b = rho c T^2 gamma lambda_Sigma/2;
    ``weights`` overrides some w_i: a test mutation)."""
    D, X, I_S, J, E, F, G, H = sp.symbols("D X I_S J E F G H", real=True)
    # hypotheses of Theorem 3 (its statement)
    hL = given(
        "L' bounds", "L'(t) <= -gamma x^T Sigma x and L'(t) <= -|f(x, t)|^2/c along x' = f(x, t)"
    )
    hS = given("Sigma bounds", "0 <= Sigma(t) <= lambda_Sigma I for every t")
    hPE = given("PE", "(1/T) int_t^{t+T} Sigma(tau) dtau >= mu I for every t")
    a = sp.Matrix(sp.symbols("a1:4", real=True))
    bb = sp.Matrix(sp.symbols("b1:4", real=True))
    w = a / sp.sqrt(1 + rho) + sp.sqrt(1 + rho) * bb
    young = identity(
        "pointwise Young: |a + b|^2 - rho/(1+rho) |a|^2 + rho |b|^2 = |a/sqrt(1+rho) + sqrt(1+rho) b|^2",
        sp.expand(
            ((a + bb).T * (a + bb))[0]
            - rho / (1 + rho) * (a.T * a)[0]
            + rho * (bb.T * bb)[0]
            - (w.T * w)[0]
        ),
    )
    u = sp.Symbol("u", positive=True)  # tau - t = T u/(1 + u) covers (0, T)
    weight = Step(
        "0 <= tau - t <= T on the window",
        PROVEN
        if sp.factor(sp.together(T - T * u / (1 + u))).is_positive and (T * u / (1 + u)).is_positive
        else UNDECIDED,
        EV_SIGN,
        "tau - t = T u/(1 + u), u > 0: T - (tau - t) = T/(1 + u) > 0 (sign inference)",
    )
    half = identity(
        "int_t^{t+T} (tau - t) dtau = T^2/2",
        sp.integrate(sp.Symbol("v"), (sp.Symbol("v"), 0, T)) - T**2 / 2,
    )
    tw = "(tau - t) " if tight else ""
    brackets = {
        1: (
            D - gam * I_S,
            rule(
                "B1 = D - gamma I_S >= 0, I_S = int x^T Sigma x",
                ("fundamental-theorem", "integral-monotone"),
                [hL],
                "L(t+T) - L(t) = int_t^{t+T} L' <= -gamma int_t^{t+T} x(tau)^T Sigma(tau) x(tau) dtau",
            ),
        ),
        2: (
            I_S - rho / (1 + rho) * J + rho * E,
            rule(
                "B2 = I_S - rho/(1+rho) J + rho E >= 0",
                ("fundamental-theorem", "integral-monotone"),
                [young],
                "x(tau) = x(t) + int_t^tau f (FTC); Young with a = Sigma^1/2(tau) x(t), b = Sigma^1/2(tau) int_t^tau f, "
                "integrated over the window: J = int x(t)^T Sigma x(t), E = int |Sigma^1/2 int_t^tau f|^2",
            ),
        ),
        3: (
            lamS * F - E,
            rule(
                "B3 = lambda_Sigma F - E >= 0, F = int |int_t^tau f|^2 dtau",
                ("rayleigh", "integral-monotone"),
                [hS],
                "v^T Sigma v <= lambda_max(Sigma) |v|^2 <= lambda_Sigma |v|^2 for v = int_t^tau f",
            ),
        ),
        4: (
            (G - F) if tight else (T * G - F),
            rule(
                f"B4 = {'G' if tight else 'T G'} - F >= 0, G = int {tw}int_t^tau |f|^2 ds dtau",
                ("cauchy-schwarz-integral", "integral-monotone"),
                [weight],
                "|int_t^tau f|^2 <= (tau - t) int_t^tau |f|^2"
                + ("" if tight else " <= T int_t^tau |f|^2"),
            ),
        ),
        5: (
            c_ * H - G,
            rule(
                f"B5 = c H - G >= 0, H = int {tw}(L(t) - L(tau)) dtau",
                ("fundamental-theorem", "integral-monotone"),
                [hL, weight],
                "int_t^tau |f|^2 <= -c int_t^tau L' = c (L(t) - L(tau)), times the weight "
                + (tw or "1")
                + ">= 0",
            ),
        ),
        6: (
            (T**2 / 2 * D - H) if tight else (T * D - H),
            rule(
                f"B6 = {'T^2/2' if tight else 'T'} D - H >= 0",
                ("monotone-from-derivative", "integral-monotone"),
                [hL, hS, weight, *([half] if tight else [])],
                "L' <= -gamma x^T Sigma x <= 0, so L(t) - L(tau) <= L(t) - L(t+T) = D on the window; "
                + ("int_t^{t+T} (tau - t) dtau = T^2/2" if tight else "int_t^{t+T} dtau = T"),
            ),
        ),
        7: (
            J - mu * T * X,
            rule(
                "B7 = J - mu T X >= 0",
                "integral-linear",
                [hPE],
                "J = x(t)^T (int_t^{t+T} Sigma) x(t) >= mu T |x(t)|^2",
            ),
        ),
    }
    bcoef = rho * c_ * T**2 * gam * lamS / (2 if tight else 1)
    k = mu * T * gam * rho / (1 + rho)
    wts = {
        1: 1,
        2: gam,
        3: gam * rho,
        4: gam * rho * lamS,
        5: gam * rho * lamS * (1 if tight else T),
        6: gam * rho * lamS * c_ * (1 if tight else T),
        7: gam * rho / (1 + rho),
    }
    wts.update(weights or {})
    combo = identity(
        f"(1 + b) D - k X = sum_i w_i B_i (b = rho c T^2 gamma lambda_Sigma{'/2' if tight else ''}, "
        "k = mu T gamma rho/(1 + rho))",
        sp.together((1 + bcoef) * D - k * X - sum(wts[i] * brackets[i][0] for i in brackets)),
        Domain(positive=[T, c_, gam, lamS, mu, rho], real=[D, X, I_S, J, E, F, G, H]),
    )
    signs = Step(
        "every weight w_i > 0",
        PROVEN if all(sp.sympify(wv).is_positive for wv in wts.values()) else UNDECIDED,
        EV_SIGN,
        "w = "
        + ", ".join(str(wts[i]) for i in sorted(wts))
        + " (sign inference on positive constants)",
    )
    return [hL, hS, hPE, young, weight, *([half] if tight else []),
            *(brackets[i][1] for i in sorted(brackets)), combo, signs]  # fmt: skip


@claim(
    "thm3.sigma",
    "Theorem 3 [thm:ES], proof and statement",
    "Under Theorem 3's hypotheses (L <= lambda_2 ||x||^2, L' <= -gamma x^T Sigma x, 0 <= Sigma <= lambda_Sigma I, "
    "(1/T) int_t^{t+T} Sigma >= mu I, L' <= -||f||^2/c along x' = f) and any rho > 0: "
    "L(t+T) - L(t) <= -mu T gamma rho/(1+rho) ||x(t)||^2 + c rho gamma lambda_Sigma T^2 (L(t) - L(t+T)) (eq. [eq:intL]), hence "
    "L(t+T) <= (1 - sigma) L(t) with sigma = rho mu T gamma / ((1+rho)(1 + rho c T^2 gamma lambda_Sigma) lambda_2); with "
    "rho = lambda_2/(mu T gamma), sigma = 1/((1+rho)(1 + rho c T^2 gamma lambda_Sigma)) < 1",
    "D = L(t) - L(t+T): (1 + b) D - k ||x||^2 = sum_i w_i B_i with seven integral inequalities B_i >= 0 and w_i > 0; "
    "D (1 + b) >= k ||x||^2 >= (k/lambda_2) L(t);  L(t) - k L(t)/((1+b) lambda_2) = (1 - sigma) L(t)",
    "symbolic identity",
    "all constants > 0; x absolutely continuous, L C^1 along the solution",
)
def _sigma():
    general = rho * mu * T * gam / ((1 + rho) * (1 + rho * c_ * T**2 * gam * lamS) * lam2)
    r = lam2 / (mu * T * gam)
    simplified = 1 / ((1 + r) * (1 + r * c_ * T**2 * gam * lamS))
    beta, L = sp.symbols("beta L", positive=True)
    D, X = sp.symbols("D X", real=True)
    k = mu * T * gam * rho / (1 + rho)
    b = rho * c_ * T**2 * gam * lamS
    s = 1 / ((1 + rho) * (1 + rho * beta))
    steps = [
        *window_steps(),
        given("L upper bound", "L(t) <= lambda_2 ||x(t)||^2 for every t"),
        identity(
            "(1 - sigma) L(t) - L(t+T) = [(1 + b) D - k X]/(1 + b) + (k/(1 + b)) [X - L(t)/lambda_2], "
            "L(t+T) = L(t) - D, X = ||x(t)||^2",
            sp.together(
                (1 - general) * L
                - (L - D)
                - (((1 + b) * D - k * X) / (1 + b) + k / (1 + b) * (X - L / lam2))
            ),
            Domain(positive=[T, c_, gam, lamS, mu, rho, lam2, L], real=[D, X]),
            note="first bracket >= 0: the certificate above; second >= 0: the upper bound on L; weights 1/(1 + b), "
            "k/(1 + b) > 0 (positive constants)",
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
        steps,
        "the integral estimate is seven integral inequalities (kernel rules: fundamental theorem, monotonicity "
        "of the integral, Rayleigh, Cauchy-Schwarz in L^2, PE) combined by an exact linear certificate; the "
        "algebra is machine-checked",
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
        note="brackets >= 0 by the hypothesis lambda_1 ||x||^2 <= L <= lambda_2 ||x||^2 and the staircase above; weights "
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
    "0 < sigma < 1, T > 0; N the smallest integer with t <= N T; L(s + T) <= (1 - sigma) L(s) (thm3.sigma), L non-increasing, "
    "lambda_1 ||x||^2 <= L <= lambda_2 ||x||^2",
)
def _rate():
    f = -sp.log(1 - sig) - sig
    N, t = sp.symbols("N t", positive=True)
    b = sp.log(1 / (1 - sig)) / T
    lhs_log = (N - 1) * sp.log(1 - sig)
    rhs_log = sp.expand_log(-b * N * T - sp.log(1 - sig), force=True)
    bb = sp.Symbol("b", positive=True)
    hW = given("one window", "L(s + T) <= (1 - sigma) L(s) for every s >= 0 (thm3.sigma)")
    hM = given("L non-increasing", "L' <= -gamma x^T Sigma x <= 0 (Sigma >= 0)")
    q, L0, Lk, L1 = sp.symbols(
        "q L_0 L_k L_k1", positive=True
    )  # q = 1 - sigma; L(0), L((N-2)T), L((N-1)T)
    ind = identity(
        "induction step: q^(N-1) L(0) - L((N-1)T) = q [q^(N-2) L(0) - L((N-2)T)] + [q L((N-2)T) - L((N-1)T)]",
        q ** (N - 1) * L0 - L1 - (q * (q ** (N - 2) * L0 - Lk) + (q * Lk - L1)),
        note="both brackets >= 0 (the induction hypothesis; one window at s = (N-2) T) and q = 1 - sigma > 0",
    )
    steps = [
        hW,
        hM,
        ind,
        rule(
            "staircase: L(t) <= L((N-1)T) <= (1 - sigma)^(N-1) L(0) for (N-1) T <= t <= N T",
            ("induction", "monotone-from-derivative"),
            [hW, hM, ind],
            "P(N): L((N-1)T) <= q^(N-1) L(0); P(1) is equality, P(N-1) => P(N) by the identity above and one window at "
            "s = (N-2) T; then L(t) <= L((N-1)T) as L is non-increasing",
        ),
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
        *window_steps(tight=True),
    ]
    return finish(
        steps,
        "(i) the window estimate with the weight (tau - t) kept (b with T^2/2), an exact linear certificate of "
        "kernel-rule inequalities; (ii) the optimal rho: both machine-checked",
    )


def _expm(A):
    """e^A in floating point by scaling and squaring with a degree-24 Taylor polynomial (||A/2^k|| <= 1/2:
    truncation below 1e-30 relative), numpy only (no scipy import in a proofs run)."""
    import numpy as np

    k = max(0, int(np.ceil(np.log2(max(np.linalg.norm(A, 1), 1e-300) / 0.5))))
    B = A / 2.0**k
    E, term = np.eye(A.shape[0]), np.eye(A.shape[0])
    for j in range(1, 25):
        term = term @ B / j
        E = E + term
    for _ in range(k):
        E = E @ E
    return E


def rotating_frame_supremum(
    kp: float = 3.0, kd: float = 10.0, w: float = 0.4
) -> tuple[float, float]:
    """(sup over x(0) and t of L(t+T)/L(t), T) for x' = -A_2(g*(t)) x with g*(t) = R(t)^T e1 about e_z.

    In coordinates rotating with R(t) the system is z' = M z, M = [[w K, I], [-kp pi0, w K - kd I]],
    and P commutes with blkdiag(R, R), so L(t+T)/L(t) = |P^1/2 e^{MT} P^-1/2 u|^2 for a unit u:
    the supremum is ||P^1/2 e^{MT} P^-1/2||_2^2 (floating point)."""
    import numpy as np

    K = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    pi0 = np.diag([0.0, 1.0, 1.0])
    I3, Tw = np.eye(3), math.pi / w
    M = np.block([[w * K, I3], [-kp * pi0, w * K - kd * I3]])
    P = 0.5 * np.block([[I3, I3 / kd], [I3 / kd, I3]])
    lam, V = np.linalg.eigh(P)  # P symmetric > 0: P^1/2 = V diag(sqrt(lam)) V^T
    Ph = V @ np.diag(np.sqrt(lam)) @ V.T
    Phi = V @ np.diag(1 / np.sqrt(lam)) @ V.T
    G = Ph @ _expm(M * Tw) @ Phi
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


def lambda_sigma_steps() -> list[Step]:
    """thm3.lambda_sigma for any m: a generic term, the finite sum, and the attaining coplanar case."""
    from ..core import proj

    term, bound = generic_psd_sum(
        "generic bearing y_j: x^T (I - pi_j) x = (y_j^T x)^2 >= 0",
        lambda y: sp.eye(3) - proj(y),
        lambda y, x: (sp.Matrix(y).T * x)[0] ** 2,
        "x^T (m I - S) x = sum_j (y_j^T x)^2 >= 0 for every m: S <= m I",
        "m I - S = sum_{j in N_i} (I - pi_j), each term PSD (the generic step above)",
    )
    return [term, bound, *coplanar_steps()]


@claim(
    "thm3.lambda_sigma",
    "Theorem 3 [thm:ES], the bound ||Sigma(t)|| <= lambda_Sigma with Sigma_i of eq. [eq:Qi_Sigmai]",
    "lambda_Sigma = m_i bounds ||Sigma_i||, Sigma_i = blkdiag(sum_j pi_{g_ij*}, I); it is attained for m_i = 1 and "
    "for coplanar bearings",
    "x^T (m I - sum_j pi_j) x = sum_j (y_j^T x)^2 >= 0 and m - 1 >= 0; coplanar bearings: S n = m n",
    "symbolic identity",
    "y_j in S^2; a generic bearing y_j (symbols standing for any of them), any m = m_i >= 1 by the kernel rule "
    "finite-sum",
)
def _lambda_sigma():
    steps = lambda_sigma_steps()
    return finish(
        steps,
        "S <= m I, and the identity block is 1 <= m, so ||Sigma_i|| <= m: lambda_Sigma = m_i is a valid (and "
        "for coplanar bearings the tight) bound",
    )
