"""The comparison steps of the validated route (issue #12): cascade bounds without hypothesis H."""

from __future__ import annotations

import sympy as sp

from ..registry import claim
from ..steps import argument, identity, rule
from ._symbols import finish
from .cascade import integral_bound_steps, resonant_bound_steps


@claim(
    "validated.integral_bound",
    "validated route (issue #12), cascade of certified envelopes; Proposition [prop:rate] tightened",
    "int_0^t e^{-a(t-s)} e^{-b s} ds <= e^{-min(a,b) t}/|a - b| for a != b (a, b > 0)",
    "int_0^t e^{-a(t-s)} e^{-b s} ds = (e^{-bt} - e^{-at})/(a - b)",
    "symbolic identity",
    "a, b > 0, a != b",
)
def _int_bound():
    return finish(
        integral_bound_steps(),
        "closed form of the convolution and the dropped negative term, machine-checked",
    )


@claim(
    "validated.resonant_bound",
    "validated route (issue #12), equal rates in the cascade",
    "t e^{-a t} <= e^{-a' t}/(e (a - a')) for 0 < a' < a and t >= 0",
    "max_t t e^{-(a - a') t} = 1/(e (a - a')) at t = 1/(a - a')",
    "symbolic identity",
    "0 < a' < a",
)
def _res_bound():
    return finish(resonant_bound_steps(), "h(t) = t e^{-d t} has its maximum 1/(e d) at t = 1/d")


@claim(
    "validated.first_exit",
    "validated route (issue #12): the certified region is forward invariant",
    "If V = z^T P z satisfies V' <= -2 lambda V at every z of the sublevel set {V <= c} (all bearings in the certified cap) and "
    "V(z(t0)) < c, then z(t) stays in the set for all t >= t0 and V(z(t)) <= e^{-2 lambda (t - t0)} V(z(t0))",
    "first exit time t* = inf{t >= t0: V(z(t)) >= c}: on [t0, t*] V' <= -2 lambda V gives V(t*) <= V(t0) < c, a contradiction",
    "symbolic inequality",
    "z absolutely continuous (a classical solution of the closed loop); the cap and the LMI are certified by analysis/",
)
def _first_exit():
    # the comparison lemma on [t0, t*], machine-checked: W = e^{2 l (t - t0)} V has
    # W' = e^{2 l (t - t0)} (V' + 2 l V) <= 0, so W(t) <= W(t0), i.e. V(t) <= e^{-2 l (t - t0)} V(t0)
    t, t0 = sp.symbols("t t0", real=True)
    lam = sp.Symbol("lambda", positive=True)
    V = sp.Function("V")(t)
    W = sp.exp(2 * lam * (t - t0)) * V
    v0, v1 = sp.symbols("V0 V1", real=True)
    flat = (sp.diff(W, t) - sp.exp(2 * lam * (t - t0)) * (sp.diff(V, t) + 2 * lam * V)).subs(
        sp.Derivative(V, t), v1
    ).subs(V, v0)
    prod = identity("W = e^{2 lambda (t - t0)} V: W' = e^{2 lambda (t - t0)} (V' + 2 lambda V) (<= 0 in the set)", flat)
    back = identity(
        "W(t) <= W(t0) is V(t) <= e^{-2 lambda (t - t0)} V(t0)",
        sp.exp(-2 * lam * (t - t0)) * W.subs(V, v0) - v0,
    )
    comparison = rule(
        "comparison on [t0, t*]: V(t) <= e^{-2 lambda (t - t0)} V(t0)",
        "monotone-from-derivative",
        [prod, back],
        "W non-increasing on [t0, t*] where V' <= -2 lambda V",
    )
    return finish(
        [
            prod,
            back,
            comparison,
            argument(
                "first-exit-time argument",
                "suppose t* = inf{t >= t0: V(z(t)) >= c} is finite; by continuity V(z(t*)) = c and z(t) is in the set on "
                "[t0, t*], where V' <= -2 lambda V, so by the comparison step V(z(t*)) <= e^{-2 lambda (t* - t0)} V(z(t0)) "
                "< c: contradiction. Hence t* = oo and the comparison bound holds for all t >= t0",
                fact="continuity of t -> V(z(t)) (the infimum of the closed set {t >= t0: V(z(t)) >= c} "
                "is attained; intermediate value theorem)",
            )
        ],
        "the comparison step is machine-checked; the first-exit step is prose (continuity), labelled as such",
    )


@claim(
    "validated.scale_equivariance",
    "validated route (issue #24, invariances): control law [eq:ui] under a change of length unit",
    "For L > 0 the control law [eq:ui] is homogeneous of degree 1 in the lengths: "
    "u_i(L p, L v; L p*, L v*, L u*) = L u_i(p, v; p*, v*, u*), because pi_{g_ij} depends on "
    "p_ij/|p_ij| only; hence if (p(t), v(t)) solves the closed loop p'' = u for the desired motion "
    "p*(t), then (p(t)/L, v(t)/L) solves it for p*(t)/L with the same gains, every edge error "
    "x~_ij and every inter-agent distance is divided by L, and every rate and time is unchanged",
    "-kp pi(L q) (L p*) + kd (L v~) + L u* = L (-kp pi(q) p* + kd v~ + u*), pi(q) = I - q q^T/(q.q)",
    "symbolic identity",
    "L > 0, q = p_j - p_i != 0",
)
def _scale_equivariance():
    L = sp.Symbol("L", positive=True)
    kp, kd = sp.symbols("k_p k_d", positive=True)
    q = sp.Matrix(sp.symbols("q1:4", real=True))
    ps = sp.Matrix(sp.symbols("pstar1:4", real=True))
    vt = sp.Matrix(sp.symbols("vt1:4", real=True))
    us = sp.Matrix(sp.symbols("ustar1:4", real=True))
    acc = sp.Matrix(sp.symbols("a1:4", real=True))

    def pi(x):
        return sp.eye(3) - x * x.T / (x.T * x)[0, 0]

    def law(q_, ps_, vt_, us_):  # one neighbour's term of [eq:ui] plus the feed-forward
        return -kp * pi(q_) * ps_ + kd * vt_ + us_

    hom = identity(
        "[eq:ui] is homogeneous of degree 1: u(L q, L p*, L v~, L u*) - L u(q, p*, v~, u*) = 0",
        list(law(L * q, L * ps, L * vt, L * us) - L * law(q, ps, vt, us)),
    )
    # the scaled trajectory: P = p/L has P'' = p''/L; with p'' - u(p) = r, P'' - u(P) = r/L
    ode = identity(
        "(p/L)'' - u(p/L, ...) = (p'' - u(p, ...))/L, so p'' = u(p) iff (p/L)'' = u(p/L)",
        list(acc / L - law(q / L, ps / L, vt / L, us / L) - (acc - law(q, ps, vt, us)) / L),
    )
    err = identity(
        "edge errors and distances scale: x~(p/L) = x~(p)/L, |q/L| = |q|/L",
        list((q / L - ps / L) - (q - ps) / L)
        + [sp.sqrt((q.T * q)[0, 0] / L**2) - sp.sqrt((q.T * q)[0, 0]) / L],
    )
    return finish(
        [hom, ode, err],
        "the law's homogeneity, the scaled ODE and the scaling of errors and distances, machine-checked",
    )
