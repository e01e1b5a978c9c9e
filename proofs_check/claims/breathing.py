"""Similarity motions with a time-varying scale (issue #25 item 1): the rotating-frame error
equations with s(t), the phase states that keep the validated enclosure autonomous, the initial
data with the s'(0) term, and the s_min argument for the caps, distances and pairs
(docs/validated note, section 1b; analysis/model/validated/system.py, route.py, pairs.py)."""

from __future__ import annotations

import sympy as sp

from ..core import EV_SIGN, PROVEN, UNDECIDED, Domain, Step, skew, unit_vector
from ..registry import claim
from ..steps import identity, matrix_eq
from ._symbols import I3, finish
from .rotating import rproj


def _vec(name: str) -> sp.Matrix:
    return sp.Matrix(sp.symbols(f"{name}1:4", real=True))


def _sign_step(name: str, expr: sp.Expr, what: str, *, sign: int = 1) -> Step:
    """expr >= 0 by sympy's sign inference on symbols declared positive / nonnegative
    (``sign = -1``: a test mutation, the negated expression)."""
    e = sp.expand(sign * expr)
    ok = e.is_nonnegative is True
    return Step(name, PROVEN if ok else UNDECIDED, EV_SIGN, f"{what}: {e} is nonnegative: {ok}")


@claim(
    "breathing.error_equations",
    "issue #25 item 1: the rotating-frame error equations with a time-varying scale "
    "(eqs. [eq:states_f], [eq:ui] with p*_i = c(t) + s(t) R(t)^T p*_i(0))",
    "With p*_i(t) = c(t) + s(t) R(t)^T p0_i (any translation c(t), any scale s(t) > 0), e_i = p_i - p*_i, "
    "y = R e, u = R e': y' = w K y + u and u' = w K u + sum_j [kp pi(q_ij)(y_j - y_i) + kd (u_j - u_i)] with "
    "q_ij = s(t) d_ij + y_j - y_i, d_ij = p0_j - p0_i; kp pi(q)(y_j - y_i) = kp (s g(q) - s d), g(q) = q (q.d)/(q.q); "
    "sigma = sin(f t + phi), kappa = cos(f t + phi) solve sigma' = f kappa, kappa' = -f sigma with "
    "sigma(0) = sin(phi), kappa(0) = cos(phi); u_i(0) = (v_i - v_L) + s(0) w a x b - s'(0) b, b = p0_i - p0_L; "
    "the Jacobian at Z = 0 does not depend on s and dh/ds = 0 there",
    "p*_j - p*_i = s R^T d_ij;  R p_ij = s d_ij + y_j - y_i;  -kp pi(p_ij) p*_ij = kp pi(p_ij)(e_j - e_i);  "
    "d/dt p*(0) = c'(0) + s'(0) p0 - s(0) w K p0;  dh/ds = -kp (d - g) + (dh/dq) d",
    "symbolic identity",
    "a generic unit axis, R by Rodrigues (modulo |a| = 1, cos^2 + sin^2 = 1); at each t the scale is the "
    "number s(t) > 0 (the identities are pointwise in t; the derivative at 0 uses s(t) = s0 + s1 t + s2 t^2, "
    "exact for the first derivative at t = 0)",
)
def _error_equations():
    t = sp.Symbol("t", real=True)
    w, s, f = sp.symbols("w s f", positive=True)
    phi = sp.Symbol("phi", real=True)
    a = unit_vector("a")
    Ka = skew(a)
    co, si = sp.symbols("co si", real=True)
    Ra = I3 + si * Ka + (1 - co) * Ka * Ka  # R(t) at one t, cos(wt) = co, sin(wt) = si
    unit = [a, (co, si)]
    d, x, p0i, p0j, c = (_vec(n) for n in ("d", "x", "p", "r", "c"))
    dom = Domain(unit_vectors=unit, positive=[s], real=[*d, *x, *p0i, *p0j, *c])
    # kp pi(q)(y_j - y_i) with q = s d + dy: the form the right-hand side evaluates (system.py)
    dy, kp = _vec("y"), sp.Symbol("kp", positive=True)
    q = s * d + dy
    qd, qq = (q.T * d)[0], (q.T * q)[0]
    g = q * qd / qq
    h = kp * rproj(q) * dy
    # dh/ds and the Jacobian in dy, at dy = 0 and in general (system.jac_interval)
    Dg = (qd * I3 + q * d.T) / qq - 2 * qd * q * q.T / qq**2
    dhds = -kp * (d - g) + s * kp * Dg * d
    zero = {v: 0 for v in dy}
    dh = Domain(positive=[s, kp], real=[*d, *dy])
    # the desired trajectory's derivative at t = 0 (generic second-order s(t), c(t))
    s0, s1, s2 = sp.symbols("s0 s1 s2", real=True)
    c0, c1, c2, p0 = (_vec(n) for n in ("c0_", "c1_", "c2_", "p0_"))
    RTt = I3 - sp.sin(w * t) * Ka + (1 - sp.cos(w * t)) * Ka * Ka  # R(t)^T
    pstar = c0 + c1 * t + c2 * t**2 + (s0 + s1 * t + s2 * t**2) * RTt * p0
    vstar0 = pstar.diff(t).subs(t, 0)
    di = Domain(unit_vectors=[a], positive=[w], real=[s0, s1, s2, *c0, *c1, *c2, *p0])
    # u_i(0) = e_i'(0) - e_L'(0) with v*_i(0) - v*_L(0) from the step above (b = p0_i - p0_L)
    vi, vl, b = (_vec(n) for n in ("vi", "vl", "b"))
    vs_i = c1 + s1 * (p0 + b) - s0 * w * Ka * (p0 + b)  # v*_i(0), p0_i = p0_L + b
    vs_l = c1 + s1 * p0 - s0 * w * Ka * p0
    u0 = (vi - vs_i) - (vl - vs_l)
    tt = sp.Symbol("tt", real=True)
    steps = [
        matrix_eq(
            "p*_j(t) - p*_i(t) = s(t) R(t)^T d_ij: the translation c(t) cancels (generic unit axis)",
            (c + s * Ra.T * p0j) - (c + s * Ra.T * p0i),
            s * Ra.T * (p0j - p0i),
            dom,
        ),
        matrix_eq(
            "R p_ij = s(t) d_ij + y_j - y_i with p_ij = s(t) R^T d_ij + e_j - e_i (generic unit axis)",
            Ra * (s * Ra.T * d + x),
            s * d + Ra * x,
            dom,
        ),
        matrix_eq(
            "[eq:ui]: -kp pi(p_ij) p*_ij = kp pi(p_ij)(e_j - e_i) for p_ij = p*_ij + e_j - e_i "
            "(pi(p) p = 0): the feedforward u*_i cancels the desired acceleration whatever s(t), c(t)",
            -kp * rproj(c + x) * c,
            kp * rproj(c + x) * x,
            Domain(positive=[kp], real=[*c, *x]),
        ),
        matrix_eq(
            "kp pi(q)(y_j - y_i) = kp (s g(q) - s d), q = s d + y_j - y_i, g = q (q.d)/(q.q)",
            h,
            kp * (s * g - s * d),
            dh,
        ),
        matrix_eq(
            "dh/ds = -kp (d - g) + (dh/dq) d with dh/dq = s kp Dg(q) (system.jac_interval)",
            h.diff(s),
            dhds,
            dh,
        ),
        matrix_eq(
            "dh/ds = 0 at y_j - y_i = 0: the phase column of the Jacobian vanishes at Z = 0",
            dhds.xreplace(zero),
            sp.zeros(3, 1),
            dh,
        ),
        matrix_eq(
            "Jacobian in (y_i, y_j) at Z = 0 is kp [-pi(d), pi(d)] for every s > 0 (scale-free)",
            h.jacobian(list(dy)).xreplace(zero),
            kp * rproj(d),
            dh,
        ),
        identity(
            "phase states: sigma = sin(f t + phi), kappa = cos(f t + phi) solve sigma' = f kappa, "
            "kappa' = -f sigma, with sigma(0) = sin(phi), kappa(0) = cos(phi)",
            [
                sp.diff(sp.sin(f * tt + phi), tt) - f * sp.cos(f * tt + phi),
                sp.diff(sp.cos(f * tt + phi), tt) + f * sp.sin(f * tt + phi),
                sp.sin(f * 0 + phi) - sp.sin(phi),
                sp.cos(f * 0 + phi) - sp.cos(phi),
            ],
            Domain(positive=[f], real=[phi, tt]),
        ),
        matrix_eq(
            "p*'(0) = c'(0) + s'(0) p0 - s(0) w K p0 (R(0) = I, (R^T)'(0) = -w K; generic unit axis)",
            vstar0,
            c1 + s1 * p0 - s0 * w * Ka * p0,
            di,
        ),
        matrix_eq(
            "u_i(0) = e_i'(0) - e_L'(0) = (v_i - v_L) + s(0) w a x b - s'(0) b, b = p0_i - p0_L "
            "(route._initial_arb, system.initial_state)",
            u0,
            (vi - vl) + s0 * w * Ka * b - s1 * b,
            Domain(unit_vectors=[a], positive=[w], real=[s0, s1, *c1, *p0, *vi, *vl, *b]),
        ),
    ]
    return finish(
        steps,
        "with the phase as two states the rotating-frame system is autonomous; the scale enters "
        "only q_ij, and not the linearisation at Z = 0",
    )


def scale_caps_steps(*, sign: int = 1) -> list[Step]:
    """Steps of breathing.scale_caps (``sign = -1`` is a test mutation)."""
    A, smin, Dn, S = sp.symbols("A s_min D S", positive=True)
    delta = sp.Symbol("delta", nonnegative=True)
    mean = sp.Symbol("mean", positive=True)
    u = sp.Symbol("u", nonnegative=True)  # u = (1 + sigma)/2 in [0, 1]
    v = sp.Symbol("v", nonnegative=True)  # v = (1 - sigma)/2 = 1 - u
    sig_u = 2 * u - 1
    sig_v = 1 - 2 * v
    s_of = lambda amp, sig: mean + amp * sig  # noqa: E731
    fvar = sp.Symbol("f", positive=True)
    x, aa, bb, dd, ww = (_vec(n) for n in ("x", "a", "b", "D", "w"))
    lam = sp.Symbol("lam", real=True)
    seg = x - aa - lam * (bb - aa)
    scaled = fvar * x - fvar * aa - lam * (fvar * bb - fvar * aa)
    return [
        _sign_step(
            "s(t) - s_min = amp sigma + |amp| >= 0 for sigma in [-1, 1], amp = A > 0 (sigma = 2u - 1)",
            s_of(A, sig_u) - (mean - A),
            "amp > 0",
            sign=sign,
        ),
        _sign_step(
            "s(t) - s_min >= 0 for amp = -A < 0 (sigma = 1 - 2v)",
            s_of(-A, sig_v) - (mean - A),
            "amp < 0",
            sign=sign,
        ),
        _sign_step(
            "s_max - s(t) >= 0, s_max = mean + |amp| (amp = A > 0, sigma = 1 - 2v)",
            (mean + A) - s_of(A, sig_v),
            "upper bound",
            sign=sign,
        ),
        _sign_step(
            "s_max - s(t) >= 0 (amp = -A < 0, sigma = 2u - 1)",
            (mean + A) - s_of(-A, sig_u),
            "upper bound",
            sign=sign,
        ),
        _sign_step(
            "monotone in s: with s = s_min + delta (delta >= 0), s|d| sin(theta) - s_min|d| sin(theta) >= 0 "
            "and s|D| - s_min|D| >= 0: a cap test |y_j - y_i| <= s_min|d| sin(theta) (rotating.cap_angle "
            "applied to s(t) d, s(t) > 0: angle(s d + v, s d) = angle(s d + v, d)) and a distance bound "
            "s_min|D| - Y hold with s(t) in place of s_min",
            (smin + delta) * Dn * S - smin * Dn * S + ((smin + delta) * Dn - smin * Dn),
            "delta D (S + 1)",
            sign=sign,
        ),
        matrix_eq(
            "pieces: s D + w = f (s_min D + w/f) with f = s/s_min (pairs.py's factor)",
            (smin * fvar) * dd + ww,
            fvar * (smin * dd + ww / fvar),
            Domain(positive=[smin, fvar], real=[*dd, *ww]),
        ),
        identity(
            "|f z|^2 = f^2 |z|^2 and the point-segment residual scales: |f x - f a - lam (f b - f a)|^2 = "
            "f^2 |x - a - lam (b - a)|^2 for every lam (line of sight homogeneous of degree 1)",
            [
                ((fvar * ww).T * (fvar * ww))[0] - fvar**2 * (ww.T * ww)[0],
                (scaled.T * scaled)[0] - fvar**2 * (seg.T * seg)[0],
            ],
            Domain(positive=[fvar], real=[*ww, *x, *aa, *bb, lam]),
        ),
    ]


@claim(
    "breathing.scale_caps",
    "issue #25 item 1: caps, invariance, distances, every pair and line of sight with s_min",
    "For s(t) = mean + amp sin(f t + phi) and s_min = mean - |amp| > 0: s_min <= s(t) <= mean + |amp| for all t; "
    "every bound the constant-scale route states with s (the cap test |y_j - y_i| < s|d| sin(theta), "
    "|q_ij| >= s|d| - S, ||p_a - p_b|| >= s||p0_a - p0_b|| - |y_a| - |y_b|, the line-of-sight bound) is "
    "nondecreasing in s, so it holds at every t when stated with s_min; on a piece where s/s_min lies in "
    "[f_lo, f_hi], ||s D + w|| = f ||s_min D + w/f|| >= f_lo (bound of the box s_min D + w [1/f_hi, 1/f_lo])",
    "s - s_min = |amp| (1 +- sigma) >= 0;  (s - s_min)|d| sin(theta) >= 0;  s D + w = f (s_min D + w/f)",
    "symbolic identity",
    "|sigma| <= 1 (sigma = sin); s_min > 0; the constant-scale bounds hold pointwise in t with s = s(t) "
    "(breathing.error_equations: the equations at time t are those of the constant scale s(t))",
)
def _scale_caps():
    return finish(
        scale_caps_steps(),
        "s_min bounds the scale below for all t; the caps, distances and pairs stated with it hold",
    )
