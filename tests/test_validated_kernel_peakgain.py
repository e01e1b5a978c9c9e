"""The peak-gain entry test of the validated route (issue #24; analysis/model/validated/peakgain.py,
claims compositional.q_coordinates and compositional.peak_gain_entry).

* The rigorous gains are upper bounds of the same integrals computed independently here (scipy's
  expm on a grid 8x finer than the module's pieces, trapezoid plus the exact tail of the slowest
  mode is NOT used: the reference stops at the module's own T0 and so is a lower bound of the
  integral), and they are tight (within 10%): a gain that lost a term or a factor fails one side.
* The tail beyond the module's T0 bounds the closed-form tail of the same integral.
* One entry record (compose.kernel_enter at t = 0) against the independent simulator, for a
  follower of the leader started at growing errors: where it enters, |z(t)| stays under its
  envelope; at 30% of the edge, driven at the leader, it must refuse (there the perturbation term
  decides: without it the linear bound is violated, which the mutation test checks).
* A formation the route certifies only through the peak-gain test (the paper example started
  within 5e-4 of the desired state: the comparison test alone cannot enter it, measured) is
  checked against the independent inertial-frame simulator of tests/test_validated_route.py:
  envelopes, times and the every-pair distance at dense samples.
"""

from __future__ import annotations

import dataclasses
from fractions import Fraction

import bearcert
import numpy as np
import pytest
from bearcert import examples
from bearcert.model.formation import Formation
from bearcert.model.validated import compose as cp
from bearcert.model.validated import peakgain, route
from bearcert.model.validated import region as rg
from bearcert.model.validated.lyapunov import exact_rate_float

from .test_region import TWO as TWO_AGENTS
from .test_validated_route import reference


@pytest.fixture(scope="module")
def paper_gains():
    model = Formation(examples.load("paper-pyramid"))
    data = route._build(model)
    certs = rg.certify_formation(data.form, {i: 0.5 for i in data.form.followers})
    loc = cp.prepare(data.form, certs)
    out = {}
    for i in data.form.followers:
        c = loc[i].cert
        out[i] = (c, peakgain.gains(i, c, loc[i].gy, loc[i].gz, exact_rate_float(c.B_float())))
    return out


def _reference_integral(cert, kg, key, r: float, sub: int = 8) -> tuple[float, float]:
    """(integral, sup) of ||C e^{A tau} X||_2 e^{r tau} on [0, T0], independently: A = T B T^-1
    from the float B, scipy expm at ``sub`` points per piece, trapezoid."""
    B = cert.B_float()
    km = float(cert.kd) * cert.m
    T = np.block([[np.eye(3), np.zeros((3, 3))], [km * np.eye(3), np.eye(3)]])
    A = T @ B @ np.linalg.inv(T)
    cn, xn = key
    C = (
        np.hstack([np.eye(3), np.zeros((3, 3))])
        if cn == "y"
        else np.hstack([-km * np.eye(3), np.eye(3)])
    )
    if xn == "E":
        X = np.vstack([np.zeros((3, 3)), np.eye(3)])
    elif xn == "T":
        X = T
    else:
        d = np.array([float(v) for v in cert.ds[xn]])
        X = np.vstack(
            [float(cert.kd) * np.eye(3), float(cert.kp) * (np.eye(3) - np.outer(d, d) / d.dot(d))]
        )
    ts = np.concatenate(
        [np.linspace(t, t + dt, sub, endpoint=False) for t, dt in zip(kg.taus, kg.dts)] + [[kg.T0]]
    )
    vals = np.linalg.norm(_expm_grid(A, ts, C, X), ord=2, axis=(1, 2)) * np.exp(r * ts)
    return float(np.trapezoid(vals, ts)), float(vals.max())


def _expm_grid(A, ts, C, X):
    """C e^{A t} X for every t (eigendecomposition of A, complex; an independent evaluation)."""
    lam, V = np.linalg.eig(A)
    Vi = np.linalg.inv(V)
    CV, ViX = C @ V, Vi @ X
    return np.real(np.einsum("ak,tk,kb->tab", CV, np.exp(np.outer(ts, lam)), ViX))


@pytest.mark.parametrize("key", [("y", 0), ("y", "E"), ("u", "E"), ("y", "T")])
def test_gains_bound_an_independent_quadrature_and_are_tight(paper_gains, key):
    for i in (1, 3):
        cert, kg = paper_gains[i]
        for frac in (Fraction(0), Fraction(1, 2)):
            r = frac * cert.lambda_
            ref_int, ref_sup = _reference_integral(cert, kg, key, float(r))
            gi, hs = float(kg.integral(key, r)), float(kg.sup(key, r))
            assert gi >= ref_int and hs >= ref_sup, (i, key, frac, gi, ref_int, hs, ref_sup)
            assert gi <= 1.1 * ref_int + 1e-9 and hs <= 1.1 * ref_sup + 1e-9, (i, key, frac, gi)


def test_decay_gain_bounds_the_decaying_input_response(paper_gains):
    """D(r) >= sup_s int_0^s f(u) e^{-r (s - u)} du, f = ||C_y e^{A u} E|| e^{r u}, evaluated
    independently by the same quadrature, and D(r) <= G(r) (it is the smaller gain)."""
    cert, kg = paper_gains[3]
    r = cert.lambda_ / 2
    B = cert.B_float()
    km = float(cert.kd) * cert.m
    T = np.block([[np.eye(3), np.zeros((3, 3))], [km * np.eye(3), np.eye(3)]])
    A = T @ B @ np.linalg.inv(T)
    C, E = np.hstack([np.eye(3), np.zeros((3, 3))]), np.vstack([np.zeros((3, 3)), np.eye(3)])
    ts = np.linspace(0.0, kg.T0, 20001)
    f = np.linalg.norm(_expm_grid(A, ts, C, E), ord=2, axis=(1, 2)) * np.exp(float(r) * ts)
    g, best, h = 0.0, 0.0, ts[1] - ts[0]
    for k in range(1, len(ts)):  # g' = f - r g (trapezoid)
        g = g * np.exp(-float(r) * h) + 0.5 * h * (f[k] + f[k - 1] * np.exp(-float(r) * h))
        best = max(best, g)
    dg = float(kg.decay_gain(("y", "E"), r))
    assert best <= dg <= float(kg.integral(("y", "E"), r))
    assert dg <= 1.1 * best


@pytest.fixture(scope="module")
def paper_box():
    """Every initial state within 5e-4 (each coordinate of every follower's position and velocity
    error) of the paper example's desired state: the comparison test alone does not enter the box
    at t = 0 and its enclosure fails (measured), the peak-gain test enters every follower at
    t = 0.  Returns (spec, model, radius, the route's result)."""
    from bearcert.certificate.region import _initial_set

    rad = 5e-4
    spec = examples.load("paper-pyramid")
    model = Formation(spec)
    data = _initial_set(model, "desired", rad)
    route.KERNEL_ENTRY = False
    try:
        alone = route.run(model, data=data, fractions=(0.5,))
    finally:
        route.KERNEL_ENTRY = True
    assert not alone.ok, alone.summary
    res = route.run(model, data=data, fractions=(0.5,))
    assert res.ok, res.summary
    assert res.t_entry == 0.0  # every follower entered at t = 0 (no enclosure)
    assert set(res.peak_gain) == {a.id for a in spec.agents if a.neighbors}
    assert all("peak-gain bound" in e.method for f in res.followers.values() for e in f.envelopes)
    return spec, model, rad, res


def test_the_certificate_rests_on_the_peak_gain_claims_only_where_it_used_them(paper_box):
    """Its step 5b and claims appear where a follower entered by the peak-gain test, and not on
    the paper example from its own initial state (the comparison test alone)."""
    from bearcert.certificate import validated as cv
    from bearcert.certificate.dependencies import _undecided_claims

    _spec, _model, _rad, res = paper_box
    cert = cv._certificate(res, 0.0)
    assert any(s.startswith("5b peak-gain") for s, _e in cert.steps())
    assert cert.to_json()["peak_gain_followers"] == list(res.peak_gain)
    ids = {r.id for r in _undecided_claims(cert)}
    assert "compositional.peak_gain_entry" in ids  # prose: it is rested on
    plain = bearcert.certify(examples.load("paper-pyramid"), tf=30.0).validated
    assert plain.ok and plain.peak_gain == ()
    assert not any(s.startswith("5b") for s, _e in plain.steps())
    assert "compositional.peak_gain_entry" not in {r.id for r in _undecided_claims(plain)}


def _check_corners(paper_box, count: int, tf: float) -> None:
    """``count`` corners of the box (the hardest states) against the independent simulator on
    [0, tf]: every certified envelope and the every-pair distance bound."""
    from bearcert.certificate import falsify as fz

    spec, model, rad, res = paper_box
    env = [e for f in res.followers.values() for e in f.envelopes]
    c, w = fz.centres(model, "desired")
    rng = np.random.default_rng(11)
    for _ in range(count):
        pos, vel = {}, {}
        for a in spec.agents:
            if a.neighbors:
                k = model.traj.index[a.id]
                pos[a.id] = c[k] + rad * (1 - 1e-9) * rng.choice([-1.0, 1.0], 3)
                vel[a.id] = w[k] + rad * (1 - 1e-9) * rng.choice([-1.0, 1.0], 3)
        agents = tuple(
            dataclasses.replace(a, position=tuple(pos[a.id]), velocity=tuple(vel[a.id])) if a.id in pos else a
            for a in spec.agents
        )  # fmt: skip
        t, err, dist = reference(dataclasses.replace(spec, agents=agents), tf, n=4001, pairs=True)
        assert min(float(d.min()) for key, d in dist.items() if len(key) == 2) >= res.min_distance
        for e in env:
            assert e.rate > 0
            assert np.all(err[e.edge] <= e.constant * np.exp(-e.rate * t) * (1 + 1e-9) + 1e-12), (
                e.edge
            )


def test_box_certified_by_the_peak_gain_test_holds_against_an_independent_simulation(paper_box):
    _check_corners(paper_box, 3, 120.0)


@pytest.mark.slow
def test_box_certified_by_the_peak_gain_test_every_corner_long_horizon(paper_box):
    _check_corners(paper_box, 16, 400.0)


def test_tail_bounds_the_closed_form_tail(paper_gains):
    for i in (1, 3):
        cert, kg = paper_gains[i]
        B = cert.B_float()
        km = float(cert.kd) * cert.m
        T = np.block([[np.eye(3), np.zeros((3, 3))], [km * np.eye(3), np.eye(3)]])
        A = T @ B @ np.linalg.inv(T)
        C, E = np.hstack([np.eye(3), np.zeros((3, 3))]), np.vstack([np.zeros((3, 3)), np.eye(3)])
        r = cert.lambda_ / 2
        ts = np.linspace(kg.T0, 12 * kg.T0, 200001)
        f = np.linalg.norm(_expm_grid(A, ts, C, E), ord=2, axis=(1, 2)) * np.exp(float(r) * ts)
        tail_ref = float(np.trapezoid(f, ts))
        tail = kg.W[("y", "E")] * np.exp(float(r) * kg.T0) / float(cert.lambda_ - r)
        assert tail >= tail_ref > 0, (i, tail, tail_ref)


# the two-agent spec of tests/test_region.py, follower 2's initial state appended
TWO = TWO_AGENTS + "position = [POS]\nvelocity = [VEL]\n"


@pytest.mark.parametrize("size, enters", [(0.002, True), (0.02, True), (0.3, False)])
def test_entry_record_at_t0_is_true_or_refused(size, enters):
    """Follower 2 of the leader (edge 1), started ``size`` off towards the leader (position and
    velocity): the record's |z_2(t)| <= Z e^{-r t} must hold against the independent simulator
    (edge (2, 1): ||x~_21|| = |z_2|), and at 0.3 the test must refuse."""
    from fractions import Fraction

    import bearcert

    pos = f"0, {1 - size}, 0"
    vel = f"0, {-3 * size}, 0"
    spec = bearcert.load_spec(TWO.replace("POS", pos).replace("VEL", vel))
    model = Formation(spec)
    data = route._build(model)
    certs = rg.certify_formation(data.form, {1: 0.5})
    loc = cp.prepare(data.form, certs)
    c = loc[1].cert
    kg = peakgain.gains(1, c, loc[1].gy, loc[1].gz, exact_rate_float(c.B_float()))
    kg.mu = rg.sqrt_up(__import__("bearcert").model.validated.lyapunov.lmax_upper([list(x) for x in c.P]))
    lo, hi = route._box(data.Z0)
    x0 = (*peakgain.homogeneous_x(c, lo[:6], hi[:6], np.zeros(3), np.zeros(3)), True)
    rec = cp.kernel_enter(1, 0, Fraction(0), x0, data.form, loc, {}, kg, kg.mu)
    assert isinstance(rec, cp.KEntered) == enters, rec
    t, err, _dist = reference(spec, 60.0, n=6001)
    if enters:
        z = err[(2, 1)]
        assert np.all(z <= float(rec.Z) * np.exp(-float(rec.r) * t) * (1 + 1e-9) + 1e-12)
        # not vacuous: the bound is within 20x of the simulated error at t = 0
        assert float(rec.Z) <= 20 * float(z[0])
    else:
        # the true error reaches the edge's scale: a linear bound from the initial state alone
        # (sup_t |C_y e^{A t} x(0)|, the homogeneous part) is exceeded by the simulation
        hom = float(kg.sup_vec("y", x0[0], x0[1], Fraction(0)))
        assert float(err[(2, 1)].max()) > hom



def test_norm_bounds_do_not_underflow_and_box_sums_round_outward():
    """The reviewer's two rounding gaps: norms of tiny matrices (squares below the smallest
    double) and the sum of the parents' box ends with round-to-nearest (1 + 3 * 2^-54 rounds up)."""
    for scale in (1e-170, 1.0, 1e150):
        M = np.arange(1.0, 10.0).reshape(3, 3) * scale
        exact = float(np.linalg.norm(np.arange(1.0, 10.0).reshape(3, 3), 2)) * scale
        assert peakgain._fro(M[None])[0] >= exact and peakgain._spec(M[None])[0] >= exact
        assert peakgain._spec(M[None])[0] <= 1.01 * exact
    lo = route._outward_sum([np.array([1.0]), np.array([2.0**-54]), np.array([2.0**-53])], -np.inf)
    hi = route._outward_sum([np.array([1.0]), np.array([2.0**-54]), np.array([2.0**-53])], np.inf)
    exact = Fraction(1) + Fraction(3, 2**54)
    assert Fraction(float(lo[0])) <= exact <= Fraction(float(hi[0]))
