"""The compositional validated route (issue #24): the steps ``analysis/model/validated/compose.py``
rests on, with their exact statements.  Machine-checked where they are algebra (sympy); the
first-exit-time induction is labelled prose; the comparison lemma and the maximum of the peak are kernel
rules (steps.RULES) on machine-checked premises."""

from __future__ import annotations

import sympy as sp

from ..core import EV_SIGN, PROVEN, UNDECIDED, Domain, Step, proj
from ..registry import claim
from ..steps import argument, identity, rule
from ._symbols import finish

lam, r, d, tau, sig = sp.symbols("lambda r d tau sigma", positive=True)
b, K, g = sp.symbols("b K g", nonnegative=True)
y = sp.Symbol("y", nonnegative=True)


def _sign(name: str, expr: sp.Expr, note: str, *, role: str = "claim") -> Step:
    """Step: ``expr >= 0`` by sympy's sign inference on the declared (non)negative symbols."""
    ok = expr.is_nonnegative is True
    return Step(
        name,
        PROVEN if ok else UNDECIDED,
        EV_SIGN,
        f"{note}: " + ("sign inferred" if ok else f"sign of {expr} not inferred"),
        None,
        role,
    )


def comparison_steps(*, slack_sign: int = 1) -> list[Step]:
    """Steps of compositional.comparison (``slack_sign = -1`` is a test mutation: the hypothesis
    with the wrong sign of its slack)."""
    L = r + d  # lambda > r
    integrand = sp.exp(-L * (tau - sig)) * sp.exp(-r * sig)
    F = sp.exp(-L * tau) * sp.exp(d * sig) / d  # an antiderivative in sigma
    w = b * sp.exp(-L * tau) + K * (sp.exp(-r * tau) - sp.exp(-L * tau)) / d
    dw = sp.diff(w, tau)
    x = sp.exp(-d * tau)
    B = K / d
    beta, Dp = sp.symbols("beta Dbeta", real=True)  # beta(tau) and D+ beta(tau)
    s = sp.Symbol("s", nonnegative=True)  # slack of the hypothesis: D+ beta = -lambda beta + K e^{-r tau} - s
    hyp = -L * beta + K * sp.exp(-r * tau) - slack_sign * s
    dini_v = sp.exp(L * tau) * (Dp - dw) + L * sp.exp(L * tau) * (beta - w)  # D+ of e^{lambda tau}(beta - w)
    ode = identity(
        "w solves the comparison equation: w' + lambda w - K e^{-r tau} = 0 and w(0) = b",
        [sp.expand(dw + L * w - K * sp.exp(-r * tau)), w.subs(tau, 0) - b],
    )
    dv = identity(
        "D+ v = -e^{lambda tau} s for v = e^{lambda tau} (beta - w), where D+ beta = -lambda beta + K e^{-r tau} - s",
        sp.expand(dini_v.subs(Dp, hyp) + sp.exp(L * tau) * s),
        note="D+ v by the limit laws of the rule below; s >= 0 is the slack of the hypothesis",
    )
    dv_sign = _sign(
        "D+ v = -e^{lambda tau} s <= 0",
        -sp.expand(dini_v.subs(Dp, hyp)),
        "-D+ v with s >= 0 (D+ beta <= -lambda beta + K e^{-r tau})",
    )
    anti = identity(
        "F(sigma) = e^{-lambda tau} e^{(lambda - r) sigma}/(lambda - r): F' = e^{-lambda(tau-sigma)} e^{-r sigma} and "
        "F(tau) - F(0) = (e^{-r tau} - e^{-lambda tau})/(lambda - r)",
        [
            sp.expand(sp.diff(F, sig) - integrand),
            sp.expand(F.subs(sig, tau) - F.subs(sig, 0) - (sp.exp(-r * tau) - sp.exp(-L * tau)) / d),
        ],
    )
    return [
        anti,
        rule(
            "int_0^tau e^{-lambda(tau-sigma)} e^{-r sigma} dsigma = (e^{-r tau} - e^{-lambda tau})/(lambda - r)",
            "fundamental-theorem",
            [anti],
            "f(sigma) = e^{-lambda(tau - sigma)} e^{-r sigma} on [0, tau], F above",
        ),
        ode,
        dv,
        dv_sign,
        rule(
            "scalar comparison lemma: beta <= w on [0, T)",
            "dini-monotone",
            [ode, dv, dv_sign],
            "v = e^{lambda tau} (beta - w) is continuous with D+ v <= 0 on [0, T), so v(tau) <= v(0) = beta(0) - b <= 0 "
            "and beta = w + e^{-lambda tau} v <= w",
        ),
        identity(
            "e^{r tau} w(tau) = x b + (1 - x) K/(lambda - r) with x = e^{-(lambda - r) tau}",
            sp.expand(sp.exp(r * tau) * w - (x * b + (1 - x) * B)),
        ),
        # x = 1/(1 + y), y = e^{d tau} - 1 >= 0, covers x in (0, 1]
        _sign(
            "convex combination, case b = B + g >= B: max - (x b + (1 - x) B) = g (1 - x) >= 0",
            sp.factor(sp.together((B + g) - (1 / (1 + y) * (B + g) + (1 - 1 / (1 + y)) * B))),
            "x = 1/(1 + y), y >= 0",
        ),
        _sign(
            "convex combination, case B = b + g > b: max - (x b + (1 - x) B) = g x >= 0",
            sp.factor(sp.together((b + g) - (1 / (1 + y) * b + (1 - 1 / (1 + y)) * (b + g)))),
            "x = 1/(1 + y), y >= 0",
        ),
        _sign(
            "slower parent rate: e^{-r sigma} - e^{-(r + g) sigma} = e^{-r sigma} (1 - e^{-g sigma}) >= 0",
            sp.factor(sp.together(sp.exp(-r * sig) * (1 - 1 / (1 + y)))),
            "e^{-g sigma} = 1/(1 + y), y = e^{g sigma} - 1 >= 0",
        ),
    ]


@claim(
    "compositional.comparison",
    "validated route (issue #24): compose.py envelope of one follower; Proposition [prop:rate] made explicit",
    "If D+ beta <= -lambda beta + K e^{-r tau} on [0, T) with beta(0) <= b, 0 < r < lambda, K >= 0, then for tau in [0, T): "
    "beta(tau) <= w(tau) := b e^{-lambda tau} + K (e^{-r tau} - e^{-lambda tau})/(lambda - r) <= max(b, K/(lambda - r)) e^{-r tau}; "
    "and a parent bound C_j e^{-r_j sigma} with r_j >= r is <= C_j e^{-r sigma}",
    "w' = -lambda w + K e^{-r tau}, w(0) = b; D+[e^{lambda tau}(beta - w)] = -e^{lambda tau} s <= 0; "
    "e^{r tau} w = x b + (1 - x) K/(lambda - r), x = e^{-(lambda - r) tau} in (0, 1]",
    "symbolic identity",
    "lambda = r + d, d > 0; tau, sigma >= 0; beta continuous, D+ the upper right Dini derivative",
)
def _comparison():
    return finish(
        comparison_steps(),
        "closed form, ODE, the Dini derivative of e^{lambda tau}(beta - w) and the convex-combination bound "
        "machine-checked; the comparison lemma is the kernel rule dini-monotone on them",
    )


def peak_steps(*, xstar_scale: sp.Expr | int = 1) -> list[Step]:
    """Steps of compositional.peak (``xstar_scale != 1`` is a test mutation: a wrong x*)."""
    L = r + d
    p = r / d
    dl = sp.Symbol("Delta", positive=True)  # B - b > 0 in the case b < B
    x = sp.Symbol("x", positive=True)
    B = K / d
    w = b * sp.exp(-L * tau) + K * (sp.exp(-r * tau) - sp.exp(-L * tau)) / d
    f = x**p * (B + (b - B) * x)
    h = p * B + (p + 1) * (b - B) * x  # f' = x^{p-1} h
    xs = xstar_scale * p * B / ((p + 1) * (B - b))
    below = {K: d * (b + dl)}  # B = b + Delta > b
    above = {b: B + g}  # b = B + g >= B
    xs_b = xs.subs(below)
    fprime = identity(
        "f'(x) = x^{p-1} (p B + (p + 1)(b - B) x)",
        sp.expand(sp.diff(f, x) - x ** (p - 1) * h),
    )
    up = _sign(
        "f' >= 0 on (0, x*] (b < B): x = x*/(1 + y), y >= 0",
        sp.factor(sp.together((x ** (p - 1) * h).subs(below).subs(x, xs_b / (1 + y)))),
        "B = b + Delta, Delta > 0",
    )
    down = _sign(
        "f' <= 0 on [x*, oo) (b < B): x = x* (1 + y), y >= 0",
        sp.factor(sp.together(-(x ** (p - 1) * h).subs(below).subs(x, xs_b * (1 + y)))),
        "B = b + Delta, Delta > 0",
    )
    up_all = _sign(
        "f' > 0 on (0, oo) when b >= B: b = B + g, g >= 0",
        sp.factor(sp.together((x ** (p - 1) * h).subs(above))),
        "g >= 0, x > 0",
    )
    return [
        identity(
            "w(tau) = x^p (B + (b - B) x) at x = e^{-(lambda - r) tau}",
            sp.expand(sp.expand_power_base(f.subs(x, sp.exp(-d * tau)), force=True) - w),
        ),
        fprime,
        identity("f(x*) = x*^p B/(p + 1)", sp.factor(f.subs(x, xs) - xs**p * B / (p + 1))),
        identity("f(1) = b", f.subs(x, 1) - b),
        up,
        down,
        up_all,
        rule(
            "the maximum over (0, 1] is f(min(1, x*)) (b < B) and f(1) = b (b >= B)",
            "monotone-from-derivative",
            [fprime, up, down, up_all],
            "L = -f on (0, x*] and L = f on [x*, oo) when b < B; L = -f on (0, 1] when b >= B; tau -> x = "
            "e^{-(lambda - r) tau} maps [0, oo) onto (0, 1]",
        ),
    ]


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
    return finish(
        peak_steps(),
        "identities and the sign of f' on each side of x* machine-checked; the maximum by the kernel rule "
        "monotone-from-derivative",
    )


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


def cap_young_steps(*, cross: int = 2) -> list[Step]:
    """Steps of compositional.cap_young for 3x3 X (``cross != 2`` is a test mutation)."""
    e, rho = sp.symbols("epsilon rho", positive=True)
    a = sp.Matrix(sp.symbols("a1:4", real=True))
    c = sp.Matrix(sp.symbols("c1:4", real=True))
    X = sp.Matrix(3, 3, sp.symbols("X1:10", real=True))
    q = sp.Symbol("q", nonnegative=True)  # rho^2 |c|^2 - |X c|^2 >= 0 (||X||_2 <= rho)
    sq = lambda v: (v.T * v)[0]  # noqa: E731
    young = e * sq(a) + rho**2 / e * sq(c) - cross * (a.T * X * c)[0]
    split = (sq(e * a - X * c) + (rho**2 * sq(c) - sq(X * c))) / e
    comp = (sq(e * a - X * c) + q) / e  # the right side with q for rho^2 |c|^2 - |X c|^2
    return [
        identity(
            "eps |a|^2 + (rho^2/eps) |c|^2 - 2 a^T X c = (|eps a - X c|^2 + (rho^2 |c|^2 - |X c|^2))/eps "
            "(generic 3x3 X, a, c in R^3)",
            sp.expand(e * (young - split)),
        ),
        _sign(
            "the right side is >= 0: a sum of squares plus (rho^2 |c|^2 - |X c|^2)/eps, |X c| <= rho |c|",
            comp,
            "rho^2 |c|^2 - |X c|^2 = q >= 0 by ||X||_2 <= rho (the definition of the operator norm)",
        ),
    ]


@claim(
    "compositional.cap_young",
    "validated route (issues #12, #24): lyapunov.py step 2, the cap LMI from the Young (Petersen) inequality",
    "for eps > 0, rho >= 0, a 3x3 matrix X with ||X||_2 <= rho (|X c| <= rho |c| for every c) and vectors a, c in R^3: "
    "2 a^T X c <= eps |a|^2 + (rho^2/eps) |c|^2",
    "eps |a|^2 + (rho^2/eps) |c|^2 - 2 a^T X c = (|eps a - X c|^2 + rho^2 |c|^2 - |X c|^2)/eps >= 0",
    "symbolic identity",
    "||X||_2 <= rho = kp sum_j sin(theta_j) (rotating.cap_norm); a = P_u^T z, c = E z (3-vectors)",
)
def _cap_young():
    return finish(
        cap_young_steps(),
        "the completion of the square is an exact identity in the entries of X, a, c; its sign by inference "
        "on a sum of squares and the norm hypothesis",
    )


def coupling_steps(*, weight: sp.Expr | None = None) -> list[Step]:
    """Steps of compositional.coupling for pi = I - g g^T, |g| = 1 (``weight`` is a test mutation
    of the factor kp^2/a + kd^2)."""
    kp, kd, a = sp.symbols("kp kd a", positive=True)
    gv = sp.symbols("g1:4", real=True)
    yv = sp.Matrix(sp.symbols("y1:4", real=True))
    uv = sp.Matrix(sp.symbols("u1:4", real=True))
    pi = proj(gv)
    sq = lambda v: (v.T * v)[0]  # noqa: E731
    wt = kp**2 / a + kd**2 if weight is None else weight
    lhs = wt * (a * sq(yv) + sq(uv)) - sq(kp * pi * yv + kd * uv)
    gy = (sp.Matrix(gv).T * yv)[0]
    rhs = (kp**2 + kd**2 * a) * gy**2 + sq(kp * uv - kd * a * pi * yv) / a
    return [
        identity(
            "(kp^2/a + kd^2)(a |y|^2 + |u|^2) - |kp pi y + kd u|^2 = (kp^2 + kd^2 a)(g^T y)^2 + |kp u - kd a pi y|^2/a "
            "(pi = I - g g^T, |g| = 1)",
            sp.expand(a * (lhs - rhs)),
            Domain(unit_vectors=[gv], real=[*yv, *uv], positive=[kp, kd, a]),
        ),
        _sign(
            "the right side is >= 0: (kp^2 + kd^2 a)(g^T y)^2 + |kp u - kd a pi y|^2/a",
            rhs,
            "a sum of squares with positive weights",
        ),
    ]


@claim(
    "compositional.coupling",
    "validated route (issues #12, #24): region.py (a), the coupling constants L_ij",
    "|kp pi y + kd u|^2 <= (kp^2/a + kd^2)(a |y|^2 + |u|^2) for the bearing projector pi = I - g g^T (|g| = 1), "
    "y, u in R^3 and a > 0",
    "(kp^2/a + kd^2)(a |y|^2 + |u|^2) - |kp pi y + kd u|^2 = (kp^2 + kd^2 a)(g^T y)^2 + |kp u - kd a pi y|^2/a",
    "symbolic identity",
    "g in S^2; kp, kd, a > 0",
)
def _coupling():
    return finish(
        coupling_steps(),
        "an exact identity modulo |g| = 1 (Groebner) and the sign of a weighted sum of squares",
    )


def q_coordinates_steps(m: int, *, kd_factor: int = 1) -> list[Step]:
    """Steps of compositional.q_coordinates for m parents (``kd_factor != 1`` is a test mutation:
    a wrong shift q = u + kd_factor kd sum_j (y_i - y_j))."""
    kp, kd = sp.symbols("k_p k_d", positive=True)
    W = sp.Matrix(3, 3, sp.symbols("w0:9"))  # any 3x3 matrix in place of w K (the identity is linear)
    yi = sp.Matrix(sp.symbols("yi0:3"))
    ui = sp.Matrix(sp.symbols("ui0:3"))
    ys = [sp.Matrix(sp.symbols(f"y{j}_0:3")) for j in range(m)]
    us = [sp.Matrix(sp.symbols(f"u{j}_0:3")) for j in range(m)]
    Pd = [sp.Matrix(3, 3, sp.symbols(f"pd{j}_0:9")) for j in range(m)]  # pi(dh_ij), any matrices
    Pg = [sp.Matrix(3, 3, sp.symbols(f"pg{j}_0:9")) for j in range(m)]  # pi(g_ij), any matrices
    I3 = sp.eye(3)
    # the rotating-frame error equations (region.py: z_i' = M_i(G) z_i + sum_j c_ij; rotating.error_equations)
    dyi = W * yi + ui
    dui = W * ui - kd * sum((ui - u for u in us), sp.zeros(3, 1)) - kp * sum(
        (Pg[j] * (yi - ys[j]) for j in range(m)), sp.zeros(3, 1)
    )
    dys = [W * ys[j] + us[j] for j in range(m)]  # each parent's y-equation (leader: y = u = 0)
    q = ui + kd_factor * kd * sum((yi - y for y in ys), sp.zeros(3, 1))
    dq = dui + kd_factor * kd * sum((dyi - dy for dy in dys), sp.zeros(3, 1))
    S = sum(Pd, sp.zeros(3, 3))
    km = kd * m
    # x' = A x + sum_j X_j y_j + E p with A = [[W - kd m I, I], [-kp S, W]], X_j = [kd I; kp pi(dh_j)]
    p = -kp * sum((( Pg[j] - Pd[j]) * (yi - ys[j]) for j in range(m)), sp.zeros(3, 1))
    rhs_y = (W - km * I3) * yi + q + kd * sum(ys, sp.zeros(3, 1))
    rhs_q = -kp * S * yi + W * q + kp * sum((Pd[j] * ys[j] for j in range(m)), sp.zeros(3, 1)) + p
    T = sp.Matrix(sp.BlockMatrix([[I3, sp.zeros(3, 3)], [km * I3, I3]]))
    Ti = sp.Matrix(sp.BlockMatrix([[I3, sp.zeros(3, 3)], [-km * I3, I3]]))
    B = sp.Matrix(sp.BlockMatrix([[W, I3], [-kp * S, W - km * I3]]))
    A = sp.Matrix(sp.BlockMatrix([[W - km * I3, I3], [-kp * S, W]]))
    u_back = q - km * yi + kd * sum(ys, sp.zeros(3, 1))
    return [
        identity(f"y_i' in x-coordinates ({m} parent(s))", list(sp.expand(dyi - rhs_y))),
        identity(f"q_i' in x-coordinates ({m} parent(s))", list(sp.expand(dq - rhs_q))),
        identity("A = T B T^{-1}, T^{-1} T = I", list(sp.expand(T * B * Ti - A)) + list(sp.expand(Ti * T - sp.eye(6)))),
        identity("u_i = C_u x_i + kd sum_j y_j, C_u = [-kd m I, I]", list(sp.expand(u_back - ui))),
    ]


@claim(
    "compositional.q_coordinates",
    "validated route (issue #24): peakgain.py, the coordinates in which a parent enters by its position error only",
    "For follower i with m parents (rotating-frame errors of region.py, every bearing defined), q_i := u_i + kd sum_j (y_i - y_j) "
    "and x_i = (y_i, q_i) satisfy x_i' = A_i x_i + sum_j [kd I; kp pi(dh_ij)] y_j + [0; I] p_i with A_i = T B_i T^{-1}, "
    "T = [[I, 0], [kd m I, I]], p_i = -kp sum_j (pi(g_ij) - pi(dh_ij)) (y_i - y_j), and u_i = [-kd m I, I] x_i + kd sum_j y_j",
    "y' = W y + u; u' = W u - kd sum_j (u_i - u_j) - kp sum_j pi(g_ij)(y_i - y_j); parents y_j' = W y_j + u_j",
    "symbolic identity",
    "checked with W, pi(dh_ij), pi(g_ij) arbitrary symbolic 3x3 matrices (the identity is linear in them) for m = 1, 2, 3 "
    "parents (the specs allow more: the sum over j is term by term the same)",
)
def _q_coordinates():
    steps = [st for m in (1, 2, 3) for st in q_coordinates_steps(m)]
    return finish(steps, "the x-coordinate equations reduce to 0 for m = 1, 2, 3 parents")


@claim(
    "compositional.peak_gain_entry",
    "validated route (issue #24): compose.kernel_enter, the peak-gain entry test of one follower",
    "With x_i as in compositional.q_coordinates, G[C, X](r) >= int_0^oo ||C e^{A_i tau} X|| e^{r tau} dtau and "
    "H >= sup_tau ||C e^{A_i tau} X|| e^{r tau} (peakgain.py, rigorous), every parent j with "
    "sup_{s >= 0} e^{r s}|y_j(t_i + s)| <= c_j, and the homogeneous bound alpha >= sup_s e^{r s}|C_y e^{A_i s} x_i(t_i)|: "
    "if Y > alpha + sum_j G[C_y, X_j] c_j + kp G[C_y, E] sum_j S_j (Y + c_j)/(s|d_ij|) with sup_{t >= t_i}|y_i - y_j| <= S_j "
    "< s|d_ij| (first proven with r = 0 and (Y + c_j)^2 in place of S_j (Y + c_j)), then |y_i(t_i + s)| < Y e^{-r s} for "
    "all s >= 0 and every bearing of i stays defined",
    "x_i(t_i + s) = e^{A s} x_i(t_i) + int_0^s e^{A (s - v)} (sum_j X_j y_j + E p_i)(t_i + v) dv; "
    "|p_i| <= kp sum_j |y_i - y_j|^2/(s|d_ij|); first exit time",
    "symbolic inequality",
    "compositional.q_coordinates; ||pi(g) - pi(dh)||_2 = sin angle(g, dh) and angle(q, d) <= arcsin(|q - s d|/(s|d|)) for "
    "|q - s d| < s|d| (rotating.cap_angle); the piecewise bounds of peakgain.py (float stepping with a rigorous P-norm "
    "error bound, arb enclosures of e^{A Delta}, interpolation error Delta^2/8 sup ||f''||, the certificate's tail)",
)
def _peak_gain_entry():
    return finish(
        [
            argument(
                "variation of constants and the weighted convolution bound",
                "the x_i equation is linear in x_i with the inputs y_j and p_i, so x_i(t_i + s) is given by the variation of "
                "constants formula; multiplying by e^{r s} and using e^{r s} = e^{r (s - v)} e^{r v}, "
                "e^{r s}|C_y x_i(t_i + s)| <= alpha + sum_j G_j sup_v e^{r v}|y_j| + G_E sup_v e^{r v}|p_i| (the L1 norm of "
                "the kernel bounds the convolution of a bounded signal)",
                fact="variation of constants for linear ODEs; Young's inequality ||h * f||_oo <= ||h||_1 ||f||_oo",
            ),
            argument(
                "first exit time",
                "alpha >= |y_i(t_i)| and Y > alpha, so e^{r s}|y_i(t_i + s)| < Y near s = 0. If it reached Y, let s* be the "
                "first such time: on [0, s*] |y_i - y_j| <= S_j < s|d_ij| keeps the bearings defined and |p_i| <= kp sum_j "
                "S_j |y_i - y_j|/(s|d_ij|), so the bound above gives e^{r s*}|y_i(t_i + s*)| < Y, a contradiction. The same "
                "argument with r = 0 proves the peak bound and S_j first; the solution exists for all s (it stays in a "
                "compact subset of the domain, compositional.invariance)",
                fact="continuity of the solution (first-exit-time argument, Khalil Sec. 3.3)",
            ),
        ],
        "prose (variation of constants, L1 kernel bound, first exit time), labelled as such",
    )
