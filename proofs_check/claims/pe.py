"""Definition 1 [def:pe of matrix] for rotations: the window average and its closed form."""

from __future__ import annotations

import sympy as sp

from ..core import Domain, skew, unit_vector
from ..registry import claim
from ..steps import identity, rule
from ._symbols import I3, finish


@claim(
    "pe.rotation_window",
    "Definition 1 [def:pe of matrix] with the Remark after Theorem 1 (used by analysis/pe.py)",
    "For R(t) = exp(w t [a]x), the window average of R^T M R over [t, t+T] equals R(t)^T A(0) R(t): every window has the spectrum of A(0)",
    "R(t + s) = R(t) R(s) (Rodrigues, angle addition) => int_t^{t+T} R(tau)^T M R(tau) dtau = R(t)^T [int_0^T R(s)^T M R(s) ds] R(t)",
    "symbolic identity",
    "a in S^2; angles th, ph real",
)
def _pe_rot():
    a = unit_vector("a")
    th, ph = sp.symbols("th ph", real=True)
    K = skew(a)

    def R(x):
        return I3 + sp.sin(x) * K + (1 - sp.cos(x)) * K * K

    diff = sp.expand(sp.expand_trig(R(th + ph) - R(ph) * R(th)))
    ct, st_, cp, sp_ = sp.symbols("ct st cp sp", real=True)
    poly = diff.xreplace({sp.cos(th): ct, sp.sin(th): st_, sp.cos(ph): cp, sp.sin(ph): sp_})
    d = Domain(unit_vectors=[a, (ct, st_), (cp, sp_)])
    add = identity("R(th + ph) = R(ph) R(th) (modulo |a| = 1, cos^2 + sin^2 = 1)", list(poly), d)
    orth = identity(
        "R(th)^T R(th) = I (orthogonal)",
        list(sp.expand(R(th).T * R(th) - I3).xreplace({sp.cos(th): ct, sp.sin(th): st_})),
        Domain(unit_vectors=[a, (ct, st_)]),
    )
    steps = [
        add,
        orth,
        rule(
            "factor R(t) out of the integral",
            "integral-linear",
            [add, orth],
            "tau = t + s: R(tau)^T M R(tau) = R(t)^T [R(s)^T M R(s)] R(t), so the window average over "
            "[t, t+T] is R(t)^T A(0) R(t), with the spectrum of A(0)",
        ),
    ]
    return finish(steps, "every window average is R(t)^T A(0) R(t)")


@claim(
    "pe.rotation_average",
    "Definition 1 [def:pe of matrix] for rotations: the closed form of A(0) used by analysis/model/pe.py and proofs_check/exact_pe.py",
    "R(th)^T M0 R(th) = C0 + C1 cos th + S1 sin th + C2 cos 2th + S2 sin 2th with C0 = P M0 P + (Pp M0 Pp - K M0 K)/2, "
    "C1 = P M0 Pp + Pp M0 P, S1 = P M0 K - K M0 P, C2 = (Pp M0 Pp + K M0 K)/2, S2 = (Pp M0 K - K M0 Pp)/2 (P = a a^T, Pp = I - P, K = [a]x); "
    "(1/T) int_0^T of cos(w tau), sin(w tau), cos(2 w tau), sin(2 w tau) = sin(wT)/(wT), (1 - cos wT)/(wT), sin(2wT)/(2wT), (1 - cos 2wT)/(2wT)",
    "R(th) = P + cos th Pp + sin th K (Rodrigues)",
    "symbolic identity",
    "a in S^2, M0 symmetric, w T != 0",
)
def _pe_avg():
    a = unit_vector("a")
    co, si = sp.symbols("co si", real=True)
    M0 = sp.Matrix(3, 3, lambda r, c: sp.Symbol(f"M{min(r, c)}{max(r, c)}", real=True))
    av = sp.Matrix(a)
    P = av * av.T
    Pp = I3 - P
    K = skew(a)
    R = P + co * Pp + si * K
    C0 = P * M0 * P + (Pp * M0 * Pp - K * M0 * K) / 2
    C1 = P * M0 * Pp + Pp * M0 * P
    S1 = P * M0 * K - K * M0 * P
    C2 = (Pp * M0 * Pp + K * M0 * K) / 2
    S2 = (Pp * M0 * K - K * M0 * Pp) / 2
    c2, s2 = 2 * co**2 - 1, 2 * si * co
    d = Domain(unit_vectors=[a, (co, si)], real=list(M0.free_symbols))
    Rr = I3 + si * K + (1 - co) * K * K
    w, T, tau = sp.symbols("w T tau", positive=True)
    # antiderivatives F_k of the harmonics f_k: F_k' = f_k, and (F_k(T) - F_k(0))/T the stated average
    harm = [
        (sp.cos(w * tau), sp.sin(w * tau) / w, sp.sin(w * T) / (w * T)),
        (sp.sin(w * tau), -sp.cos(w * tau) / w, (1 - sp.cos(w * T)) / (w * T)),
        (sp.cos(2 * w * tau), sp.sin(2 * w * tau) / (2 * w), sp.sin(2 * w * T) / (2 * w * T)),
        (
            sp.sin(2 * w * tau),
            -sp.cos(2 * w * tau) / (2 * w),
            (1 - sp.cos(2 * w * T)) / (2 * w * T),
        ),
    ]
    avg = [sp.diff(F, tau) - f for f, F, _ in harm] + [
        (F.subs(tau, T) - F.subs(tau, 0)) / T - a for _, F, a in harm
    ]
    steps = [
        identity("Rodrigues: I + sin K + (1 - cos) K^2 = P + cos Pp + sin K", list(Rr - R), d),
        identity(
            "R^T M0 R = C0 + C1 cos + S1 sin + C2 cos 2th + S2 sin 2th",
            list(R.T * M0 * R - (C0 + C1 * co + S1 * si + C2 * c2 + S2 * s2)),
            d,
        ),
        identity("S1, S2 are symmetric", list(S1 - S1.T) + list(S2 - S2.T), d),
        (
            anti := identity(
                "antiderivatives of the harmonics: F' = f and (F(T) - F(0))/T = the stated average",
                avg,
            )
        ),
        rule(
            "window averages of the harmonics",
            "fundamental-theorem",
            [anti],
            "f = cos(w tau), sin(w tau), cos(2 w tau), sin(2 w tau) on [0, T], F above",
        ),
    ]
    return finish(
        steps, "A(0) is affine in the four harmonic averages, with symmetric coefficient matrices"
    )


@claim(
    "remark.static_not_pe",
    "Section 3, the remark after Definition [def:relaxedLFF]: 'for the static case ... g_21 is not PE'",
    "A constant bearing g is not PE: every window average of pi_g is pi_g, and g^T pi_g g = 0, so no mu > 0 works",
    "(1/T) int_t^{t+T} pi_g = pi_g;  mu I <= pi_g  =>  mu = mu g^T g <= g^T pi_g g = 0",
    "symbolic identity",
    "g in S^2 constant (v_ij = 0), any T > 0",
)
def _static():
    g = unit_vector("g")
    t, tau = sp.symbols("t tau", real=True)
    T = sp.Symbol("T", positive=True)
    P = I3 - sp.Matrix(g) * sp.Matrix(g).T
    avg = P.applyfunc(lambda e: sp.integrate(e, (tau, t, t + T)) / T)
    mu = sp.Symbol("mu", positive=True)
    gv = sp.Matrix(g)
    d = Domain(unit_vectors=[g], real=[t], positive=[T, mu])
    steps = [
        identity("window average of the constant pi_g is pi_g", list(avg - P), d),
        identity("g^T pi_g g = 0", (gv.T * P * gv)[0], d),
        identity(
            "g^T (pi_g - mu I) g = -mu < 0: mu I <= pi_g fails for every mu > 0",
            (gv.T * (P - mu * I3) * gv)[0] + mu,
            d,
        ),
    ]
    return finish(steps, "a constant bearing has PE level 0 over every window")
