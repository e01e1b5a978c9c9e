"""Rigorous steps for expression motions (issue #16): ball evaluators and the proofs of
periodicity, bounds and PE level.  Reference values are closed forms derived here or mpmath
values at high precision, never numbers from the code under test."""

from __future__ import annotations

import math
import random
import time

import flint  # a hard dependency (pyproject): a missing flint must fail, not skip
import mpmath
import pytest
import sympy
from bearcert.errors import SpecError
from bearcert.expr import parse_expression
from bearcert.model.arbexpr import compile_exprs, lower, precision, upper
from bearcert.model.exprproof import (
    period_candidates,
    prove_bounds,
    prove_pe_level,
    prove_period,
)
from bearcert.status import Evidence, Status

arb = flint.arb

T = sympy.Symbol("t", real=True)


def P(text):
    return parse_expression(text, "test")


def agents(*rows):
    return [[P(c) for c in row] for row in rows]


def soon(seconds=20.0):
    """A work budget large enough for these proofs; ``seconds`` (x4) only as the safety net."""
    from bearcert.model.budget import WorkBudget

    return WorkBudget(10**6, 4 * seconds, "test")


# ----------------------------------------------------------------------------- arbexpr
EXPRS = [
    "cos(t) + 0.75*sin(t)",
    "exp(sin(2*t))*atan(t - 1)",
    "sqrt(2 + cos(t))/(1.5 + sin(3*t))",
    "log(3 + tanh(t))*sinh(t/4)",
    "cosh(t/5)**3 - t**2/7",
    "tan(t/4)",
    "(2 + sin(t))**(-3)",
    "t**0.25 * exp(-t)",
]


def test_enclosures_contain_high_precision_values():
    rng = random.Random(16)
    exprs = [P(s) for s in EXPRS]
    exprs += [sympy.diff(e, T) for e in exprs] + [sympy.diff(e, T, 2) for e in exprs]
    comp = compile_exprs(exprs)
    mpmath.mp.dps = 40
    funcs = [sympy.lambdify(T, e, modules="mpmath") for e in exprs]  # independent evaluator
    for _ in range(40):
        a = rng.uniform(0.05, 5.0)
        w = rng.choice([1e-6, 1e-3, 0.05, 0.3])
        balls = comp.ball(arb(a + w / 2, w / 2))
        for _ in range(3):
            x = mpmath.mpf(a) + mpmath.mpf(w) * mpmath.mpf(rng.random())
            for f, b in zip(funcs, balls):
                v = f(x)
                if b.is_finite():
                    assert lower(b) <= v <= upper(b), (f, x, b)


def test_enclosure_is_tight_for_narrow_balls():
    (b,) = compile_exprs([P("sin(t)")]).ball(arb(1.0, 1e-12))
    assert upper(b) - lower(b) < 1e-11
    assert lower(b) <= math.sin(1.0) <= upper(b)


def test_exact_constants_are_enclosed_exactly():
    with precision(300):
        (b,) = compile_exprs([P("pi")]).ball(arb(0))
        mpmath.mp.dps = 90
        assert upper(b) - lower(b) < 1e-80 or b.rad() < 1e-80
        mpmath.mp.dps = 130  # the ball's ends are exact dyadics of <= 300 bits (~ 91 digits)
        lo = mpmath.mpf(b.lower().str(120, radius=False))
        hi = mpmath.mpf(b.upper().str(120, radius=False))
        assert lo <= mpmath.pi <= hi
        (q,) = compile_exprs([P("1/3")]).ball(arb(0))
        assert q.rad() < 1e-80 and (q * 3 - 1).contains(0)


@pytest.mark.parametrize(
    "text,lo,hi",
    [
        ("log(t - 1)", 0.5, 1.5),  # log of a ball reaching <= 0
        ("sqrt(t)", -0.1, 1.0),  # sqrt of a ball reaching < 0
        ("1/t", -0.1, 0.1),  # division by a ball containing 0
        ("tan(t)", 1.5, 1.7),  # across the pole pi/2
        ("t**(1/3)", -1.0, 1.0),  # non-integer power of a ball that is not positive
        ("(t - 1)**(-2)", 0.9, 1.1),
    ],
)
def test_domain_violations_give_non_finite_balls(text, lo, hi):
    (b,) = compile_exprs([P(text.replace("(1/3)", "0.5"))]).ball(arb((lo + hi) / 2, (hi - lo) / 2))
    assert not b.is_finite()


def test_even_power_of_ball_containing_zero_is_nonnegative():
    (b,) = compile_exprs([P("t**2")]).ball(arb(0, 1))
    assert b.is_finite() and lower(b) >= -1e-8 and upper(b) <= 1.0 + 1e-8  # not [-1, 1]


def test_unknown_symbols_are_refused():
    with pytest.raises(NotImplementedError):
        compile_exprs([sympy.Symbol("x") + T])


# ----------------------------------------------------------------------------- periodicity
def test_float_two_pi_is_proven_as_two_pi():
    r = prove_period(agents(["cos(t)", "sin(t)", "0.3"]), 6.283185307179586, budget=soon())
    assert r.status is Status.HOLDS and r.evidence is Evidence.EXACT
    assert r.period == 2 * sympy.pi
    assert "2*pi" in r.detail and "declared 6.28319" in r.detail


def test_candidates_of_a_float_period():
    c = period_candidates(2 * math.pi / 3)
    assert c[0] == 2 * sympy.pi / 3
    assert sympy.Rational(1, 2) in period_candidates(0.5)


def test_exact_period_with_fractional_frequencies():
    comps = agents(["cos(t/3)", "sin(2*t/3)", "cos(t)**2"])
    assert prove_period(comps, 6 * sympy.pi, budget=soon()).status is Status.HOLDS
    bad = prove_period(comps, 2 * sympy.pi, budget=soon())
    assert bad.status is Status.FAILS and bad.component in (0, 1) and bad.t is not None
    # the refutation is real: evaluate the mismatch independently at the reported t
    f = [math.cos, lambda x: math.sin(2 * x)][bad.component]
    x = bad.t / 3 if bad.component == 0 else bad.t / 3
    g = (lambda s: math.cos(s / 3)) if bad.component == 0 else (lambda s: math.sin(2 * s / 3))
    assert abs(g(bad.t + 2 * math.pi) - g(bad.t)) > 1e-3
    del f, x


def test_perturbed_period_is_refuted_with_time():
    # mutation: a period 1e-6 off; the mismatch |cos(t + P) - cos(t)| ~ 6e-6 is far above noise
    comps = agents(["cos(t)", "sin(t)", "0"])
    r = prove_period(comps, 2 * math.pi * (1 + 1e-6), budget=soon())
    assert r.status is Status.FAILS and r.t is not None and r.agent == 1
    p = 2 * math.pi * (1 + 1e-6)
    gap = [abs(math.cos(r.t + p) - math.cos(r.t)), abs(math.sin(r.t + p) - math.sin(r.t))]
    assert gap[r.component] > 1e-7


def test_float_noise_period_is_undecided_not_invalid():
    exact_float = sympy.Rational(*(2 * math.pi).as_integer_ratio())  # the float's exact value
    r = prove_period(agents(["sin(t)", "0", "0"]), exact_float, budget=soon())
    assert r.status is Status.UNDECIDED and r.noise
    assert "2*pi" in r.detail


# ----------------------------------------------------------------------------- bounds
@pytest.mark.parametrize("r,w", [(1.0, 1.0), (2.5, 3.0), (0.4, 0.5)])
def test_sup_velocity_and_acceleration_of_a_circle(r, w):
    comps = agents([f"{r}*cos({w}*t)", f"{r}*sin({w}*t)", "0.2"])
    period = 2 * sympy.pi / sympy.nsimplify(w)
    res = prove_bounds(comps, [], period, budget=soon())
    assert res.bounded.status is Status.HOLDS and res.bounded.evidence is Evidence.VALIDATED
    # closed form: ||v*|| = r w, ||u*|| = r w^2 for all t
    assert r * w <= res.vmax[1] <= r * w * 1.03
    assert r * w * w <= res.umax[1] <= r * w * w * 1.03


def test_min_distance_of_two_circles():
    # ||p_2 - p_1||^2 = 4 + 1 - 4 cos(t) (radii 2 and 1, rates 1 and 2): min 1 at t = 0, max 3
    comps = agents(["2*cos(t)", "2*sin(t)", "0"], ["cos(2*t)", "sin(2*t)", "0"])
    res = prove_bounds(comps, [(2, 1)], 2 * sympy.pi, budget=soon())
    assert res.bearings.status is Status.HOLDS
    assert 0.97 <= res.dmin[(2, 1)] <= 1.0


def test_vanishing_relative_position_fails_with_time():
    # p_2 - p_1 = (1 - cos t)(1, 1, 1): zero at t = 0 (and 2 pi) exactly
    comps = agents(["0", "0", "0"], ["1 - cos(t)", "1 - cos(t)", "1 - cos(t)"])
    res = prove_bounds(comps, [(2, 1)], 2 * sympy.pi, budget=soon())
    assert res.bearings.status is Status.FAILS and res.bearings.evidence is Evidence.EXACT
    assert min(abs(res.bearings.t), abs(res.bearings.t - 2 * math.pi)) < 1e-6


def test_pole_is_assumption1_failure_with_time():
    comps = agents(["0", "0", "0"], ["cos(2*t)", "sin(2*t)", "0.3 + 0.1*tan(t)"])
    per = prove_period(comps, math.pi, budget=soon())
    assert per.status is Status.HOLDS and per.period == sympy.pi
    res = prove_bounds(comps, [(2, 1)], per.period, budget=soon())
    assert res.bounded.status is Status.FAILS
    assert "Assumption 1 fails: unbounded desired trajectory" in res.bounded.detail
    assert abs(res.bounded.t - math.pi / 2) < 1e-9
    assert not math.isfinite(res.vmax[2])  # never a finite bound


# ----------------------------------------------------------------------------- PE level
def test_pe_level_of_a_bearing_rotating_at_constant_rate():
    # g = (cos t, sin t, 0): A(s) = (1/T) int (I - g g^T) has eigenvalues 1 (z) and
    # 1/2 +/- |sin T| / (2 T) in the plane, for every s: mu = 1/2 - |sin T| / (2 T)
    window = 2.0
    mu = 0.5 - abs(math.sin(window)) / (2 * window)
    res = prove_pe_level(
        [(P("cos(t)"), P("sin(t)"), P("0"))], 2 * sympy.pi, window, budget=soon(), max_cells=1024
    )
    assert res.status is Status.HOLDS and res.evidence is Evidence.VALIDATED
    assert 0.85 * mu <= res.value <= mu
    # derivative bound: ||d/dt pi_g|| = ||g'|| = 1 exactly
    assert 1.0 <= res.dbound <= 1.05


def test_pe_level_of_two_edges_with_closed_form():
    # two neighbours with constant perpendicular bearings x and y: sum pi = diag(1, 1, 2), mu = 1
    res = prove_pe_level(
        [(P("1 + 0*t"), P("0"), P("0")), (P("0"), P("2"), P("0"))], 2 * sympy.pi, 1.0,
        budget=soon(),
    )  # fmt: skip
    assert res.status is Status.HOLDS and 0.9 <= res.value <= 1.0


def test_constant_single_bearing_is_never_proven_pe():
    res = prove_pe_level([(P("1"), P("0.5"), P("0"))], 2 * sympy.pi, 1.0, budget=soon(5))
    assert res.status is Status.UNDECIDED and (res.value is None or res.value <= 0)


def test_pe_budget_ends_with_undecided_and_named_reason():
    # a fast wiggle: the proven derivative bound is ~ 50 * 300 / 1: a 512-cell cap cannot resolve it
    edge = (P("cos(t)"), P("sin(t)"), P("0.3 + 50*sin(300*t)**2"))
    t0 = time.monotonic()
    res = prove_pe_level([edge], 2 * sympy.pi, math.pi, budget=soon(10), max_cells=512)
    assert time.monotonic() - t0 < 12
    assert res.status is Status.UNDECIDED
    assert "varies too fast" in res.detail and res.dbound is not None and res.dbound > 100


def test_spec_period_may_be_an_exact_expression():
    from pathlib import Path

    from bearcert import load_spec

    src = Path(__file__).resolve().parents[1] / "analysis" / "examples" / "orbit-expr.toml"
    text = src.read_text().replace("period = 6.283185307179586", 'period = "2*pi"')
    text = text.replace('period = "2*pi"', 'period = "2*pi"')  # the example may already say so
    spec = load_spec(text)
    assert spec.motion.period_text == "2*pi" and spec.motion.period == 2 * math.pi
    for bad in ('"t"', '"-pi"', '"log(0)"', '"exp(exp(exp(10)))"'):
        with pytest.raises(SpecError, match="motion.period"):
            load_spec(text.replace('period = "2*pi"', f"period = {bad}"))


# ----------------------------------------------------------------------------- wiring
def _orbit_mu_agent2() -> float:
    # p_21* = -(cos t, sin t, 0.3), r^2 = 1.09; over a half period [s, s + pi] (rotate to s = 0):
    # (1/T) int g g^T = (1/1.09) [[1/2, 0, 0], [0, 1/2, 0.6/pi], [0, 0.6/pi, 0.09]], so
    # mu = 1 - lambda_max of that matrix (the 2x2 block in closed form)
    a, b, c = 0.5, 0.6 / math.pi, 0.09
    lmax = max(0.5, (a + c) / 2 + math.sqrt(((a - c) / 2) ** 2 + b * b)) / 1.09
    return 1.0 - lmax


def test_orbit_expr_pe_level_is_proven_and_then_reported_validated():
    from bearcert import examples
    from bearcert.model.formation import Formation
    from bearcert.model.pe import pe_level, pe_validated, proven_level
    from bearcert.status import Evidence

    model = Formation(examples.load("orbit-expr"))
    traj = model.traj
    mu = _orbit_mu_agent2()
    quad = pe_level(traj, 2, math.pi)
    assert quad.derivative_bound is Evidence.VALIDATED and not quad.validated
    assert quad.lower <= mu <= quad.upper
    res = pe_validated(traj, 2, math.pi)
    assert res.status is Status.HOLDS and 0.9 * mu <= res.value <= mu
    after = proven_level(traj, 2, math.pi)
    assert after.validated and after.lower == res.value and after.method == "validated cover"
    # no order dependence (issue #23): the quadrature is the quadrature, before or after a proof
    assert pe_level(traj, 2, math.pi) == quad
    b = traj.motion.bounds_proof()
    # closed forms: ||v_2*|| = 1; ||v_3*||^2 = 1.5625 - 1.5 sin 2t, max 1.75; min ||p_21*|| = sqrt(1.09)
    assert 1.0 <= b.vmax[2] <= 1.02 and 1.75 <= b.vmax[3] <= 1.78
    assert 0.98 * math.sqrt(1.09) <= b.dmin[(2, 1)] <= math.sqrt(1.09)


@pytest.mark.slow
def test_orbit_expr_motion_hypotheses_are_rigorous():
    from bearcert import examples
    from bearcert.certificate.certify import certify

    cert = certify(examples.load("orbit-expr"))
    mot = [h for h in cert.hypotheses if "Assumption 1" in h.name]
    assert len(mot) >= 5  # periodicity, bounded, bearings, PE of both followers
    assert all(h.status is Status.HOLDS and h.rigorous for h in mot), [
        (h.name, h.evidence) for h in mot if not h.rigorous
    ]
    assert cert.verdict.value != "NOT_CERTIFIED"
