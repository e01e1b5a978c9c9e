"""Composed conclusions (issue #28, item 6): Theorem 3's exponential bound as the chain of its
registered steps, Lemma 2's per-edge bound for the first follower with the corrected constants of
the errata, and the Corollary of Section 3 (relaxed bearing rigid => Theorem 1).

Each cited claim enters as a ``cites`` step carrying that claim's effective status (an erratum's
correction; a claim proven by argument makes the composed claim proven by argument too, naming the
prose step it inherits).  The glue between the cited statements is machine-checked here."""

from __future__ import annotations

import sympy as sp

from ..core import EV_SIGN, PROVEN, UNDECIDED, Domain, Step
from ..registry import claim
from ..steps import cites, identity
from ._symbols import finish, kd, kp, lambda_M

# the cited claims' modules (imported so that the proofs cache keys this module on their sources)
from .closedloop import _lyap as _closedloop_dep  # noqa: F401
from .lemma2 import _alpha as _lemma2_dep  # noqa: F401
from .lemmaA1 import _a1_gamma as _lemmaA1_dep  # noqa: F401
from .lemmaA2 import _a2_hyp as _lemmaA2_dep  # noqa: F401
from .preliminaries import _remark as _preliminaries_dep  # noqa: F401
from .theorem1 import _thm1_conv as _theorem1_dep  # noqa: F401
from .thm3 import T, c_, gam, lam1, lam2, lamS, mu, rho

_pos = Domain(positive=[T, c_, gam, lam1, lam2, lamS, mu, rho])


def _sign_step(name: str, expr: sp.Expr, note: str) -> Step:
    ok = expr.is_positive is True
    return Step(
        name, PROVEN if ok else UNDECIDED, EV_SIGN,
        f"{note}: " + ("sign inferred" if ok else f"sign of {expr} not inferred"),
    )  # fmt: skip


def sigma_of(lam_2, mu_, T_, gamma_, c, lam_S):
    """sigma of Theorem 3 at rho = lambda_2/(mu T gamma) (thm3.sigma)."""
    r = lam_2 / (mu_ * T_ * gamma_)
    return 1 / ((1 + r) * (1 + r * c * T_**2 * gamma_ * lam_S))


def conclusion_steps(*, one_minus: sp.Expr | None = None) -> list[Step]:
    """The glue of thm3.conclusion (``one_minus`` is a test mutation of 1 - sigma)."""
    beta = c_ * T**2 * gam * lamS
    sigma = 1 / ((1 + rho) * (1 + rho * beta))
    om = (rho + rho * beta + rho**2 * beta) / ((1 + rho) * (1 + rho * beta)) if one_minus is None else one_minus
    return [
        identity(
            "1 - sigma = (rho + rho beta + rho^2 beta)/((1 + rho)(1 + rho beta)), beta = c T^2 gamma lambda_Sigma",
            sp.together(1 - sigma - om),
            _pos,
        ),
        _sign_step("0 < sigma < 1: sigma > 0 and 1 - sigma > 0", sigma * om, "every constant > 0"),
    ]


@claim(
    "thm3.conclusion",
    "Theorem 3 [thm:ES], statement: the composed conclusion",
    "If lambda_1 ||x||^2 <= L <= lambda_2 ||x||^2, L' <= -gamma x^T Sigma x with 0 <= Sigma(t), ||Sigma(t)|| <= lambda_Sigma, "
    "Sigma PE with (mu, T), and L' <= -||f(x, t)||^2/c, then for every t >= 0 "
    "||x(t)|| <= sqrt(lambda_2/(lambda_1 (1 - sigma))) ||x(0)|| exp(-sigma t/(2T)) with "
    "sigma = 1/((1 + rho)(1 + rho c T^2 gamma lambda_Sigma)) in (0, 1), rho = lambda_2/(mu T gamma)",
    "thm3.young + thm3.sigma (L(t+T) <= (1 - sigma) L(t)) + thm3.rate (the staircase and the norm envelope)",
    "symbolic identity",
    "all constants > 0; the chain of the registered steps of Theorem 3",
)
def _thm3_conclusion():
    steps = [
        cites("Young's inequality in the integral estimate", "thm3.young"),
        cites("one window: L(t+T) <= (1 - sigma) L(t)", "thm3.sigma"),
        *conclusion_steps(),
        cites("the staircase and the norm envelope", "thm3.rate"),
    ]
    return finish(steps, "the chain thm3.young -> thm3.sigma -> thm3.rate with 0 < sigma < 1 checked")


def lemma2_steps(*, lam_m: sp.Expr | None = None, ratio: sp.Expr | None = None) -> list[Step]:
    """The glue of lemma2.exponential for m = 1 (``lam_m``, ``ratio``: test mutations)."""
    c1, c2, c3 = kd - 1 / kd, kp / 2, kp / kd
    lm = kp * (kd**2 - 1 - kp * kd**2 / 4) / (kd * (kp + kd**2 - 1)) if lam_m is None else lam_m
    l1, l2 = (1 - 1 / kd) / 2, (1 + 1 / kd) / 2
    rt = (kd + 1) / (kd - 1) if ratio is None else ratio
    e, v = sp.symbols("e v", positive=True)  # kd = 1 + e, kp = 4 (1 - 1/kd^2) v/(1 + v)
    gains = {kp: 4 * (1 - 1 / kd**2) * v / (1 + v)}
    # PE of Sigma = blkdiag(pi*, I) from the PE of pi*: x^T Sbar x - mu |x|^2 = [x1^T Pbar x1 - mu |x1|^2] + (1 - mu) |x2|^2
    x = sp.Matrix(sp.symbols("x1:7", real=True))
    Pb = sp.Matrix(3, 3, lambda r, c: sp.Symbol(f"P{min(r, c)}{max(r, c)}", real=True))
    Sb = sp.diag(Pb, sp.eye(3))
    x1, x2 = x[:3, :], x[3:, :]
    mu_ = sp.Symbol("mu", positive=True)
    pe_gap = (x.T * Sb * x)[0] - mu_ * (x.T * x)[0]
    w, q, a2, cc = sp.symbols("w q a2 c", positive=True)  # w = x1^T Pbar x1 - mu |x1|^2 >= 0
    return [
        identity(
            "lambda_M(c1, c2, c3) at m = 1 = kp (kd^2 - 1 - kp kd^2/4)/(kd (kp + kd^2 - 1)) (corrected gamma_2 factor)",
            sp.together(lambda_M(c1, c2, c3) - lm),
            Domain(positive=[kp, kd], ranges={kd: (1.05, 20.0), kp: (0.05, 3.9)}),
        ),
        _sign_step(
            "lambda_M > 0 under the gain condition kd > 1, 0 < kp < 4 - 4/kd^2",
            sp.factor(sp.together(lm.subs(gains).subs(kd, 1 + e))),
            "kd = 1 + e, kp = 4 (1 - 1/kd^2) v/(1 + v), e, v > 0",
        ),
        identity(
            "lambda_2/lambda_1 = (kd + 1)/(kd - 1) for P = (1/2)[[I, I/kd],[I/kd, I]] (lemma2.alpha_bound's bounds)",
            sp.together(l2 / l1 - rt),
            Domain(positive=[kd], ranges={kd: (1.05, 20.0)}),
        ),
        identity(
            "PE of Sigma = blkdiag(pi*, I): x^T Sbar x - mu |x|^2 = [x1^T Pbar x1 - mu |x1|^2] + (1 - mu) |x2|^2",
            sp.expand(pe_gap - (((x1.T * Pb * x1)[0] - mu_ * (x1.T * x1)[0]) + (1 - mu_) * (x2.T * x2)[0])),
            Domain(real=[*x, *Pb], positive=[mu_]),
        ),
        Step(
            "so (1/T) int Sigma >= mu I for 0 < mu <= 1: w + (1 - mu) |x2|^2 >= 0 (mu = 1 - u, u >= 0)",
            PROVEN if (w + sp.Symbol("u", nonnegative=True) * (x2.T * x2)[0]).is_nonnegative else UNDECIDED,
            EV_SIGN,
            "w = x1^T Pbar x1 - mu |x1|^2 >= 0 (PE of pi_{g21*}), |x2|^2 >= 0: sign inferred",
        ),
        identity(
            "condition 2 of Theorem 3: -x^T Q x + |A x|^2/c = -(x^T (c Q - A^T A) x)/c, so c Q - A^T A >= 0 gives "
            "L' <= -|f|^2/c (f = -A x)",
            -q + a2 / cc + (cc * q - a2) / cc,
            Domain(positive=[q, a2, cc]),
        ),
    ]


@claim(
    "lemma2.exponential",
    "Lemma 2 [lem:2agent], conclusion (per-edge exponential bound, with the errata's corrected constants)",
    "For the first follower (N_2 = {1}, m = 1) with kd > 1, 0 < kp < 4 - 4/kd^2, a PE desired bearing "
    "((1/T) int_t^{t+T} pi_{g21*} >= mu I, 0 < mu <= 1) and alpha_2(t) >= alpha_min > 0 (lemma2.alpha_bound): "
    "||x~21(t)|| <= sqrt((kd + 1)/((kd - 1)(1 - sigma))) ||x~21(0)|| exp(-sigma t/(2T)) for every t >= 0, with "
    "gamma = lambda_M min(1, alpha_min^2), lambda_M = kp (kd^2 - 1 - kp kd^2/4)/(kd (kp + kd^2 - 1)), "
    "c = l_A/l_Q (Lemma A2 corrected, m = 1), lambda_Sigma = 1, rho = (1 + 1/kd)/(2 mu T gamma), "
    "sigma = 1/((1 + rho)(1 + rho c T^2 gamma)) in (0, 1)",
    "Theorem 3 (thm3.conclusion) with lambda_{1,2} = (1 -+ 1/kd)/2, L' = -x^T Q x (lyapunov.identity), "
    "Q >= gamma Sigma (lemmaA1.gamma corrected), c Q - A^T A >= 0 (lemmaA2.hypothesis corrected), ||Sigma|| <= 1 (thm3.lambda_sigma)",
    "symbolic identity",
    "gains as stated; x~21' = -A_2(g_2(t)) x~21 ([eq:dotx_1]); bearings well defined (Assumption 3)",
)
def _lemma2_exponential():
    steps = [
        cites("L' = -x^T Q x along x~' = -A x~", "lyapunov.identity"),
        cites("P's bounds and the floor alpha_min of alpha_2", "lemma2.alpha_bound"),
        cites("the corrected gamma_2 factor lambda_M (erratum)", "lemma2.gamma2"),
        cites("Q >= gamma Sigma with gamma = lambda_M min(1, alpha_min^2) (erratum)", "lemmaA1.gamma"),
        cites("c Q - A^T A >= 0 for c >= m l_A/l_Q when c1 c3 > c2^2 (erratum)", "lemmaA2.hypothesis"),
        cites("||Sigma|| <= lambda_Sigma = m = 1", "thm3.lambda_sigma"),
        *lemma2_steps(),
        cites("Theorem 3's conclusion at these constants", "thm3.conclusion"),
    ]
    return finish(
        steps,
        "Theorem 3's hypotheses for the first follower, each a registered claim (corrected forms of the errata), "
        "and the glue (lambda_M, lambda_2/lambda_1, PE of Sigma, condition 2) machine-checked",
    )


@claim(
    "corollary.relaxed_rigid",
    "Section 3, Corollary after the definition of relaxed bearing rigidity",
    "If the leader-follower formation is relaxed bearing rigid (bearing PE [def:pe_formation] and moving by a similarity "
    "p_i(t) = c(t) + s(t) R(t)^T p_i(0), s(t) > 0, with the leader's motion and the relative velocities known and bounded), "
    "then Theorem 1 applies: the bearings are well defined and rotate as g_ij(t) = R(t)^T g_ij(0), the estimator error obeys "
    "[eq:dot_pi], and every follower's estimator error converges UGE (thm1.cascade; m_i <= 3 neighbours)",
    "||p_ij(t)|| = s(t) ||p_ij(0)|| > 0 (remark.similarity_bearings); [eq:dot_pi] (thm1.estimator_error); thm1.convergence; "
    "thm1.cascade",
    "symbolic identity",
    "Theorem 1's standing assumptions; s(t) > 0",
)
def _corollary():
    return finish(
        corollary_steps(), "relaxed bearing rigid = bearing PE + a similarity motion: Theorem 1's hypotheses hold"
    )


def corollary_steps(*, scale_positive: bool = True) -> list[Step]:
    """Steps of corollary.relaxed_rigid (``scale_positive=False`` is a test mutation: a scale
    factor s(t) allowed to vanish or change sign)."""
    s0 = sp.Symbol("s", positive=True) if scale_positive else sp.Symbol("s", real=True)
    n0 = sp.Symbol("n", positive=True)  # ||p_ij(0)||
    return [
        cites("similarity motions: g_ij(t) = R(t)^T g_ij(0), ||p_ij(t)|| = s ||p_ij(0)||", "remark.similarity_bearings"),
        _sign_step(
            "the bearings are well defined: ||p_ij(t)|| = s(t) ||p_ij(0)|| > 0", s0 * n0,
            "s(t) > 0 and ||p_ij(0)|| > 0 (distinct agents at t = 0)",
        ),
        cites("the estimator error equations [eq:dot_pi]", "thm1.estimator_error"),
        cites("Theorem 1's conclusion under bearing PE", "thm1.convergence"),
        cites("Theorem 1's conclusion for every follower", "thm1.cascade"),
    ]
