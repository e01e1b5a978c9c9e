"""The compositional validated route (issue #24): the steps ``analysis/model/validated/compose.py``
rests on, with their exact statements.  Machine-checked where they are algebra (sympy); the
comparison lemma, the first-exit-time induction and the norm inequalities are labelled prose."""

from __future__ import annotations

import sympy as sp

from ..core import EV_EXACT, PROVEN, UNDECIDED, Step
from ..registry import claim
from ..steps import argument, identity
from ._symbols import finish

lam, r, d, tau, sig = sp.symbols("lambda r d tau sigma", positive=True)
b, K, g = sp.symbols("b K g", nonnegative=True)
y = sp.Symbol("y", nonnegative=True)


def _nonneg(name: str, expr: sp.Expr, note: str) -> Step:
    ok = sp.simplify(expr).is_nonnegative
    return Step(name, PROVEN if ok else UNDECIDED, EV_EXACT, note)


@claim(
    "compositional.comparison",
    "validated route (issue #24): compose.py envelope of one follower; Proposition [prop:rate] made explicit",
    "If D+ beta <= -lambda beta + K e^{-r tau} on [0, T) with beta(0) <= b, 0 < r < lambda, K >= 0, then for tau in [0, T): "
    "beta(tau) <= w(tau) := b e^{-lambda tau} + K (e^{-r tau} - e^{-lambda tau})/(lambda - r) <= max(b, K/(lambda - r)) e^{-r tau}; "
    "and a parent bound C_j e^{-r_j sigma} with r_j >= r is <= C_j e^{-r sigma}",
    "w' = -lambda w + K e^{-r tau}, w(0) = b;  e^{r tau} w = x b + (1 - x) K/(lambda - r), x = e^{-(lambda - r) tau} in (0, 1]",
    "symbolic identity",
    "lambda = r + d, d > 0; tau, sigma >= 0; beta continuous, D+ the upper right Dini derivative",
)
def _comparison():
    L = r + d  # lambda > r
    conv = sp.integrate(sp.exp(-L * (tau - sig)) * sp.exp(-r * sig), (sig, 0, tau), conds="none")
    w = b * sp.exp(-L * tau) + K * (sp.exp(-r * tau) - sp.exp(-L * tau)) / d
    x = sp.exp(-d * tau)
    B = K / d
    steps = [
        identity(
            "int_0^tau e^{-lambda(tau-sigma)} e^{-r sigma} dsigma = (e^{-r tau} - e^{-lambda tau})/(lambda - r)",
            sp.simplify(conv - (sp.exp(-r * tau) - sp.exp(-L * tau)) / d),
        ),
        identity(
            "w solves the comparison equation: w' + lambda w - K e^{-r tau} = 0 and w(0) = b",
            [
                sp.simplify(sp.diff(w, tau) + L * w - K * sp.exp(-r * tau)),
                sp.simplify(w.subs(tau, 0) - b),
            ],
        ),
        argument(
            "scalar comparison lemma",
            "Khalil, Nonlinear Systems (3rd ed.), Lemma 3.4 (comparison lemma; the Dini-derivative form of "
            "its proof): D+ beta <= -lambda beta + K e^{-r tau} and beta(0) <= w(0) give beta <= w on [0, T)",
            fact="comparison lemma (Khalil, Nonlinear Systems, 3rd ed., Lemma 3.4)",
        ),
        identity(
            "e^{r tau} w(tau) = x b + (1 - x) K/(lambda - r) with x = e^{-(lambda - r) tau}",
            sp.simplify(sp.exp(r * tau) * w - (x * b + (1 - x) * B)),
        ),
        # x = 1/(1 + y), y = e^{d tau} - 1 >= 0, covers x in (0, 1]
        _nonneg(
            "convex combination, case b = B + g >= B: max - (x b + (1 - x) B) = g (1 - x) >= 0",
            (B + g) - (1 / (1 + y) * (B + g) + (1 - 1 / (1 + y)) * B),
            "x = 1/(1 + y), y >= 0; sympy sign inference on nonnegative symbols",
        ),
        _nonneg(
            "convex combination, case B = b + g > b: max - (x b + (1 - x) B) = g x >= 0",
            (b + g) - (1 / (1 + y) * b + (1 - 1 / (1 + y)) * (b + g)),
            "x = 1/(1 + y), y >= 0; sympy sign inference on nonnegative symbols",
        ),
        _nonneg(
            "slower parent rate: e^{-r sigma} - e^{-(r + g) sigma} = e^{-r sigma} (1 - e^{-g sigma}) >= 0",
            sp.exp(-r * sig) * (1 - 1 / (1 + y)),
            "e^{-g sigma} = 1/(1 + y), y = e^{g sigma} - 1 >= 0",
        ),
    ]
    return finish(
        steps,
        "closed form, ODE and the convex-combination bound machine-checked; the comparison lemma is prose",
    )


@claim(
    "compositional.peak",
    "validated route (issue #24): compose.peak_upper, the cap test's sup of a follower's bound",
    "for 0 < r < lambda, B = K/(lambda - r) > b >= 0, p = r/(lambda - r): sup_{tau >= 0} w(tau) = max_{x in (0,1]} x^p (B + (b - B) x), "
    "attained at x = min(1, x*), x* = p B/((p + 1)(B - b)), with value x*^p B/(p + 1) when x* < 1; sup w = b when b >= B",
    "w(tau) = x^p (B + (b - B) x), x = e^{-(lambda - r) tau};  d/dx [x^p (B + (b - B) x)] = x^{p-1} (p B + (p + 1)(b - B) x)",
    "symbolic identity",
    "lambda = r + d, d > 0",
)
def _peak():
    L = r + d
    p = r / d
    B = K / d
    x = sp.Symbol("x", positive=True)
    w = b * sp.exp(-L * tau) + K * (sp.exp(-r * tau) - sp.exp(-L * tau)) / d
    f = x**p * (B + (b - B) * x)
    xs = p * B / ((p + 1) * (B - b))
    steps = [
        identity(
            "w(tau) = x^p (B + (b - B) x) at x = e^{-(lambda - r) tau}",
            sp.simplify(sp.expand_power_base(f.subs(x, sp.exp(-d * tau)), force=True) - w),
        ),
        identity(
            "f'(x) = x^{p-1} (p B + (p + 1)(b - B) x)",
            sp.simplify(sp.diff(f, x) - x ** (p - 1) * (p * B + (p + 1) * (b - B) * x)),
        ),
        identity(
            "f(x*) = x*^p B/(p + 1)",
            sp.simplify(f.subs(x, xs) - xs**p * B / (p + 1)),
        ),
        argument(
            "sign of f'",
            "x^{p-1} > 0 on (0, 1]; the factor p B + (p + 1)(b - B) x is affine in x, positive at x = 0, and "
            "decreasing with its root x* when b < B (nondecreasing when b >= B): so f increases on (0, min(1, x*)] "
            "and decreases after; the maximum over (0, 1] is f(min(1, x*)), i.e. b = f(1) when x* >= 1 or b >= B",
            fact="a differentiable function is nondecreasing where f' >= 0 and nonincreasing where f' <= 0 "
            "(mean value theorem)",
        ),
    ]
    return finish(steps, "identities machine-checked; the monotonicity reading of f' is prose")


@claim(
    "compositional.invariance",
    "validated route (issue #24): Assumption 3 for t >= t_i and the envelopes, by induction along the topological order",
    "Let every parent j of follower i satisfy beta_j(t) <= C_j e^{-r_j t} for t >= t_j, t_j <= t_i (leader: beta = 0). "
    "If gy_i peak_i + gy_j sup_{t >= t_i} beta_j < s |d_ij| sin(theta_ij) for every edge (i, j), with peak_i >= sup w_i, then for all "
    "t >= t_i every bearing of i stays in its cap, beta_i(t) <= w_i(t - t_i) <= C_i e^{-r_i t} and |q_ij(t)| >= s|d_ij| - S_ij > 0",
    "T* = sup{T >= t_i: |y_j - y_i| <= s|d_ij| sin theta_ij on [t_i, T] for every edge of i}; strict bound at T* contradicts T* < oo",
    "symbolic inequality",
    "the closed loop's solution exists on [0, T_max) (F smooth where every q_ij != 0); the local certificate and its cap "
    "verified (analysis/ lyapunov.py), |y| <= gy ||z||_P (exact PD test), |q - s d| <= s|d| sin theta => angle(q, d) <= theta "
    "(rotating.cap_angle), the cap LMI for every bearing in the cap (rotating.cap_norm, compositional.cap_young)",
)
def _invariance():
    return finish(
        [
            argument(
                "first-exit-time argument, one follower",
                "at t_i, |y_j - y_i| <= gy_i beta_i + gy_j beta_j <= gy_i b_i + gy_j sup beta_j < margin (strict). Let T* be "
                "the supremum above, T* > t_i by continuity. On [t_i, T*) the bearings are in their caps, so the cap LMI gives "
                "D+ beta_i <= -lambda_i beta_i + sum_j L_ij beta_j <= -lambda_i beta_i + K e^{-r_i (t - t_i)} and, by "
                "compositional.comparison, beta_i <= w_i; hence |y_j - y_i| <= gy_i peak_i + gy_j sup beta_j = S_ij < margin on "
                "[t_i, T*). If T* < T_max, continuity gives the strict bound at T* and beyond it, contradicting maximality; so "
                "the bounds hold on [t_i, T_max)",
                fact="continuity of the solution and of the bounds (first-exit-time argument, Khalil Sec. 3.3)",
            ),
            argument(
                "induction along the topological order and global existence",
                "followers are processed in topological order with t_j <= t_i for every parent j, so each parent's envelope "
                "holds on [t_i, T_max) when i is treated; before its entry time each follower is inside the validated "
                "enclosure. Every z_i is then bounded and every |q_ij| bounded away from 0 on [0, T_max), a compact subset of "
                "the domain of the smooth F, so T_max = oo (standard continuation of solutions)",
                fact="continuation of solutions of a locally Lipschitz ODE that stay in a compact set "
                "(Khalil, Nonlinear Systems, 3rd ed., Thm 3.3)",
            ),
        ],
        "prose (first exit time + induction on the topological order), labelled as such",
    )


@claim(
    "compositional.cap_young",
    "validated route (issues #12, #24): lyapunov.py step 2, the cap LMI from the Young (Petersen) inequality",
    "for eps > 0, rho >= 0 and vectors a, c with |a^T X c| <= rho |a| |c|: 2 a^T X c <= eps |a|^2 + (rho^2/eps) |c|^2",
    "eps A^2 + (rho^2/eps) C^2 - 2 rho A C = (sqrt(eps) A - rho C/sqrt(eps))^2 >= 0,  A = |a|, C = |c|",
    "symbolic identity",
    "||X||_2 <= rho = kp sum_j sin(theta_j) (rotating.cap_norm)",
)
def _cap_young():
    e, rho, A, C = sp.symbols("epsilon rho A C", positive=True)
    return finish(
        [
            identity(
                "eps A^2 + (rho^2/eps) C^2 - 2 rho A C = (sqrt(eps) A - rho C/sqrt(eps))^2",
                sp.expand(
                    e * A**2
                    + rho**2 / e * C**2
                    - 2 * rho * A * C
                    - (sp.sqrt(e) * A - rho * C / sp.sqrt(e)) ** 2
                ),
            ),
            argument(
                "norm bound",
                "|a^T X c| <= |a| ||X||_2 |c| (Cauchy-Schwarz and the operator norm)",
                fact="Cauchy-Schwarz inequality and the definition of the operator 2-norm",
            ),
        ],
        "the square completion is machine-checked; the norm bound is prose",
    )


@claim(
    "compositional.coupling",
    "validated route (issues #12, #24): region.py (a), the coupling constants L_ij",
    "|kp pi y + kd u|^2 <= (kp^2/a + kd^2)(a |y|^2 + |u|^2) for every orthogonal projector pi and a > 0",
    "(kp Y + kd U)^2 <= (kp^2/a + kd^2)(a Y^2 + U^2), the difference being (kp U/sqrt(a) - kd sqrt(a) Y)^2",
    "symbolic identity",
    "Y = |y|, U = |u|; |pi y| <= |y| (||pi|| <= 1)",
)
def _coupling():
    kp, kd, a, Y, U = sp.symbols("kp kd a Y U", positive=True)
    return finish(
        [
            argument(
                "triangle inequality",
                "|kp pi y + kd u| <= kp |pi y| + kd |u| <= kp Y + kd U, as ||pi||_2 <= 1",
                fact="triangle inequality; an orthogonal projector has 2-norm <= 1",
            ),
            identity(
                "(kp^2/a + kd^2)(a Y^2 + U^2) - (kp Y + kd U)^2 = (kp U/sqrt(a) - kd sqrt(a) Y)^2",
                sp.expand(
                    (kp**2 / a + kd**2) * (a * Y**2 + U**2)
                    - (kp * Y + kd * U) ** 2
                    - (kp * U / sp.sqrt(a) - kd * sp.sqrt(a) * Y) ** 2
                ),
            ),  # fmt: skip
        ],
        "Cauchy-Schwarz machine-checked; the triangle inequality is prose",
    )
